"""A simulated walk: every tick's pose, joints, contacts, feet and statics; read back from a run's folder
(:func:`load`) and as a table (:meth:`Trajectory.to_pandas`)."""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..defaults import TIE
from ..errors import ValidationError
from ..model import SpiderModel
from ..stance import Stance
from ..statics import DirectionalPad, InertialLoads, Pad, StaticsOptions
from ..surfaces import Cylinder, Plane, Surface, Terrain
from .params import GaitParams
from .plan import GaitPlan
from .schedule import Phase
from .swing import true_runs
from .timing import Stretch

if TYPE_CHECKING:
    import pandas

__all__ = ["Posture", "Trajectory", "load"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Posture:
    """A body posture and what it holds.

    Attributes:
        height: body height over the surface [m].
        offset: the body centre's offset from its path in its own x and y [m].
        tilt: the body's pitch and roll relative to its path [rad].
        min_load_factor: the smallest load factor of the run in this posture (the run's own ticks).
        nominal_min_load_factor: the same for the nominal posture (the starting height, no offset, no tilt).
        probes: probe walks simulated by the search; search_s: its wall time [s].
    """

    height: float
    offset: tuple[float, float]
    min_load_factor: float
    nominal_min_load_factor: float
    probes: int
    tilt: tuple[float, float] = (0.0, 0.0)
    search_s: float = 0.0

    def params(self, params: GaitParams | None = None) -> GaitParams:
        """``params`` (default :class:`GaitParams`) in this posture."""
        return replace(params or GaitParams(), height=self.height, body_offset=self.offset, body_tilt=self.tilt)


@dataclass(frozen=True)
class Trajectory:
    """A walk sampled at every tick (T ticks, n legs); its fields are not reassigned (a variant is
    :func:`dataclasses.replace`'s).

    Attributes:
        t: (T,) time [s]; T_world_body: (T, 4, 4); pose: (T, 6) ZYZ pose [m, rad]; q: (T, n, 4) [rad].
        contact: (T, n) the supporting feet (support or detach; a foot preloading or dragging is on its surface
            but not supporting); foot: (T, n, 3) world foot positions [m]; approach: (T, n) approach angles to the
            surface under each foot [rad]; phase: (T, n) phase codes (:class:`~spidersym.gait.Phase`); normal:
            (T, n, 3) the surface's normal at each foot; surface_id: (T, n) the surface id under each foot;
            solver_status: (T,) the body solver's status per tick.
        force: (T, n, 3) the surface's force on each foot, world frame [N]; torque: (T, n, 4) motor torques [N m]
            (:mod:`spidersym.statics`); utilisation: (T, n); load_factor: (T,) (inf where nothing limits it);
            com: (T, 3) centre of mass, world [m]; binding: (T,) the binding ``(leg, limit)`` or ``None``.
        surface: the surface walked on; model: the model; pads: the pad(s); plan: the plan (``None`` for a run
            read back by :func:`load`: its files hold the walk, not its plan); posture: the posture chosen to hold
            on (``simulate(posture="hold")``), ``None`` for the nominal one.
        statics: the statics' settings (:class:`~spidersym.statics.StaticsOptions`: the limits that count, the cone,
            the distribution of ``force`` … ``binding``); other_load_factor: (T,) the other distribution's load factor
            (the passive split's where ``force`` is the minimax one: what a robot without force control holds).
        qd: (T, n, 4) joint rates [rad/s] and qdd: (T, n, 4) joint accelerations [rad/s^2], from the walk's time laws
            (:mod:`~spidersym.gait.rates`; ``None`` for a run saved without them); stretch: how much the slots were
            stretched to keep the joints within their rate limits (:class:`~spidersym.gait.timing.Stretch`).
        inertia: the motion's d'Alembert loads (:mod:`~spidersym.gait.inertia`), with which ``load_factor`` and
            ``other_load_factor`` are the dynamic ones; static_load_factor: (T,) the first distribution's load factor
            under gravity alone (``None`` for a run read back: its folder keeps the dynamic figures; and for a probe walk,
            ``StaticsOptions(other=False)``).
        angle_steps: (T, n) where a leg's joints step instead of following a time law (a swing's approach angle
            fallen back to the nearest reachable one, a detach's extra angle, a step onto another IK branch no
            joint-space flight replaced: their rates there are the plan's), from the walk's solve (``None`` for a run
            read back).
    """

    t: Array
    T_world_body: Array
    pose: Array
    q: Array
    contact: NDArray[np.bool_]
    foot: Array
    approach: Array
    phase: NDArray[np.int64]
    normal: Array
    surface_id: NDArray[np.int64]
    solver_status: list[str]
    force: Array
    torque: Array
    utilisation: Array
    load_factor: Array
    com: Array
    binding: list
    surface: Surface
    model: SpiderModel
    pads: Pad | DirectionalPad | dict
    plan: GaitPlan | None = field(repr=False)
    posture: Posture | None = None
    statics: StaticsOptions | None = None
    other_load_factor: Array | None = None
    qd: Array | None = None
    qdd: Array | None = None
    stretch: Stretch = field(default_factory=Stretch)
    inertia: InertialLoads | None = field(default=None, repr=False)
    static_load_factor: Array | None = None
    angle_steps: NDArray[np.bool_] | None = None

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> Trajectory:
        """The run written into ``folder`` (``simulate --out``, :func:`~spidersym.gait.outputs.write_outputs`):
        :func:`load`."""
        return load(folder)

    def to_pandas(self) -> pandas.DataFrame:
        """One row per tick and leg (tick-major, legs in the model's order), the units in the column names: the
        tick, ``t_s``, ``leg``, ``phase`` (its name), ``contact``, the joints ``theta1_rad`` .. ``theta4_rad``, the
        foot ``foot_x_m`` .., ``approach_rad``, the ``normal_x`` .., ``surface_id``, the surface's force on the foot
        ``force_x_N`` .. and its ``force_normal_N``, ``force_shear_N``, the motor torques ``tau1_Nm`` .., the pad's
        ``utilisation``; and the tick's body pose ``body_x_m`` .. ``body_psi_rad`` (ZYZ), ``com_x_m`` ..,
        ``load_factor`` and ``solver_status``. Needs pandas (the ``sweep`` extra)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Trajectory.to_pandas needs pandas: pip install 'spidersym[sweep]' (or pip install pandas)") from None
        T, n = self.contact.shape
        per_tick = lambda a: np.repeat(a, n)  # noqa: E731
        cols: dict[str, object] = {"tick": per_tick(np.arange(T)), "t_s": per_tick(self.t),
                                   "leg": np.tile(np.array(self.model.leg_names), T)}
        names = {p.code: p.name.lower() for p in Phase}
        cols["phase"] = pd.Categorical([names.get(int(c), str(int(c))) for c in self.phase.reshape(-1)],
                                       categories=list(names.values()))
        cols["contact"] = self.contact.reshape(-1)
        cols.update({f"theta{j + 1}_rad": self.q[..., j].reshape(-1) for j in range(4)})
        cols.update({f"foot_{a}_m": self.foot[..., i].reshape(-1) for i, a in enumerate("xyz")})
        cols["approach_rad"] = self.approach.reshape(-1)
        cols.update({f"normal_{a}": self.normal[..., i].reshape(-1) for i, a in enumerate("xyz")})
        cols["surface_id"] = self.surface_id.reshape(-1)
        cols.update({f"force_{a}_N": self.force[..., i].reshape(-1) for i, a in enumerate("xyz")})
        cols["force_normal_N"], cols["force_shear_N"] = self.force_normal.reshape(-1), self.force_shear.reshape(-1)
        cols.update({f"tau{j + 1}_Nm": self.torque[..., j].reshape(-1) for j in range(4)})
        cols["utilisation"] = self.utilisation.reshape(-1)
        body = ("x_m", "y_m", "z_m", "phi_rad", "theta_rad", "psi_rad")
        cols.update({f"body_{name}": per_tick(self.pose[:, i]) for i, name in enumerate(body)})
        cols.update({f"com_{a}_m": per_tick(self.com[:, i]) for i, a in enumerate("xyz")})
        cols["load_factor"] = per_tick(self.load_factor)
        cols["solver_status"] = per_tick(np.array(self.solver_status, dtype=object))
        return pd.DataFrame(cols)

    def stances(self) -> list[Stance]:
        """Every tick's supporting feet as a :class:`~spidersym.stance.Stance` (world points and normals), one object
        per support phase, as a controller holds it (a new one where the supporting feet change): what
        :meth:`spidersym.statics.ContactForceSolver.solve` takes pose after pose, warm-started."""
        out: list[Stance] = []
        prev = None
        for t in range(len(self.t)):
            legs = tuple(np.flatnonzero(self.contact[t]).tolist())
            pts = self.foot[t][list(legs)]
            if prev is None or prev[0] != legs or not np.allclose(prev[1], pts, rtol=0.0, atol=1e-12):
                prev = (legs, pts, Stance.of({k: self.foot[t, k] for k in legs}, {k: self.normal[t, k] for k in legs}))
            out.append(prev[2])
        return out

    def slip_events(self) -> list[dict]:
        """Intervals where the load factor drops below 1 (the pads cannot hold): start, end [s], the smallest load
        factor, the binding foot and limit at it (:meth:`binding_at`), the legs in contact."""
        events = []
        for i, j in true_runs(self.load_factor < 1.0):
            worst = i + _lowest(self.load_factor[i : j + 1])
            legs = sorted({self.model.leg_names[k] for r in range(i, j + 1) for k in np.flatnonzero(self.contact[r])})
            events.append({
                "t_start": float(self.t[i]), "t_end": float(self.t[j]), "min_load_factor": float(self.load_factor[worst]),
                "binding": self.binding_at(worst), "legs_in_contact": legs,
            })
        return events

    def binding_at(self, tick: int) -> dict | None:
        """The binding limit of ``tick`` as ``{"leg", "limit", "tied_with"}``: the limits that count (the feet in
        contact's pads, the motors) whose utilisation ties the tick's largest (within :data:`~spidersym.defaults.TIE`)
        bind together, and the first of them (pads in stance order, then motors) is the one named; the others as
        ``"L3"`` (a pad) or ``"L3 theta2"`` (a motor); ``None`` where nothing binds."""
        bind = self.binding[tick]
        if bind is None:
            return None
        limits = self.statics.limits if self.statics is not None else ("pads",)
        names, values = [], []
        if "pads" in limits:
            legs = np.flatnonzero(self.contact[tick])
            names += [self.model.leg_names[k] for k in legs]
            values += [float(self.utilisation[tick, k]) for k in legs]
        if "motors" in limits:
            util = np.abs(self.torque[tick]) / self.model.torque_limits_per_leg
            names += [f"{self.model.leg_names[k]} theta{j + 1}" for k in range(self.model.n_legs) for j in range(4)]
            values += util.ravel().tolist()
        top = max(values)
        me = bind[0] if not bind[1].startswith("theta") else f"{bind[0]} {bind[1]}"
        tied = [n for n, v in zip(names, values) if n != me and v >= top * (1.0 - TIE)]
        return {"leg": bind[0], "limit": bind[1], "tied_with": tied}

    @property
    def force_normal(self) -> Array:
        """(T, n) the forces' components along each foot's outward normal [N] (negative: pulling off)."""
        return np.einsum("tki,tki->tk", self.force, self.normal)

    @property
    def force_shear(self) -> Array:
        """(T, n) the forces' tangential magnitudes [N]."""
        tangential = self.force - self.force_normal[..., None] * self.normal
        return np.linalg.norm(tangential, axis=-1)

    def pad_of(self, leg: int) -> Pad | DirectionalPad:
        """The pad of ``leg`` (the default pad for a leg a mapping leaves out: one that never supports)."""
        if isinstance(self.pads, (Pad, DirectionalPad)):
            return self.pads
        by = {self.model.leg_index(k): v for k, v in self.pads.items()}
        return by.get(leg, Pad.default())

    @property
    def min_load_factor(self) -> tuple[float, int]:
        """The smallest load factor and its tick: the first within :data:`TIE` (relative) of it, so that ticks equal
        to rounding (a stance held still) name the earliest whatever the rounding."""
        i = _lowest(self.load_factor)
        return float(self.load_factor[i]), i

    @property
    def duration(self) -> float:
        """[s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def speed(self) -> float:
        """Mean speed of the body [m/s] (distance from start to end over the duration)."""
        d = float(np.linalg.norm(self.pose[-1, :3] - self.pose[0, :3]))
        return d / self.duration if self.duration > 0 and math.isfinite(d) else 0.0


def _lowest(lf: Array) -> int:
    """The tick of the smallest load factor of ``lf (T,)``: the first within :data:`TIE` (relative) of it."""
    low = float(lf.min())
    return int(np.argmax(lf <= low + TIE * abs(low))) if math.isfinite(low) else int(np.argmin(lf))


#: The arrays of ``trajectory.npz`` and their shapes after the tick count T (``n``: the legs).
_ARRAYS = {"t": (), "T_world_body": (4, 4), "pose": (6,), "q": ("n", 4), "contact": ("n",), "foot": ("n", 3),
           "approach": ("n",), "phase": ("n",), "normal": ("n", 3), "surface": ("n",), "force": ("n", 3),
           "torque": ("n", 4), "utilisation": ("n",), "load_factor": (), "com": (3,)}


def load(folder: str | os.PathLike[str]) -> Trajectory:
    """The :class:`Trajectory` of a run's output folder (``spidersym simulate --out FOLDER``): its
    ``trajectory.npz`` (the arrays, the model) and ``summary.json`` (the surface, the pads, the posture). The
    plan is not kept (``plan`` is ``None``). A folder written before the per-tick solver statuses and binding
    feet were saved gives the statuses where the summary's counts name one for every tick (else ``"unknown"``)
    and no binding foot.

    Raises:
        ValidationError: the folder holds no run, or its files are not those a run writes.
    """
    path = Path(folder)
    for name in ("trajectory.npz", "summary.json"):
        if not (path / name).is_file():
            raise ValidationError(f"{str(folder)!r} holds no {name}: give the output folder of a run (spidersym simulate --out)")
    try:
        with np.load(path / "trajectory.npz", allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        info = json.loads((path / "summary.json").read_text())
        model = SpiderModel.from_dict(json.loads(str(arrays["model"])))
        surface, pads = _surface(info["terrain"]), _pads(info["statics"]["pad"])
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as e:
        raise ValidationError(f"{str(folder)!r} is not a run's output folder spidersym can read ({type(e).__name__}: {e})") from None
    ticks = len(arrays.get("t", ()))
    for key, tail in _ARRAYS.items():
        shape = (ticks, *(model.n_legs if d == "n" else d for d in tail))
        if key not in arrays or arrays[key].shape != shape:
            got = arrays[key].shape if key in arrays else "missing"
            raise ValidationError(f"{str(folder)!r}: trajectory.npz's {key} must have shape {shape}, got {got}")
    status = arrays["solver_status"].tolist() if "solver_status" in arrays else _statuses(info, ticks)
    binding = [None if not leg else (leg, limit) for leg, limit in arrays["binding"].tolist()] if "binding" in arrays \
        else [None] * ticks
    a = arrays
    st = info["statics"]
    options = StaticsOptions(tuple(st["limits"]), st["cone"], st["distribution"]) if st.get("limits") else None
    return Trajectory(a["t"], a["T_world_body"], a["pose"], a["q"], a["contact"], a["foot"], a["approach"], a["phase"],
                      a["normal"], a["surface"], status, a["force"], a["torque"], a["utilisation"], a["load_factor"],
                      a["com"], binding, surface, model, pads, None, _posture(info.get("posture")), options,
                      a.get("other_load_factor"), *_rates(arrays, ticks, model.n_legs, folder), _stretch(info))


def _rates(arrays: dict, ticks: int, n: int, folder) -> tuple:
    """``qd`` and ``qdd`` of a run's arrays (``None`` for a folder written before they were saved)."""
    out = []
    for key in ("qd", "qdd"):
        if key in arrays and arrays[key].shape != (ticks, n, 4):
            raise ValidationError(f"{str(folder)!r}: trajectory.npz's {key} must have shape {(ticks, n, 4)}, got {arrays[key].shape}")
        out.append(arrays.get(key))
    return tuple(out)


def _stretch(info: dict) -> Stretch:
    d = info.get("rates", {}).get("stretch", {})
    return Stretch(float(d.get("transition", 1.0)), float(d.get("swing", 1.0)))


def _surface(d: dict) -> Surface:
    """The surface of its :meth:`~spidersym.surfaces.Surface.describe`."""
    kind = d["type"]
    if kind == "Plane":
        return Plane(tuple(d["point"]), tuple(d["normal"]))
    if kind == "Cylinder":
        return Cylinder(tuple(d["point"]), tuple(d["axis"]), float(d["radius"]))
    if kind == "Terrain":
        return Terrain(tuple(tuple(p) for p in d["profile"]))
    raise ValueError(f"unknown surface type {kind!r}")


def _pads(d: dict) -> Pad | DirectionalPad | dict:
    """The pad, or the pads by leg name, of the summary's ``statics.pad``."""
    def one(v: dict) -> Pad | DirectionalPad:
        v = dict(v)
        kind = v.pop("kind", "isotropic")
        if kind == "directional":
            return DirectionalPad(**{**v, "direction": None if v.get("direction") is None else tuple(v["direction"])})
        return Pad(**v)

    return one(d) if "kind" in d or "pull_off" in d else {leg: one(v) for leg, v in d.items()}


def _posture(d: dict | None):
    if not d or d.get("kind") != "hold":
        return None
    def get(new: str, old: str) -> float:  # (a folder of an earlier version names the figures the probes')
        return float(d[new] if new in d else d[old])

    tilt = tuple(float(v) for v in np.radians(d.get("tilt_deg", (0.0, 0.0))))
    return Posture(float(d["height_m"]), tuple(d["offset_m"]), get("min_load_factor", "probe_min_load_factor"),
                   get("nominal_min_load_factor", "probe_min_load_factor_nominal"), int(d["probes"]), tilt,
                   float(d.get("search_s", 0.0)))


def _statuses(info: dict, ticks: int) -> list[str]:
    counts = info.get("body_solver_status", {})
    return [next(iter(counts))] * ticks if len(counts) == 1 else ["unknown"] * ticks
