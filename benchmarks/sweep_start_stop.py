"""A sweep's start and stop against its size: the first row, the memory until then, and Ctrl-C.

For sweeps of 100, 1,000,000 and 10,000,000 random designs (the documented limit), ``spidersym sweep`` runs
in a child process (one worker, ``--quiet``) until its first row is on disk; then the whole process group gets
SIGINT, as a terminal's Ctrl-C does. Printed per size: the seconds to the first row (the cluster's start
included), the main process's peak resident memory until then (``VmHWM``, Linux), the seconds from the
signal to the exit, the exit code and the lines on stderr (one: ``spidersym: error: interrupted ...``).

Run:  python benchmarks/sweep_start_stop.py [--sizes 100 1000000 10000000]
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SPEC = """[model]
len_f = {{min = 0.05, max = 0.08}}
len_t = {{min = 0.05, max = 0.08}}

[conditions]
dt = [0.05]

[sampling]
method = "random"
n = {n}
"""


def one(n: int, folder: Path) -> None:
    (folder / "spec.toml").write_text(SPEC.format(n=n))
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "spidersym", "sweep", "spec.toml", "--out", "r.parquet", "--workers", "1",
                             "--quiet"], cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        while not any(p.stat().st_size > 1000 for p in folder.glob(".r.parquet-*.tmp")):
            if proc.poll() is not None or time.monotonic() - start > 300:
                raise SystemExit(f"n = {n:,}: no row ({proc.poll()=}); {proc.communicate()}")
            time.sleep(0.02)
        first = time.monotonic() - start
        peak = int(re.search(r"VmHWM:\s+(\d+) kB", Path(f"/proc/{proc.pid}/status").read_text()).group(1)) / 1024
        signalled = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        stop = time.monotonic() - signalled
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    print(f"n = {n:>10,}: first row {first:5.2f} s, peak memory until then {peak:5.0f} MB; Ctrl-C to exit {stop:4.2f} s, "
          f"exit {proc.returncode}, {len(err.strip().splitlines())} line(s) on stderr")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1_000_000, 10_000_000])
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    for n in args.sizes:
        with tempfile.TemporaryDirectory() as folder:
            one(n, Path(folder))


if __name__ == "__main__":
    main()
