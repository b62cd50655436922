"""Statics: the cost of one tick, what the default model and pad hold, and the posture for holding on.

Run:  python benchmarks/statics.py [--no-posture]

1. One tick's forces + load factor + torques along a 3-cycle tetrapod walk on a wall: ``solve_series`` (every tick
   at once, per tick), ``ContactForceSolver.solve`` called pose after pose (warm-started; a stance per support phase,
   and a new Stance every tick), and one pose solved again and again (median of many calls).
2. The load factor, binding foot and peak torque of the nominal stance on slopes 0..180 deg (tetrapod support A
   and all eight feet; the default pad).
3. The worst tick's load factor of a 3-cycle tetrapod walk at 90 and 135 deg, nominal posture and ``hold``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from spidersym import Plane, SpiderModel
from spidersym.defaults import TIE
from spidersym.gait import simulate
from spidersym.kinematics import nominal_stance
from spidersym.stance import Stance
from spidersym.statics import ContactForceSolver, solve_contact_forces

MODEL = SpiderModel.default()
GROUP_A = (7, 5, 1, 3)  # R1, R3, L2, L4


def tick_cost() -> None:
    """(a) the gait's per-tick cost through solve_series; (b) one tick answered by a solver called pose after pose
    along the same walk (warm: its last active set, the stance prepared once per support phase, checked=False); the
    same with a new Stance every tick; one pose solved again and again."""
    traj = simulate(MODEL, slope=math.radians(90), cycles=3)
    m = len(traj.t)
    stances = traj.stances()
    fresh = [Stance.of({k: traj.foot[t, k] for k in np.flatnonzero(traj.contact[t])},
                       {k: traj.normal[t, k] for k in np.flatnonzero(traj.contact[t])}) for t in range(m)]
    T, Q = traj.T_world_body, traj.q

    def per_tick(run, reps=5) -> float:
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            run()
            times.append((time.perf_counter() - t0) / m)
        return statistics.median(times) * 1e6

    def walk(given, reps=5) -> tuple[float, float]:
        """Median and mean per call [us] of a solver called tick after tick (the first walk's solver kept warm)."""
        solver, calls = ContactForceSolver(MODEL), []
        for _ in range(reps):
            for t in range(m):
                t0 = time.perf_counter()
                solver.solve(T[t], Q[t], given[t], checked=False)
                calls.append(time.perf_counter() - t0)
        return statistics.median(calls) * 1e6, statistics.fmean(calls) * 1e6

    solver = ContactForceSolver(MODEL)
    series = per_tick(lambda: solver.solve_series(T, Q, traj.contact, traj.foot, traj.normal))
    warm, warm_mean = walk(stances)
    new, _ = walk(fresh)
    hits = 0
    solver = ContactForceSolver(MODEL)
    for t in range(m):
        solver.solve(T[t], Q[t], stances[t], checked=False)
        hits += int(solver.warm_start(tuple(np.flatnonzero(traj.contact[t]).tolist()))[1])
    plane = Plane.incline(math.radians(90))
    T0, feet = nominal_stance(MODEL, plane)
    Q0 = MODEL.nominal_robot_q()
    stance = Stance.on(plane, {k: feet[k] for k in GROUP_A})
    solver = ContactForceSolver(MODEL)
    solver.solve(T0, Q0, stance, checked=False)
    times = []
    for _ in range(2000):
        t0 = time.perf_counter()
        solver.solve(T0, Q0, stance, checked=False)
        times.append(time.perf_counter() - t0)
    print(f"one tick, forces + load factor + torques ({m} ticks of a 3-cycle tetrapod walk on a wall, backend "
          f"{MODEL.backend.kind}): solve_series {series:.1f} us per tick; solve pose after pose, warm "
          f"{warm:.1f} us median ({warm_mean:.1f} us mean; warm start taken on {hits} of {m} ticks), a new Stance "
          f"every tick {new:.1f} us median; one pose again and again {statistics.median(times) * 1e6:.1f} us median")


def slopes() -> None:
    print(f"\n{'slope':>6} {'lf, 4 feet':>11} {'binding':>21} {'lf, 8 feet':>11} {'binding':>21} {'peak torque':>12}")
    for slope in (0, 30, 45, 90, 135, 180):
        plane = Plane.incline(math.radians(slope))
        T, feet = nominal_stance(MODEL, plane)
        Q = MODEL.nominal_robot_q()
        rows = [solve_contact_forces(MODEL, T, Q, Stance.on(plane, {k: feet[k] for k in legs})) for legs in (GROUP_A, range(8))]

        def lf(r):
            return "unlimited" if math.isinf(r.load_factor) else f"{r.load_factor:.3g}"

        def bind(r):  # the binding foot and limit, and how many feet tie with it (within TIE: the first is named)
            if r.binding is None:
                return "-"
            u = r.utilisation
            tied = int((u >= u.max() * (1 - TIE)).sum())
            return f"{r.binding[0]} {r.binding[1]}" + (f" ({tied} tie)" if tied > 1 else "")

        print(f"{slope:4d} d {lf(rows[0]):>11} {bind(rows[0]):>21} {lf(rows[1]):>11} {bind(rows[1]):>21} "
              f"{rows[0].peak_torque:9.3f} N m")


def postures() -> None:
    print(f"\n{'slope':>6} {'worst tick, nominal':>20} {'worst tick, hold':>17} {'height':>9} {'offset':>16} {'search':>8}")
    for slope in (90, 135):
        nominal = simulate(MODEL, slope=math.radians(slope), cycles=3)
        t = time.perf_counter()
        hold = simulate(MODEL, slope=math.radians(slope), cycles=3, posture="hold")
        wall = time.perf_counter() - t
        p = hold.posture
        print(f"{slope:4d} d {nominal.load_factor.min():20.3f} {hold.load_factor.min():17.3f} {p.height * 1e3:6.1f} mm "
              f"({p.offset[0] * 1e3:+.1f}, {p.offset[1] * 1e3:+.1f}) mm {wall:6.1f} s")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-posture", action="store_true", help="skip the posture search (some seconds)")
    args = parser.parse_args()
    np.set_printoptions(precision=4)
    tick_cost()
    slopes()
    if not args.no_posture:
        postures()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
