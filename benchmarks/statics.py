"""Statics: the cost of one tick, what the default model and pad hold, and the posture for holding on.

Run:  python benchmarks/statics.py [--no-posture]

1. One tick's forces + load factor + torques: ``ContactForceSolver.solve`` (one pose; median of many calls) and
   ``solve_series`` (every tick of a gait at once, per tick), for the tetrapod support on a wall.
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
from spidersym.gait import simulate
from spidersym.kinematics import nominal_stance
from spidersym.stance import Stance
from spidersym.statics import ContactForceSolver, solve_contact_forces

MODEL = SpiderModel.default()
GROUP_A = (7, 5, 1, 3)  # R1, R3, L2, L4


def tick_cost() -> None:
    plane = Plane.incline(math.radians(90))
    T, feet = nominal_stance(MODEL, plane)
    Q = MODEL.nominal_robot_q()
    stance = Stance.on(plane, {k: feet[k] for k in GROUP_A})
    solver = ContactForceSolver(MODEL)
    solver.solve(T, Q, stance, checked=False)
    times = []
    for _ in range(2000):
        t = time.perf_counter()
        solver.solve(T, Q, stance, checked=False)
        times.append(time.perf_counter() - t)
    traj = simulate(MODEL, slope=math.radians(90), cycles=3)
    series = []
    for _ in range(5):
        t = time.perf_counter()
        solver.solve_series(traj.T_world_body, traj.q, traj.contact, traj.foot, traj.normal)
        series.append((time.perf_counter() - t) / len(traj.t))
    print(f"one tick, forces + load factor + torques (wall, tetrapod support): solve {statistics.median(times) * 1e6:.1f} us "
          f"median; solve_series {statistics.median(series) * 1e6:.1f} us per tick ({len(traj.t)} ticks of a 3-cycle walk)")


def slopes() -> None:
    print(f"\n{'slope':>6} {'lf, 4 feet':>11} {'binding':>14} {'lf, 8 feet':>11} {'binding':>14} {'peak torque':>12}")
    for slope in (0, 30, 45, 90, 135, 180):
        plane = Plane.incline(math.radians(slope))
        T, feet = nominal_stance(MODEL, plane)
        Q = MODEL.nominal_robot_q()
        rows = [solve_contact_forces(MODEL, T, Q, Stance.on(plane, {k: feet[k] for k in legs})) for legs in (GROUP_A, range(8))]

        def lf(r):
            return "unlimited" if math.isinf(r.load_factor) else f"{r.load_factor:.3g}"

        def bind(r):
            return "-" if r.binding is None else f"{r.binding[0]} {r.binding[1]}"

        print(f"{slope:4d} d {lf(rows[0]):>11} {bind(rows[0]):>14} {lf(rows[1]):>11} {bind(rows[1]):>14} "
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
