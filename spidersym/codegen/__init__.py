"""Code generation (CasADi -> C) and the compiled fast path."""

from .functions import FUNCTION_NAMES, build_functions
from .generate import check_sources, generate_sources, model_digest, write_sources

__all__ = ["FUNCTION_NAMES", "build_functions", "check_sources", "generate_sources", "model_digest", "write_sources"]
