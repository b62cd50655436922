"""What every kinematics backend offers: batched kernels over NumPy arrays for one model.

A backend is the *data* half of Pinocchio's model/data split: built once for a
:class:`~spidersym.SpiderModel` (the constant half), it owns the compiled library or the NumPy kernels and
evaluates them. The kernels of the C API's signature table are written once, here: each method below is
:meth:`Backend.kernel` of its row, which a backend implements once (:meth:`Backend._evaluate`); a backend overrides a
method only for a fast path or an algorithm of its own. It takes arrays that are already checked (the model's methods and the kinematics
functions validate user input) and never keeps scratch memory between calls, so two threads may call one
backend at once. Frames and units follow ``docs/conventions.md``; ``leg`` is a leg index.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from .kernel_calls import KernelCall, kernel_call

__all__ = ["ModelLike", "Backend", "HeldSolve", "StanceLegs", "ContactIK", "ContactCandidates", "Status"]

Array = NDArray[np.float64]


class ModelLike(Protocol):
    """What the backends and the kinematics functions read of a model (:class:`spidersym.SpiderModel` has it
    all; the layers below the model know it by this protocol alone)."""

    n_legs: int
    leg_names: tuple[str, ...]
    mount_angles: tuple[float, ...]
    joint_limits: tuple[tuple[float, float], ...]

    @property
    def lengths(self) -> tuple[float, float, float, float]:
        """``(len_hip, len_f, len_t, len_m)`` [m]."""

    @property
    def link_masses(self) -> tuple[float, float, float]:
        """Femur, tibia and metatarsus masses of one leg [kg]."""

    @property
    def body_mass(self) -> float:
        """The body's mass [kg]."""

    @property
    def lower(self) -> Array:
        """``(4,)`` lower joint limits [rad]."""

    @property
    def upper(self) -> Array:
        """``(4,)`` upper joint limits [rad]."""

    @property
    def reach(self) -> tuple[float, float]:
        """The foot's least and largest distance from the hip [m]."""

    @property
    def backend(self) -> Backend:
        """The model's kinematics backend."""

    def leg_index(self, leg: int | str | np.integer) -> int:
        """The index of a leg given by index or name."""

    def leg_name(self, leg: int | str | np.integer) -> str:
        """The name of a leg given by index or name."""

    def within_limits(self, q, tol: float = 0.0, *, checked: bool = True) -> NDArray[np.bool_]:
        """Whether joint vectors ``(..., 4)`` lie inside the limits (widened by ``tol`` [rad])."""

    def robot_joints(self, Q, name: str = "Q") -> Array:
        """``Q`` checked as one robot's joints ``(n_legs, 4)`` [rad]."""


class HeldSolve(Protocol):
    """A compiled held solve of one stance (:attr:`~spidersym.backends.accelerators.Accelerators.held_kernel`):
    ``(Q (n, 4), approach (n,), QP count)`` at body pose ``T_world_body`` from the last joints and stance approach
    angles ``(g,)`` (and those before, or ``None``), or ``None`` where the caller takes the Python path."""

    def __call__(self, T_world_body: Array, Q_last: Array, beta: Array, beta_before: Array | None,
                 candidates: NDArray[np.intc], max_iter: int) -> tuple[Array, Array, int] | None:
        """The solve (see the class docstring)."""


class Status:
    """Contact-IK outcomes (the C API's return codes)."""

    OK = 0  #: reached, inside the joint limits
    UNREACHABLE = 1  #: not reached (the nearest configuration is returned)
    LIMITS = 2  #: reached, outside the joint limits


class ContactIK(NamedTuple):
    """Contact IK by the preference rule (see :meth:`Backend.contact_ik`)."""

    q: Array  #: (..., 4) joints [rad]
    spherical: Array  #: (..., 3) theta5..theta7 [rad]
    candidate: NDArray[np.intc]  #: (...) which candidate, 4 * pitch + branch
    status: NDArray[np.intc]  #: (...) a :class:`Status` code


class ContactCandidates(NamedTuple):
    """Every contact-IK candidate (``c = 4 * pitch + branch``; pitch 0 out, 1 in)."""

    q: Array  #: (..., 8, 4) [rad]
    spherical: Array  #: (..., 8, 3) [rad]
    valid: NDArray[np.bool_]  #: (..., 8) reached
    inside: NDArray[np.bool_]  #: (..., 8) reached and inside the joint limits


class StanceLegs(NamedTuple):
    """Stance legs of one body pose (see :meth:`Backend.stance_legs`)."""

    q: Array  #: (g, 4) joints [rad]
    ok: NDArray[np.bool_]  #: (g,) reached, inside the limits, well conditioned, near q_ref
    tangent: Array  #: (g, 4) self-motion dq/dbeta [rad/rad]
    beta: Array  #: (g,) approach angles of q [rad]
    conditioning: Array  #: (g,)
    room: Array  #: (g, 2) the room of beta along the tangent [rad]
    count: int  #: how many are ok


def active_guess(guess, nv: int) -> list[int]:
    """A guess of a QP's active set as row indices (ints).

    Raises:
        ValidationError: more than ``nv`` rows (the variables' count).
    """
    rows = [int(i) for i in guess]
    if len(rows) > nv:
        raise ValidationError(f"a guess of the active set has at most nv = {nv} rows, got {len(rows)}")
    return rows


def check_legs(name: str, legs, n_legs: int) -> None:
    """A :class:`~spidersym.errors.ValidationError` unless ``legs`` (an index, or an array of them) are integers in
    ``0 … n_legs - 1``."""
    if isinstance(legs, (int, np.integer)):
        if 0 <= legs < n_legs:
            return
        bad = legs
    else:
        a = np.asarray(legs)
        if a.size == 0 or (a.dtype.kind in "iu" and a.min() >= 0 and a.max() < n_legs):
            return
        bad = a.tolist() if a.dtype.kind in "iu" else legs
    raise ValidationError(f"{name}: a leg index must be an integer in 0 … {n_legs - 1}, got {bad!r}")


class Backend(ABC):
    """Batched kinematics of one model; see the module docstring.

    Args:
        model: the model (any :class:`ModelLike`).
    """

    #: ``"c"`` or ``"numpy"``.
    kind: str = ""
    #: Whether the single-item contact IK checks its own inputs as the kinematics functions do (NaN or inf, a
    #: transform that is not rigid, a normal that is not a unit vector), so that a caller may skip its own checks.
    checks_inputs: bool = False

    def __init__(self, model: ModelLike):
        self.model = model

    def __repr__(self) -> str:
        return f"<{type(self).__name__} ({self.kind}) for a {self.model.n_legs}-legged model>"

    # ---------------------------------------------------------------- the signature table's kernels
    def kernel(self, name: str, *args):
        """A batch form of the C API's signature table (:mod:`spidersym.backends.kernel_calls`): its unrepeated
        arguments (a leg index; the legs of a form over legs), then its inputs, each of shape ``(...) + item`` with
        leading shapes that broadcast; its outputs of shape ``lead + item`` (flags as booleans) in the row's order,
        one array where it has one output. A kernel added to the table is called so on every backend, with no code
        of its own.

        Raises:
            ValidationError: an unknown name, a leg index outside ``0 … n_legs - 1``, or inputs of the wrong shapes.
        """
        call = kernel_call(name)
        if len(args) != call.head + len(call.inputs):
            raise ValidationError(f"{name} takes {call.head + len(call.inputs)} arguments, got {len(args)}")
        if call.head:
            check_legs(name, args[0], self.model.n_legs)
        out = self._evaluate(call, args[:call.head], args[call.head:])
        return out[0] if len(out) == 1 else out

    @abstractmethod
    def _evaluate(self, call: KernelCall, head: tuple, inputs: tuple) -> tuple:
        """The outputs of ``call`` (see :meth:`kernel`) for its unrepeated arguments and its inputs."""

    # ---------------------------------------------------------------- one leg, batched
    def leg_fk(self, leg: int, q: Array) -> Array:
        """``T_body_foot`` ``(..., 4, 4)`` for joints ``(..., 4)``."""
        return self.kernel("leg_fk", leg, q)

    def leg_jacobian(self, leg: int, q: Array) -> tuple[Array, Array]:
        """Foot-position and approach-vector Jacobians ``(..., 3, 4)`` [m/rad], [1/rad], body frame."""
        return self.kernel("leg_jacobian", leg, q)

    def leg_points(self, leg: int, q: Array) -> Array:
        """Hip, knee, P4 and foot tip ``(..., 4, 3)`` in the body frame [m]."""
        return self.kernel("leg_points", leg, q)

    def leg_approach(self, leg: int, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """Approach angle ``(...)`` [rad], its gradient in the joints ``(..., 4)`` and in a body rotation
        ``(..., 3)`` (body frame) for substrate normals ``(..., 3)`` in the body frame."""
        return self.kernel("leg_approach", leg, q, normal_body)

    def legs_approach(self, legs: NDArray[np.intc], q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """:meth:`leg_approach` of g legs of one robot: ``q (g, 4)``, ``normal_body (g, 3)`` -> ``beta (g,)``,
        ``grad_q (g, 4)``, ``grad_w (g, 3)``."""
        return self.kernel("legs_approach", legs, q, normal_body)

    def leg_gravity(self, leg: int, q: Array, gravity_body: Array) -> tuple[Array, Array]:
        """Gravity's generalised force on the joints ``(..., 4)`` [N m] and the links' mass-weighted centres
        ``(..., 3)`` [kg m], body frame, for gravity ``(..., 3)`` [m/s^2] in the body frame."""
        return self.kernel("leg_gravity", leg, q, gravity_body)

    def leg_ik(self, leg: int, p: Array, phi: Array) -> tuple[Array, NDArray[np.bool_]]:
        """All four free-flight branches: ``q (..., 4, 4)`` (``q[..., j, :]`` branch j), ``valid (..., 4)``."""
        return self.kernel("leg_ik", leg, p, phi)

    def pitch(self, leg: int, p: Array, beta: Array, normal_body: Array) -> tuple[Array, NDArray[np.bool_]]:
        """Both pitches ``(..., 2)`` (out, in) [rad] for approach angle ``beta`` and ``valid (...)``."""
        return self.kernel("pitch", leg, p, beta, normal_body)

    @abstractmethod
    def contact_ik_candidates(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactCandidates:
        """Every contact-IK candidate for body poses ``(..., 4, 4)``, contact points ``(..., 3)``, approach
        angles ``(...)`` and world normals ``(..., 3)``."""

    @abstractmethod
    def contact_ik(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactIK:
        """Contact IK by the preference rule: the first candidate that reaches inside the limits (status OK),
        else the first that reaches (LIMITS), else candidate 0's nearest configuration (UNREACHABLE)."""

    def stance_tangent(self, leg: int, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """Self-motion ``dq/dbeta (..., 4)``, approach angle ``(...)`` and conditioning ``(...)``."""
        return self.kernel("stance_tangent", leg, q, normal_body)

    def stance_tangents(self, legs: NDArray[np.intc], q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """:meth:`stance_tangent` of g legs of one robot: ``q (g, 4)``, ``normal_body (g, 3)``."""
        return self.kernel("stance_tangents", legs, q, normal_body)

    # ---------------------------------------------------------------- every leg
    def robot_frames(self, Q: Array) -> Array:
        """Every leg's ``T_body_foot (..., n_legs, 4, 4)`` for ``Q (..., n_legs, 4)``."""
        Q = np.asarray(Q, dtype=np.float64)
        out = np.empty(Q.shape[:-1] + (4, 4))
        for k in range(self.model.n_legs):
            out[..., k, :, :] = self.leg_fk(k, Q[..., k, :])
        return out

    def robot_points(self, Q: Array) -> Array:
        """Every leg's hip, knee, P4 and foot ``(..., n_legs, 4, 3)`` in the body frame for ``Q (..., n_legs, 4)``."""
        Q = np.asarray(Q, dtype=np.float64)
        out = np.empty(Q.shape[:-1] + (4, 3))
        for k in range(self.model.n_legs):
            out[..., k, :, :] = self.leg_points(k, Q[..., k, :])
        return out

    @abstractmethod
    def robot_fk(self, Q: Array) -> Array:
        """Every foot ``(..., n_legs, 3)`` in the body frame for ``Q (..., n_legs, 4)``."""

    @abstractmethod
    def robot_kinematics(self, Q: Array) -> tuple[Array, Array, Array]:
        """Every leg's ``T_body_foot (n, 4, 4)``, foot Jacobian ``(n, 3, 4)`` and approach Jacobian
        ``(n, 3, 4)`` for one robot's joints ``(n, 4)``."""

    @abstractmethod
    def robot_gravity(self, Q: Array, gravity_body: Array) -> tuple[Array, Array]:
        """Gravity's generalised force on every leg ``(n, 4)`` [N m] and the robot's centre of mass ``(3,)``
        in the body frame [m], for one robot's joints ``(n, 4)``."""

    def robots_statics(self, Q: Array, gravity_body: Array) -> tuple[Array, Array, Array]:
        """For ``m`` robots' joints ``Q (m, n, 4)`` and gravity in each body frame ``(m, 3)``: every foot's position
        Jacobian ``(m, n, 3, 4)`` and gravity's generalised force on every leg ``(m, n, 4)`` [N m] (body frame), and
        the centres of mass ``(m, 3)`` in the body frames [m]."""
        Q = np.asarray(Q, dtype=np.float64)
        m, n = Q.shape[:2]
        J, tau, moment = np.empty((m, n, 3, 4)), np.empty((m, n, 4)), np.zeros((m, 3))
        for k in range(n):
            J[:, k] = self.leg_jacobian(k, Q[:, k])[0]
            tau[:, k], mk = self.leg_gravity(k, Q[:, k], gravity_body)
            moment += mk
        mass = self.model.body_mass + n * float(sum(self.model.link_masses))
        return J, tau, moment / mass

    @abstractmethod
    def stance_legs(
        self, legs: NDArray[np.intc], candidates: NDArray[np.intc], T: Array, p: Array, beta: Array, normals: Array,
        q_ref: Array | None = None, max_jump: float = np.inf, margin: float = 0.0, trust: float = np.inf,
        min_conditioning: float = 0.0,
    ) -> StanceLegs:
        """Contact IK of g stance legs of one body pose ``T`` on their candidates, with their self-motion.

        ``p (g, 3)`` contact points, ``beta (g,)``, ``normals (g, 3)`` world frame. ``room`` is the change of
        beta along the tangent that keeps every joint inside its limits tightened by ``margin`` (linearised),
        no joint moving more than ``trust`` [rad]; ``ok`` as in the C API's ``spidersym_stance_legs``.
        """


def beta_room(lower: Array, upper: Array, q: Array, tangent: Array, margin: float = 0.0, trust: float = np.inf) -> Array:
    """``(g, 2)``: the changes of beta along self-motion tangents ``(g, 4)`` at joints ``q (g, 4)`` that keep
    every joint inside ``[lower + margin, upper - margin]`` (linearised), no joint moving more than
    ``trust`` [rad]; ``lower <= 0 <= upper`` (the NumPy twin of the C API's). A joint whose rate is below 1e-12 of
    the largest one is taken not to move."""
    lo = np.minimum(np.maximum(lower + margin - q, -trust), 0.0)  # lo <= g dbeta <= hi
    hi = np.maximum(np.minimum(upper - margin - q, trust), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = lo / tangent, hi / tangent
    scale = 1e-12 * np.abs(tangent).max(axis=-1, keepdims=True)  # a joint slower than this does not move (rounding)
    pos, neg = tangent > scale, tangent < -scale
    low = np.where(pos, a, np.where(neg, b, -np.inf)).max(axis=-1)
    high = np.where(pos, b, np.where(neg, a, np.inf)).min(axis=-1)
    return np.stack([low, high], axis=-1)
