"""What a walk leaves: its summary, figures, animation and files."""

from .animation import animate
from .clearance import leg_clearance
from .figures import FIGURES, figure_data, plot_angles, plot_forces, plot_gait, plot_torques
from .files import OUTPUTS, FigureError, save_trajectory, write_outputs
from .run_summary import RunSummary
from .summary import summary

__all__ = [
    "FIGURES",
    "OUTPUTS",
    "RunSummary",
    "FigureError",
    "animate",
    "figure_data",
    "leg_clearance",
    "plot_angles",
    "plot_forces",
    "plot_gait",
    "plot_torques",
    "save_trajectory",
    "summary",
    "write_outputs",
]
