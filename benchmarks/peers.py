"""spidersym against Pinocchio, ikpy and the Robotics Toolbox, on the same leg and the same targets.

Run:  python -m pip install -e ".[bench]" && python benchmarks/peers.py
A peer that fails to import is skipped with its reason. Every figure is measured in this run. The first table
runs each library on the same FK inputs and IK targets; the second is one call from Python (the public model
methods, ``benchmarks/one_call.py``) beside Pinocchio's.
"""

from __future__ import annotations

import math
import os
import platform
import tempfile
import time
import warnings

import numpy as np
import one_call

from spidersym import SpiderModel
from spidersym.export import to_urdf

LEG = 0  # L1
N_BATCH = 100_000
N_TARGETS = 1000
TOL = 1e-6  # IK success: position [m] and approach vector (where the peer supports it)

MODEL = SpiderModel.default()  # the default backend: compiled C where a compiler works
NUMPY_MODEL = one_call.numpy_model()
RNG = np.random.default_rng(2008)
Q_TARGETS = RNG.uniform(MODEL.lower, MODEL.upper, (N_TARGETS, 4))
T_TARGETS = MODEL.leg_fk(LEG, Q_TARGETS)
Q_FK = RNG.uniform(MODEL.lower, MODEL.upper, (2000, 4))
T_FK = MODEL.leg_fk(LEG, Q_FK)
Q_BATCH = RNG.uniform(MODEL.lower, MODEL.upper, (N_BATCH, 4))


def per_call(fn, args, repeat=3):
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for a in args:
            fn(a)
        best = min(best, (time.perf_counter() - t) / len(args))
    return best


def facing_pitch(p, a):
    t0 = MODEL.mount_angles[LEG]
    p0 = (math.cos(t0) * p[0] + math.sin(t0) * p[1] - MODEL.len_hip, -math.sin(t0) * p[0] + math.cos(t0) * p[1])
    yaw = t0 + math.atan2(p0[1], p0[0])
    return math.atan2(a[2], math.cos(yaw) * a[0] + math.sin(yaw) * a[1])


def ik_stats(solve, fk, use_approach: bool):
    ok, times = 0, []
    for T in T_TARGETS:
        t = time.perf_counter()
        q = solve(T)
        times.append(time.perf_counter() - t)
        if q is None:
            continue
        Tq = fk(q)
        good = np.linalg.norm(Tq[:3, 3] - T[:3, 3]) < TOL
        if use_approach:
            good = good and np.linalg.norm(Tq[:3, 0] - T[:3, 0]) < TOL
        ok += bool(good)
    return ok / N_TARGETS, float(np.median(times))


# ----------------------------------------------------------------------------- spidersym
def spidersym_row(label: str, model: SpiderModel, n_fk: int):
    """The public model methods: ``leg_fk`` one call at a time and batched, ``leg_ik`` (the pitch in the leg plane
    facing the target from its approach vector, then all four branches; the first is taken)."""
    fk1 = lambda q: model.leg_fk(LEG, q)  # noqa: E731

    def ik(T):
        return model.leg_ik(LEG, T[:3, 3], facing_pitch(T[:3, 3], T[:3, 0]))[0]

    fk_us = per_call(fk1, Q_FK[:n_fk]) * 1e6
    t = time.perf_counter()
    model.leg_fk(LEG, Q_BATCH)
    batch = time.perf_counter() - t
    succ, ik_t = ik_stats(ik, fk1, True)
    err = float(np.max(np.abs(model.leg_fk(LEG, Q_FK) - T_FK)))
    return (label, fk_us, batch / N_BATCH * 1e9, succ, ik_t * 1e6, err)


def spidersym_rows():
    rows = []
    if MODEL.backend.kind == "c":
        rows.append(spidersym_row("spidersym C backend (default)", MODEL, 2000))
    rows.append(spidersym_row("spidersym NumPy backend", NUMPY_MODEL, 300))
    return rows


# ----------------------------------------------------------------------------- Pinocchio
def pinocchio_row(urdf_path):
    import pinocchio as pin

    full = pin.buildModelFromUrdf(urdf_path)
    lock = [full.getJointId(f"{leg}_theta{j}") for leg in MODEL.leg_names[1:] for j in range(1, 5)]
    pm = pin.buildReducedModel(full, lock, pin.neutral(full))
    data = pm.createData()
    fid = pm.getFrameId(f"{MODEL.leg_names[LEG]}_foot")

    def fk(q):
        pin.framesForwardKinematics(pm, data, q)
        M = data.oMf[fid]
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = M.rotation, M.translation
        return T

    def ik(T, iters=100):
        # damped least squares on (position, approach vector): Pinocchio has no IK of its own
        q = MODEL.nominal.copy()
        for _ in range(iters):
            pin.framesForwardKinematics(pm, data, q)
            M = data.oMf[fid]
            e = np.concatenate([T[:3, 3] - M.translation, T[:3, 0] - M.rotation[:, 0]])
            if np.linalg.norm(e) < 1e-10:
                return q
            J = pin.computeFrameJacobian(pm, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            Jp = J[:3]
            Ja = -np.cross(M.rotation[:, 0], J[3:].T).T  # d a / dq = w x a
            Jt = np.vstack([Jp, Ja])
            q = q + np.linalg.solve(Jt.T @ Jt + 1e-9 * np.eye(4), Jt.T @ e)
        return q

    fk_us = per_call(fk, Q_FK[:1000]) * 1e6
    t = time.perf_counter()
    for q in Q_BATCH:
        pin.framesForwardKinematics(pm, data, q)
    batch = time.perf_counter() - t
    succ, ik_t = ik_stats(ik, fk, True)
    err = max(float(np.max(np.abs(fk(q) - T))) for q, T in zip(Q_FK, T_FK))
    return ("Pinocchio " + pin.__version__ + " (DLS IK, pos+approach)", fk_us, batch / N_BATCH * 1e9, succ, ik_t * 1e6, err)


# ----------------------------------------------------------------------------- ikpy
def ikpy_row(urdf_path):
    import ikpy
    from ikpy.chain import Chain

    leg = MODEL.leg_names[LEG]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = Chain.from_urdf_file(urdf_path, base_elements=["body", f"{leg}_mount"], last_link_vector=None,
                                     active_links_mask=None)
    names = [link.name for link in chain.links]
    mask = [any(n == f"{leg}_theta{j}" for j in range(1, 5)) for n in names]
    chain.active_links_mask = np.array(mask)
    idx = [i for i, m in enumerate(mask) if m]

    def full(q):
        v = np.zeros(len(names))
        v[idx] = q
        return v

    def fk(q):
        return chain.forward_kinematics(full(q))

    def ik(T):
        sol = chain.inverse_kinematics(T[:3, 3], T[:3, 0], orientation_mode="X", initial_position=full(MODEL.nominal))
        return np.asarray(sol)[idx]

    fk_us = per_call(fk, Q_FK[:300]) * 1e6
    n = 5000
    t = time.perf_counter()
    for q in Q_BATCH[:n]:
        chain.forward_kinematics(full(q))
    batch = (time.perf_counter() - t) / n  # scaled from 5,000
    succ, ik_t = ik_stats(ik, fk, True)
    err = max(float(np.max(np.abs(fk(q) - T))) for q, T in zip(Q_FK[:500], T_FK[:500]))
    return (f"ikpy {ikpy.__version__} (pos+approach)", fk_us, batch * 1e9, succ, ik_t * 1e6, err)


# ----------------------------------------------------------------------------- Robotics Toolbox
def rtb_row():
    import roboticstoolbox as rtb
    from spatialmath import SE3

    leg = rtb.DHRobot(
        [rtb.RevoluteDH(a=0.0, alpha=math.pi / 2), rtb.RevoluteDH(a=MODEL.len_f), rtb.RevoluteDH(a=MODEL.len_t),
         rtb.RevoluteDH(a=MODEL.len_m)],
        base=SE3.Rz(MODEL.mount_angles[LEG]) * SE3.Tx(MODEL.len_hip),
        name="spider_leg",
    )

    def fk(q):
        return leg.fkine(q).A

    q0 = np.array(MODEL.nominal)  # (its C function takes a writable float64 array: MODEL.nominal is read-only)
    mask = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])

    def ik(T):
        # joint_limits as an int, the type its C function (IK_LM_c, 1.5.0) declares: the bool default is refused
        sol = leg.ik_LM(SE3(T), q0=q0, mask=mask, tol=1e-12, joint_limits=int(True))
        return np.asarray(sol.q)  # (success is judged by its FK, as for every peer)

    fk_us = per_call(fk, Q_FK[:300]) * 1e6
    t = time.perf_counter()
    leg.fkine(Q_BATCH)
    batch = time.perf_counter() - t
    succ, ik_t = ik_stats(ik, fk, False)
    err = max(float(np.max(np.abs(fk(q) - T))) for q, T in zip(Q_FK[:500], T_FK[:500]))
    return (f"Robotics Toolbox {rtb.__version__} (ik_LM, pos only)", fk_us, batch / N_BATCH * 1e9, succ, ik_t * 1e6, err)


def main() -> int:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, NumPy {np.__version__}")
    print(f"leg {MODEL.leg_names[LEG]} of the default model; {N_TARGETS} IK targets (position + approach vector) from "
          f"seeded random joints inside the limits; FK batch {N_BATCH:,} (ikpy: timed on 5,000)\n")
    rows = spidersym_rows()
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as fh:
        fh.write(to_urdf(MODEL))
        urdf = fh.name
    for name, fn in (("Pinocchio", lambda: pinocchio_row(urdf)), ("ikpy", lambda: ikpy_row(urdf)), ("Robotics Toolbox", rtb_row)):
        try:
            rows.append(fn())
        except ImportError as exc:
            print(f"skipped {name}: not installed ({exc})")
        except Exception as exc:  # a peer that breaks is reported, not fatal
            print(f"skipped {name}: {type(exc).__name__}: {exc}")
    os.unlink(urdf)
    by_kind = {("c" if "C backend" in r[0] else "numpy"): r for r in rows if r[0].startswith("spidersym")}
    ref_c, ref_np = by_kind.get("c"), by_kind["numpy"]
    head = (f"{'implementation':44s} {'FK us/call':>10s} {'FK batch ns/item':>16s} {'IK success':>10s} {'IK median us':>12s} "
            f"{'FK max err':>10s} {'FK vs NumPy':>11s} {'FK vs C':>8s} {'IK vs NumPy':>11s} {'IK vs C':>8s}")
    print(head)
    print("-" * len(head))
    nan = float("nan")
    for name, fk_us, batch_ns, succ, ik_us, err in rows:
        r = [batch_ns / ref_np[2], batch_ns / ref_c[2] if ref_c else nan, ik_us / ref_np[4], ik_us / ref_c[4] if ref_c else nan]
        print(f"{name:44s} {fk_us:10.2f} {batch_ns:16.1f} {succ:10.1%} {ik_us:12.1f} {err:10.1e} {r[0]:10.2f}x {r[1]:7.1f}x {r[2]:10.2f}x {r[3]:7.1f}x")
    print("\nratios: the peer's batch FK time per item and median IK time over spidersym's (NumPy backend, C backend);\n"
          "FK us/call loops over distinct inputs; spidersym's IK includes turning the approach vector into the pitch")
    one_call_table()
    return 0


def one_call_table(number: int = 2000, repeat: int = 31) -> None:
    """One call from Python, the same input every time (``benchmarks/one_call.py``), beside Pinocchio's."""
    x = one_call.inputs(MODEL)
    print(f"\none call from Python, leg {MODEL.leg_names[LEG]}, nominal joints: median (best) of {repeat} x {number} calls [us]")
    cols = ("leg_fk", "leg_jacobian", "leg_ik", "contact_ik")
    print(f"{'implementation':44s} {'FK':>14s} {'Jacobian':>14s} {'IK (4 branches)':>16s} {'contact IK':>14s}")
    models = [("spidersym C backend (default)", MODEL)] if MODEL.backend.kind == "c" else []
    for label, model in models + [("spidersym NumPy backend", NUMPY_MODEL)]:
        calls = one_call.calls(model, x)
        n = number if model.backend.kind == "c" else max(number // 20, 20)
        cells = [one_call.per_call(calls[c], n, repeat) for c in cols]
        print(f"{label:44s} " + " ".join(f"{m:7.2f} ({b:5.2f})" for m, b in cells[:2]) + f" {cells[2][0]:8.2f} ({cells[2][1]:5.2f})"
              f" {cells[3][0]:7.2f} ({cells[3][1]:5.2f})")
    pin = one_call.pinocchio_calls(MODEL, x["q"])
    if isinstance(pin, dict):
        fk, jac = (one_call.per_call(pin[c], number, repeat) for c in ("leg_fk", "leg_jacobian"))
        print(f"{'Pinocchio ' + pin['version'] + ' (FK + 4x4; frame Jacobian)':44s} {fk[0]:7.2f} ({fk[1]:5.2f}) {jac[0]:7.2f} ({jac[1]:5.2f})"
              f" {'(no IK)':>16s} {'(no IK)':>14s}")
    else:
        print(f"Pinocchio skipped: {pin}")
    print("the model methods check every input (shapes, NaN/inf, rigid transforms, unit normals, leg names); Pinocchio's "
          "calls take its own types unchecked")

if __name__ == "__main__":
    raise SystemExit(main())
