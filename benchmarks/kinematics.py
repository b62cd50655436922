"""Kinematics benchmarks: the generated C (parametric and specialised), the C and NumPy backends, and the build.

Run:  python benchmarks/kinematics.py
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
from spidersym.backends.c import build as c_build
from spidersym.backends.c.backend import CBackend
from spidersym.backends.c.signatures import C_UNITS
from spidersym.backends.numpy.backend import NumpyBackend
from spidersym.pose import make_transform

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
BATCH = 100_000


def best(fn, repeat=5, number=1) -> float:
    """Best wall time of ``number`` calls over ``repeat`` runs [s per call]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def c_harness(src: Path, parametric: bool, tmp: Path) -> dict[str, float]:
    """ns per call of the C API of the sources in ``src`` (benchmarks/bench_c.c)."""
    exe = tmp / ("bench_param" if parametric else "bench_spec")
    cc = c_build.find_compiler()
    flags = ["-DPARAMETRIC"] if parametric else []
    units = [str(src / f) for f in C_UNITS]
    subprocess.run([cc, "-O2", "-std=c99", *flags, f"-I{src}", str(HERE / "bench_c.c"), *units, "-lm", "-o", str(exe)], check=True)
    runs = [dict(line.split() for line in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines())
            for _ in range(3)]
    return {k: min(float(r[k]) for r in runs) for k in runs[0]}


def batches(model: SpiderModel, backend, rng) -> dict[str, float]:
    """ns per item of the batched backend calls."""
    q = rng.uniform(model.lower, model.upper, (BATCH, 4))
    T = backend.leg_fk(0, q)
    p, phi = T[:, :3, 3], q[:, 1:].sum(axis=1)
    Tw = np.tile(make_transform(np.eye(3), [0.0, 0.0, 0.04]), (BATCH, 1, 1))
    pw, nrm, beta = p + [0.0, 0.0, 0.04], np.tile([0.0, 0.0, 1.0], (BATCH, 1)), np.full(BATCH, 0.5)
    Q = rng.uniform(model.lower, model.upper, (BATCH // 8, 8, 4))
    return {
        "leg_fk": best(lambda: backend.leg_fk(0, q)) / BATCH * 1e9,
        "leg_jacobian": best(lambda: backend.leg_jacobian(0, q)) / BATCH * 1e9,
        "leg_ik": best(lambda: backend.leg_ik(0, p, phi)) / BATCH * 1e9,
        "contact_ik": best(lambda: backend.contact_ik(0, Tw, pw, beta, nrm)) / BATCH * 1e9,
        "robot_fk": best(lambda: backend.robot_fk(Q)) / (BATCH // 8) * 1e9,
    }


def build_times(tmp: Path) -> tuple[float, float]:
    """Wall [s] of ``spidersym codegen`` (the C regenerated through SymPy and CasADi) and of a fresh C build."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "spidersym", "codegen", "--out", str(tmp / "cli")], check=True, capture_output=True)
    codegen = time.perf_counter() - t0
    env = dict(os.environ, SPIDERSYM_CACHE=str(tmp / "cache"))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "from spidersym.backends.c.binding import load_binding; load_binding()"], check=True,
                   env=env)
    return codegen, time.perf_counter() - t0


def main() -> int:
    model = SpiderModel.default()
    rng = np.random.default_rng(2008)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"NumPy {np.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        codegen_s, build_s = build_times(tmp)
        if c_build.find_compiler() is None:
            print("no C compiler: the C figures are skipped")
            return 0
        param = c_harness(REPO / "spidersym" / "backends" / "c" / "src", True, tmp)
        spec = c_harness(REPO / "generated", False, tmp)
    cb, nb = CBackend(model), NumpyBackend(model)
    c_batch, np_batch = batches(model, cb, rng), batches(model, nb, rng)
    print(f"\nspidersym codegen (SymPy + CasADi -> C): {codegen_s:.2f} s; a fresh C build (3 units + the cffi module): {build_s:.2f} s")
    print(f"\n{'per call / item [ns]':<18} {'C param':>9} {'C spec':>9} {'param/spec':>10} {'C batch':>9} {'NumPy batch':>12} {'NumPy/C':>8}")
    for k in param:
        batch = f"{c_batch[k]:9.1f} {np_batch[k]:12.1f} {np_batch[k] / c_batch[k]:8.1f}" if k in c_batch else ""
        print(f"{k:<18} {param[k]:9.1f} {spec[k]:9.1f} {param[k] / spec[k]:10.2f} {batch}")
    print("contact_ik: mixed targets (many need a candidate other than the first, or none reaches); contact_ik_stance:\n"
          "in-limit stance targets, whose first candidate holds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
