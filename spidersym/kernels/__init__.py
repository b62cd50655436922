"""The NumPy kernels: every symbolic program of the derivation, printed once as NumPy code.

:mod:`spidersym.kernels.generated` is generated (``python -m spidersym.codegen --update``) and checked in,
so nothing at run time needs SymPy; :func:`kernel` calls one of its functions on arrays of input groups
and returns named output arrays, broadcasting. The NumPy backend and the pose helpers evaluate them.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import generated as kernels

__all__ = ["Kernel", "kernel"]


class Kernel:
    """A kernel of :mod:`spidersym.kernels.generated`.

    Call it with one array per input group, of shape ``(..., k)`` for a group of ``k`` scalars (a group of
    one scalar also takes shape ``(...)``); the leading shapes broadcast to ``S``. It returns a dict:
    output name -> float64 array of shape ``S + output shape``.
    """

    def __init__(self, name: str):
        self.name = name
        self._fn: Callable[..., tuple] = getattr(kernels, name)
        inputs, outputs = kernels.SIGNATURES[name]
        self.groups: tuple[tuple[str, int], ...] = inputs
        self.outputs: tuple[tuple[str, tuple[int, ...]], ...] = outputs

    def __call__(self, *groups: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Evaluate on one array per input group (see the class docstring)."""
        if len(groups) != len(self.groups):
            raise TypeError(f"kernel {self.name} takes {len(self.groups)} input groups, got {len(groups)}")
        columns, leads = [], []
        for (name, k), value in zip(self.groups, groups):
            arr = np.asarray(value, dtype=np.float64)
            if k == 1 and (arr.ndim == 0 or arr.shape[-1] != 1):
                arr = arr[..., None]
            if arr.shape[-1:] != (k,):
                raise ValueError(f"input {name} of kernel {self.name} must have shape (..., {k}), got {arr.shape}")
            leads.append(arr.shape[:-1])
            columns.extend(arr[..., i] for i in range(k))
        lead = np.broadcast_shapes(*leads)
        if lead:  # one shape for every argument, so that numpy.select and reductions see equal shapes
            columns = [np.broadcast_to(c, lead) for c in columns]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            flat = self._fn(*columns)
        result = {}
        i = 0
        for name, shape in self.outputs:
            size = int(np.prod(shape))
            block = np.empty(lead + (size,))
            for j in range(size):
                block[..., j] = flat[i + j]
            result[name] = block.reshape(lead + shape)
            i += size
        return result


@cache
def kernel(name: str) -> Kernel:
    """The kernel called ``name`` (one wrapper per process)."""
    return Kernel(name)
