"""Instructions per tracker tick and per walk, counted by Valgrind's callgrind: a figure that, unlike wall time, does
not move with the load of a shared machine (the same code gives the same count to a fraction of a percent).

Run:  python benchmarks/instructions.py            (needs ``valgrind``: Debian's package; about two minutes)

Each figure is the difference of two runs of this script's ``--child`` part under callgrind, one doing the work and
one only its set-up (imports, the C library, the first solves), so the set-up cancels:

- the tracker's warm tick: ``BodyPoseTracker.solve`` along a body sliding 0.1 mm per tick on a 30 deg incline,
  tetrapod support (as ``benchmarks/body_pose.py``), 500 ticks;
- a walk: ``simulate`` of the tetrapod, 3 cycles at 100 Hz, on the floor and on a wall (as ``benchmarks/gait.py``).

``PYTHONPATH=OTHER_CHECKOUT python benchmarks/instructions.py`` counts another version of the package the same way.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import shutil
import subprocess
import sys


def child(what: str, n: int) -> None:
    """The work (``n`` times) after its set-up."""

    from spidersym import Plane, SpiderModel
    from spidersym.gait import simulate

    model = SpiderModel.default()
    if what == "tracker":
        from spidersym.kinematics import nominal_stance
        from spidersym.optimize import BodyPoseTracker, solve_body_pose
        from spidersym.pose import retract

        plane = Plane.incline(math.radians(30))
        T0, nominal = nominal_stance(model, plane)
        feet = {k: nominal[k] for k in (7, 5, 1, 3)}
        r = solve_body_pose(model, T0, feet, substrate=plane, q0=model.nominal_robot_q(), T0=T0)
        targets = [retract(T0, [1e-4 * i, 0.0, 0.0, 0.0, 0.0, 2e-4 * i]) for i in range(100)]
        gc.collect()
        gc.disable()
        for _ in range(n):
            tracker = BodyPoseTracker(model, feet, substrate=plane, q0=r.q, T0=r.T_world_body)
            for T in targets:
                tracker.solve(T)
    else:
        simulate(model, slope=math.radians(30), cycles=1, dt=0.05)  # (the caches warm)
        gc.collect()
        for _ in range(n):
            simulate(model, slope=math.radians(float(what)), cycles=3)


def count(what: str, n: int) -> int:
    """Instructions of this script's child doing ``what`` ``n`` times, set-up included."""
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, __file__,
                          "--child", what, str(n)], capture_output=True, text=True, env=env, check=True)
    line = next(line for line in out.stderr.splitlines() if "Collected" in line)
    return int(line.split()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=2, metavar=("WHAT", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]))
        return 0
    if shutil.which("valgrind") is None:
        print("valgrind is not installed (Debian: apt install valgrind)", file=sys.stderr)
        return 1
    tick = (count("tracker", 5) - count("tracker", 0)) / 500
    print(f"tracker warm tick (30 deg incline, tetrapod): {tick / 1e3:.1f} k instructions")
    for slope in ("0", "90"):
        walk = count(slope, 1) - count(slope, 0)
        print(f"tetrapod walk, 3 cycles at 100 Hz, {slope} deg: {walk / 1e6:.0f} M instructions ({walk / 601 / 1e3:.0f} k a tick)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
