"""Statics: the cost of one tick, what the default model and pad hold, and the posture for holding on.

Run:  python benchmarks/statics.py [--no-posture]

1. One tick's forces + load factor + torques along a 3-cycle tetrapod walk on a wall: ``solve_series`` (every tick
   at once, per tick), ``ContactForceSolver.solve`` called pose after pose (warm-started; a stance per support phase,
   and a new Stance every tick), one pose solved again and again (median of many calls), and one
   ``solve_contact_forces`` call (a solver made and a stance prepared every call, every input checked).
2. The load factor and binding limit of the nominal tetrapod stance on slopes 0..180 deg under each setting (the
   default pad isotropic or directional; the inscribed pyramid or the exact cone; pads alone or with the motors;
   minimax or passive), and the worst tick of the main job's walk on 30..180 deg under each.
3. The worst tick's load factor of a 3-cycle tetrapod walk at 90 and 135 deg, nominal posture and ``hold``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from spidersym import Plane, SpiderModel
from spidersym.gait import GaitParams, simulate
from spidersym.kinematics import nominal_stance
from spidersym.stance import Stance
from spidersym.statics import ContactForceSolver, DirectionalPad, Pad, StaticsOptions, solve_contact_forces

MODEL = SpiderModel.default()
GROUP_A = (7, 5, 1, 3)  # R1, R3, L2, L4


def per_tick_of(run, ticks: int, reps: int = 5) -> float:
    """The median over ``reps`` runs of ``run()``'s wall time per tick [us]."""
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        run()
        times.append((time.perf_counter() - t0) / ticks)
    return statistics.median(times) * 1e6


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
        return per_tick_of(run, m, reps)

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
    plane = Plane.incline(math.radians(90))
    T0, feet = nominal_stance(MODEL, plane)
    Q0 = MODEL.nominal_robot_q()
    stance = Stance.on(plane, {k: feet[k] for k in GROUP_A})
    solver = ContactForceSolver(MODEL)
    solver.solve(T0, Q0, stance, checked=False)
    times, once = [], []
    for _ in range(2000):
        t0 = time.perf_counter()
        solver.solve(T0, Q0, stance, checked=False)
        times.append(time.perf_counter() - t0)
    for _ in range(500):  # (a user's one call: the solver made, the stance prepared, every input checked)
        t0 = time.perf_counter()
        solve_contact_forces(MODEL, T0, Q0, stance)
        once.append(time.perf_counter() - t0)
    # a walk whose exact cones bind on many feet at once (the pads alone at 90 deg, the posture the search found there
    # before its probes kept the first probe's timing): many cut rounds a tick, each a warm start of the dual method
    pads = StaticsOptions(limits=("pads",))
    tilted = simulate(MODEL, slope=math.radians(90), cycles=2, dt=0.02, statics=pads,
                      params=GaitParams(height=0.0205, body_offset=(-0.0079, -0.003), body_tilt=(0.216, 0.166)))
    tilted_solver = pads.solver(MODEL, None)
    tilted_tick = per_tick_of(lambda: tilted_solver.solve_series(tilted.T_world_body, tilted.q, tilted.contact,
                                                                  tilted.foot, tilted.normal), len(tilted.t))
    print(f"one tick of a walk whose cones bind on many feet (90 deg, pads alone, 20.5 mm, (-7.9, -3.0) mm, (12.4, 9.5) "
          f"deg; {len(tilted.t)} ticks at 20 ms): solve_series {tilted_tick:.1f} us per tick")
    print(f"one tick, forces + load factor + torques ({m} ticks of a 3-cycle tetrapod walk on a wall, backend "
          f"{MODEL.backend.kind}): solve_series {series:.1f} us per tick; solve pose after pose, warm "
          f"{warm:.1f} us median ({warm_mean:.1f} us mean), a new Stance "
          f"every tick {new:.1f} us median; one pose again and again {statistics.median(times) * 1e6:.1f} us median; "
          f"one solve_contact_forces call (the wall's tetrapod stance) {statistics.median(once) * 1e6:.0f} us median")


SETTINGS = {  # column -> (pad, solver settings)
    "pyramid, pads": (Pad.default(), dict(cone="pyramid", limits=("pads",))),
    "cone, pads": (Pad.default(), dict(limits=("pads",))),
    "cone+motors": (Pad.default(), {}),
    "passive": (Pad.default(), dict(distribution="passive")),
    "directional": (DirectionalPad.default(), {}),
    "dir. passive": (DirectionalPad.default(), dict(distribution="passive")),
}


def slopes() -> None:
    """The nominal tetrapod stance (support A) on slopes 0..180 deg: its load factor and binding limit under each
    setting (the default pad isotropic or directional; pads alone or with the motors; minimax or passive)."""
    print("\nnominal tetrapod stance (R1, R3, L2, L4), load factor (binding limit):")
    print(f"{'slope':>6} " + " ".join(f"{k:>24}" for k in SETTINGS))
    for slope in (0, 16, 30, 45, 90, 135, 180):
        plane = Plane.incline(math.radians(slope))
        T, feet = nominal_stance(MODEL, plane)
        Q = MODEL.nominal_robot_q()
        stance = Stance.on(plane, {k: feet[k] for k in GROUP_A})
        cells = []
        for pad, kw in SETTINGS.values():
            r = solve_contact_forces(MODEL, T, Q, stance, pad=pad, **kw)
            lf = "unlimited" if math.isinf(r.load_factor) else f"{r.load_factor:.3g}"
            cells.append(f"{lf} ({'-' if r.binding is None else ' '.join(r.binding)})")
        print(f"{slope:4d} d " + " ".join(f"{c:>24}" for c in cells))


def walks() -> None:
    """The worst tick's load factor of the main job's walk (3 tetrapod cycles) on 30, 90, 135 and 180 deg under each
    setting, and the minimax walk's passive figure beside it."""
    print("\nworst tick of a 3-cycle tetrapod walk, nominal posture:")
    print(f"{'slope':>6} " + " ".join(f"{k:>14}" for k in SETTINGS))
    for slope in (30, 90, 135, 180):
        cells = []
        for pad, kw in SETTINGS.values():
            opts = StaticsOptions(**kw)
            traj = simulate(MODEL, slope=math.radians(slope), cycles=3, pad=pad, statics=opts)
            cells.append(f"{traj.load_factor.min():.3g}")
        print(f"{slope:4d} d " + " ".join(f"{c:>14}" for c in cells))


def postures() -> None:
    print(f"\n{'slope':>14} {'worst tick, nominal':>20} {'worst tick, hold':>17} {'height':>9} {'offset':>16} "
          f"{'tilt':>16} {'search':>8}")
    pads = StaticsOptions(limits=("pads",))
    for slope, statics, label in ((90, None, ""), (135, None, ""), (90, pads, ", pads alone")):
        nominal = simulate(MODEL, slope=math.radians(slope), cycles=3, statics=statics)
        t = time.perf_counter()
        hold = simulate(MODEL, slope=math.radians(slope), cycles=3, posture="hold", statics=statics)
        wall = time.perf_counter() - t
        p = hold.posture
        print(f"{f'{slope} deg{label}':>14} {nominal.load_factor.min():20.3f} {hold.load_factor.min():17.3f} "
              f"{p.height * 1e3:6.1f} mm ({p.offset[0] * 1e3:+.1f}, {p.offset[1] * 1e3:+.1f}) mm "
              f"({math.degrees(p.tilt[0]):.1f}, {math.degrees(p.tilt[1]):.1f}) deg {wall:6.1f} s")
    # the best posture issue 22 measured by hand on the walk of its day, walked today (the pads alone at 90 deg)
    hand = simulate(MODEL, slope=math.radians(90), cycles=3, statics=pads,
                    params=GaitParams(height=0.0205, body_offset=(-0.010, 0.0)))
    print(f"{'90 deg, pads alone, issue 22 posture (20.5 mm, (-10, 0) mm, no tilt)':>14}: worst tick "
          f"{hand.load_factor.min():.3f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-posture", action="store_true", help="skip the posture search (some seconds)")
    args = parser.parse_args()
    np.set_printoptions(precision=4)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    tick_cost()
    slopes()
    walks()
    if not args.no_posture:
        postures()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
