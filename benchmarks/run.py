"""Kinematics benchmarks: C, the Python fast path (ctypes), NumPy, and `spidersym codegen`.

Run:  python benchmarks/run.py
Prints one table; every figure is measured in this run on this machine.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from spidersym import SpiderModel
from spidersym.codegen import generate_sources, write_sources
from spidersym.fast import CKinematics, NumpyKinematics, build_library, find_compiler
from spidersym.pose import make_transform

HERE = Path(__file__).resolve().parent
BATCH = 100_000


def best(fn, repeat=5, number=1):
    """Best wall time of `number` calls, over `repeat` runs [s per call]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def c_harness(model: SpiderModel, tmp: Path) -> dict[str, float]:
    src = write_sources(tmp / "gen", generate_sources(model))
    exe = tmp / "bench_c"
    cc = find_compiler()
    subprocess.run(
        [cc, "-O2", "-std=c99", f"-I{src}", str(HERE / "bench_c.c"), str(src / "spidersym_kinematics.c"), str(src / "spidersym.c"), "-lm", "-o", str(exe)],
        check=True,
    )
    runs = [dict(line.split() for line in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines()) for _ in range(3)]
    return {k: min(float(r[k]) for r in runs) for k in runs[0]}


def main() -> int:
    model = SpiderModel.default()
    rng = np.random.default_rng(2008)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, NumPy {np.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "spidersym", "codegen", "--out", str(tmp / "cli")], check=True, capture_output=True)
        codegen_s = time.perf_counter() - t0
        if find_compiler() is None:
            print("no C compiler: C and fast-path rows skipped")
            c = {}
            ck = None
        else:
            c = c_harness(model, tmp)
            os.environ.setdefault("SPIDERSYM_CACHE", str(tmp / "cache"))
            ck = CKinematics(model, build_library(model))
    npk = NumpyKinematics(model)

    q1 = model.nominal
    qb = rng.uniform(model.lower, model.upper, (BATCH, 4))
    Tb = model.leg_fk(3, qb)
    p1, pb = Tb[0, :3, 3], Tb[:, :3, 3]
    phib = qb[:, 1:].sum(axis=1)
    Tw = make_transform(np.eye(3), (0, 0, 0.041))
    pw1 = (Tw @ model.leg_fk(3, q1))[:3, 3]
    pwb = pb + (0, 0, 0.041)
    betab = rng.uniform(0.4, 0.6, BATCH)
    nb = np.tile([0.0, 0.0, 1.0], (BATCH, 1))
    Twb = np.broadcast_to(Tw, (BATCH, 4, 4))
    Qb = rng.uniform(model.lower, model.upper, (BATCH // 8, 8, 4))

    cases = {
        "leg_fk": (lambda k: k.leg_fk(3, q1), lambda k: k.leg_fk(3, qb), BATCH),
        "leg_jacobian": (lambda k: k.leg_jacobian(3, q1), lambda k: k.leg_jacobian(3, qb), BATCH),
        "leg_ik (4 branches)": (lambda k: k.leg_ik(3, p1, phib[0]), lambda k: k.leg_ik(3, pb, phib), BATCH),
        "contact_ik": (lambda k: k.contact_ik(3, Tw, pw1, 0.5, (0, 0, 1)), lambda k: k.contact_ik(3, Twb, pwb, betab, nb), BATCH),
        "robot_fk (8 legs)": (lambda k: k.robot_fk(model.nominal_robot_q()), lambda k: k.robot_fk(Qb), BATCH // 8),
    }
    c_key = {"leg_fk": "leg_fk", "leg_jacobian": "leg_jacobian", "leg_ik (4 branches)": "leg_ik", "contact_ik": "contact_ik", "robot_fk (8 legs)": "robot_fk"}
    header = f"{'function':22s} {'C ns/call':>10s} {'fast ns/call':>13s} {'fast batch ns/item':>19s} {'fast Mitems/s':>14s} {'NumPy us/call':>14s} {'NumPy batch ns/item':>20s}"
    print(header)
    print("-" * len(header))
    for name, (single, batch, n) in cases.items():
        c_ns = c.get(c_key[name], float("nan"))
        if ck is not None:
            fs = best(lambda: single(ck), number=2000) * 1e9
            fb = best(lambda: batch(ck), repeat=3) / n * 1e9
        else:
            fs = fb = float("nan")
        ns = best(lambda: single(npk), number=50) * 1e6
        nbt = best(lambda: batch(npk), repeat=2) / n * 1e9
        print(f"{name:22s} {c_ns:10.1f} {fs:13.1f} {fb:19.1f} {1e3 / fb:14.2f} {ns:14.1f} {nbt:20.1f}")
    if c:
        print(f"\nhand-written closed-form C FK (same chain, same run): {c['hand_fk']:.1f} ns/call; "
              f"generated leg_fk through the C API: {c['leg_fk']:.1f} ns ({c['leg_fk'] / c['hand_fk']:.2f}x); "
              f"raw CasADi leg_fk: {c['casadi_leg_fk']:.1f} ns ({c['casadi_leg_fk'] / c['hand_fk']:.2f}x)")
    print(f"spidersym codegen (default model, new process): {codegen_s:.2f} s wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
