"""The files of a walk: ``trajectory.npz``, ``summary.json``, the figures and, on request, ``animation.gif``."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

from ... import walk_figures
from ...output_folder import output_folder
from ..trajectory import Trajectory
from .animation import animate
from .figures import figure_data
from .summary import summary

__all__ = ["write_outputs", "save_trajectory", "figure_jobs", "job_inputs", "FigureJob", "Painter", "OUTPUTS", "FIGURES"]


class FigureJob(NamedTuple):
    """A drawn file of a run: its name; the function that draws it, ``draw(what, path)``; its rough cost relative to
    the others (to share the figures among processes); and ``prepare(traj)``, which gives the ``what`` that ``draw``
    takes (``None``: the trajectory itself). A figure process needs only ``draw``'s module and ``what``."""

    name: str
    draw: Callable[[Any, Path], None]
    cost: float
    prepare: Callable[[Trajectory], Any] | None = None


#: The figures of a run (costs: the wall time of each in hundredths of a second, drawn alone after a figure process'
#: warm-up, for the main job's run: forces 0.17-0.24 s, angles 0.15-0.16, torques 0.10-0.13, gait 0.08-0.20; two figure
#: processes then draw forces + gait and angles + torques).
FIGURES = (FigureJob("gait.png", walk_figures.draw_gait, 9.0, figure_data),
           FigureJob("angles.png", walk_figures.draw_angles, 16.0, figure_data),
           FigureJob("forces.png", walk_figures.draw_forces, 20.0, figure_data),
           FigureJob("torques.png", walk_figures.draw_torques, 12.0, figure_data))

#: The animation of a run (``--animate``).
ANIMATION = FigureJob("animation.gif", animate, 60.0)

#: The files a run writes (``animation.gif`` on request).
OUTPUTS = ("trajectory.npz", "summary.json", *(job.name for job in FIGURES), ANIMATION.name)


class Painter(Protocol):
    """Draws a run's figures elsewhere (other processes, :mod:`spidersym.cli.figure_workers`) while the rest is
    written: :meth:`begin` hands over the work, :meth:`finish` returns once every file is in ``folder`` (raising
    where one failed), :meth:`cancel` stops whatever still runs and returns once it has stopped (called on every
    way out of :func:`write_outputs`, after :meth:`finish` too)."""

    def begin(self, traj: Trajectory, folder: Path, jobs: Sequence[FigureJob]) -> None: ...  # noqa: D102

    def finish(self) -> None: ...  # noqa: D102

    def cancel(self) -> None: ...  # noqa: D102


def figure_jobs(*, figures: bool = True, animation: bool = False) -> list[FigureJob]:
    """The figures a run draws: the four of :data:`FIGURES` unless ``figures`` is false, the animation where asked."""
    return [*(FIGURES if figures else ()), *((ANIMATION,) if animation else ())]


def job_inputs(traj: Trajectory, jobs: Sequence[FigureJob]) -> list[Any]:
    """What each of ``jobs`` draws from ``traj`` (each ``prepare`` called once, its result shared)."""
    made: dict[Callable | None, Any] = {None: traj}
    for job in jobs:
        if job.prepare not in made:
            made[job.prepare] = job.prepare(traj)
    return [made[job.prepare] for job in jobs]


def save_trajectory(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """``trajectory.npz``: every tick's arrays (see :class:`~spidersym.gait.Trajectory`; ``binding`` (T, 2) leg and
    limit, empty strings where nothing binds) and the model as JSON (:meth:`Trajectory.load` reads it back)."""
    np.savez_compressed(
        path,
        t=traj.t, T_world_body=traj.T_world_body, pose=traj.pose, q=traj.q, contact=traj.contact, foot=traj.foot,
        approach=traj.approach, phase=traj.phase, normal=traj.normal, surface=traj.surface_id, force=traj.force,
        torque=traj.torque, utilisation=traj.utilisation, load_factor=traj.load_factor, com=traj.com,
        solver_status=np.array(traj.solver_status, dtype=str).reshape(-1),
        binding=np.array([("", "") if b is None else (str(b[0]), str(b[1])) for b in traj.binding], dtype=str).reshape(-1, 2),
        model=np.array(json.dumps(traj.model.to_dict())),
    )


def write_outputs(traj: Trajectory, out_dir: str | os.PathLike[str], *, animation: bool = False, figures: bool = True,
                  what: str = "--out", painter: Painter | None = None, run_summary: dict | None = None) -> Path:
    """Write the run's files into ``out_dir``, whole or not at all (:func:`spidersym.output_folder.output_folder`):
    the trajectory and summary (``run_summary`` where the caller has made it already, else :func:`summary`), the four
    figures unless ``figures`` is false, the animation where asked; returns the folder. The figures are drawn here, or
    by ``painter`` into the staged folder before it is swapped in."""
    jobs = figure_jobs(figures=figures, animation=animation)
    with output_folder(out_dir, what) as stage:
        try:
            if painter is not None and jobs:
                painter.begin(traj, stage, jobs)  # (drawing elsewhere while the files below are written)
            save_trajectory(traj, stage / "trajectory.npz")
            (stage / "summary.json").write_text(json.dumps(summary(traj) if run_summary is None else run_summary, indent=2) + "\n")
            if painter is None:
                for job, data in zip(jobs, job_inputs(traj, jobs)):
                    job.draw(data, stage / job.name)
            elif jobs:
                painter.finish()
        finally:
            if painter is not None:
                painter.cancel()  # (on every way out: nothing draws into the staged folder once it may go)
    return Path(out_dir)
