"""Sweep specs: which designs to build and under which conditions to walk them, read from TOML and validated.

A spec has three tables (``docs/sweeps.md`` has an example)::

    [model]         # SpiderModel fields (SI units: m, rad, kg, N m), each a list of values or {min, max, n}
    len_f = {min = 0.04, max = 0.08, n = 5}
    len_t = [0.05, 0.06, 0.07]

    [conditions]    # every combination of these is walked by every design; each a list (or {min, max, n})
    slope_deg = [0, 45, 90]

    [sampling]      # how the designs are drawn from [model]
    method = "grid" # or "random" / "lhs" with n = designs and seed

Every key and value is checked here, before anything runs: an unknown key names the valid ones, a bad value
names its valid range. What only a whole design can tell (a nominal posture outside swept joint limits, hips
that collide) is found when the design is built, and recorded in its row.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Union

from ..defaults import CORNER_DISTANCE, LIFTOFF_BETA_DEG, MAX_LEGS, WINDOW_DEG
from ..errors import ValidationError
from .errors import SpecError

__all__ = ["Range", "Spec", "load_spec", "MODEL_FIELDS", "CONDITIONS", "METHODS", "MAX_ROWS"]

#: Sampling methods: the full grid, uniform random draws, a Latin hypercube.
METHODS = ("grid", "random", "lhs")
#: The largest sweep a spec may describe (designs x conditions).
MAX_ROWS = 10_000_000
_GAITS = ("default", "tetrapod", "tripod", "alternating", "wave", "ripple")


@dataclass(frozen=True)
class Domain:
    """The valid values of one parameter: a kind (float, int, vector, str), a unit and bounds."""

    kind: str
    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    shape: tuple = ()
    even: bool = False
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        """The valid values, in words."""
        if self.kind == "str":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        unit = f" {self.unit}" if self.unit else ""
        lo = "" if self.lo == -math.inf else f"{'>' if self.lo_open else '>='} {self.lo:g}"
        hi = "" if self.hi == math.inf else f"<= {self.hi:g}"
        bounds = " and ".join(b for b in (lo, hi) if b) or "finite"
        if self.kind == "vector":
            dims = " x ".join("n_legs" if d is None else str(d) for d in self.shape)
            return f"a list of {dims} numbers, each {bounds}{unit}"
        what = "an even integer" if self.even else "an integer" if self.kind == "int" else "a number"
        return f"{what} {bounds}{unit}"

    def check(self, value: Any, where: str) -> Any:
        """``value`` checked and normalised (float, int, str, or nested lists of floats)."""
        if self.kind == "str":
            if not isinstance(value, str) or value not in self.choices:
                raise SpecError(f"{where}: {value!r} is not valid; valid: {self.describe()}")
            return value
        if self.kind == "vector":
            return self._vector(value, where, self.shape)
        number = self._number(value, where)
        if self.kind == "int" and (not isinstance(value, numbers.Integral) or (self.even and value % 2)):
            raise SpecError(f"{where}: {value!r} is not valid; valid: {self.describe()}")
        return int(value) if self.kind == "int" else number

    def _number(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise SpecError(f"{where}: {value!r} is not a number; valid: {self.describe()}")
        x = float(value)
        low_bad = x <= self.lo if self.lo_open else x < self.lo
        if not math.isfinite(x) or low_bad or x > self.hi:
            raise SpecError(f"{where}: {value!r} is out of range; valid: {self.describe()}")
        return x

    def _vector(self, value: Any, where: str, shape: tuple) -> list:
        if not isinstance(value, list) or (shape[0] is not None and len(value) != shape[0]):
            raise SpecError(f"{where}: {value!r} is not valid; each value is {self.describe()} "
                            f"(a list of such values sweeps them, e.g. [[...], [...]])")
        if len(shape) > 1:
            return [self._vector(v, where, shape[1:]) for v in value]
        return [self._number(v, where) for v in value]


_LENGTH = Domain("float", "m", lo=0.0, lo_open=True)

#: The SpiderModel fields a spec may sweep, and their valid values (``leg_names`` is not a design parameter).
MODEL_FIELDS: dict[str, Domain] = {
    "len_hip": _LENGTH,
    "len_f": _LENGTH,
    "len_t": _LENGTH,
    "len_m": _LENGTH,
    "mass": Domain("float", "kg", lo=0.0, lo_open=True),
    "body_mass_fraction": Domain("float", "", lo=0.0, hi=1.0),
    "n_legs": Domain("int", "", lo=4, hi=MAX_LEGS, even=True),
    "mount_angles": Domain("vector", "rad", shape=(None,)),
    "joint_limits": Domain("vector", "rad", lo=-math.pi, hi=math.pi, shape=(4, 2)),
    "nominal_q": Domain("vector", "rad", lo=-math.pi, hi=math.pi, shape=(4,)),
    "torque_limits": Domain("vector", "N m", lo=0.0, lo_open=True, shape=(4,)),
}

#: The conditions every design is walked under, their valid values and defaults (``gait = "default"``: the
#: model's alternating gait). A ``terrain`` condition joins these once ``simulate`` takes one.
CONDITIONS: dict[str, tuple[Domain, Any]] = {
    "slope_deg": (Domain("float", "deg", lo=0.0, hi=180.0), 0.0),
    "direction_deg": (Domain("float", "deg"), 0.0),
    "gait": (Domain("str", choices=_GAITS), "default"),
    "cycles": (Domain("int", "", lo=1, hi=1000), 1),
    "dt": (Domain("float", "s", lo=1e-4, hi=0.1), 0.01),
    "stride": (Domain("float", "m", lo=0.0), 0.03),
    "slot_time": (Domain("float", "s", lo=0.0, lo_open=True), 1.0),
    "window_lo_deg": (Domain("float", "deg", lo=0.0, hi=90.0, lo_open=True), WINDOW_DEG[0]),
    "window_hi_deg": (Domain("float", "deg", lo=0.0, hi=90.0, lo_open=True), WINDOW_DEG[1]),
    "liftoff_deg": (Domain("float", "deg", lo=0.0, hi=90.0, lo_open=True), LIFTOFF_BETA_DEG),
    "terrain": (Domain("str", choices=("plane", "corner", "cylinder")), "plane"),
    "corner_distance": (Domain("float", "m", lo=0.0, lo_open=True), CORNER_DISTANCE),
    "corner_angle_deg": (Domain("float", "deg", lo=1.0, hi=179.0), 90.0),
    "radius": (Domain("float", "m", lo=0.0, lo_open=True), 0.15),
    "axis_slope_deg": (Domain("float", "deg", lo=0.0, hi=90.0), 90.0),
}

_TABLES = {"model": MODEL_FIELDS, "conditions": CONDITIONS, "sampling": None}
_SAMPLING_KEYS = ("method", "n", "seed")


@dataclass(frozen=True)
class Range:
    """A continuous range of a float field: ``n`` evenly spaced points for a grid, uniform draws otherwise."""

    min: float
    max: float
    n: int | None = None

    def grid(self) -> list[float]:
        """The grid's points, ``min`` to ``max`` (one point: ``min``), to 12 significant digits (0.06, not
        0.060000000000000005: the values a reader types to select rows)."""
        return [self.point(i) for i in range(self.n)]

    def point(self, i: int) -> float:
        """The grid's point ``i`` (0-based) of ``n``, as :meth:`grid` gives it."""
        if self.n == 1:
            return self.min
        return float(f"{self.min + (self.max - self.min) * i / (self.n - 1):.12g}")

    def to_dict(self) -> dict[str, Any]:
        """The TOML form."""
        out: dict[str, Any] = {"min": self.min, "max": self.max}
        if self.n is not None:
            out["n"] = self.n
        return out


Axis = Union[tuple, Range]


@dataclass(frozen=True)
class Spec:
    """A validated sweep spec.

    Attributes:
        model: each swept SpiderModel field (file order) -> its values (a tuple) or a :class:`Range`.
        conditions: every condition (defaults filled in) -> its values, a tuple.
        method: ``"grid"``, ``"random"`` or ``"lhs"``; n: the number of random/lhs designs (``None`` for a grid);
        seed: the random generator's seed.
        source: the file it was read from, if any.
    """

    model: dict[str, Axis]
    conditions: dict[str, tuple]
    method: str = "grid"
    n: int | None = None
    seed: int = 0
    source: str | None = None

    @property
    def n_designs(self) -> int:
        """How many designs the sampling draws."""
        if self.method != "grid":
            return int(self.n)
        return math.prod(a.n if isinstance(a, Range) else len(a) for a in self.model.values())

    @property
    def n_conditions(self) -> int:
        """How many conditions each design is walked under."""
        return math.prod(len(v) for v in self.conditions.values())

    @property
    def n_rows(self) -> int:
        """Designs x conditions."""
        return self.n_designs * self.n_conditions

    def to_dict(self) -> dict[str, Any]:
        """The spec as a plain mapping (what :func:`load_spec` reads back); stored in the results' metadata."""
        sampling: dict[str, Any] = {"method": self.method, "seed": self.seed}
        if self.n is not None:
            sampling["n"] = self.n
        return {
            "model": {k: v.to_dict() if isinstance(v, Range) else list(v) for k, v in self.model.items()},
            "conditions": {k: list(v) for k, v in self.conditions.items()},
            "sampling": sampling,
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text, keys in spec order (the order fixes the designs' numbering)."""
        return json.dumps(self.to_dict())


def load_spec(spec: str | os.PathLike[str] | Mapping[str, Any] | Spec) -> Spec:
    """A validated :class:`Spec` from a TOML file, a parsed mapping of the same form, or a :class:`Spec`.

    Raises:
        SpecError: a file that cannot be read or is not TOML; an unknown table, field or key (the message lists
            the valid ones); an empty list; a value out of its range; a range with min > max or n < 1; a bad
            sampling method; a sweep of more than :data:`MAX_ROWS` rows.
    """
    if isinstance(spec, Spec):
        return spec
    source = None
    if isinstance(spec, (str, os.PathLike)):
        source = os.fspath(spec)
        spec = _read(source)
    if not isinstance(spec, Mapping):
        raise SpecError(f"a spec is a TOML file's path or a mapping of its tables, got {type(spec).__name__}")
    spec = _lists(spec)
    _unknown(spec, tuple(_TABLES), "spec", "table")
    for name in _TABLES:
        if name in spec and not isinstance(spec[name], Mapping):
            raise SpecError(f"spec [{name}] must be a table, got {spec[name]!r}")
    model_raw = spec.get("model", {})
    if not model_raw:
        raise SpecError(f"spec [model] is empty or missing; sweep at least one of: {', '.join(MODEL_FIELDS)}")
    method, n, seed = _sampling(spec.get("sampling", {}))
    _unknown(model_raw, tuple(MODEL_FIELDS), "spec [model]", "field", "leg_names is not a design parameter; ")
    model = {k: _axis(f"spec [model] {k}", v, MODEL_FIELDS[k], method) for k, v in model_raw.items()}
    cond_raw = spec.get("conditions", {})
    _unknown(cond_raw, tuple(CONDITIONS), "spec [conditions]", "condition")
    conditions = {}
    for k, (domain, default) in CONDITIONS.items():
        axis = _axis(f"spec [conditions] {k}", cond_raw[k], domain, "grid") if k in cond_raw else (default,)
        if isinstance(axis, Range) and axis.n > MAX_ROWS:  # (before its points are listed)
            raise SpecError(f"spec [conditions] {k}: n = {axis.n:,} points, over the limit of {MAX_ROWS:,} rows")
        conditions[k] = tuple(axis.grid()) if isinstance(axis, Range) else axis
    _check_gait_params(conditions)
    out = Spec(model, conditions, method, n, seed, source)
    if out.n_rows > MAX_ROWS:
        raise SpecError(f"the spec describes {out.n_rows:,} rows ({out.n_designs:,} designs x {out.n_conditions:,} "
                        f"conditions), over the limit of {MAX_ROWS:,}; use fewer values or random/lhs sampling")
    return out


def _lists(value: Any) -> Any:
    """A parsed spec with tuples as lists (a Python caller's mapping may hold either)."""
    if isinstance(value, Mapping):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_lists(v) for v in value]
    return value


def _toml():
    try:
        import tomllib
    except ImportError:  # Python 3.10
        try:
            import tomli as tomllib
        except ImportError:
            raise SpecError("reading a TOML spec needs Python 3.11 (tomllib) or the tomli package: pip install tomli; "
                            "or pass the spec as a mapping") from None
    return tomllib


def _read(path: str) -> dict[str, Any]:
    tomllib = _toml()
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise SpecError(f"cannot read the spec file {path!r}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise SpecError(f"the spec file {path!r} is not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"the spec file {path!r} is not valid TOML: {exc}") from exc


def _unknown(table: Mapping, valid: tuple, where: str, what: str, note: str = "") -> None:
    bad = [k for k in table if k not in valid]
    if bad:
        raise SpecError(f"{where}: unknown {what}{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
                        f"{note}valid {what}s are {', '.join(valid)}")


def _sampling(raw: Mapping) -> tuple[str, int | None, int]:
    _unknown(raw, _SAMPLING_KEYS, "spec [sampling]", "key")
    method = raw.get("method", "grid")
    if method not in METHODS:
        raise SpecError(f"spec [sampling] method: {method!r} is not valid; valid methods are {', '.join(METHODS)}")
    n = raw.get("n")
    if method == "grid" and n is not None:
        raise SpecError("spec [sampling] n: a grid has every combination of the [model] values (no n); "
                        "n is the number of designs of method = \"random\" or \"lhs\"")
    if method != "grid":
        if n is None:
            raise SpecError(f"spec [sampling] n: method = {method!r} needs n, the number of designs (an integer >= 1)")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SpecError(f"spec [sampling] n: {n!r} is not valid; valid: an integer >= 1 (the number of designs)")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(f"spec [sampling] seed: {seed!r} is not valid; valid: an integer >= 0")
    return method, n, seed


def _axis(where: str, raw: Any, domain: Domain, method: str) -> Axis:
    """One parameter's values: a list (or, for a float, a bare number) checked by ``domain``, or a range."""
    if isinstance(raw, Mapping):
        return _range(where, raw, domain, method)
    if domain.kind == "vector" or isinstance(raw, list):
        if not isinstance(raw, list) or not raw:
            raise SpecError(f"{where}: {'an empty list' if raw == [] else repr(raw)}: give a non-empty list of values, "
                            f"each {domain.describe()}" + ("" if domain.kind == "vector" else ", or {min, max, n}"))
        values = [domain.check(v, where) for v in raw]
    else:
        values = [domain.check(raw, where)]
    seen: set[str] = set()
    for v in values:
        key = json.dumps(v)
        if key in seen:
            raise SpecError(f"{where}: {v!r} is listed twice; every value of a sweep is distinct")
        seen.add(key)
    return tuple(values)


def _range(where: str, raw: Mapping, domain: Domain, method: str) -> Range:
    if domain.kind != "float":
        raise SpecError(f"{where}: a {{min, max, n}} range is for number fields; give a list of values, each {domain.describe()}")
    _unknown(raw, ("min", "max", "n"), where, "key")
    for key in ("min", "max"):
        if key not in raw:
            raise SpecError(f"{where}: a range needs min and max (and n points for a grid), got {dict(raw)!r}")
    lo, hi = domain.check(raw["min"], f"{where} min"), domain.check(raw["max"], f"{where} max")
    n = raw.get("n")
    if n is None and method == "grid":
        raise SpecError(f"{where}: a grid needs the range's number of points n (an integer >= 1)")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise SpecError(f"{where} n: {n!r} is not valid; valid: an integer >= 1 (the grid's points)")
    if lo > hi:
        raise SpecError(f"{where}: min {lo:g} is above max {hi:g}; valid: min <= max")
    if lo == hi and n not in (None, 1):
        raise SpecError(f"{where}: min = max = {lo:g} with n = {n} gives the same value {n} times; give n = 1 or min < max")
    if n is not None and n > 1 and (hi - lo) / (n - 1) <= 1e-11 * max(abs(lo), abs(hi)):
        raise SpecError(f"{where}: {n:,} points from {lo:g} to {hi:g} are closer than the grid's 12 significant digits "
                        "(some would be the same value); give fewer points or a wider range")
    return Range(lo, hi, n)


def _check_gait_params(conditions: dict[str, tuple]) -> None:
    """Every stride and slot time must make valid gait parameters (a slot longer than its transition), and every
    support window and lift-off angle (low < high < lift-off < 90 deg)."""
    from ..gait.params import GaitParams

    for stride in conditions["stride"]:
        for slot in conditions["slot_time"]:
            try:
                GaitParams(stride=stride, slot_time=slot)
            except ValidationError as exc:
                raise SpecError(f"spec [conditions] stride = {stride:g} m, slot_time = {slot:g} s: {exc}") from exc
    for lo in conditions["window_lo_deg"]:
        for hi in conditions["window_hi_deg"]:
            for lift in conditions["liftoff_deg"]:
                try:
                    GaitParams(window=(math.radians(lo), math.radians(hi)), liftoff_beta=math.radians(lift))
                except ValidationError as exc:
                    raise SpecError(f"spec [conditions] window_lo_deg = {lo:g}, window_hi_deg = {hi:g}, liftoff_deg = "
                                    f"{lift:g}: {exc}") from exc
