"""The compiled fast path: the generated C, built on demand and called through ``ctypes``.

:func:`fast_kinematics` returns a :class:`CKinematics` for a model (its C library is generated,
compiled with the system's C compiler into a cache folder, and reused by later processes), or,
where no compiler is found, a :class:`NumpyKinematics` with the same methods and a warning
saying so. Both take and return NumPy arrays in batches.

Cache folder: ``$SPIDERSYM_CACHE``, else ``$XDG_CACHE_HOME/spidersym``, else ``~/.cache/spidersym``.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import scalar, vector
from .codegen.generate import generate_sources, write_sources
from .errors import CodegenError, ValidationError
from .model import Leg, SpiderModel
from .pose import angle_difference

__all__ = ["CKinematics", "NumpyKinematics", "StanceLegs", "beta_room", "fast_kinematics", "find_compiler", "cache_dir", "SpiderSymWarning"]


class SpiderSymWarning(UserWarning):
    """Warnings of spidersym (e.g. the fast path falling back to NumPy)."""


def cache_dir() -> Path:
    """Where compiled libraries are kept."""
    if os.environ.get("SPIDERSYM_CACHE"):
        return Path(os.environ["SPIDERSYM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "spidersym"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc`` or ``gcc`` on PATH, else ``None``."""
    for cand in (os.environ.get("CC"), "cc", "gcc"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


CFLAGS = ("-O2", "-std=c99", "-fPIC", "-shared")


def build_library(model: SpiderModel, compiler: str | None = None) -> Path:
    """Generate and compile the C library for ``model`` (once; cached by the sources' hash)."""
    cc = compiler or find_compiler()
    if cc is None:
        raise CodegenError("no C compiler found ($CC, cc or gcc on PATH)")
    files = generate_sources(model)
    digest = hashlib.sha256("".join(files[k] for k in sorted(files)).encode() + " ".join(CFLAGS).encode()).hexdigest()[:20]
    target = cache_dir() / digest / "libspidersym.so"
    if target.is_file():
        return target
    target.parent.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="spidersym-build-", dir=target.parent.parent) as tmp:
        src = write_sources(Path(tmp) / "src", files)
        out = Path(tmp) / "libspidersym.so"
        cmd = [cc, *CFLAGS, str(src / "spidersym_kinematics.c"), str(src / "spidersym.c"), "-lm", "-o", str(out)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CodegenError(f"compiling the generated C failed ({' '.join(cmd)}):\n{proc.stderr}")
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(out, target)
    return target


_D = ctypes.c_void_p  # double * (arrays are passed by address: contiguous float64)
_I = ctypes.c_void_p  # int * (contiguous np.intc)


def _ptr(a: NDArray) -> int:
    return a.__array_interface__["data"][0]


class StanceLegs(NamedTuple):
    """What :meth:`CKinematics.stance_legs` gives for g stance legs (see there)."""

    q: NDArray[np.float64]
    ok: NDArray[np.bool_]
    tangent: NDArray[np.float64]
    beta: NDArray[np.float64]
    conditioning: NDArray[np.float64]
    room: NDArray[np.float64]
    count: int


def beta_room(model: SpiderModel, q: NDArray[np.float64], tangent: NDArray[np.float64], margin: float = 0.0,
              trust: float = np.inf) -> NDArray[np.float64]:
    """``(g, 2)``: the changes of beta along self-motion tangents ``(g, 4)`` at joints ``q (g, 4)`` that
    keep every joint inside its limits tightened by ``margin`` [rad] (linearised), no joint moving
    more than ``trust`` [rad]; ``lower <= 0 <= upper`` (the NumPy twin of the generated C's)."""
    lo = np.minimum(np.maximum(model.lower + margin - q, -trust), 0.0)  # lo <= g dbeta <= hi
    hi = np.maximum(np.minimum(model.upper - margin - q, trust), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = lo / tangent, hi / tangent
    pos, neg = tangent > 0, tangent < 0
    lower = np.where(pos, a, np.where(neg, b, -np.inf)).max(axis=-1)
    upper = np.where(pos, b, np.where(neg, a, np.inf)).min(axis=-1)
    return np.stack([lower, upper], axis=-1)


class _Base:
    def __init__(self, model: SpiderModel):
        self.model = model

    def _q(self, q: ArrayLike, name: str = "q", size: int = 4) -> NDArray[np.float64]:
        return np.ascontiguousarray(vector(q, name, size, batch=True))


#: Batches at least this large are split over threads (ctypes releases the GIL during C calls).
PARALLEL_MIN = 20_000


@cache
def _pool() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1), thread_name_prefix="spidersym")


def _run(fn, n: int, arrays: list[tuple[NDArray, int]], *scalars) -> int:
    """Call ``fn(*scalars, count, *pointers)`` over ``n`` items, in one chunk per core for large
    batches; ``arrays`` pairs each array with its item size (in elements)."""
    workers = max(1, os.cpu_count() or 1)
    if n < PARALLEL_MIN or workers == 1:
        return fn(*scalars, n, *(_ptr(a) for a, _ in arrays))
    bounds = np.linspace(0, n, workers + 1).astype(int)

    def chunk(i: int) -> int:
        lo, hi = int(bounds[i]), int(bounds[i + 1])
        return fn(*scalars, hi - lo, *(_ptr(a) + lo * size * a.itemsize for a, size in arrays))

    return min(_pool().map(chunk, range(workers)))


class _Scratch:
    """Contiguous input/output buffers of the unchecked calls, with their addresses (one per thread)."""

    def __init__(self, capacity: int = 64):
        self.Q = np.empty((8, 4))
        self.T = np.empty((8, 4, 4))
        self.J = np.empty((8, 3, 4))
        self.T_in = np.empty((4, 4))
        self.n = np.empty(3)
        self.Q_ptr, self.T_ptr, self.J_ptr = _ptr(self.Q), _ptr(self.T), _ptr(self.J)
        self.T_in_ptr, self.n_ptr = _ptr(self.T_in), _ptr(self.n)
        self.grow(capacity)

    def load(self, legs, T_world_body, p_world, beta, normal) -> int:
        """Copy the inputs of one stance-legs call in (growing the buffers where needed); the leg count."""
        g = self.fit(legs)
        self.T_in[...] = T_world_body
        self.p[:g] = p_world
        self.beta[:g] = beta
        self.n[...] = normal
        return g

    def fit(self, legs) -> int:
        """Room for ``len(legs)`` legs, the legs copied in; the leg count."""
        g = len(legs)
        if g > self.capacity:
            self.grow(g)
        self.legs[:g] = legs
        return g

    def grow(self, capacity: int) -> None:
        """Room for ``capacity`` legs in one contact-IK call."""
        self.capacity = capacity
        self.legs = np.empty(capacity, dtype=np.intc)
        self.p = np.empty((capacity, 3))
        self.beta = np.empty(capacity)
        self.q = np.empty((capacity, 4))
        self.sph = np.empty((capacity, 3))
        self.valid = np.empty(capacity, dtype=np.intc)
        self.q_in = np.empty((capacity, 4))
        self.cond = np.empty(capacity)
        self.tangent = np.empty((capacity, 4))
        self.approach = np.empty(capacity)  # approach angles, or their sines (stance_tangents)
        self.room = np.empty((2, capacity))  # lower row, then upper row
        self.room_ptr = _ptr(self.room)
        self.q_in_ptr, self.cond_ptr = _ptr(self.q_in), _ptr(self.cond)
        self.tangent_ptr, self.approach_ptr = _ptr(self.tangent), _ptr(self.approach)
        self.legs_ptr, self.p_ptr, self.beta_ptr = _ptr(self.legs), _ptr(self.p), _ptr(self.beta)
        self.q_ptr, self.sph_ptr, self.valid_ptr = _ptr(self.q), _ptr(self.sph), _ptr(self.valid)


class CKinematics(_Base):
    """Batched kinematics through the compiled C library of one model (large batches use every core)."""

    backend = "c"

    def __init__(self, model: SpiderModel, library: str | os.PathLike[str]):
        super().__init__(model)
        self.library_path = Path(library)
        lib = ctypes.CDLL(str(library))
        L = ctypes.c_long
        sig = {
            "spidersym_leg_fk_batch": [ctypes.c_int, L, _D, _D],
            "spidersym_leg_jacobian_batch": [ctypes.c_int, L, _D, _D],
            "spidersym_leg_ik_batch": [ctypes.c_int, L, _D, _D, _D, _I],
            "spidersym_contact_ik_batch": [ctypes.c_int, L, _D, _D, _D, _D, _D, _D, _I],
            "spidersym_robot_fk_batch": [L, _D, _D],
            "spidersym_leg_fk": [ctypes.c_int, _D, _D],
            "spidersym_robot_kinematics": [_D, _D, _D],
            "spidersym_contact_ik_legs": [ctypes.c_int, _I, _D, _D, _D, _D, _D, _D, _I],
            "spidersym_stance_tangents": [ctypes.c_int, _I, _D, _D, _D, _D, _D],
            "spidersym_pitch_batch": [ctypes.c_int, L, _D, _D, _D, _D, _I],
            "spidersym_stance_legs": [
                ctypes.c_int, _I, _D, _D, _D, _D, _D, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                _D, _I, _D, _D, _D, _D, _D,
            ],
        }
        for name, args in sig.items():
            fn = getattr(lib, name)
            fn.argtypes = args
            fn.restype = ctypes.c_int
        self._lib = lib
        self._local = threading.local()

    def _check(self, rc: int, what: str) -> None:
        if rc < 0:
            raise CodegenError(f"{what} failed in C with code {rc}")

    def leg_fk(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """``T_body_foot`` ``(..., 4, 4)`` for joints ``(..., 4)``."""
        k = self.model.leg_index(leg)
        arr = self._q(q)
        out = np.empty(arr.shape[:-1] + (4, 4))
        self._check(_run(self._lib.spidersym_leg_fk_batch, arr.size // 4, [(arr, 4), (out, 16)], k), "leg_fk")
        return out

    def leg_jacobian(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """Foot-position Jacobian ``(..., 3, 4)`` [m/rad]."""
        k = self.model.leg_index(leg)
        arr = self._q(q)
        out = np.empty(arr.shape[:-1] + (3, 4))
        self._check(_run(self._lib.spidersym_leg_jacobian_batch, arr.size // 4, [(arr, 4), (out, 12)], k), "leg_jacobian")
        return out

    def leg_ik(self, leg: Leg, p_body: ArrayLike, phi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """All four branches: ``q (..., 4, 4)`` (``q[..., j, :]`` = branch j), ``valid (..., 4)``."""
        k = self.model.leg_index(leg)
        p = self._q(p_body, "p_body", 3)
        ph = np.asarray(scalar(phi, "phi", batch=True), dtype=np.float64)
        lead = np.broadcast_shapes(p.shape[:-1], ph.shape)
        p = np.ascontiguousarray(np.broadcast_to(p, lead + (3,)))
        ph = np.ascontiguousarray(np.broadcast_to(ph, lead))
        n = ph.size
        q = np.empty(lead + (4, 4))
        valid = np.empty(lead + (4,), dtype=np.intc)
        self._check(_run(self._lib.spidersym_leg_ik_batch, n, [(p, 3), (ph, 1), (q, 16), (valid, 4)], k), "leg_ik")
        return q, valid.astype(bool)

    def pitch(
        self, leg: Leg, p_body: ArrayLike, beta: ArrayLike, normal_body: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Metatarsus pitch for approach angle ``beta`` [rad] at foot targets ``p_body (..., 3)``, substrate
        normal ``normal_body (..., 3)`` (body frame), batched: ``phi (...)`` [rad], ``valid (...)``
        (see :func:`spidersym.kinematics.pitch_for_approach`)."""
        k = self.model.leg_index(leg)
        p = self._q(p_body, "p_body", 3)
        n = self._q(normal_body, "normal_body", 3)
        b = np.asarray(scalar(beta, "beta", batch=True), dtype=np.float64)
        lead = np.broadcast_shapes(p.shape[:-1], n.shape[:-1], b.shape)
        p = np.ascontiguousarray(np.broadcast_to(p, lead + (3,)))
        n = np.ascontiguousarray(np.broadcast_to(n, lead + (3,)))
        b = np.ascontiguousarray(np.broadcast_to(b, lead))
        phi = np.empty(lead)
        valid = np.empty(lead, dtype=np.intc)
        self._check(_run(self._lib.spidersym_pitch_batch, b.size, [(p, 3), (b, 1), (n, 3), (phi, 1), (valid, 1)], k), "pitch")
        return phi, valid.astype(bool)

    def contact_ik(
        self, leg: Leg, T_world_body: ArrayLike, p_world: ArrayLike, beta: ArrayLike, normal: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """Contact IK (branch 0), batched: ``q (..., 4)``, ``spherical (..., 3)``, ``valid (...)``."""
        k = self.model.leg_index(leg)
        T = np.asarray(T_world_body, dtype=np.float64)
        if T.shape[-2:] != (4, 4):
            raise ValidationError(f"T_world_body must have shape (..., 4, 4), got {T.shape}")
        p = self._q(p_world, "p_world", 3)
        n = self._q(normal, "normal", 3)
        b = np.asarray(scalar(beta, "beta", batch=True), dtype=np.float64)
        lead = np.broadcast_shapes(T.shape[:-2], p.shape[:-1], n.shape[:-1], b.shape)
        T = np.ascontiguousarray(np.broadcast_to(T, lead + (4, 4)))
        p = np.ascontiguousarray(np.broadcast_to(p, lead + (3,)))
        n = np.ascontiguousarray(np.broadcast_to(n, lead + (3,)))
        b = np.ascontiguousarray(np.broadcast_to(b, lead))
        count = int(np.prod(lead))
        q = np.empty(lead + (4,))
        sph = np.empty(lead + (3,))
        valid = np.empty(lead, dtype=np.intc)
        arrays = [(T, 16), (p, 3), (b, 1), (n, 3), (q, 4), (sph, 3), (valid, 1)]
        rc = _run(self._lib.spidersym_contact_ik_batch, count, arrays, k)
        self._check(rc, "contact_ik")
        return q, sph, valid.astype(bool)

    def _scratch(self) -> _Scratch:
        """This thread's buffers for the unchecked inner-loop calls (their addresses are taken once)."""
        scratch = getattr(self._local, "scratch", None)
        if scratch is None:
            scratch = self._local.scratch = _Scratch()
        return scratch

    def robot_kinematics(self, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Every leg's ``T_body_foot`` (8, 4, 4) and position Jacobian (8, 3, 4) for joints (8, 4).

        Unchecked (for solvers' inner loops): ``Q`` must be a finite (8, 4) array.
        """
        s = self._scratch()
        s.Q[...] = Q
        self._check(self._lib.spidersym_robot_kinematics(s.Q_ptr, s.T_ptr, s.J_ptr), "robot_kinematics")
        return s.T.copy(), s.J.copy()

    def contact_ik_legs(
        self, legs: NDArray[np.intc], T_world_body: NDArray[np.float64], p_world: NDArray[np.float64],
        beta: NDArray[np.float64], normal: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Contact IK (branch 0) of several legs of one body pose: ``q (g, 4)``, ``valid (g,)``.

        Unchecked (for solvers' inner loops): finite arrays of shapes (g,), (4, 4), (g, 3), (g,), (3,).
        """
        s = self._scratch()
        g = s.load(legs, T_world_body, p_world, beta, normal)
        rc = self._lib.spidersym_contact_ik_legs(g, s.legs_ptr, s.T_in_ptr, s.p_ptr, s.beta_ptr, s.n_ptr, s.q_ptr, s.sph_ptr, s.valid_ptr)
        self._check(rc, "contact_ik_legs")
        return s.q[:g].copy(), s.valid[:g] != 0

    def stance_tangents(
        self, legs: NDArray[np.intc], q: NDArray[np.float64], normal_body: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Self-motion tangents ``dq/dbeta (g, 4)``, ``sin beta (g,)`` and conditioning ``(g,)`` of stance
        legs at joints ``q (g, 4)``, substrate normal in the body frame (see
        :func:`spidersym.symbolic.stance_tangent_program`).

        Unchecked (for solvers' inner loops): finite arrays of shapes (g,), (g, 4), (3,).
        """
        s = self._scratch()
        g = s.fit(legs)
        s.q_in[:g] = q
        s.n[...] = normal_body
        rc = self._lib.spidersym_stance_tangents(g, s.legs_ptr, s.q_in_ptr, s.n_ptr, s.tangent_ptr, s.approach_ptr, s.cond_ptr)
        self._check(rc, "stance_tangents")
        return s.tangent[:g].copy(), s.approach[:g].copy(), s.cond[:g].copy()

    def stance_legs(self, legs, T_world_body, p_world, beta, normal, q_ref=None, max_jump: float = np.inf,
                    margin: float = 0.0, trust: float = np.inf, min_conditioning: float = 0.0) -> StanceLegs:
        """Contact IK (branch 0) of stance legs of one body pose with their self-motion there, as a
        :class:`StanceLegs`: ``q (g, 4)``; ``tangent (g, 4)``, ``beta (g,)`` (the approach angles of
        ``q``), ``conditioning (g,)`` (see :meth:`stance_tangents`); ``room (g, 2)``: the changes of beta
        along the tangent that keep every joint inside its limits tightened by ``margin``, linearised,
        no joint moving more than ``trust`` [rad] (``room[:, 0] <= 0 <= room[:, 1]``, infinite where
        nothing bounds them); ``ok (g,)``: reached, inside the limits, conditioning above
        ``min_conditioning`` and, with ``q_ref (g, 4)``, within ``max_jump`` [rad] of it in every joint
        (wrapped); ``count``: how many are ok. ``normal`` in the world frame.

        Unchecked (for solvers' inner loops): finite arrays of shapes (g,), (4, 4), (g, 3), (g,), (3,), (g, 4).
        """
        s = self._scratch()
        g = s.load(legs, T_world_body, p_world, beta, normal)
        ref = 0
        if q_ref is not None:
            s.q_in[:g] = q_ref
            ref = s.q_in_ptr
        rc = self._lib.spidersym_stance_legs(
            g, s.legs_ptr, s.T_in_ptr, s.p_ptr, s.beta_ptr, s.n_ptr, ref, float(max_jump), float(margin), float(trust),
            float(min_conditioning), s.q_ptr, s.valid_ptr, s.tangent_ptr, s.approach_ptr, s.cond_ptr, s.room_ptr,
            s.room_ptr + 8 * s.capacity,
        )
        self._check(rc, "stance_legs")
        return StanceLegs(s.q[:g].copy(), s.valid[:g] != 0, s.tangent[:g].copy(), s.approach[:g].copy(), s.cond[:g].copy(),
                          s.room[:, :g].T.copy(), rc)

    def robot_fk(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Every foot position in the body frame, ``(..., 8, 3)``, for ``Q`` of shape ``(..., 8, 4)``."""
        arr = self._q(Q, "Q")
        if arr.ndim < 2 or arr.shape[-2] != 8:
            raise ValidationError(f"Q must have shape (..., 8, 4), got {arr.shape}")
        out = np.empty(arr.shape[:-2] + (8, 3))
        self._check(_run(self._lib.spidersym_robot_fk_batch, arr.size // 32, [(arr, 32), (out, 24)]), "robot_fk")
        return out


class NumpyKinematics(_Base):
    """The same interface as :class:`CKinematics`, evaluated by the NumPy reference."""

    backend = "numpy"

    def leg_fk(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`CKinematics.leg_fk`."""
        return self.model.leg_fk(leg, q)

    def leg_jacobian(self, leg: Leg, q: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`CKinematics.leg_jacobian`."""
        return self.model.leg_jacobian(leg, q)

    def leg_ik(self, leg: Leg, p_body: ArrayLike, phi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """See :meth:`CKinematics.leg_ik`."""
        return self.model.leg_ik_branches(leg, p_body, phi)

    def pitch(self, leg: Leg, p_body: ArrayLike, beta: ArrayLike, normal_body: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """See :meth:`CKinematics.pitch`."""
        from . import numeric

        out = numeric.pitch_fn()(self.model.mount_angles[self.model.leg_index(leg)], p_body, beta, normal_body, self.model.lengths)
        return out["phi"][..., 0], out["valid"][..., 0] > 0.5

    def contact_ik(
        self, leg: Leg, T_world_body: ArrayLike, p_world: ArrayLike, beta: ArrayLike, normal: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """See :meth:`CKinematics.contact_ik`."""
        from . import numeric

        T = np.asarray(T_world_body, dtype=np.float64)
        Tcol = np.swapaxes(T, -1, -2).reshape(T.shape[:-2] + (16,))
        out = numeric.contact_ik_fn(0)(Tcol, self.model.mount_angles[self.model.leg_index(leg)], p_world, beta, normal, self.model.lengths)
        return out["q"], out["spherical"], out["valid"][..., 0] > 0.5

    def robot_fk(self, Q: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`CKinematics.robot_fk`."""
        return self.model.robot_fk(Q)[..., :3, 3]

    def robot_kinematics(self, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """See :meth:`CKinematics.robot_kinematics`."""
        from . import numeric

        theta0 = self.model.mount_angles_array
        T = numeric.leg_fk_fn()(theta0, Q, self.model.lengths)["T"]
        J = numeric.leg_jacobian_fn()(theta0, Q, self.model.lengths)["J"]
        return T, J

    def stance_tangents(self, legs, q, normal_body) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """See :meth:`CKinematics.stance_tangents`."""
        from . import numeric

        out = numeric.stance_tangent_fn()(self.model.mount_angles_array[np.asarray(legs)], q, self.model.lengths, normal_body)
        return out["tangent"], out["sin_beta"][..., 0], out["conditioning"][..., 0]

    def stance_legs(self, legs, T_world_body, p_world, beta, normal, q_ref=None, max_jump: float = np.inf,
                    margin: float = 0.0, trust: float = np.inf, min_conditioning: float = 0.0) -> StanceLegs:
        """See :meth:`CKinematics.stance_legs`."""
        T = np.asarray(T_world_body, dtype=np.float64)
        q, ok = self.contact_ik_legs(legs, T, p_world, beta, normal)
        ok = ok & self.model.within_limits(q, checked=False)
        if q_ref is not None:
            ok = ok & (np.abs(angle_difference(q, q_ref)) < max_jump).all(axis=-1)
        tangent, sin_beta, conditioning = self.stance_tangents(legs, q, np.asarray(normal) @ T[:3, :3])
        ok = ok & (conditioning > min_conditioning) & np.isfinite(tangent).all(axis=-1)
        beta_q = np.arcsin(np.clip(sin_beta, -1.0, 1.0))
        return StanceLegs(q, ok, tangent, beta_q, conditioning, beta_room(self.model, q, tangent, margin, trust), int(ok.sum()))

    def contact_ik_legs(self, legs, T_world_body, p_world, beta, normal) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """See :meth:`CKinematics.contact_ik_legs`."""
        from . import numeric

        T = np.asarray(T_world_body, dtype=np.float64)
        out = numeric.contact_ik_fn(0)(
            T.reshape(16, order="F"), self.model.mount_angles_array[np.asarray(legs)], p_world, beta, normal, self.model.lengths
        )
        return out["q"], out["valid"][..., 0] > 0.5


@cache
def _c_kinematics(model: SpiderModel) -> CKinematics:
    return CKinematics(model, build_library(model))


def fast_kinematics(model: SpiderModel | None = None, *, require_c: bool = False) -> CKinematics | NumpyKinematics:
    """Batched kinematics for ``model``: compiled C where a compiler exists, else NumPy (with a warning).

    Args:
        model: the robot model (default: :meth:`SpiderModel.default`).
        require_c: raise :class:`CodegenError` instead of falling back to NumPy.
    """
    model = model or SpiderModel.default()
    if find_compiler() is None:
        if require_c:
            raise CodegenError("no C compiler found ($CC, cc or gcc on PATH) for the fast path")
        warnings.warn(
            "spidersym: no C compiler found ($CC, cc or gcc on PATH); the fast path uses NumPy instead",
            SpiderSymWarning,
            stacklevel=2,
        )
        return NumpyKinematics(model)
    return _c_kinematics(model)
