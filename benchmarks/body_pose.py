"""Body-pose solver benchmark: warm-started per-tick solves, cold solves, and SciPy SLSQP on the
same problem; the tracker's rows for the hexapod (``SpiderModel(n_legs=6)``) beside the spider's.

Run:  python benchmarks/body_pose.py
"""

from __future__ import annotations

import time

import numpy as np
import qpsolvers
from scipy.optimize import minimize

from spidersym import Plane, SpiderModel
from spidersym.kinematics import nominal_stance
from spidersym.legs import alternating_groups
from spidersym.optimize import BodyPoseTracker, QPWorkspace, solve_body_pose
from spidersym.pose import difference, retract

PLANE = Plane.incline(np.radians(30))


def on_plane(model: SpiderModel) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """The body pose at the nominal height on :data:`PLANE` and every foot's world point there, by leg."""
    T, feet = nominal_stance(model, PLANE)
    return T, dict(enumerate(feet))


MODEL = SpiderModel.default()
T0, FEET = on_plane(MODEL)
TETRAPOD = {k: FEET[k] for k in (7, 5, 1, 3)}
HEXAPOD = SpiderModel(n_legs=6)
HEX_T0, HEX_FEET = on_plane(HEXAPOD)
TRIPOD = {k: HEX_FEET[k] for k in alternating_groups(6)[0]}


def targets(n: int, rng: np.random.Generator) -> list[np.ndarray]:
    xi = np.concatenate([rng.uniform(-0.008, 0.008, (n, 3)), rng.uniform(-0.04, 0.04, (n, 3))], axis=1)
    return [retract(T0, x) for x in xi]


def _options(solver: str) -> tuple[str, QPWorkspace | None, bool]:
    """(qpsolvers backend, workspace, reduced) of a benchmark row."""
    workspace = QPWorkspace() if solver in ("osqp+workspace", "tracker") else None
    return ("osqp" if solver in ("osqp+workspace", "osqp full QP", "tracker") else solver), workspace, solver != "osqp full QP"


def warm_ticks(solver: str, contacts, steps: int = 100, model: SpiderModel = MODEL, start=T0) -> tuple[float, float]:
    """A body sliding 0.1 mm per tick: the per-tick case of a gait. Returns (median, p90) [ms]."""
    backend, ws, reduced = _options(solver)
    r = solve_body_pose(model, start, contacts, substrate=PLANE, q0=model.nominal_robot_q(), T0=start, solver=backend, workspace=ws)
    tracker = BodyPoseTracker(model, contacts, substrate=PLANE, q0=r.q, T0=r.T_world_body, workspace=ws) if solver == "tracker" else None
    times = []
    for i in range(steps):
        target = retract(start, [1e-4 * i, 0.0, 0.0, 0.0, 0.0, 2e-4 * i])
        t = time.perf_counter()
        if tracker is not None:
            r = tracker.solve(target)
        else:
            r = solve_body_pose(model, target, contacts, substrate=PLANE, q0=r.q, T0=r.T_world_body, solver=backend,
                                workspace=ws, reduced=reduced)
        times.append(time.perf_counter() - t)
        assert r.status.value == "optimal"
    return float(np.median(times) * 1e3), float(np.percentile(times, 90) * 1e3)


def cold(solver: str, contacts, tgts) -> tuple[float, int]:
    times, ok = [], 0
    for target in tgts:
        backend, ws, reduced = _options(solver)  # a new workspace: nothing kept from before
        t = time.perf_counter()
        r = solve_body_pose(MODEL, target, contacts, substrate=PLANE, solver=backend, workspace=ws, reduced=reduced)
        times.append(time.perf_counter() - t)
        ok += r.status.value == "optimal"
    return float(np.median(times) * 1e3), ok


def slsqp(contacts, target, start_T, start_Q):
    """The same problem for scipy's SLSQP: variables (xi, q), feet equalities, window, bounds."""
    stance = sorted(contacts)
    pts = np.array([contacts[k] for k in stance])
    lo, hi = np.radians(25), np.radians(35)
    w_pose = np.array([1e4, 1e4, 1e4, 1e2, 1e2, 1e2])

    def unpack(z):
        return retract(start_T, z[:6]), z[6:].reshape(8, 4)

    def feet_and_beta(z):
        T, Q = unpack(z)
        Tb = MODEL.robot_fk(Q)
        foot = Tb[stance, :3, 3] @ T[:3, :3].T + T[:3, 3]
        a = Tb[stance, :3, 0] @ T[:3, :3].T
        return foot, np.arcsin(np.clip(-(a @ PLANE.n), -1, 1))

    def objective(z):
        T, Q = unpack(z)
        e = difference(target, T)
        _, beta = feet_and_beta(z)
        return float(w_pose @ e**2 + np.sum((beta - np.radians(30)) ** 2) + 1e-3 * np.sum((Q - start_Q) ** 2))

    cons = [
        {"type": "eq", "fun": lambda z: (feet_and_beta(z)[0] - pts).ravel()},
        {"type": "ineq", "fun": lambda z: np.concatenate([feet_and_beta(z)[1] - lo, hi - feet_and_beta(z)[1]])},
    ]
    bounds = [(None, None)] * 6 + [(lo_, hi_) for _ in range(8) for lo_, hi_ in MODEL.joint_limits]
    z0 = np.concatenate([np.zeros(6), start_Q.ravel()])
    t = time.perf_counter()
    res = minimize(objective, z0, method="SLSQP", constraints=cons, bounds=bounds, options={"maxiter": 500, "ftol": 1e-14})
    dt = time.perf_counter() - t
    T, Q = unpack(res.x)
    foot, beta = feet_and_beta(res.x)
    return dt, {
        "target": float(np.max(np.abs(difference(target, T)))),
        "foot": float(np.max(np.linalg.norm(foot - pts, axis=1))),
        "window": float(max(0.0, np.max(np.maximum(lo - beta, beta - hi)))),
        "limits": float(max(0.0, -MODEL.limit_margin(Q).min())),
    }


def main() -> int:
    rng = np.random.default_rng(2008)
    tgts = targets(20, rng)
    solvers = [s for s in ("osqp", "daqp") if s in qpsolvers.available_solvers] + ["osqp full QP", "osqp+workspace", "tracker"]
    print("body-pose solver, default model on a 30 deg incline (times in ms)")
    print(f"{'solver':14s} {'stance':8s} {'warm median':>12s} {'warm p90':>9s} {'cold median':>12s} {'cold optimal':>13s}")
    for solver in solvers:
        for label, contacts in (("8 legs", FEET), ("tetrapod", TETRAPOD)):
            wm, wp = warm_ticks(solver, contacts)
            cm, ok = cold(solver, contacts, tgts)
            print(f"{solver:14s} {label:8s} {wm:12.3f} {wp:9.3f} {cm:12.2f} {ok:>10d}/{len(tgts)}")
    for label, contacts in (("6 legs", HEX_FEET), ("tripod", TRIPOD)):
        wm, wp = warm_ticks("tracker", contacts, model=HEXAPOD, start=HEX_T0)
        print(f"{'tracker':14s} {label:8s} {wm:12.3f} {wp:9.3f} {'':>12s} {'':>13s}  (hexapod)")
    print("\nSciPy SLSQP on the same problems (8 legs, same targets, started from the same feasible pose):")
    ours, theirs, worst_ours, worst_theirs = [], [], {}, {}
    for target in tgts[:10]:
        t = time.perf_counter()
        r = solve_body_pose(MODEL, target, FEET, substrate=PLANE, q0=MODEL.nominal_robot_q(), T0=T0)
        ours.append(time.perf_counter() - t)
        mine = {"target": float(np.max(np.abs(difference(target, r.T_world_body)))), "foot": r.residuals["foot"],
                "window": r.residuals["approach_window"], "limits": r.residuals["joint_limits"]}
        dt, res = slsqp(FEET, target, T0, MODEL.nominal_robot_q())
        theirs.append(dt)
        for k in mine:
            worst_ours[k] = max(worst_ours.get(k, 0.0), mine[k])
            worst_theirs[k] = max(worst_theirs.get(k, 0.0), res[k])
    print(f"  spidersym (osqp): median {np.median(ours) * 1e3:.1f} ms; worst residuals " + ", ".join(f"{k} {v:.1e}" for k, v in worst_ours.items()))
    print(f"  SLSQP:            median {np.median(theirs) * 1e3:.1f} ms; worst residuals " + ", ".join(f"{k} {v:.1e}" for k, v in worst_theirs.items()))
    print(f"  ratio (SLSQP / spidersym): {np.median(theirs) / np.median(ours):.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
