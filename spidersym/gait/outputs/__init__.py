"""What a walk leaves: its summary, figures, animation and files."""

from .animation import animate
from .clearance import leg_clearance
from .figures import figure_data, plot_angles, plot_forces, plot_gait, plot_torques
from .files import FIGURES, OUTPUTS, FigureJob, Painter, figure_jobs, job_inputs, save_trajectory, write_outputs
from .summary import summary

__all__ = [
    "FIGURES",
    "OUTPUTS",
    "FigureJob",
    "Painter",
    "animate",
    "figure_data",
    "figure_jobs",
    "job_inputs",
    "leg_clearance",
    "plot_angles",
    "plot_forces",
    "plot_gait",
    "plot_torques",
    "save_trajectory",
    "summary",
    "write_outputs",
]
