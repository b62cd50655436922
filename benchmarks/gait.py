"""Gait simulator speed: one fundamental step at 100 Hz, against the simulated time.

Run:  python benchmarks/gait.py
"""

from __future__ import annotations

import math
import statistics
import time

from spidersym import SpiderModel
from spidersym.gait import simulate

RUNS = 7


def main() -> int:
    model = SpiderModel.default()
    simulate(model, slope=math.radians(30), cycles=1, dt=0.05)  # compile and warm up
    print(f"one fundamental step (cycles=1) at 100 Hz, default model; {RUNS} runs per slope, without --animate")
    print(f"{'slope':>9s} {'ticks':>6s} {'simulated':>10s} {'wall median':>12s} {'wall best':>10s} {'x real time':>12s} {'per tick':>10s}")
    for slope in (0, 30, 45, 90, 135, 180):
        walls = []
        for _ in range(RUNS):
            t = time.perf_counter()
            traj = simulate(model, slope=math.radians(slope), cycles=1, dt=0.01)
            walls.append(time.perf_counter() - t)
        wall = statistics.median(walls)
        sim = float(traj.t[-1])
        print(f"{slope:5d} deg {len(traj.t):6d} {sim:8.2f} s {wall * 1e3:9.1f} ms {min(walls) * 1e3:7.1f} ms "
              f"{sim / wall:11.1f}x {wall / len(traj.t) * 1e6:7.0f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
