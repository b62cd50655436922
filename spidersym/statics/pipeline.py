"""The statics pipeline of one set of stance legs over ``m`` poses: program, solve, refine, decode.

Every path (one pose, pose after pose, a gait's every tick; C or NumPy backend) runs through :func:`solve_set`:

1. the program (:func:`~spidersym.statics.program.build_programs`) of the pads and motors that count;
2. its solve by the solver seam (:class:`QpSeam`: the backend's exact dual active-set solver, warm-started pose after
   pose, or a qpsolvers backend), with an exact cone refined by cuts until no foot exceeds it (:meth:`PadRows.cuts
   <spidersym.statics.pad_rows.PadRows.cuts>`; a pose starts from the previous pose's cuts);
3. or, for ``distribution="passive"``, the forces of the stance's elastic closed chains (:mod:`.passive`);
4. the figures, decoded in one place: forces [N, world], the pads' exact utilisations, the motors' torques [N m] and
   utilisations, the load factor ``1 / max`` of the utilisations that count, and the limit that binds first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..defaults import TIE
from ..errors import SolverError
from .pad_rows import PadRows
from .passive import passive_forces
from .program import build_programs, problem_of

__all__ = ["QpSeam", "SetResult", "solve_set", "rounding", "MAX_CUT_ROUNDS", "JOINTS"]

#: The most rounds of cuts refining an exact cone in one pose (each adds at most one facet per foot).
MAX_CUT_ROUNDS = 60
#: The joints' names, as a binding motor names them.
JOINTS = ("theta1", "theta2", "theta3", "theta4")

Array = NDArray[np.float64]


def rounding(W: float, f: Array) -> Array:
    """The solver's rounding of a zero capacity [N] for forces ``f (m, g, 3)`` of a robot of weight ``W`` [N]: one
    figure per pose."""
    return 1e-9 * np.maximum(W, np.abs(f).max(axis=(-2, -1), initial=0.0))


class QpSeam:
    """The one place the statics' QPs are solved: ``"exact"`` (the backend's dual active-set solver, warm-started
    from the last active set) or a qpsolvers backend by name."""

    def __init__(self, backend, solver: str, eps: float):
        self.backend, self.solver, self.eps = backend, solver, eps

    def __call__(self, C: Array, b: Array, guess: list[int]) -> tuple[Array | None, list[int]]:
        """The solution of rows ``C x >= b`` (six equalities first) or ``None``; and its active set (exact only)."""
        d = np.zeros(C.shape[1])
        d[-1] = -1.0 / self.eps
        if self.solver == "exact":
            guess = [i for i in guess if i < len(C)][: C.shape[1]]
            x, active, _ = self.backend.qp_identity_warm(C, b, d, 6, guess)
            return x, active
        import qpsolvers

        problem = problem_of(C, b, self.eps)
        options = {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 100000} if self.solver == "osqp" else {}
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.solver, **options)
        except Exception as exc:  # noqa: BLE001 - any backend error becomes ours, with the problem
            raise SolverError(f"statics solver {self.solver} failed: {exc}", problem=problem) from exc
        if not sol.found or sol.x is None or not np.isfinite(sol.x).all():
            return None, []
        A = C[:6]
        return sol.x + A.T @ np.linalg.lstsq(A @ A.T, b[:6] - A @ sol.x, rcond=None)[0], []  # equalities to rounding


@dataclass(frozen=True)
class SetResult:
    """The statics of ``m`` poses of one set of ``g`` stance legs (of ``n``): ``forces (m, g, 3)`` [N, world],
    ``ok (m,)`` balanced, pad ``utilisation (m, g)``, motor ``torques (m, n, 4)`` [N m] and their utilisation
    ``(m, n, 4)``, ``load_factor (m,)``, ``binding`` per pose (``(stance index, None)`` for a pad,
    ``(leg, joint)`` for a motor, or ``None``), ``rounds (m,)`` solves per pose."""

    forces: Array
    ok: NDArray[np.bool_]
    utilisation: Array
    torques: Array
    torque_utilisation: Array
    load_factor: Array
    binding: list
    rounds: NDArray[np.intp]
    pads: PadRows


def solve_set(settings: Any, seam: QpSeam | None, legs: NDArray[np.intc], pads: PadRows, J: Array, tau_g: Array,
              com: Array, points: Array, weight: Array, tau_max: Array, stiffness: Array, warm: list) -> SetResult:
    """The statics of ``m`` poses of stance legs ``legs (g,)``: every leg's world foot Jacobian ``J (m, n, 3, 4)`` and
    gravity torques ``tau_g (m, n, 4)`` [N m], centres of mass ``com (m, 3)`` and contact points ``(m, g, 3)`` [m],
    the weight ``(3,)`` [N], torque limits ``(n, 4)`` [N m], joint stiffnesses ``(n, 4)`` [N m/rad] (passive only).
    ``settings`` has ``limits``, ``distribution``; ``warm`` is the warm-start state of these legs (updated)."""
    m, g = points.shape[:2]
    W = float(np.linalg.norm(weight))
    pads_count, motors_count = "pads" in settings.limits, "motors" in settings.limits
    rounds = np.ones(m, dtype=np.intp)
    if settings.distribution == "passive":
        f, ok = passive_forces(J[:, legs], tau_g[:, legs], stiffness[legs], points - com[:, None], weight)
    else:
        prog = build_programs(points, com, weight, pads if pads_count else None, J if motors_count else None,
                              tau_g, tau_max, legs)
        x, ok, rounds = _solve_all(prog, pads if pads_count else None, seam, warm, W)
        f = np.where(ok[:, None, None], W * np.nan_to_num(x[:, :-1]).reshape(m, g, 3), 0.0)
    torques = -tau_g.copy()
    torques[:, legs] -= np.einsum("mkij,mki->mkj", J[:, legs], f)
    tol = rounding(W, f)
    util = np.where(ok[:, None], pads.gauges(f, tol), np.inf)
    motor = np.abs(torques) / tau_max
    load, binding = _load_factors(util if pads_count else None, motor if motors_count else None, ok, legs)
    return SetResult(f, ok, util, torques, motor, load, binding, rounds, pads)


def _solve_all(prog, pads: PadRows | None, seam: QpSeam, warm: list, W: float) -> tuple[Array, NDArray[np.bool_], NDArray[np.intp]]:
    """Each pose's solution ``(m, nv)`` (NaN where none), whether it has one, and its solves; warm-started pose after
    pose (the last active set and the last pose's cuts)."""
    m, nv = prog.C.shape[0], prog.n_vars
    x = np.full((m, nv), np.nan)
    ok = np.zeros(m, dtype=bool)
    rounds = np.zeros(m, dtype=np.intp)
    carried: dict[int, Array] = {}  # foot -> the last pose's final cut direction (world tangent)
    base_facets = {} if pads is None else {int(i): list(prog.cone_rows[c]) for c, i in enumerate(np.flatnonzero(pads.iso))}
    for j in range(m):
        C, b = prog.C[j], prog.b[j]
        owners = list(carried)  # the foot of each cut row
        cuts = [pads.cut_row(j, i, carried[i], W) for i in owners] if pads is not None else []
        for r in range(MAX_CUT_ROUNDS):
            Cj, bj = (np.vstack([C] + cuts), np.concatenate([b, np.zeros(len(cuts))])) if cuts else (C, b)
            xj, active = seam(Cj, bj, list(warm))
            warm[:] = active
            rounds[j] = r + 1
            if xj is None:
                break
            new = pads.cuts(j, xj, W) if pads is not None else []
            if not new:
                x[j], ok[j] = xj, True
                break
            facets = {i: rows + [len(C) + c for c, o in enumerate(owners) if o == i] for i, rows in base_facets.items()}
            for i, own in new:  # the cut along the force's own direction (progress assured) and, where the foot
                # sits at a vertex of its facets, along the multipliers' estimate of the optimum's (fast convergence)
                estimate = _aggregate(Cj, xj, active, facets[i], i, seam.eps) if active else None
                for direction in (own,) if estimate is None else (own, estimate):
                    owners.append(i)
                    cuts.append(pads.cut_row(j, i, direction, W))
                carried[i] = own if estimate is None else estimate
        else:
            raise SolverError(f"the exact cone did not converge in {MAX_CUT_ROUNDS} rounds of cuts (pose {j})")
    return x, ok, rounds


def _aggregate(C: Array, x: Array, active: list[int], facets: list[int], i: int, eps: float) -> Array | None:
    """The direction of foot ``i``'s cone normal at the optimum, estimated from the multipliers of its active facets:
    ``sum_r lambda_r u_r`` over the facets ``mu n - u_r`` (at a vertex of the polygon, the cone's normal there; a
    Newton-like step where cutting at the force's own direction would only halve the angle). ``None`` where fewer
    than two of its facets are active."""
    mine = [r for r in active if r in set(facets)]
    if len(mine) < 2:
        return None
    d = np.zeros(C.shape[1])
    d[-1] = -1.0 / eps
    lam = np.linalg.lstsq(C[active].T, x - d, rcond=None)[0]
    w = dict(zip(active, lam))
    agg = -sum(w[r] * C[r, 3 * i:3 * i + 3] for r in mine)
    norm = float(np.linalg.norm(agg))
    return agg / norm if norm > 0 and all(w[r] > 0 for r in mine) else None


def _load_factors(util: Array | None, motor: Array | None, ok: NDArray[np.bool_], legs: NDArray[np.intc]
                  ) -> tuple[Array, list]:
    """Each pose's load factor ``1 / max`` of the utilisations that count (0 unbalanced, inf where nothing limits it)
    and the limit that binds first: the first, pads in stance order then motors in leg order, within
    :data:`~spidersym.defaults.TIE` of the largest."""
    m = len(ok)
    parts = ([util] if util is not None else []) + ([motor.reshape(m, -1)] if motor is not None else [])
    every = np.concatenate(parts, axis=1) if parts else np.zeros((m, 0))
    largest = every.max(axis=1, initial=0.0)
    with np.errstate(divide="ignore"):
        load = np.where(~ok, 0.0, np.where(largest <= 1e-12, math.inf, 1.0 / largest))
    first = np.argmax(every >= largest[:, None] * (1.0 - TIE), axis=1) if every.shape[1] else np.zeros(m, dtype=int)
    g = 0 if util is None else util.shape[1]
    binding: list = []
    for j in range(m):
        if not ok[j] or largest[j] <= 1e-12:
            binding.append(None)
            continue
        i = int(first[j])
        binding.append((i, None) if i < g else divmod(i - g, 4))
    return load, binding
