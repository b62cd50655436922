"""The NumPy backend: the generated NumPy kernels."""
