"""``simulate``'s figure processes (:mod:`spidersym.cli.figure_workers`): the figures they draw, their errors as one
line, signals and a killed command leaving nothing behind, the fallback without ``os.fork``.

The processes run through ``python WRAPPER MODE MARKS ARGV`` (a subprocess): the wrapper patches Matplotlib's
``Figure.savefig`` (or the walk) before the command starts, and the figure processes, forked from it, inherit the
patch — a figure that fails, a figure process killed, one that hangs until it is stopped.
"""

from __future__ import annotations

import os
import pickle
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from spidersym import SpiderModel
from spidersym.cli import EXIT, main
from spidersym.cli.figure_workers import pack, share
from spidersym.gait import Phase, simulate
from spidersym.gait.outputs import FIGURES, FigureJob, figure_data, plot_gait
from spidersym.statics import Pad
from spidersym.surfaces import Cylinder
from spidersym.walk_figures import PHASE_COLOURS

QUICK = ("--dt", "0.05", "--cycles", "1", "--quiet")
ERROR = "spidersym: error:"

#: The figures' sizes [px]: (width, height) at 90 dpi.
SIZES = {"gait.png": (855, 450), "angles.png": (900, 540), "forces.png": (900, 720), "torques.png": (900, 360)}

WRAPPER = '''
import os, sys, time
import matplotlib.figure
import spidersym.gait

mode, marks = sys.argv[1], sys.argv[2]
save = matplotlib.figure.Figure.savefig

def mark(what):
    with open(os.path.join(marks, f"{what}-{os.getpid()}"), "w"):
        pass

def savefig(self, fname, **kw):
    name = os.path.basename(str(fname))
    if mode == "chatty":
        import warnings
        from spidersym.errors import SpiderSymWarning
        warnings.warn("drawing a figure", SpiderSymWarning)
        for i in range(100):
            print(f"line {i} of {name}", file=sys.stderr)
    if mode == "clue" and name == "torques.png":
        print("a clue to what went wrong", file=sys.stderr)
        raise RuntimeError("no ink left")
    if mode == "raise" and name == "torques.png":
        raise RuntimeError("no ink left")
    if mode == "kill" and name == "forces.png":
        os.kill(os.getpid(), 9)
    if mode == "hang":
        mark("drawing")
        time.sleep(600)
    return save(self, fname, **kw)

def walk(*args, **kwargs):
    mark("walking")
    time.sleep(600)

matplotlib.figure.Figure.savefig = savefig
if mode == "walk-hang":
    spidersym.gait.simulate = walk
from spidersym.cli.main import main
sys.exit(main(sys.argv[3:]))
'''


@pytest.fixture
def wrapped(tmp_path):
    """``start(mode, *argv)``: the wrapped command started in ``tmp_path/work`` (its marks in ``tmp_path/marks``);
    every process that left a mark is killed at the end, whatever the test found."""
    work, marks = tmp_path / "work", tmp_path / "marks"
    work.mkdir()
    marks.mkdir()
    script = tmp_path / "wrapper.py"
    script.write_text(WRAPPER)
    started = []

    def start(mode, *argv):
        proc = subprocess.Popen([sys.executable, str(script), mode, str(marks), *map(str, argv)], cwd=work,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        started.append(proc)
        return proc, work, marks

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    for p in marks.iterdir():
        pid = int(p.name.rsplit("-", 1)[1])
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, dead but not reaped by its new parent, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def wait_for(predicate, what: str, timeout: float = 120.0):
    """Poll ``predicate`` until it is true (a hang detector: the limit is far beyond any normal run)."""
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            pytest.fail(f"gave up waiting for {what}")
        time.sleep(0.05)


def marked(marks: Path, what: str) -> list[int]:
    return [int(p.name.rsplit("-", 1)[1]) for p in marks.iterdir() if p.name.startswith(what + "-")]


def one_error(proc, code: int) -> str:
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code != 0, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert lines and lines[-1].startswith(ERROR) and sum(line.startswith(ERROR) for line in lines) == 1, err
    return lines[-1]


def run_cli(*argv, cwd):
    return subprocess.run([sys.executable, "-m", "spidersym", *map(str, argv)], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


# ---------------------------------------------------------------------------------------------------- the figures
def test_the_main_job_writes_every_figure_as_a_whole_png(tmp_path):
    done = run_cli("simulate", "--slope-deg", "30", "--cycles", "3", "--quiet", "--out", "run", cwd=tmp_path)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    out = tmp_path / "run"
    assert sorted(p.name for p in out.iterdir()) == sorted([".spidersym-run", "trajectory.npz", "summary.json", *SIZES])
    for name, size in SIZES.items():
        with Image.open(out / name) as img:
            assert img.format == "PNG" and img.size == size
            img.verify()  # (the whole file: a truncated one fails)
        with Image.open(out / name) as img:
            pixels = np.asarray(img.convert("L"))
            assert pixels.min() < 64 and pixels.max() == 255  # drawn: text and lines on a white background
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging folder left


def test_the_figures_are_the_same_drawn_in_processes_or_here(tmp_path, capsys, monkeypatch):
    assert main(["simulate", *QUICK, "--out", str(tmp_path / "forked")]) == 0
    monkeypatch.delattr(os, "fork")
    assert main(["simulate", *QUICK, "--out", str(tmp_path / "here")]) == 0
    err = capsys.readouterr().err
    warning = "spidersym: warning: the figures are drawn after the walk, in this process, which takes longer " \
              "(os.fork is not available on this platform)"
    assert err.strip().splitlines() == [warning]  # said once
    for name in SIZES:
        with Image.open(tmp_path / "forked" / name) as a, Image.open(tmp_path / "here" / name) as b:
            assert np.array_equal(np.asarray(a), np.asarray(b)), name


def test_no_figures_starts_no_figure_process(tmp_path, capsys, monkeypatch):
    def refuse():
        raise AssertionError("forked with --no-figures")

    monkeypatch.setattr(os, "fork", refuse)
    assert main(["simulate", *QUICK, "--no-figures", "--out", str(tmp_path / "run")]) == 0
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [".spidersym-run", "summary.json", "trajectory.npz"]


def test_the_figures_are_shared_costliest_first_to_the_least_loaded():
    jobs = [FigureJob(f"{c}.png", None, c) for c in (1.0, 5.0, 2.0, 2.0, 1.5)]
    shares = share(jobs, 2)
    assert [[j.cost for j in s] for s in shares] == [[5.0, 1.0], [2.0, 2.0, 1.5]]  # 6 and 5.5
    assert [[j.cost for j in s] for s in share(jobs, 8)] == [[5.0], [2.0], [2.0], [1.5], [1.0]]  # no idle process
    assert share(jobs, 1) == [sorted(jobs, key=lambda j: -j.cost)]
    assert sorted(j.name for s in share(list(FIGURES), 2) for j in s) == sorted(SIZES)


def test_a_trajectory_pickles_whole_without_its_library_handle():
    model = SpiderModel.default()
    for traj in (simulate(model, slope=np.radians(30), cycles=1, dt=0.05),
                 simulate(model, terrain=Cylinder.pole(0.15), cycles=1, dt=0.05)):
        back = pickle.loads(pickle.dumps(traj))
        assert back.model == traj.model and back.plan.schedule.name == traj.plan.schedule.name
        for field in ("t", "q", "force", "torque", "load_factor", "contact", "phase"):
            assert np.array_equal(getattr(back, field), getattr(traj, field)), field
        assert type(back.plan.backend) is type(traj.plan.backend)  # the model's again, rebuilt
        assert back.slip_events() == traj.slip_events()

UNPACK = """
import pickle, sys
folder, shares = pickle.loads(sys.stdin.buffer.read())
for names, share in shares:
    assert [name for name, _, _ in pickle.loads(share)] == list(names)
walk = sorted(m for m in sys.modules if m.startswith("spidersym.") and m not in ("spidersym.walk_figures", "spidersym._version"))
print(folder, [list(names) for names, _ in shares], walk)
"""


def test_the_four_figures_travel_as_plain_arrays_needing_none_of_the_walks_modules(tmp_path):
    traj = simulate(SpiderModel.default(), slope=np.radians(90), cycles=1, dt=0.05)
    work = pack(traj, tmp_path, FIGURES, 2)
    done = subprocess.run([sys.executable, "-c", UNPACK], input=work, capture_output=True, check=True)
    # forces + gait and angles + torques, by cost; each share unpickled on its own, with spidersym.walk_figures alone
    assert done.stdout.decode().split() == [str(tmp_path), "[['forces.png',", "'gait.png'],", "['angles.png',",
                                            "'torques.png']]", "[]"]


FORK_POINT = """
import os, sys
fork = os.fork
def recording_fork():
    if not os.environ.get("SEEN"):
        os.environ["SEEN"] = "1"
        print("at the fork:", sorted(m for m in ("spidersym.gait", "spidersym.model", "spidersym.statics", "numpy")
                                      if m in sys.modules), file=sys.stderr)
    return fork()
os.fork = recording_fork
from spidersym.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def test_the_figure_process_forks_before_the_walks_modules_are_imported(tmp_path):
    done = subprocess.run([sys.executable, "-c", FORK_POINT, "simulate", *QUICK, "--out", "run"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr.splitlines()[0] == "at the fork: ['numpy']"


@pytest.mark.parametrize("mistake, message", [
    (("--stride", "-1"), "stride"),
    (("--model", "no-such-model.json"), "cannot read model file 'no-such-model.json'"),
])
def test_a_mistake_found_after_the_fork_is_one_line_and_leaves_nothing(tmp_path, mistake, message):
    """The figure process is importing Matplotlib when the mistake is found: it ends by itself, quietly, and what
    Matplotlib made for itself in a temporary folder goes with it (its own folder unwritable here)."""
    env = dict(os.environ, MPLCONFIGDIR=str(tmp_path / "a-file" / "mpl"), TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "tmp").mkdir()
    (tmp_path / "work").mkdir()
    done = subprocess.run([sys.executable, "-m", "spidersym", "simulate", *QUICK, *mistake, "--out", "run"],
                          cwd=tmp_path / "work", env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == EXIT["error"]
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR) and message in lines[0], done.stderr  # (nothing of Matplotlib's)
    assert list((tmp_path / "work").iterdir()) == [] and list((tmp_path / "tmp").iterdir()) == []


def test_what_a_figure_process_writes_to_stderr_comes_back_as_warnings(tmp_path):
    env = dict(os.environ, MPLCONFIGDIR=str(tmp_path / "a-file" / "mpl"), TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "tmp").mkdir()
    done = subprocess.run([sys.executable, "-m", "spidersym", "simulate", *QUICK, "--out", "run"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    said = [line for line in done.stderr.splitlines() if line.startswith("spidersym: warning: a figure process said: ")]
    assert any("Matplotlib created a temporary" in line for line in said), done.stderr
    assert list((tmp_path / "tmp").iterdir()) == []  # (Matplotlib's temporary folder removed with the process)
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == sorted([".spidersym-run", "trajectory.npz", "summary.json", *SIZES])


def test_without_fork_a_mistake_is_the_one_line_said(tmp_path, capsys, monkeypatch):
    monkeypatch.delattr(os, "fork")
    assert main(["simulate", *QUICK, "--stride", "-1", "--out", str(tmp_path / "run")]) == EXIT["error"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(ERROR), err


def test_figure_data_is_what_the_trajectory_says():
    """Every field of the figures' data against the trajectory, on a run that slips (a weak pull-off at 120 deg) with
    one foot's pad of its own."""
    model = SpiderModel.default()
    pads = {leg: Pad(0.5, 10.0, 0.3) for leg in model.leg_names} | {"R2": Pad(0.5, 4.0, 0.5)}
    traj = simulate(model, slope=np.radians(120), cycles=1, dt=0.05, pad=pads)
    d = figure_data(traj)
    n = model.n_legs
    assert d.order == (0, 1, 2, 3, 7, 6, 5, 4)  # left front to back, then right front to back
    assert d.gait == "tetrapod" and d.leg_names == model.leg_names and len(d.leg_colours) == n
    for name, runs in d.phase_runs.items():  # every tick of a phase in exactly one run, none of another phase
        mask = np.zeros_like(traj.phase, dtype=bool)
        for k, i, j in runs:
            assert not mask[i : j + 1, k].any()
            mask[i : j + 1, k] = True
        assert np.array_equal(mask, traj.phase == Phase[name.upper()].code), name
    assert np.array_equal(d.t, traj.t) and np.array_equal(d.contact, traj.contact)
    assert np.allclose(d.approach_deg, np.degrees(traj.approach), equal_nan=True)
    assert np.allclose(d.margin_deg, np.degrees(np.minimum(traj.q - model.lower, model.upper - traj.q).min(axis=-1)))
    assert d.window_deg == (25.0, 35.0) and d.liftoff_deg == 70.0
    normal = np.sum(traj.force * traj.normal, axis=-1)
    assert np.allclose(d.force_normal, normal)
    assert np.allclose(d.force_shear, np.linalg.norm(traj.force - normal[..., None] * traj.normal, axis=-1))
    for k, leg in enumerate(model.leg_names):
        pad = pads[leg]
        assert (d.pull_off[k], d.shear_capacity[k], d.friction[k]) == (pad.pull_off, pad.shear, pad.friction), leg
    assert np.array_equal(d.load_factor, traj.load_factor) and np.array_equal(d.torque, traj.torque)
    assert d.torque_limits == tuple(model.torque_limits)
    events = traj.slip_events()
    assert events and d.slip_spans == tuple((ev["t_start"], ev["t_end"]) for ev in events)


def test_the_gait_diagram_draws_the_phases_that_occur_in_their_colours(tmp_path):
    """Each phase's colour is in the picture exactly where the walk has that phase (a bar per run, and its legend)."""
    from matplotlib.colors import to_rgb

    for traj in (simulate(SpiderModel.default(), slope=np.radians(30), cycles=1, dt=0.05),
                 simulate(SpiderModel.default(), slope=np.radians(90), gait="wave", cycles=1, dt=0.05)):
        plot_gait(traj, tmp_path / "gait.png")
        with Image.open(tmp_path / "gait.png") as im:
            assert im.size == SIZES["gait.png"]
            pixels = np.asarray(im.convert("RGB")).reshape(-1, 3)
        for name, colour in PHASE_COLOURS.items():
            rgb = np.round(np.array(to_rgb(colour)) * 255)
            drawn = int((np.abs(pixels - rgb).max(axis=1) == 0).sum())
            occurs = bool((traj.phase == Phase[name.upper()].code).any())
            assert (drawn > 50) == occurs, (name, drawn, occurs)


# ---------------------------------------------------------------------------------------------------- failures
def test_an_error_in_a_figure_process_is_one_line_and_nothing_is_written(wrapped):
    proc, work, _ = wrapped("raise", "simulate", *QUICK, "--out", "a/b/run")
    line = one_error(proc, EXIT["error"])
    assert line == f"{ERROR} could not draw torques.png: RuntimeError: no ink left"
    assert list(work.iterdir()) == []  # no run, no staging folder, no parent folder made for it


def test_what_a_failing_figure_process_wrote_comes_before_its_error(wrapped):
    proc, work, _ = wrapped("clue", "simulate", *QUICK, "--out", "run")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == EXIT["error"] and "Traceback" not in err, err
    assert err.strip().splitlines() == ["spidersym: warning: a figure process said: a clue to what went wrong",
                                        f"{ERROR} could not draw torques.png: RuntimeError: no ink left"]
    assert list(work.iterdir()) == []


def test_a_figure_process_said_at_most_twenty_lines_and_once_each(wrapped):
    """400 lines and four of spidersym's own warnings on the figure processes' stderr: twenty come back, then how
    many more; a warning of spidersym's keeps one prefix."""
    proc, work, _ = wrapped("chatty", "simulate", *QUICK, "--out", "run")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    said = [line for line in err.splitlines() if line.startswith("spidersym: warning: a figure process said")]
    more = re.fullmatch(r"spidersym: warning: a figure process said (\d+) more line\(s\)", said[-1])
    assert len(said) == 21 and more and int(more.group(1)) >= 380, said  # (and the warm-up's drawing: its own lines)
    assert said[0] == "spidersym: warning: a figure process said: drawing a figure"  # (one prefix, not two)
    assert sorted(p.name for p in (work / "run").iterdir()) == sorted([".spidersym-run", "trajectory.npz", "summary.json", *SIZES])


def test_a_figure_process_killed_is_one_line_and_nothing_is_written(wrapped):
    proc, work, _ = wrapped("kill", "simulate", *QUICK, "--out", "run")
    line = one_error(proc, EXIT["error"])
    assert line.startswith(f"{ERROR} could not draw ") and "forces.png" in line, line
    assert line.endswith("was killed by SIGKILL"), line
    assert list(work.iterdir()) == []


@pytest.mark.parametrize(("sig", "why"), [(signal.SIGTERM, "stopped by signal SIGTERM"), (signal.SIGINT, "Ctrl-C")])
def test_a_signal_while_the_figures_are_drawn_stops_them_and_leaves_nothing(wrapped, sig, why):
    proc, work, marks = wrapped("hang", "simulate", *QUICK, "--out", "run")
    (work / "run").mkdir()  # a previous run's folder, to be kept as it was
    (work / "run" / ".spidersym-run").write_text("written by spidersym\n")
    (work / "run" / "summary.json").write_text("{}\n")
    wait_for(lambda: marked(marks, "drawing"), "a figure process drawing")
    drawing = marked(marks, "drawing")
    proc.send_signal(sig)
    line = one_error(proc, EXIT["interrupted"])
    assert f"interrupted ({why}); nothing was written" in line, line
    assert sorted(p.name for p in work.iterdir()) == ["run"]  # no staging folder, no .prev-* or .old-* folder
    assert sorted(p.name for p in (work / "run").iterdir()) == [".spidersym-run", "summary.json"]
    assert not any(alive(pid) for pid in drawing + marked(marks, "drawing"))


def test_a_figure_process_does_not_outlive_a_killed_command(wrapped):
    proc, work, marks = wrapped("walk-hang", "simulate", *QUICK, "--out", "run")
    wait_for(lambda: marked(marks, "walking"), "the walk")

    def children():
        found = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError):
                continue
            if int(fields[1]) == proc.pid:
                found.append(int(stat.parent.name))
        return found

    wait_for(children, "the figure process")
    figure_processes = children()
    proc.kill()  # SIGKILL: the command cleans nothing up
    proc.communicate()
    wait_for(lambda: not any(alive(pid) for pid in figure_processes), "the figure process to end by itself")
    assert list(work.iterdir()) == []  # it had nothing to write
