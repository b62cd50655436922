"""The C backend: the compiled parametric library through cffi."""
