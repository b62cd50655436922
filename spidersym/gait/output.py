"""Summaries, figures and files of a simulated walk."""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from .plan import Phase
from .simulate import Trajectory, true_runs

__all__ = ["summary", "leg_clearance", "write_outputs", "plot_gait", "plot_angles", "plot_adhesion", "animate"]

# neighbouring legs around the body: k and k + 1 (mod 8)
_PAIRS = [(k, (k + 1) % 8) for k in range(8)]


def _segment_distance(p1, q1, p2, q2):
    """Distance between segments p1-q1 and p2-q2, batched over leading axes."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    s = np.where(denom > 1e-18, np.clip((b * f - c * e) / np.where(denom > 1e-18, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / np.where(e > 1e-18, e, 1.0)
    t_c = np.clip(t, 0.0, 1.0)
    s = np.where((t < 0) | (t > 1), np.clip((b * t_c - c) / np.where(a > 1e-18, a, 1.0), 0.0, 1.0), s)
    closest1 = p1 + d1 * s[..., None]
    closest2 = p2 + d2 * t_c[..., None]
    return np.linalg.norm(closest1 - closest2, axis=-1)


def leg_clearance(traj: Trajectory) -> np.ndarray:
    """(T,) smallest distance between the segments of neighbouring legs [m], femur against femur left
    out (their hips are a fixed 2 len_hip sin(22.5°) = 3.8 cm apart on the rim)."""
    theta0 = traj.model.mount_angles_array
    from .. import numeric

    pts = numeric.leg_points_fn()(theta0, traj.q, traj.model.lengths)["points"]  # (T, 8, 4, 3), body frame
    best = np.full(len(traj.t), np.inf)
    for a, b in _PAIRS:
        for i in range(3):
            for j in range(3):
                if i == 0 and j == 0:
                    continue
                d = _segment_distance(pts[:, a, i], pts[:, a, i + 1], pts[:, b, j], pts[:, b, j + 1])
                best = np.minimum(best, d)
    return best


def summary(traj: Trajectory) -> dict:
    """Figures of a walk (SI units, angles also in degrees where named so)."""
    model = traj.model
    plan = traj.plan
    start, end = traj.pose[0, :3], traj.pose[-1, :3]
    travelled = float(np.linalg.norm(end - start))
    along = float((end - start) @ plan.direction_world)
    support = traj.phase == Phase.SUPPORT.code
    beta_support = np.degrees(traj.approach[support])
    # approach angle just before each lift-off (last tick of each detaching run)
    lift = []
    for k in range(8):
        det = traj.phase[:, k] == Phase.DETACH.code
        ends = np.flatnonzero(det[:-1] & ~det[1:])
        lift += np.degrees(traj.approach[ends, k]).tolist()
    margin_q = model.limit_margin(traj.q)
    # foot slip: how far a foot moves while in contact
    slip = 0.0
    for k in range(8):
        for i, j in true_runs(traj.contact[:, k]):
            seg = traj.foot[i : j + 1, k]
            slip = max(slip, float(np.max(np.linalg.norm(seg - seg[0], axis=1))))
    per_cycle = []
    step = plan.params.step_time
    for c in range(plan.half_steps // 2):
        i0 = int(np.searchsorted(traj.t, c * step - 1e-9))
        i1 = int(np.searchsorted(traj.t, (c + 1) * step - 1e-9))
        i1 = min(i1, len(traj.t) - 1)
        per_cycle.append(float((traj.pose[i1, :3] - traj.pose[i0, :3]) @ plan.direction_world))
    m = float(np.min(traj.adhesion_margin))
    groups = {frozenset(plan.groups[0]), frozenset(plan.groups[1]), frozenset(range(8))}
    contact_sets_ok = all(frozenset(np.flatnonzero(row)) in groups for row in traj.contact)
    return {
        "slope_deg": math.degrees(math.acos(max(-1.0, min(1.0, traj.plane.n[2])))),
        "direction": plan.direction_world.tolist(),
        "duration_s": float(traj.t[-1]),
        "ticks": int(len(traj.t)),
        "distance_travelled_m": travelled,
        "advance_along_direction_m": along,
        "advance_per_cycle_m": per_cycle,
        "mean_speed_m_s": travelled / float(traj.t[-1]) if traj.t[-1] > 0 else 0.0,
        "min_adhesion_margin": None if math.isinf(m) else m,
        "adhesion_demand_n": dict(zip(("pull_off", "shear"), traj.adhesion.demand(traj.plane.n))),
        "safety_factor": traj.adhesion.safety_factor,
        "support_approach_deg": [float(beta_support.min()), float(beta_support.max())],
        "liftoff_approach_deg_min": float(min(lift)) if lift else None,
        "min_joint_limit_margin_rad": float(margin_q.min()),
        "min_leg_clearance_m": float(leg_clearance(traj).min()),
        "max_foot_slip_m": slip,
        "contact_sets_are_tetrapods_or_all": bool(contact_sets_ok),
        "body_solver_status": {s: traj.solver_status.count(s) for s in sorted(set(traj.solver_status))},
        "slip_events": traj.slip_events(),
        "phase_codes": {p.name.lower(): p.code for p in Phase},
    }


def plot_gait(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """The classic gait diagram: a bar per leg where it is in contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = traj.model.leg_names
    order = [names.index(n) for n in ("L1", "L2", "L3", "L4", "R1", "R2", "R3", "R4")]
    fig, ax = plt.subplots(figsize=(9, 3.6))
    colours = {Phase.SUPPORT.code: "#2b6cb0", Phase.DETACH.code: "#90cdf4"}
    dt = np.diff(traj.t, append=traj.t[-1] + (traj.t[-1] - traj.t[-2]))
    for row, k in enumerate(order):
        for code, colour in colours.items():
            mask = traj.phase[:, k] == code
            spans = [(t0, w) for t0, w, m in zip(traj.t, dt, mask) if m]
            ax.broken_barh(spans, (row - 0.35, 0.7), color=colour, label=Phase(code).name.lower() if row == 0 else None)
    ax.set_yticks(range(8), [names[k] for k in order])
    ax.invert_yaxis()
    ax.set_xlabel("time [s]")
    ax.set_title("Alternate tetrapod: feet in contact (support, detaching)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_angles(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Approach angles with the support window and the 70° line; joints against their limits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting import LEG_COLORS

    model = traj.model
    fig, axes = plt.subplots(5, 1, figsize=(10, 11), sharex=True)
    ax = axes[0]
    ax.axhspan(25, 35, color="g", alpha=0.12, label="support window 25–35°")
    ax.axhline(70, color="r", lw=1, ls="--", label="lift-off above 70°")
    for k in range(8):
        beta = np.where(traj.contact[:, k], np.degrees(traj.approach[:, k]), np.nan)
        ax.plot(traj.t, beta, color=LEG_COLORS[k], lw=1.2, label=model.leg_names[k])
    ax.set_ylabel("approach angle\nin contact [deg]")
    ax.legend(ncol=5, fontsize=7, loc="upper right")
    for j in range(4):
        ax = axes[j + 1]
        lo, hi = np.degrees(model.joint_limits[j])
        ax.axhline(lo, color="k", lw=0.8, ls=":")
        ax.axhline(hi, color="k", lw=0.8, ls=":")
        for k in range(8):
            ax.plot(traj.t, np.degrees(traj.q[:, k, j]), color=LEG_COLORS[k], lw=1)
        ax.set_ylabel(f"theta{j + 1} [deg]")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Approach angles and joints (dotted: joint limits)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_adhesion(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Adhesion margin over time, with the slip threshold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.4))
    m = traj.adhesion_margin
    if np.isinf(m).all():
        ax.text(0.5, 0.5, "level floor: gravity pulls neither off nor along the substrate (margin infinite)",
                ha="center", va="center", transform=ax.transAxes)
    else:
        ax.semilogy(traj.t, np.where(np.isinf(m), np.nan, m), label="adhesion / gravity demand")
        ax.axhline(1.0, color="r", ls="--", label="slip below 1")
        for ev in traj.slip_events():
            ax.axvspan(ev["t_start"], ev["t_end"], color="r", alpha=0.2)
        ax.legend(fontsize=8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("margin")
    ax.set_title(f"Adhesion margin (SF = {traj.adhesion.safety_factor:g})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def animate(traj: Trajectory, path: str | os.PathLike[str], *, fps: int = 20) -> None:
    """A GIF of the robot on its substrate, stance feet marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    from ..plotting import draw_robot

    every = max(1, int(round(1.0 / (fps * (traj.t[1] - traj.t[0])))))
    frames = list(range(0, len(traj.t), every))
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="3d")
    centre = traj.T_world_body[:, :3, 3].mean(axis=0)

    def draw(i):
        ax.clear()
        draw_robot(ax, traj.model, traj.T_world_body[i], traj.q[i], contact=traj.contact[i], plane=traj.plane)
        span = 0.25 + 0.5 * float(np.ptp(traj.T_world_body[:, :3, 3], axis=0).max())
        ax.set_xlim(centre[0] - span, centre[0] + span)
        ax.set_ylim(centre[1] - span, centre[1] + span)
        ax.set_zlim(centre[2] - span, centre[2] + span)
        ax.set_title(f"t = {traj.t[i]:.2f} s")
        return []

    anim = FuncAnimation(fig, draw, frames=frames)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)


def write_outputs(traj: Trajectory, out_dir: str | os.PathLike[str], *, animation: bool = False) -> Path:
    """Write trajectory.npz, summary.json, gait.png, angles.png, adhesion.png (and animation.gif) into
    ``out_dir``: everything goes to a temporary folder beside it first, so a failure leaves no partial
    output folder."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValidationError(f"output path {str(out)!r} is a file, not a folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    tmp.chmod(0o755)
    try:
        np.savez_compressed(
            tmp / "trajectory.npz",
            t=traj.t, T_world_body=traj.T_world_body, pose=traj.pose, q=traj.q, contact=traj.contact,
            foot=traj.foot, approach=traj.approach, phase=traj.phase, adhesion_margin=traj.adhesion_margin,
            substrate_normal=traj.plane.n, substrate_point=np.array(traj.plane.point),
            model=np.array(json.dumps(traj.model.to_dict())),
        )
        (tmp / "summary.json").write_text(json.dumps(summary(traj), indent=2) + "\n")
        plot_gait(traj, tmp / "gait.png")
        plot_angles(traj, tmp / "angles.png")
        plot_adhesion(traj, tmp / "adhesion.png")
        if animation:
            animate(traj, tmp / "animation.gif")
        if not out.exists():
            tmp.rename(out)
        else:
            for f in tmp.iterdir():
                os.replace(f, out / f.name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out
