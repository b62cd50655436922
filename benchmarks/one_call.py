"""One call from Python: the public model methods for one leg and one input (issue 15, section 2).

Run:  python benchmarks/one_call.py [--quick]
Prints the median (and best) time per call of ``model.leg_fk``, ``model.leg_jacobian``, ``model.leg_ik`` (all four
branches) and ``model.contact_ik`` on the C backend (the default) and on the NumPy backend, Pinocchio's Python FK of
the same leg where ``pinocchio`` imports, and what one C call costs through each binding (cffi API mode, cffi ABI
mode, ctypes). Every call checks its input as a user's call does. Times: ``timeit``, many repeats, the median of
the repeats' per-call means.
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import platform
import tempfile
import timeit
from collections.abc import Callable

import cffi
import numpy as np

from spidersym import SpiderModel
from spidersym.backends import NumpyBackend, default_backend
from spidersym.backends.c.binding import load_binding
from spidersym.backends.c.build import build
from spidersym.backends.c.signatures import cdef
from spidersym.export import to_urdf

LEG = 0  # L1
TARGETS = {"leg_fk": 3.0, "leg_jacobian": 3.0, "leg_ik": 5.0, "contact_ik": 5.0}  # issue 15 [us]


def per_call(fn: Callable[[], object], number: int, repeat: int) -> tuple[float, float]:
    """``(median, best)`` over ``repeat`` runs of the mean time of ``number`` calls [us]."""
    runs = np.array(timeit.Timer(fn).repeat(repeat=repeat, number=number)) / number * 1e6
    return float(np.median(runs)), float(runs.min())


def inputs(model: SpiderModel) -> dict[str, object]:
    """One leg's inputs: nominal joints, the foot they reach with its pitch, the body level at the nominal height."""
    q = np.array(model.nominal)  # a writable float64 array, as a user would have
    T_foot = model.leg_fk(LEG, q)
    p = T_foot[:3, 3].copy()
    phi = float(np.arctan2(T_foot[2, 0], np.hypot(T_foot[0, 0], T_foot[1, 0])))
    T = np.eye(4)
    T[2, 3] = model.nominal_height
    return {"q": q, "p": p, "phi": phi, "T": T, "p_world": (T @ T_foot)[:3, 3].copy(), "beta": math.radians(30.0),
            "normal": np.array([0.0, 0.0, 1.0])}


def calls(model: SpiderModel, x: dict) -> dict[str, Callable[[], object]]:
    """The timed calls; the first four are the issue's targets."""
    q, p, phi, T, pw, beta, n = (x[k] for k in ("q", "p", "phi", "T", "p_world", "beta", "normal"))
    q_list, T_foot = q.tolist(), model.leg_fk(LEG, q)
    T_contact = T @ T_foot
    return {
        "leg_fk": lambda: model.leg_fk(LEG, q),
        "leg_jacobian": lambda: model.leg_jacobian(LEG, q),
        "leg_ik": lambda: model.leg_ik(LEG, p, phi),
        "contact_ik": lambda: model.contact_ik(LEG, T, pw, beta),
        "contact_ik (normal array)": lambda: model.contact_ik(LEG, T, pw, beta, n),
        "leg_fk (q a list)": lambda: model.leg_fk(LEG, q_list),
        "leg_fk (leg by name)": lambda: model.leg_fk("L1", q),
        "leg_ik (p = T_foot[:3, 3], a view)": lambda: model.leg_ik(LEG, T_foot[:3, 3], phi),
        "contact_ik (p_world a view)": lambda: model.contact_ik(LEG, T, T_contact[:3, 3], beta),
        "leg_ik (beta)": lambda: model.leg_ik(LEG, p, beta=beta),
        "contact_ik_candidates": lambda: model.contact_ik_candidates(LEG, T, pw, beta),
    }


def numpy_model() -> SpiderModel:
    """A default model on the NumPy backend, chosen as a user would: ``SPIDERSYM_BACKEND=numpy`` when the model's
    backend is first used."""
    saved = os.environ.get("SPIDERSYM_BACKEND")
    os.environ["SPIDERSYM_BACKEND"] = "numpy"
    try:
        model = SpiderModel.default()
        assert isinstance(model.backend, NumpyBackend)
    finally:
        if saved is None:
            del os.environ["SPIDERSYM_BACKEND"]
        else:
            os.environ["SPIDERSYM_BACKEND"] = saved
    return model


def pinocchio_calls(model: SpiderModel, q: np.ndarray) -> dict[str, Callable[[], object]] | str:
    """Pinocchio's one-call FK and frame Jacobian of the same leg (the URDF export, the other legs locked), or why
    there are none. FK: ``framesForwardKinematics`` and the foot's 4x4; Jacobian: ``computeFrameJacobian`` (6x4, the
    FK included)."""
    try:
        import pinocchio as pin
    except ImportError as exc:
        return f"not installed ({exc})"
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as fh:
        fh.write(to_urdf(model))
    try:
        full = pin.buildModelFromUrdf(fh.name)
    finally:
        os.unlink(fh.name)
    lock = [full.getJointId(f"{leg}_theta{j}") for leg in model.leg_names if leg != model.leg_names[LEG] for j in range(1, 5)]
    pm = pin.buildReducedModel(full, lock, pin.neutral(full))
    data = pm.createData()
    fid = pm.getFrameId(f"{model.leg_names[LEG]}_foot")
    assert pm.nq == 4
    pin.framesForwardKinematics(pm, data, q)
    err = float(np.abs(data.oMf[fid].homogeneous - model.leg_fk(LEG, q)).max())
    assert err < 1e-12, f"Pinocchio's chain disagrees with spidersym's by {err:g} m"
    frame = pin.LOCAL_WORLD_ALIGNED

    def fk():
        pin.framesForwardKinematics(pm, data, q)
        return data.oMf[fid].homogeneous

    return {"version": pin.__version__, "leg_fk": fk, "leg_fk (placements only)": lambda: pin.framesForwardKinematics(pm, data, q),
            "leg_jacobian": lambda: pin.computeFrameJacobian(pm, data, q, fid, frame)}


def bindings(model: SpiderModel, q: np.ndarray) -> dict[str, Callable[[], object]]:
    """One ``spidersym_leg_fk`` through each binding, output array allocated per call as the methods do."""
    api = load_binding()
    P = default_backend(model, "c").P
    out = np.empty((4, 4))
    lib, fb = api.lib, api.ffi.from_buffer
    qp, op = fb("double[]", q), fb("double[]", out)
    result = {
        "cffi API, pointers made once (floor)": lambda: lib.spidersym_leg_fk(P, LEG, qp, op),
        "cffi API, from_buffer per call": lambda: lib.spidersym_leg_fk(P, LEG, fb("double[]", q), fb("double[]", np.empty((4, 4)))),
    }
    library = str(build().library)
    abi = cffi.FFI()
    abi.cdef(cdef())
    alib = abi.dlopen(library)
    Pa = abi.new("spidersym_params *")
    abi.memmove(Pa, api.ffi.buffer(P), api.ffi.sizeof("spidersym_params"))
    afb = abi.from_buffer
    result["cffi ABI, from_buffer per call"] = lambda: alib.spidersym_leg_fk(Pa, LEG, afb("double[]", q), afb("double[]", np.empty((4, 4))))
    cl = ctypes.CDLL(library)
    f = cl.spidersym_leg_fk
    f.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
    f.restype = ctypes.c_int
    Pc = ctypes.c_void_p(int(api.ffi.cast("uintptr_t", P)))

    def via_ctypes():
        o = np.empty((4, 4))
        return f(Pc, LEG, q.ctypes.data, o.ctypes.data)

    result["ctypes, argtypes set, .ctypes.data per call"] = via_ctypes
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    args = parser.parse_args()
    number, repeat = (500, 7) if args.quick else (2000, 51)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, NumPy {np.__version__}, "
          f"cffi {cffi.__version__}; load average {os.getloadavg()[0]:.2f}")
    print(f"leg {LEG} (L1) of the default model, nominal joints; median (best) of {repeat} x {number} calls [us per call]\n")
    c_model, n_model = SpiderModel.default(), numpy_model()
    x = inputs(c_model)
    c_calls, n_calls = calls(c_model, x), calls(n_model, x)
    print(f"{'call':40s} {'C backend':>18s} {'NumPy backend':>18s} {'target':>8s}")
    for name in c_calls:
        c_med, c_best = per_call(c_calls[name], number, repeat)
        n_med, n_best = per_call(n_calls[name], max(number // 20, 20), repeat)
        target = TARGETS.get(name)
        verdict = "" if target is None else f"{target:5.1f} {'met' if c_med <= target else 'MISSED'}"
        print(f"{'model.' + name:40s} {c_med:8.2f} ({c_best:6.2f}) {n_med:8.1f} ({n_best:6.1f}) {verdict}")
    pin = pinocchio_calls(c_model, x["q"])
    if isinstance(pin, dict):
        print(f"\nPinocchio {pin['version']} through Python, the same leg:")
        for name, label in (("leg_fk", "framesForwardKinematics + oMf[foot].homogeneous"),
                            ("leg_fk (placements only)", "framesForwardKinematics alone"),
                            ("leg_jacobian", "computeFrameJacobian (6x4, its FK included)")):
            med, best = per_call(pin[name], number, repeat)
            print(f"  {label:50s} {med:6.2f} ({best:5.2f}) us")
    else:
        print(f"\nPinocchio skipped: {pin}")
    print("\none spidersym_leg_fk through each binding (no input checks):")
    for name, fn in bindings(c_model, x["q"]).items():
        med, best = per_call(fn, number, repeat)
        print(f"  {name:50s} {med:6.2f} ({best:5.2f}) us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
