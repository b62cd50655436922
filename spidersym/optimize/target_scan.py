"""Whether the body can stand at the target itself: each stance leg's search over its approach angle.

With the body held at the target the stance legs are independent, each with one free parameter: its approach
angle. The target holds the stance exactly where every leg reaches its contact point at some angle inside the
window, on some contact-IK candidate, with every joint inside its limits. :func:`scan_target` searches each leg's
angles (a grid across the window, then finer grids around the best angle) and returns, per leg, the angle and
candidate with the most room inside the joint limits: a start at the target where the SQP from afar stalled, or
the limit that binds (:meth:`TargetScan.certificate`) where the target cannot hold the stance.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .terms import ApproachAngle

if TYPE_CHECKING:
    from .problem import BodyPoseProblem

__all__ = ["TargetScan", "scan_target", "GRID", "REFINEMENTS", "FINE"]

#: Approach angles of the first grid across the window (0.05 deg apart in the default 10 deg).
GRID = 201
#: Finer grids (each ``FINE`` angles across two of the last one's spacings) around each candidate's best angle
#: where the first grid found none inside the limits.
REFINEMENTS = 4
FINE = 21
#: A leg counts as inside its limits with at least this room [rad] beyond the joint limits' margin.
ROOM = 1e-9

Array = NDArray[np.float64]


class TargetScan(NamedTuple):
    """Each stance leg's best angle at the target (see :func:`scan_target`), in the stance's order.

    Attributes:
        beta: (g,) approach angles [rad].
        candidates: (g,) contact-IK candidates.
        q: (g, 4) joints there [rad].
        room: (g,) the least distance of a joint to its limit there [rad]: negative past it, ``-inf`` where the
            leg reaches its point at no angle in the window.
        needed: the room a leg needs to count as inside [rad].
    """

    beta: Array
    candidates: NDArray[np.intc]
    q: Array
    room: Array
    needed: float

    @property
    def ok(self) -> bool:
        """Whether every stance leg holds its point at the target inside its limits and the window."""
        return bool(np.all(self.room >= self.needed))

    def certificate(self, problem: BodyPoseProblem) -> str:
        """Why the target cannot hold the stance: the legs that reach their points at no angle of the window, and
        each other failing leg's binding joint limit at its best angle (empty where every leg holds)."""
        model = problem.model
        lo, hi = (math.degrees(v) for v in problem.window)
        bad = np.flatnonzero(self.room < self.needed)
        if not len(bad):
            return ""
        far = [problem.stance_names[i] for i in bad if not np.isfinite(self.room[i])]
        parts = [f"{', '.join(far)} cannot reach {'its contact point' if len(far) == 1 else 'their contact points'}"] if far else []
        for i in bad[np.isfinite(self.room[bad])]:
            gaps = np.stack([self.q[i] - model.lower, model.upper - self.q[i]])  # (2, 4): below lower, above upper
            side, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            limit = (model.lower if side == 0 else model.upper)[j]
            parts.append(f"{problem.stance_names[i]}.theta{j + 1} is {math.degrees(-gaps[side, j]):.3g} deg past its "
                         f"{('lower', 'upper')[side]} limit ({math.degrees(limit):g} deg) even at its best angle "
                         f"({math.degrees(self.beta[i]):.4g} deg)")
        return f"at the target, at every approach angle of the {lo:g}-{hi:g} deg window: " + "; ".join(parts)


def _leg_room(problem: BodyPoseProblem, i: int, betas: Array) -> tuple[Array, Array]:
    """Leg ``i`` of the stance at the target for each angle of ``betas (m,)``: joints ``(m, 8, 4)`` and the room
    ``(m, 8)`` of every candidate (``-inf`` where it does not reach)."""
    st = problem.stance
    model = problem.model
    m = len(betas)
    c = problem.backend.contact_ik_candidates(int(st.legs[i]), problem.T_target, np.broadcast_to(st.points[i], (m, 3)),
                                             betas, np.broadcast_to(st.normals[i], (m, 3)))
    room = np.minimum(c.q - model.lower, model.upper - c.q).min(axis=-1)
    return c.q, np.where(c.valid, room, -np.inf)


def scan_target(problem: BodyPoseProblem) -> TargetScan:
    """Each stance leg's approach angle, candidate and joints at the target pose with the most room in the limits.

    Where some angle of the first grid is inside (with :data:`ROOM` beyond the joint limits' margin), the leg
    takes, of those, the stance's own candidate where it can, at the angle nearest the
    :class:`~spidersym.optimize.terms.ApproachAngle` optimum (the window's centre without one). Otherwise finer
    grids close in on each candidate's angle of most room: where even that is past a limit, the target cannot hold the stance.
    """
    st = problem.stance
    g = len(st)
    lo, hi = problem.window
    lo, hi = max(lo, -1.5), min(hi, 1.5)
    aim = next((t.beta_opt for t in problem.terms if isinstance(t, ApproachAngle)), 0.5 * (lo + hi))
    needed = problem.joint_margin + ROOM
    beta, room = np.empty(g), np.empty(g)
    q, candidates = np.empty((g, 4)), np.empty(g, dtype=np.intc)
    grid = problem.admissible_beta(np.linspace(lo, hi, GRID))
    for i in range(g):
        Qc, R = _leg_room(problem, i, grid)
        inside = R >= needed
        if inside.any():  # (the usual case)
            own = inside[:, st.candidates[i]]
            c = int(st.candidates[i]) if own.any() else int(np.argmax(inside.any(axis=0)))
            r = int(np.argmin(np.where(inside[:, c], np.abs(grid - aim), np.inf)))
            beta[i], room[i], q[i], candidates[i] = grid[r], R[r, c], Qc[r, c], c
        else:
            beta[i], room[i], q[i], candidates[i] = _refine(problem, i, grid, Qc, R, needed, lo, hi)
    return TargetScan(beta, candidates, q, room, needed)


def _refine(problem: BodyPoseProblem, i: int, betas: Array, Qc: Array, R: Array, needed: float, lo: float, hi: float):
    """Leg ``i``'s angle of most room, by finer grids around each candidate's best angle: ``(beta, room, q, c)``."""
    cols = np.arange(R.shape[1])
    step = (hi - lo) / (len(betas) - 1)
    rows = np.argmax(R, axis=0)
    best_beta, best_room, best_q = betas[rows], R[rows, cols], Qc[rows, cols]
    for _ in range(REFINEMENTS):
        if (best_room >= needed).any():
            break
        live = np.flatnonzero(np.isfinite(best_room))
        if not len(live):
            break
        around = np.linspace(-step, step, FINE)
        betas = problem.admissible_beta(np.clip((best_beta[live, None] + around).reshape(-1), lo, hi))
        step *= 2.0 / (FINE - 1)
        Qc, R = _leg_room(problem, i, betas)
        rows = np.argmax(R, axis=0)
        better = R[rows, cols] > best_room
        best_beta[better], best_room[better], best_q[better] = betas[rows[better]], R[rows, cols][better], Qc[rows, cols][better]
    own = int(problem.stance.candidates[i])
    c = own if best_room[own] >= needed else int(np.argmax(best_room))
    return best_beta[c], best_room[c], best_q[c], c
