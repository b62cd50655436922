"""A results row's columns: what each holds, and in which unit."""

from __future__ import annotations

__all__ = ["KEYS", "METRICS", "STATUS"]

#: The row's identity: a stable id, the design's and the condition's numbers (0-based, spec order).
KEYS: dict[str, str] = {
    "id": "a stable id of the design's values and the condition, and of a random design's draw (16 hex digits)",
    "design": "the design's number, 0-based in the spec's order",
    "condition": "the condition's number, 0-based in the spec's order",
}

#: The figures of a row and their units (NaN where a design failed). Then come the model fields and the
#: conditions under their own names (SI units; the conditions' units in their names).
METRICS: dict[str, str] = {
    "speed_mps": "mean body speed, start to end over the duration [m/s]",
    "min_joint_margin_deg": "smallest distance of any joint to its nearest limit over the walk [deg]",
    "min_approach_deg": "smallest approach angle of a supporting foot [deg]",
    "min_liftoff_approach_deg": "smallest approach angle just before a lift-off [deg] (past liftoff_deg, 70 by default: the pad detaches)",
    "min_leg_clearance_m": "smallest distance between neighbouring legs' segments [m]",
    "min_load_factor": "smallest load factor of the pads over the walk (inf: nothing limits it, a level floor)",
    "peak_torque_nm": "largest motor torque magnitude over the walk [N m]",
    "max_torque_utilisation": "largest motor torque over its limit (above 1: a motor is too weak)",
}

#: How the row went.
STATUS: dict[str, str] = {
    "status": '"ok", or the class of the error that stopped the design (GaitError, ValidationError, ...)',
    "error": 'the error\'s message ("" when ok)',
    "warnings": "warnings the design's build or walk raised, joined by '; ' (\"\" when none)",
    "wall_s": "wall time of the row on its worker, building the design included [s]",
}
