"""``simulate``'s figures as the user sees them: every figure a whole PNG, what they show, a drawing error as one
line with nothing written, Matplotlib's warnings as one warning line each, a signal while drawing stopping the run
at once with nothing written.

The failures run through ``python WRAPPER MODE MARKS ARGV`` (a subprocess): the wrapper patches Matplotlib's
``Figure.savefig`` before the command starts — a figure that fails, that warns, one that hangs until it is stopped.
"""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from spidersym import SpiderModel
from spidersym.cli import EXIT, main
from spidersym.gait import Phase, simulate
from spidersym.gait.outputs import FIGURES, OUTPUTS, figure_data, plot_gait
from spidersym.gait.outputs.figures import PHASE_COLOURS
from spidersym.statics import Pad
from spidersym.surfaces import Cylinder

QUICK = ("--dt", "0.05", "--cycles", "1", "--quiet")
ERROR = "spidersym: error:"

#: The figures' sizes [px]: (width, height) at 90 dpi.
SIZES = {"gait.png": (855, 450), "angles.png": (900, 540), "forces.png": (900, 720), "torques.png": (900, 360),
         "rates.png": (900, 540)}

WRAPPER = '''
import os, sys, time
import matplotlib.figure

mode, marks = sys.argv[1], sys.argv[2]
save = matplotlib.figure.Figure.savefig

def savefig(self, fname, **kw):
    name = os.path.basename(str(fname))
    if mode == "warn":
        import warnings
        warnings.warn("a glyph is missing from the font", UserWarning)
    if mode == "raise" and name == "torques.png":
        raise RuntimeError("no ink left")
    if mode == "hang":
        with open(os.path.join(marks, "drawing"), "w"):
            pass
        time.sleep(600)
    return save(self, fname, **kw)

matplotlib.figure.Figure.savefig = savefig
from spidersym.cli.main import main
sys.exit(main(sys.argv[3:]))
'''


@pytest.fixture
def wrapped(tmp_path):
    """``start(mode, *argv)``: the wrapped command started in ``tmp_path/work`` (its marks in ``tmp_path/marks``), in
    a session of its own; at the end its whole process group is killed (a figure worker it left behind too, which
    would hold its pipes open), whatever the test found."""
    work, marks = tmp_path / "work", tmp_path / "marks"
    work.mkdir()
    marks.mkdir()
    script = tmp_path / "wrapper.py"
    script.write_text(WRAPPER)
    started = []

    def start(mode, *argv, env=None):
        proc = subprocess.Popen([sys.executable, str(script), mode, str(marks), *map(str, argv)], cwd=work,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                start_new_session=True)
        started.append(proc)
        return proc, work, marks

    yield start
    for proc in started:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass  # (the group is gone: the command and all it started have ended)
        proc.communicate(timeout=60)


def wait_for(predicate, what: str, timeout: float = 120.0):
    """Poll ``predicate`` until it is true (a hang detector: the limit is far beyond any normal run)."""
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            pytest.fail(f"gave up waiting for {what}")
        time.sleep(0.05)


def one_error(proc, code: int) -> str:
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code != 0, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert lines and lines[-1].startswith(ERROR) and sum(line.startswith(ERROR) for line in lines) == 1, err
    return lines[-1]


def run_cli(*argv, cwd, env=None):
    return subprocess.run([sys.executable, "-m", "spidersym", *map(str, argv)], capture_output=True, text=True, cwd=cwd,
                          timeout=300, env=env)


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


def test_no_figures_writes_only_the_trajectory_and_summary(tmp_path, capsys):
    assert main(["simulate", *QUICK, "--no-figures", "--out", str(tmp_path / "run")]) == 0
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [".spidersym-run", "summary.json", "trajectory.npz"]
    assert set(OUTPUTS) == {"trajectory.npz", "summary.json", "animation.gif", *SIZES} and set(FIGURES) == set(SIZES)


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
        assert d.pull_off[k] == pads[leg].pull_off, leg
    assert np.array_equal(d.utilisation, traj.utilisation)
    assert np.array_equal(d.load_factor, traj.load_factor) and np.array_equal(d.torque, traj.torque)
    assert np.array_equal(d.other_load_factor, traj.other_load_factor) and d.distributions == ("minimax", "passive")
    assert d.limits == "pads and motors"
    assert np.array_equal(d.torque_limits, np.broadcast_to(model.torque_limits, (n, 4)))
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
def test_an_error_while_drawing_is_one_line_and_nothing_is_written(wrapped):
    proc, work, _ = wrapped("raise", "simulate", *QUICK, "--out", "a/b/run")
    line = one_error(proc, EXIT["error"])
    assert line == f"{ERROR} could not draw torques.png: RuntimeError: no ink left"
    assert list(work.iterdir()) == []  # no run, no staging folder, no parent folder made for it


def test_a_warning_while_drawing_is_one_warning_line(wrapped):
    """The same warning at each of the four figures: one line, as the command's own warnings are; the run is whole."""
    proc, work, _ = wrapped("warn", "simulate", *QUICK, "--out", "run")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert err.splitlines() == ["spidersym: warning: a glyph is missing from the font"], err
    assert sorted(p.name for p in (work / "run").iterdir()) == sorted([".spidersym-run", "trajectory.npz", "summary.json", *SIZES])


def test_what_matplotlib_logs_is_a_warning_line_of_the_commands(tmp_path):
    """Matplotlib's configuration folder unwritable: what it logs are warning lines of the command's, and the
    temporary folder it made for itself instead is gone once the command has."""
    env = dict(os.environ, MPLCONFIGDIR=str(tmp_path / "a-file" / "mpl"), TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "tmp").mkdir()
    done = run_cli("simulate", *QUICK, "--out", "run", cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()  # (each thing it logs one line of the command's)
    assert lines and all(line.startswith("spidersym: warning: ") for line in lines), done.stderr
    assert any(line.startswith("spidersym: warning: Matplotlib created a temporary") for line in lines), done.stderr
    assert list((tmp_path / "tmp").iterdir()) == []
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == sorted([".spidersym-run", "trajectory.npz", "summary.json", *SIZES])


@pytest.mark.parametrize("mistake, message", [
    (("--stride", "-1"), "stride"),
    (("--model", "no-such-model.json"), "cannot read model file 'no-such-model.json'"),
])
def test_a_mistake_is_one_line_and_leaves_nothing(tmp_path, mistake, message):
    env = dict(os.environ, MPLCONFIGDIR=str(tmp_path / "a-file" / "mpl"), TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "tmp").mkdir()
    (tmp_path / "work").mkdir()
    done = run_cli("simulate", *QUICK, *mistake, "--out", "run", cwd=tmp_path / "work", env=env)
    assert done.returncode == EXIT["error"]
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR) and message in lines[0], done.stderr  # (nothing of Matplotlib's)
    assert list((tmp_path / "work").iterdir()) == [] and list((tmp_path / "tmp").iterdir()) == []


@pytest.mark.parametrize(("sig", "why"), [(signal.SIGTERM, "stopped by signal SIGTERM"), (signal.SIGINT, "Ctrl-C")])
def test_a_signal_while_the_figures_are_drawn_stops_at_once_and_leaves_nothing(wrapped, sig, why):
    """A figure that would take ten minutes: the signal stops the command (exit 130, one line), and the previous
    run's folder is as it was."""
    proc, work, marks = wrapped("hang", "simulate", *QUICK, "--out", "run")
    (work / "run").mkdir()  # a previous run's folder, to be kept as it was
    (work / "run" / ".spidersym-run").write_text("written by spidersym\n")
    (work / "run" / "summary.json").write_text("{}\n")
    wait_for(lambda: (marks / "drawing").exists(), "a figure being drawn")
    proc.send_signal(sig)
    line = one_error(proc, EXIT["interrupted"])
    assert f"interrupted ({why}); nothing was written" in line, line
    assert sorted(p.name for p in work.iterdir()) == ["run"]  # no staging folder, no .old-* folder
    assert sorted(p.name for p in (work / "run").iterdir()) == [".spidersym-run", "summary.json"]


def test_the_animation_has_a_frame_every_twentieth_of_a_second_and_the_robot_moves(tmp_path):
    """``animate``: one frame per 0.05 s of the walk (20 fps of simulated time), each shown 50 ms, the robot's pixels
    moving from frame to frame over a still scene (the view never moves: the corners stay the same)."""
    from spidersym.gait.outputs.animation import animate

    traj = simulate(SpiderModel.default(), slope=np.radians(30), cycles=1, dt=0.01)
    animate(traj, tmp_path / "a.gif")
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == len(range(0, len(traj.t), 5)) and im.info["duration"] == 50
        frames = []
        for i in (0, im.n_frames // 2, im.n_frames - 1):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB"), dtype=int))
    assert all((np.abs(a - b).sum(axis=-1) > 0).mean() > 0.002 for a, b in zip(frames, frames[1:]))  # the robot moved
    corner = (slice(0, 40), slice(0, 40))
    assert all(np.array_equal(f[corner], frames[0][corner]) for f in frames)


def test_the_posture_search_and_the_animation_show_their_progress(tmp_path, capsys):
    """``--posture hold --animate`` in a log (no terminal): a start and an end line for the search and for the
    animation's frames; ``--quiet``: none (the same display serves both, so the quiet run animates alone)."""
    from spidersym.cli import main

    args = ["simulate", "--slope-deg", "30", "--cycles", "1", "--dt", "0.05", "--animate"]
    assert main([*args, "--posture", "hold", "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err.splitlines()
    for what in ("searching the posture", "animating"):
        assert any(line.startswith(f"{what}: ") and line.endswith(" steps") for line in err), err
        assert any(line.startswith(f"{what}: done, ") for line in err), err
    assert main([*args, "--out", str(tmp_path / "b"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_a_worker_draws_the_same_figures_as_this_process(tmp_path):
    """The drawer's worker process (which loads Matplotlib while the robot walks) writes the very bytes the figures
    drawn in this process have."""
    from spidersym.gait.outputs.drawing import FigureDrawer

    data = figure_data(simulate(SpiderModel(), slope=0.5, cycles=1, dt=0.05))
    (tmp_path / "here").mkdir()
    (tmp_path / "worker").mkdir()
    with FigureDrawer(workers=0) as here:
        here.draw_all(FIGURES, data, tmp_path / "here")
    with FigureDrawer(workers=1) as worker:
        assert worker.workers == 1
        worker.draw_all(FIGURES, data, tmp_path / "worker")
    for name in FIGURES:
        assert (tmp_path / "here" / name).read_bytes() == (tmp_path / "worker" / name).read_bytes(), name
