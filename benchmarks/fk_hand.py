"""The generated C ``leg_fk`` against a hand-written closed-form FK compiled beside it (benchmarks/bench_fk.c).

Run:  python benchmarks/fk_hand.py
Prints the machine's load (``os.getloadavg``) before and after, then for the specialised build (generated/, the
firmware bundle) and the package's parametric one: both times side by side and their ratio, from one run; where
``valgrind`` is installed, also the instructions per call of each (callgrind: a count the load does not move).
Target: the specialised ``leg_fk`` within 1.0x of the hand-written FK. Exits 1 if the two FKs disagree.
``--root DIR`` measures the C of another checkout (e.g. ``git archive COMMIT generated spidersym/backends/c/src``
unpacked into DIR) with this harness.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from spidersym.backends.c import build as c_build

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
BUILDS = (("specialised", Path("generated"), []), ("parametric", Path("spidersym", "backends", "c", "src"), ["-DPARAMETRIC"]))
UNITS = ("spidersym.c", "spidersym_kinematics.c")
FLAGS = [f for f in c_build.CFLAGS if f != "-fPIC"]  # the library's flags


def load() -> str:
    """The 1, 5 and 15 minute load averages."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def run(src: Path, flags: list[str], exe: Path, cc: str) -> tuple[float, float, float]:
    """(max |T_api - T_hand|, hand ns per call, API ns per call) of the sources in ``src``."""
    units = [str(src / u) for u in UNITS]
    subprocess.run([cc, *FLAGS, *flags, f"-I{src}", str(HERE / "bench_fk.c"), *units, "-lm", "-o", str(exe)], check=True)
    out = dict(line.split(None, 1) for line in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines())
    hand, _, api = out["hand"].split()
    return float(out["check"]), float(hand), float(api)


def instructions(src: Path, flags: list[str], exe: Path, cc: str) -> tuple[float, float] | None:
    """Instructions per call (hand-written, generated), counted by callgrind over one round; None without valgrind."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    units = [str(src / u) for u in UNITS]
    subprocess.run([cc, *FLAGS, *flags, "-DROUNDS=1", f"-I{src}", str(HERE / "bench_fk.c"), *units, "-lm", "-o", str(exe)],
                   check=True)
    out = exe.with_suffix(".callgrind")
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe)], check=True, capture_output=True)
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(out)], capture_output=True, text=True, check=True).stdout
    counts = {}
    for name in ("hand_fk", "spidersym_leg_fk"):
        match = re.search(rf"^\s*([\d,]+) .*:{name}(?:\.[a-z]+\.\d+)* ", text, re.M)
        counts[name] = int(match.group(1).replace(",", "")) if match else math.nan
    calls = 4096 * (1 + 40)  # the check, then one round of 4096 x 40 (bench_fk.c)
    return counts["hand_fk"] / calls, counts["spidersym_leg_fk"] / calls


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", type=Path, default=REPO, help="the checkout whose C is measured (default: this one)")
    root = p.parse_args(argv).root.resolve()
    cc = c_build.find_compiler()
    if cc is None:
        print("no C compiler: nothing to measure")
        return 0
    print(f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}; {root}; load before: {load()}; flags: {' '.join(FLAGS)}")
    rows, counts = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, src, flags in BUILDS:
            rows.append((name, *run(root / src, flags, Path(tmp) / name, cc)))
        print(f"load after: {load()}")
        for name, src, flags in BUILDS:
            counts[name] = instructions(root / src, flags, Path(tmp) / f"{name}-count", cc)
    print(f"\n{'build':<12} {'hand-written [ns]':>18} {'generated leg_fk [ns]':>22} {'ratio':>6} {'max |dT|':>9}"
          f" {'instructions hand / generated':>30}")
    for name, err, hand, api in rows:
        count = counts[name]
        ir = f"{count[0]:.0f} / {count[1]:.0f} ({count[1] / count[0]:.2f})" if count else "(no valgrind)"
        print(f"{name:<12} {hand:18.1f} {api:22.1f} {api / hand:6.2f} {err:9.1e} {ir:>30}")
    print("(best of 31 interleaved rounds of 4096 seeded joint vectors x 40; the generated call includes the C API's"
          " input checks, the hand-written one has none)")
    bad = [name for name, err, *_ in rows if not err < 1e-12]
    if bad:
        print(f"the generated and hand-written FK disagree in the {', '.join(bad)} build", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
