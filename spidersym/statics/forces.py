"""Does the robot hold on? Contact forces, load factor and joint torques of a stance.

:func:`solve_contact_forces` answers for one pose; a :class:`ContactForceSolver` (the pads and solver settings
validated once, the backend's exact solver by default) answers tick after tick. Frames and signs:

- ``forces`` are the surface's forces on the feet, world frame [N]; ``normal`` their components along each
  foot's outward normal (positive: pressing the foot into the surface, negative: pulling it off) and ``shear``
  their tangential magnitudes [N].
- ``contact_torques = J^T f`` (J the foot-position Jacobian in the world frame): the surface's force about each
  joint [N m]; ``torques = -(J^T f + sum_k m_k J_k^T g)``: the torque each motor must give to hold the leg, its
  contact and its own links' weight, positive about the joint's own z axis (the direction that increases its
  angle) [N m].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import scalar, vector
from ..backends import Backend, backend_for
from ..backends.c.statics import unpack, warm_state
from ..errors import ContactError, SolverError, ValidationError
from ..model import SpiderModel
from ..pose import as_transform
from ..stance import Stance, as_stance
from ..surfaces import Surface
from .pad import Pad, capacities_of, pads_for
from .qp import EPS, FACETS, contact_qp
from .series import StaticsSeries, feet_figures, limit_name, solve_series
from .series import tol as _tol

__all__ = ["ContactForces", "ContactForceSolver", "solve_contact_forces", "GRAVITY", "FOOT_TOL"]

#: Gravity in the world frame [m/s^2].
GRAVITY = (0.0, 0.0, -9.81)
#: Most facets of the pyramid (a larger one costs memory and time for no accuracy: its error falls as 1/K^2).
MAX_FACETS = 1024
#: Largest distance of a stance foot (the forward kinematics of ``q``) from its contact point [m].
FOOT_TOL = 1e-6

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ContactForces:
    """The statics of one pose (see the module docstring for frames and signs).

    Attributes:
        forces: (n_legs, 3) the surface's force on each foot, world frame [N]; zero rows for swing legs.
        normal: (n_legs,) normal components [N] (negative: pulling off).
        shear: (n_legs,) tangential magnitudes [N].
        utilisation: (n_legs,) each pad's utilisation (the gauge of the set solved: the inscribed pyramid).
        load_factor: the largest multiple of gravity the pads can balance (inf where nothing limits it, 0 where no
            scale of the pads holds the robot).
        holds: ``load_factor >= 1``.
        binding: ``(leg name, limit)`` of the foot that binds first, limit ``"pull_off"``, ``"shear"`` (the pad's
            shear capacity carries most of the tangential force) or ``"friction"`` (friction carries most); ``None``
            where nothing binds or nothing balances.
        balanced: whether the forces balance gravity (False where no scale of the pads holds the robot).
        com: (3,) the robot's centre of mass, world frame [m]; mass: [kg].
        contact_torques: (n_legs, 4) ``J^T f`` [N m]; torques: (n_legs, 4) the motors' torques [N m].
        torque_utilisation: (n_legs, 4) ``|torques| / torque_limits``.
        stance: the stance legs' names.
    """

    forces: Array
    normal: Array
    shear: Array
    utilisation: Array
    load_factor: float
    holds: bool
    binding: tuple[str, str] | None
    balanced: bool
    com: Array
    mass: float
    contact_torques: Array
    torques: Array
    torque_utilisation: Array
    stance: tuple[str, ...]

    @property
    def peak_torque(self) -> float:
        """The largest motor torque magnitude [N m]."""
        return float(np.abs(self.torques).max())

    def to_dict(self, leg_names: tuple[str, ...]) -> dict[str, Any]:
        """JSON-ready form (newtons, newton-metres; an infinite load factor as ``null`` with ``"unlimited": true``)."""
        lf = self.load_factor
        return {
            "load_factor": None if math.isinf(lf) else lf,
            "unlimited": math.isinf(lf),
            "holds": self.holds,
            "binding": None if self.binding is None else {"leg": self.binding[0], "limit": self.binding[1]},
            "balanced": self.balanced,
            "mass_kg": self.mass,
            "com_m": self.com.tolist(),
            "feet": {
                leg_names[k]: {
                    "force_n": self.forces[k].tolist(), "normal_n": float(self.normal[k]), "shear_n": float(self.shear[k]),
                    "utilisation": float(self.utilisation[k]),
                }
                for k in range(len(leg_names)) if leg_names[k] in self.stance
            },
            "torques_nm": {leg_names[k]: self.torques[k].tolist() for k in range(len(leg_names))},
            "peak_torque_nm": self.peak_torque,
            "max_torque_utilisation": float(self.torque_utilisation.max()),
        }


def _available() -> list[str]:
    import qpsolvers

    return list(qpsolvers.available_solvers)


class ContactForceSolver:
    """The statics of a model, pose after pose (the pads and the solver chosen once).

    Args:
        model: the robot model.
        pad: one :class:`~spidersym.statics.Pad` for every foot, a mapping leg -> pad, or ``None`` (the default pad).
        gravity: gravity in the world frame [m/s^2].
        facets: facets of the inscribed pyramid (>= 8 by default; at least 3).
        solver: ``"exact"`` (the backend's exact dual active-set solver, the default here) or a qpsolvers backend.
        eps: the regulariser (see :mod:`spidersym.statics.qp`).
        backend: the kinematics backend (default the model's).

    A solver keeps mutable state (the last stance prepared, the warm start of each set of stance legs): unlike a
    backend, which two threads may call at once, a solver is one per thread (as Pinocchio's ``Data``).
    """

    def __init__(self, model: SpiderModel, *, pad: Pad | Mapping | None = None, gravity: ArrayLike = GRAVITY, facets: int = FACETS,
                 solver: str = "exact", eps: float = EPS, backend: Backend | None = None):
        if not isinstance(model, SpiderModel):
            raise ValidationError(f"model must be a SpiderModel, got {type(model).__name__}")
        self.model = model
        self.backend = backend_for(model, backend)
        self.pad = pad
        pads_for(model, np.arange(model.n_legs, dtype=np.intc), pad)  # validated once
        self.gravity = vector(gravity, "gravity", 3)
        if not np.linalg.norm(self.gravity) > 0:
            raise ValidationError(f"gravity must be a non-zero vector [m/s^2], got {self.gravity.tolist()}")
        if isinstance(facets, bool) or not isinstance(facets, (int, np.integer)) or not 3 <= facets <= MAX_FACETS:
            raise ValidationError(f"facets must be an integer in 3..{MAX_FACETS}, got {facets!r}")
        self.facets = int(facets)
        if solver != "exact" and solver not in _available():
            raise SolverError(f"statics solver {solver!r} is not available; use 'exact' or one of {', '.join(_available())}")
        self.solver = solver
        e = scalar(eps, "eps")
        if not 0.0 < e <= 1e-2:
            raise ValidationError(f"eps (the distribution's regulariser) must be in (0, 1e-2], got {e!r}")
        self.eps = e
        self.mass = model.mass
        self._limits = np.array(model.torque_limits)
        #: Whether a tick is one call of the C backend's fused statics (the C backend and the exact solver).
        self.fused = self.backend.kind == "c" and solver == "exact"
        self._warm: dict[bytes, Any] = {}  # the warm start of each set of stance legs: its last active set
        self._last: tuple[Stance, _Prepared] | None = None

    def warm_start(self, legs: tuple[int, ...]) -> Any:
        """The warm-start state of the stance legs ``legs`` (indices, sorted): the exact solver's last active set,
        created cold; a state per set of legs (at most 256 kept)."""
        key = np.asarray(legs, dtype=np.intc).tobytes()
        state = self._warm.get(key)
        if state is None:
            if len(self._warm) >= 256:
                self._warm.clear()
            state = self._warm[key] = warm_state(len(legs)) if self.fused else []
        return state

    def solve(self, T_world_body: ArrayLike, q: ArrayLike, stance: Stance, *, checked: bool = True) -> ContactForces:
        """The statics of body pose ``T_world_body`` and joints ``q (n_legs, 4)`` on ``stance``.

        Warm-started: the stance's legs, frames and pads are prepared once for a stance given again (the same
        object), and the exact solver starts from the last active set of the same stance legs (the same answer as
        a cold start, to rounding). ``checked=False`` skips the input checks (a solver's own poses, in a per-tick
        loop; ``T_world_body`` 4x4 and ``q`` float64 arrays).

        Raises:
            ValidationError: bad shapes, NaN, fewer than 3 stance feet.
            ContactError: a stance foot (the forward kinematics of ``q``) off its contact point.
        """
        model, backend = self.model, self.backend
        T = as_transform(T_world_body, "T_world_body") if checked else np.asarray(T_world_body, dtype=np.float64)
        Q = model.robot_joints(q, "q") if checked else np.asarray(q, dtype=np.float64)
        prep = self._prepare(stance)
        st = prep.st
        R, p = T[:3, :3], T[:3, 3]
        if checked:
            off = np.linalg.norm(backend.robot_fk(Q)[st.legs] @ R.T + p - st.points, axis=1)
            if off.max() > FOOT_TOL:
                i = int(np.argmax(off))
                raise ContactError(f"stance foot {model.leg_names[st.legs[i]]} is {off[i]:.3g} m from its contact point "
                                   f"(tolerance {FOOT_TOL:g} m): q does not put it there")
        pull, shear, mu = prep.caps if prep.caps is not None else self._capacities(st, prep.pads, Q, R)
        if prep.kernel is not None:
            if prep.caps is None:
                prep.kernel.caps[:] = np.stack([pull, shear, mu], axis=1)
            ok, out = prep.kernel(T, Q)
            return self._wrap(prep, out, ok, pull, shear, mu)
        _, Jb, _ = backend.robot_kinematics(Q)
        tau_g, com_body = backend.robot_gravity(Q, R.T @ self.gravity)
        com = R @ com_body + p
        qp = contact_qp(st.points, prep.frames, pull, shear, mu, com, self.mass * self.gravity, self.facets)
        x = self._solve(qp, prep.warm)
        return self._result(st, prep.frames, R, Jb, tau_g, com, qp, x, pull, shear, mu)

    def _prepare(self, stance: Stance) -> _Prepared:
        """The stance bound once: its legs, frames, pads (and capacities where no approach factor scales them), the
        warm-start state of its legs and, on the C backend, its fused kernel."""
        if self._last is not None and self._last[0] is stance:
            return self._last[1]
        if not isinstance(stance, Stance):
            raise ValidationError(f"stance must be a spidersym Stance, got {type(stance).__name__}")
        model = self.model
        st = stance.bind(model)
        if len(st) < 3:
            raise ValidationError(f"{len(st)} stance feet: at least 3 are needed for the statics")
        frames = np.ascontiguousarray(stance.frames[np.argsort([model.leg_index(leg) for leg in stance.legs], kind="stable")])
        pads = pads_for(model, st.legs, self.pad)
        caps = None if any(p.approach_factor for p in pads) else capacities_of(pads)  # (no factor: once)
        warm = self.warm_start(tuple(st.legs.tolist()))
        kernel = None
        if self.fused:
            c3 = np.zeros((len(st), 3)) if caps is None else np.stack(caps, axis=1)
            kernel = self.backend.statics_kernel(st.legs, st.points, frames, c3, self.gravity, self.mass, self.facets,
                                                 self.eps, warm)
        prep = _Prepared(st, frames, pads, caps, warm, kernel, tuple(model.leg_names[k] for k in st.index))
        self._last = (stance, prep)
        return prep

    def _wrap(self, prep: _Prepared, out: Array, ok: bool, pull: Array, shear: Array, mu: Array) -> ContactForces:
        """The fused kernel's figures as a :class:`ContactForces` (views of ``out``)."""
        u = unpack(out, self.model.n_legs)
        i, lf = int(out[1]), float(out[0])
        binding = None
        if i >= 0:
            k = int(prep.st.legs[i])
            binding = (self.model.leg_names[k], limit_name(float(u["normal"][k]), float(u["shear"][k]), float(pull[i]),
                                                          float(shear[i]), float(mu[i]), float(u["utilisation"][k]), float(out[2])))
        torques = u["torques"]
        return ContactForces(u["forces"], u["normal"], u["shear"], u["utilisation"], lf, lf >= 1.0, binding, ok, u["com"],
                             self.mass, u["contact_torques"], torques, np.abs(torques) / self._limits, prep.names)

    def _capacities(self, st, pads, Q: Array, R: Array) -> tuple[Array, Array, Array]:
        beta, _, _ = self.backend.legs_approach(st.legs, Q[st.legs], st.normals @ R)
        return capacities_of(pads, beta)

    def _solve(self, qp, warm: list) -> Array | None:
        if self.solver == "exact":
            x, warm[:], _ = self.backend.qp_identity_warm(qp.C, qp.b, qp.d(self.eps), 6, warm)
            return x
        import qpsolvers

        problem = qp.problem(self.eps)
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.solver, **({"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 100000} if self.solver == "osqp" else {}))
        except Exception as exc:  # noqa: BLE001 - any backend error becomes ours, with the problem
            raise SolverError(f"statics solver {self.solver} failed: {exc}", problem=problem) from exc
        if not sol.found or sol.x is None or not np.isfinite(sol.x).all():
            return None
        x = sol.x
        A = qp.C[:6]
        return x + A.T @ np.linalg.lstsq(A @ A.T, qp.b[:6] - A @ x, rcond=None)[0]  # the equalities to rounding

    def _result(self, st, frames, R, Jb, tau_g, com, qp, x, pull, shear, mu) -> ContactForces:
        model = self.model
        n = model.n_legs
        forces = np.zeros((n, 3))
        balanced = x is not None
        if balanced:
            forces[st.legs] = qp.forces(x)
        f = forces[st.legs]
        N, sh, gauge, load, bind = feet_figures(f[None], frames[None], pull, shear, mu, np.array([balanced]), qp.W, self.facets)
        normal, shear_mag, util = np.zeros(n), np.zeros(n), np.zeros(n)
        normal[st.legs], shear_mag[st.legs], util[st.legs] = N[0], sh[0], gauge[0]
        i = int(bind[0])
        binding = None if i < 0 else (model.leg_names[int(st.legs[i])],
                                      limit_name(N[0, i], sh[0, i], pull[i], shear[i], mu[i], float(gauge[0, i]), float(_tol(qp.W, f))))
        contact = np.einsum("kij,ki->kj", Jb, forces @ R)  # J_world^T f = J_body^T R^T f
        torques = -(contact + tau_g)
        lf = float(load[0])
        return ContactForces(
            forces, normal, shear_mag, util, lf, lf >= 1.0, binding, balanced, com, self.mass, contact, torques,
            np.abs(torques) / self._limits, tuple(model.leg_names[k] for k in st.index),
        )

    def solve_series(self, T: ArrayLike, Q: ArrayLike, contact: ArrayLike, points: ArrayLike, normals: ArrayLike) -> StaticsSeries:
        """The statics of many poses at once (:func:`~spidersym.statics.series.solve_series`): body poses
        ``T (m, 4, 4)``, joints ``Q (m, n_legs, 4)``, supporting feet ``contact (m, n_legs)``, contact points and
        outward normals ``(m, n_legs, 3)`` (world); inputs already checked (a solver's own poses)."""
        return solve_series(self, np.asarray(T, dtype=np.float64), np.asarray(Q, dtype=np.float64),
                            np.asarray(contact, dtype=bool), np.asarray(points, dtype=np.float64),
                            np.asarray(normals, dtype=np.float64))


@dataclass(frozen=True)
class _Prepared:
    """A stance bound for a solver (see :meth:`ContactForceSolver._prepare`)."""

    st: Any
    frames: Array
    pads: list
    caps: tuple[Array, Array, Array] | None
    warm: Any
    kernel: Any
    names: tuple[str, ...]


def solve_contact_forces(
    model: SpiderModel,
    T_world_body: ArrayLike,
    q: ArrayLike,
    stance: Stance | Mapping,
    *,
    substrate: Surface | None = None,
    pad: Pad | Mapping | None = None,
    gravity: ArrayLike = GRAVITY,
    facets: int = FACETS,
    solver: str = "exact",
    eps: float = EPS,
    backend: Backend | None = None,
) -> ContactForces:
    """The contact forces, load factor and joint torques of a stance (see the module docstring).

    Args:
        model: the robot model.
        T_world_body: body pose, 4x4 or ZYZ 6-vector [m, rad].
        q: (n_legs, 4) joints [rad]; the stance feet must be at their contact points.
        stance: the stance (:class:`~spidersym.stance.Stance`), or a mapping leg -> contact point with ``substrate``.
        substrate: the surface of a mapping's contact points.
        pad: one pad for every foot, a mapping leg -> pad, or ``None`` (:meth:`Pad.default`).
        gravity: gravity in the world frame [m/s^2].
        facets: facets of the inscribed pyramid linearising each pad's cone.
        solver: ``"exact"`` (the default: the backend's exact dual active-set solver) or any qpsolvers backend (DAQP,
            OSQP, ...; OSQP's ADMM may stop at its iteration limit on this nearly linear program, see ``docs/statics.md``).
        eps: the regulariser making the distribution unique.
        backend: the kinematics backend (default the model's).

    Raises:
        ValidationError: bad input, fewer than 3 stance feet, negative capacities.
        ContactError: a stance foot off its contact point.
        SolverError: an unknown or failing QP solver.
    """
    st = as_stance(stance, substrate)
    solver_ = ContactForceSolver(model, pad=pad, gravity=gravity, facets=facets, solver=solver, eps=eps, backend=backend)
    return solver_.solve(T_world_body, q, st)
