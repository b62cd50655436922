"""Gait simulator speed: one fundamental step at 100 Hz, against the simulated time.

Run:  python benchmarks/gait.py
"""

from __future__ import annotations

import math
import time

from spidersym import SpiderModel
from spidersym.gait import simulate


def main() -> int:
    model = SpiderModel.default()
    simulate(model, slope=math.radians(30), cycles=1, dt=0.05)  # compile and warm up
    for slope in (0, 30, 90, 180):
        t = time.perf_counter()
        traj = simulate(model, slope=math.radians(slope), cycles=1, dt=0.01)
        wall = time.perf_counter() - t
        print(f"slope {slope:3d} deg: {len(traj.t)} ticks, simulated {traj.t[-1]:.2f} s in {wall:.2f} s wall "
              f"({traj.t[-1] / wall:.2f}x real time, {wall / len(traj.t) * 1e3:.1f} ms per tick)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
