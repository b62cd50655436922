"""Kinematics backends: the compiled C library where a compiler works, else the NumPy kernels.

A backend is chosen once and passed where it is needed (Pinocchio's model/data split: the
:class:`~spidersym.SpiderModel` is constant, the backend owns the compiled code); every model has one,
:attr:`SpiderModel.backend <spidersym.SpiderModel.backend>`, made by :func:`default_backend` on first use.

Choice: ``kind`` (or ``$SPIDERSYM_BACKEND``) ``"c"`` forces C (a :class:`~spidersym.CodegenError` where it
cannot be built), ``"numpy"`` forces NumPy, ``"auto"`` (the default) takes C and, where C cannot be built,
NumPy with one warning per process naming the cause and the cost.
"""

from __future__ import annotations

import os
import threading
import warnings

from ..errors import CodegenError, SpiderSymWarning, ValidationError
from .base import Backend, ContactCandidates, ContactIK, ModelLike, StanceLegs, Status, beta_room
from .c.backend import CBackend
from .c.binding import Binding, load_binding
from .numpy.backend import NumpyBackend

__all__ = [
    "backend_for",
    "Backend",
    "CBackend",
    "ContactCandidates",
    "ContactIK",
    "ModelLike",
    "NumpyBackend",
    "StanceLegs",
    "Status",
    "beta_room",
    "default_backend",
    "BACKEND_KINDS",
]

#: What ``kind`` and ``$SPIDERSYM_BACKEND`` may be.
BACKEND_KINDS = ("auto", "c", "numpy")

#: How much slower the NumPy backend is on the gait (``python benchmarks/gait.py``: 19-22x on a wall, statics included).
NUMPY_SLOWDOWN = "about 20x"

_lock = threading.Lock()
_c_state: dict[str, object] = {}


def _c_binding() -> Binding | None:
    """The C build, or None where it cannot be built (the reason warned about once per process)."""
    with _lock:
        if "library" in _c_state:
            return _c_state["library"]  # type: ignore[return-value]
        try:
            lib = load_binding()
        except CodegenError as exc:
            lib = None
            warnings.warn(
                f"spidersym: the C backend is not available ({exc}); using the NumPy backend, {NUMPY_SLOWDOWN} "
                f"slower on gaits and body-pose solves. Set SPIDERSYM_BACKEND=numpy to choose NumPy (and silence this), "
                f"or SPIDERSYM_BACKEND=c to make it an error.",
                SpiderSymWarning,
                stacklevel=4,
            )
        _c_state["library"] = lib
        return lib


def default_backend(model: ModelLike, kind: str | None = None) -> Backend:
    """A backend for ``model``: ``kind`` (else ``$SPIDERSYM_BACKEND``, else ``"auto"``), see the module docstring.

    Raises:
        ValidationError: an unknown kind.
        CodegenError: ``"c"`` where the C library cannot be built (the message says why).
    """
    choice = kind if kind is not None else os.environ.get("SPIDERSYM_BACKEND", "auto") or "auto"
    if choice not in BACKEND_KINDS:
        source = "kind" if kind is not None else "$SPIDERSYM_BACKEND"
        raise ValidationError(f"{source} must be one of {', '.join(BACKEND_KINDS)}, got {choice!r}")
    if choice == "numpy":
        return NumpyBackend(model)
    if choice == "c":
        return CBackend(model, load_binding())
    lib = _c_binding()
    return NumpyBackend(model) if lib is None else CBackend(model, lib)


def backend_for(model: ModelLike, backend: Backend | None) -> Backend:
    """``backend`` where one is given, else ``model``'s own (:attr:`spidersym.SpiderModel.backend`).

    Raises:
        ValidationError: ``backend`` is no spidersym backend, or one of another model (its kinematics would not be
            ``model``'s).
    """
    if backend is None:
        return model.backend
    if not isinstance(backend, Backend):
        raise ValidationError(f"backend must be a spidersym Backend, got {type(backend).__name__}")
    if backend.model is not model and backend.model != model:
        raise ValidationError("backend was made for another model: make it for this one (e.g. NumpyBackend(model)) or "
                              "give none (the model's own)")
    return backend
