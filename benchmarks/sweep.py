"""Design-sweep throughput on a local Dask cluster: scaling with workers and with designs, a large sweep
extrapolated to 10,000 designs x 3 slopes, and the compiler runs after the first.

Every design is a random draw of femur and tibia lengths (``len_f`` 0.055..0.085 m, ``len_t`` 0.06..0.085 m)
walked one cycle (a tetrapod's fundamental step, 2 s of simulated time) at ``--dt``. The clusters are started
and their workers warmed (spidersym imported, the compiled library loaded) before the clock starts: the
figures are the sweep's, not the cluster's start-up, which is printed on its own. Each run also prints the
machine's load average before it and how many workers were busy on average (the rows' own time over the
wall time): other work on the machine shows there, and the speed-up only means something on a quiet machine.

Run:  python benchmarks/sweep.py [--dt 0.02] [--big 500] [--repeat 2]
"""

from __future__ import annotations

import argparse
import logging
import os
import time

from dask.distributed import Client, LocalCluster

from spidersym import SpiderModel
from spidersym.backends.c.build import BUILDS
from spidersym.sweep import run, worker_compiler_runs

TARGET_DESIGNS, TARGET_SLOPES, TARGET_MINUTES = 10_000, 3, 30.0


def spec(n: int, slopes: list[float], dt: float, seed: int) -> dict:
    return {
        "model": {"len_f": {"min": 0.055, "max": 0.085}, "len_t": {"min": 0.06, "max": 0.085}},
        "conditions": {"slope_deg": slopes, "cycles": [1], "dt": [dt]},
        "sampling": {"method": "random", "n": n, "seed": seed},
    }


def warm(client: Client) -> None:
    """Import the sweep's worker code and load the compiled library on every worker."""
    def load():
        from spidersym.sweep.evaluate import evaluate_batch  # noqa: F401

        return type(SpiderModel().backend).__name__

    client.run(load)


def timed(client: Client, n: int, slopes: list[float], dt: float, seed: int) -> tuple[float, int, int]:
    load = os.getloadavg()[0]
    t = time.perf_counter()
    df = run(spec(n, slopes, dt, seed), client)
    wall = time.perf_counter() - t
    busy = df["wall_s"].sum()
    print(f"  [{len(df)} rows in {wall:.1f} s; rows' own time {busy:.1f} s: {busy / wall:.2f} workers busy on average; "
          f"load average before {load:.2f} on {os.cpu_count()} cores]")
    failed = df[df["status"] != "ok"]
    if len(failed):
        counts = ", ".join(f"{k} {v}" for k, v in failed["status"].value_counts().items())
        print(f"  ({len(failed)} of {len(df)} rows failed: {counts}; first: {failed['error'].iloc[0][:160]})")
    return wall, len(df), len(df) - len(failed)


def cluster(n: int) -> tuple[LocalCluster, Client, float]:
    t = time.perf_counter()
    c = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(c)
    warm(client)
    return c, client, time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt", type=float, default=0.02, help="tick [s]")
    ap.add_argument("--big", type=int, default=500, help="designs of the large sweep (x 3 slopes)")
    ap.add_argument("--repeat", type=int, default=2, help="pairs of 1- and 2-worker runs for the speed-up")
    args = ap.parse_args()
    first = BUILDS["count"]
    SpiderModel().backend  # noqa: B018  (the first build, if the cache has none)
    print(f"compiler runs in this process for the first model: {BUILDS['count'] - first} (0: the cache had the build)")
    print(f"one cycle at dt = {args.dt} s, random len_f x len_t designs; wall times exclude cluster start-up\n")

    walls: dict[int, list[float]] = {1: [], 2: []}
    runs: dict[str, int] = {}
    for r in range(args.repeat):  # pairs of fresh clusters, one after the other: the same code, a similar load
        for n in (1, 2):
            c, client, up = cluster(n)
            print(f"cluster of {n} worker(s), pair {r + 1}: start-up and warm-up {up:.1f} s")
            wall, rows, ok = timed(client, 200, [90.0], args.dt, seed=1)
            walls[n].append(wall)
            runs.update({f"{n}/{r}/{k}": v for k, v in worker_compiler_runs(client).items()})
            if n == 2 and r == args.repeat - 1:
                break  # keep the last 2-worker cluster for the runs below
            client.close()
            c.close()
    print("200 designs x 1 slope (90 deg), wall per pair:")
    for r in range(args.repeat):
        print(f"  pair {r + 1}: 1 worker {walls[1][r]:6.1f} s, 2 workers {walls[2][r]:6.1f} s: speed-up {walls[1][r] / walls[2][r]:.2f}x")
    print(f"  best of each: {min(walls[1]):.1f} s / {min(walls[2]):.1f} s = speed-up {min(walls[1]) / min(walls[2]):.2f}x "
          f"(target >= 1.8x)")
    client2, c2, wall2 = client, c, walls[2][-1]  # the last 200-design run, on the cluster that now runs 400
    wall4, rows4, ok4 = timed(client2, 400, [90.0], args.dt, seed=2)
    print(f"200 then 400 designs x 1 slope, 2 workers: {wall2:.1f} s, {wall4:.1f} s ({ok4}/{rows4} ok); cost ratio "
          f"{wall4 / wall2:.2f} (linear: 2.00); per row {wall2 / 200 * 1e3:.0f} ms vs {wall4 / rows4 * 1e3:.0f} ms")

    slopes = [0.0, 45.0, 90.0]
    wallb, rowsb, okb = timed(client2, args.big, slopes, args.dt, seed=3)
    per_design = wallb / args.big
    minutes = per_design * TARGET_DESIGNS / 60.0
    print(f"{args.big} designs x {len(slopes)} slopes x 1 cycle, 2 workers: {wallb:.1f} s ({okb}/{rowsb} ok, "
          f"{rowsb / wallb:.2f} rows/s)")
    print(f"  extrapolated to {TARGET_DESIGNS:,} designs x {TARGET_SLOPES} slopes: {minutes:.1f} min "
          f"(target <= {TARGET_MINUTES:g} min; extrapolated linearly from the measured {args.big} designs)")
    runs.update({f"big/{k}": v for k, v in worker_compiler_runs(client2).items()})
    client2.close()
    c2.close()
    after = sum(runs.values())
    print(f"compiler runs after the first (on each of the {len(runs)} workers of every cluster): {after} (must be 0)")
    return 0 if after == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
