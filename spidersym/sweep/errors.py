"""The sweep's exceptions, and the check that its optional dependencies are installed."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import SpiderSymError, ValidationError

__all__ = ["SpecError", "SweepError", "MissingDependencyError", "require"]

INSTALL = 'pip install "spidersym[sweep]"'


class SpecError(ValidationError):
    """A sweep spec that cannot be read or that holds a bad key or value (the message names it and what is valid)."""


class SweepError(SpiderSymError):
    """A sweep that cannot run or finish: a results file that cannot be resumed, a cluster that cannot be reached,
    rows lost to the cluster."""


class MissingDependencyError(SweepError):
    """Dask, pyarrow or pandas is not installed."""


def require(name: str) -> ModuleType:
    """Import the module ``name`` (dask.distributed, pyarrow, pandas, ...), or say how to install it.

    Raises:
        MissingDependencyError: the module (or one it needs) is not installed.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        missing = exc.name or name
        raise MissingDependencyError(
            f"design sweeps need {missing!r}, which is not installed ({exc}): {INSTALL}"
        ) from exc
