"""The kinematics backends: the compiled C against the NumPy kernels, its binding, its build, its choice."""

import os
import subprocess
import sys
import threading

import cffi
import numpy as np
import pytest
from conftest import TOL_C, requires_cc

from spidersym import CodegenError, SpiderModel, ValidationError
from spidersym.backends import CBackend, NumpyBackend, default_backend
from spidersym.backends.accelerators import accelerators
from spidersym.backends.c.binding import Binding, load_binding
from spidersym.backends.c.build import BUILDS, build
from spidersym.backends.c.signatures import cdef
from spidersym.pose import compose, so3_exp

N = 4000


@pytest.fixture(scope="module")
def pair():
    model = SpiderModel.default()
    return CBackend(model), NumpyBackend(model), model


def angle_close(a, b, tol):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi) <= tol


def random_poses(rng, n):
    return np.stack([compose(so3_exp(w), t) for w, t in zip(rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 0.1)])


def unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@requires_cc
def test_every_kernel_matches_numpy(pair, leg, rng):
    c, n, model = pair
    q = rng.uniform(-np.pi, np.pi, (N, 4))
    nb, g = unit(rng, N), rng.normal(size=(N, 3)) * 9.81
    np.testing.assert_allclose(c.leg_fk(leg, q), n.leg_fk(leg, q), atol=TOL_C, rtol=0)
    for a, b in zip(c.leg_jacobian(leg, q), n.leg_jacobian(leg, q)):
        np.testing.assert_allclose(a, b, atol=TOL_C, rtol=0)
    np.testing.assert_allclose(c.leg_points(leg, q), n.leg_points(leg, q), atol=TOL_C, rtol=0)
    for a, b in zip(c.leg_approach(leg, q, nb), n.leg_approach(leg, q, nb)):
        np.testing.assert_allclose(a, b, atol=1e-9, rtol=1e-9)  # (divided by cos(beta): larger near +-90 deg)
    for a, b in zip(c.leg_gravity(leg, q, g), n.leg_gravity(leg, q, g)):
        np.testing.assert_allclose(a, b, atol=TOL_C, rtol=0)
    qs = rng.uniform(model.lower, model.upper, (N, 4))
    for a, b in zip(c.stance_tangent(leg, qs, nb), n.stance_tangent(leg, qs, nb)):
        np.testing.assert_allclose(a, b, atol=1e-8, rtol=1e-8)


@requires_cc
def test_ik_and_contact_ik_match_numpy(pair, leg, rng):
    c, n, model = pair
    q = rng.uniform(model.lower, model.upper, (N, 4))
    p = n.leg_fk(leg, q)[:, :3, 3] + rng.normal(size=(N, 3)) * 0.02  # some out of reach
    phi = rng.uniform(-np.pi, np.pi, N)
    (qc, vc), (qn, vn) = c.leg_ik(leg, p, phi), n.leg_ik(leg, p, phi)
    assert np.array_equal(vc, vn) and 0 < vc[:, 0].mean() < 1 and np.isfinite(qc).all()
    assert angle_close(qc, qn, TOL_C).all()
    nb = unit(rng, N)
    (fc, ac), (fn, an) = c.pitch(leg, p, phi, nb), n.pitch(leg, p, phi, nb)
    assert np.array_equal(ac, an) and np.allclose(fc[ac], fn[an], atol=TOL_C)
    T = random_poses(rng, N)
    feet = np.einsum("nij,nj->ni", T[:, :3, :3], n.leg_fk(leg, q)[:, :3, 3]) + T[:, :3, 3]
    normal, beta = unit(rng, N), rng.uniform(-1.2, 1.2, N)
    a, b = c.contact_ik_candidates(leg, T, feet, beta, normal), n.contact_ik_candidates(leg, T, feet, beta, normal)
    assert np.array_equal(a.valid, b.valid) and np.array_equal(a.inside, b.inside) and a.valid.mean() > 0.2
    assert angle_close(a.q[a.valid], b.q[b.valid], 1e-9).all() and angle_close(a.spherical[a.valid], b.spherical[b.valid], 1e-9).all()
    x, y = c.contact_ik(leg, T, feet, beta, normal), n.contact_ik(leg, T, feet, beta, normal)
    assert np.array_equal(x.status, y.status) and np.array_equal(x.candidate, y.candidate)
    assert np.isfinite(x.q).all() and np.isfinite(x.spherical).all()


@requires_cc
def test_robot_kernels_match_numpy(pair, rng):
    c, n, model = pair
    Q = rng.uniform(model.lower, model.upper, (300, model.n_legs, 4))
    np.testing.assert_allclose(c.robot_fk(Q), n.robot_fk(Q), atol=TOL_C)
    for i in range(5):
        for a, b in zip(c.robot_kinematics(Q[i]), n.robot_kinematics(Q[i])):
            np.testing.assert_allclose(a, b, atol=TOL_C)
        for a, b in zip(c.robot_gravity(Q[i], [0.0, 0.0, -9.81]), n.robot_gravity(Q[i], [0.0, 0.0, -9.81])):
            np.testing.assert_allclose(a, b, atol=TOL_C)


@requires_cc
def test_stance_kernels_match_numpy(pair, rng):
    c, n, model = pair
    for _ in range(20):
        T = random_poses(rng, 1)[0]
        legs = rng.choice(model.n_legs, size=6, replace=False).astype(np.intc)
        q = rng.uniform(model.lower, model.upper, (6, 4))
        feet = np.array([(T @ n.leg_fk(int(k), qi))[:3, 3] for k, qi in zip(legs, q)])
        cand = rng.integers(0, 8, 6).astype(np.intc)
        beta, normals = rng.uniform(0.2, 0.8, 6), unit(rng, 6)
        a = c.stance_legs(legs, cand, T, feet, beta, normals, q, 0.5, 1e-7, 0.3, 1e-9)
        b = n.stance_legs(legs, cand, T, feet, beta, normals, q, 0.5, 1e-7, 0.3, 1e-9)
        np.testing.assert_array_equal(a.ok, b.ok)
        assert a.count == b.count
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
        well = a.conditioning > 1e-6  # (the tangent of a singular self-motion is ill-conditioned in both)
        for x, y in ((a.tangent, b.tangent), (a.beta, b.beta), (a.conditioning, b.conditioning), (a.room, b.room)):
            np.testing.assert_allclose(x[well], y[well], atol=1e-8, rtol=1e-8)
        for x, y in zip(c.legs_approach(legs, q, normals), n.legs_approach(legs, q, normals)):
            np.testing.assert_allclose(x, y, atol=1e-9)


@requires_cc
def test_the_threaded_batch_path_is_the_serial_one(rng):
    """A batch split over threads (small ``parallel_min`` so it is taken): every chunk's offset must be right."""
    model = SpiderModel.default()
    threaded = CBackend(model, parallel_min=10, workers=3)
    serial = CBackend(model, parallel_min=10**9)
    q = rng.uniform(-np.pi, np.pi, (1001, 4))
    T = random_poses(rng, 1001)
    np.testing.assert_array_equal(threaded.leg_fk(2, q), serial.leg_fk(2, q))
    np.testing.assert_array_equal(threaded.leg_jacobian(2, q)[1], serial.leg_jacobian(2, q)[1])
    p = serial.leg_fk(2, q)[:, :3, 3]
    np.testing.assert_array_equal(threaded.leg_ik(2, p, q[:, 0])[0], serial.leg_ik(2, p, q[:, 0])[0])
    np.testing.assert_array_equal(threaded.contact_ik(2, T, p, 0.5, [0.0, 0.0, 1.0]).q, serial.contact_ik(2, T, p, 0.5, [0.0, 0.0, 1.0]).q)
    Q = rng.uniform(-1, 1, (1001, 8, 4))
    np.testing.assert_array_equal(threaded.robot_fk(Q), serial.robot_fk(Q))


@requires_cc
def test_two_threads_call_one_backend_at_once(rng):
    backend = CBackend(SpiderModel.default(), parallel_min=10**9)
    qs = [rng.uniform(-np.pi, np.pi, (20000, 4)) for _ in range(2)]
    expected = [backend.leg_fk(1, q) for q in qs]
    got = [None, None]

    def work(i):
        for _ in range(5):
            got[i] = backend.leg_fk(1, qs[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(got, expected):
        np.testing.assert_array_equal(a, b)


@requires_cc
def test_abi_mode_calls_the_same_functions(rng):
    api = load_binding()
    ffi = cffi.FFI()
    ffi.cdef(cdef())
    abi = Binding(ffi, ffi.dlopen(str(build().library)), "abi", "")
    model = SpiderModel.default()
    q = rng.uniform(-1, 1, (50, 4))
    np.testing.assert_array_equal(CBackend(model, abi).leg_fk(4, q), CBackend(model, api).leg_fk(4, q))


@requires_cc
def test_one_build_serves_every_model():
    before = BUILDS["count"]
    for model in (SpiderModel(len_f=0.07), SpiderModel(n_legs=6), SpiderModel(n_legs=12, len_hip=0.09)):
        backend = CBackend(model)
        T = backend.leg_fk(model.n_legs - 1, model.nominal)
        np.testing.assert_allclose(T, NumpyBackend(model).leg_fk(model.n_legs - 1, model.nominal), atol=TOL_C)
    assert BUILDS["count"] == before  # no compiler run for a new design


@requires_cc
def test_bad_inputs_are_caught_in_c(pair):
    c, _, model = pair
    with pytest.raises(ValidationError, match="NaN or infinite"):
        c.leg_fk(0, np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValidationError, match="not a unit vector"):
        c.contact_ik(0, np.eye(4), [0.1, 0.1, 0.0], 0.5, [0.0, 0.0, 3.0])
    with pytest.raises(ValidationError, match=r"q must be finite; entry \(1,\) is inf"):
        model.leg_fk("L1", [0.0, np.inf, 0.0, 0.0])  # (the model checks first, naming the entry)


def _run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, **env})


def test_a_broken_compiler_falls_back_to_numpy_with_one_warning(tmp_path):
    code = (
        "import warnings, numpy as np\n"
        "from spidersym import SpiderModel\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    a = SpiderModel.default(); b = SpiderModel(len_f=0.07)\n"
        "    print(type(a.backend).__name__, type(b.backend).__name__, a.leg_fk(0, a.nominal)[2, 3])\n"
        "    print(len([x for x in w if 'C backend is not available' in str(x.message)]))\n"
        "    print([str(x.message) for x in w][0])\n"
    )
    proc = _run(code, CC="/bin/false", SPIDERSYM_CACHE=str(tmp_path), SPIDERSYM_BACKEND="auto")
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0, proc.stderr
    assert lines[0].startswith("NumpyBackend NumpyBackend -0.0409")
    assert lines[1] == "1"  # one warning per process, naming the cause and the cost
    assert "/bin/false" in lines[2] and "slower" in lines[2]


def test_forcing_a_backend(tmp_path):
    forced = _run("from spidersym import SpiderModel; print(type(SpiderModel().backend).__name__)", SPIDERSYM_BACKEND="numpy")
    assert forced.stdout.strip() == "NumpyBackend" and "warning" not in forced.stderr.lower()
    broken = _run("from spidersym import SpiderModel; SpiderModel().backend", CC="/bin/false", SPIDERSYM_BACKEND="c",
                  SPIDERSYM_CACHE=str(tmp_path))
    assert broken.returncode != 0 and "CodegenError" in broken.stderr and "/bin/false" in broken.stderr
    with pytest.raises(ValidationError, match="must be one of auto, c, numpy"):
        default_backend(SpiderModel(), "fortran")
    assert isinstance(default_backend(SpiderModel(), "numpy"), NumpyBackend)


def test_no_compiler_at_all_is_a_clear_codegen_error(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("SPIDERSYM_CACHE", str(tmp_path))
    with pytest.raises(CodegenError, match="no C compiler"):
        build()


def test_a_backend_of_another_model_is_refused():
    """The statics and the body-pose solver take a backend only of their own model (else its lengths would be used)."""
    from spidersym import Plane, SpiderModel, ValidationError
    from spidersym.backends import NumpyBackend
    from spidersym.optimize import solve_body_pose
    from spidersym.statics import ContactForceSolver

    model, other = SpiderModel.default(), SpiderModel(len_f=0.07)
    ContactForceSolver(model, backend=NumpyBackend(SpiderModel.default()))  # (an equal model's is its own)
    with pytest.raises(ValidationError, match="another model"):
        ContactForceSolver(model, backend=NumpyBackend(other))
    with pytest.raises(ValidationError, match="another model"):
        solve_body_pose(model, np.eye(4), {0: [0.1, 0.0, 0.0]}, substrate=Plane.incline(0.0), backend=NumpyBackend(other))
    with pytest.raises(ValidationError, match="spidersym Backend"):
        ContactForceSolver(model, backend="c")


@requires_cc
def test_the_accelerators_are_found_through_one_seam(pair):
    """The backends offer kinematics only; the seam gives the C backend its compiled algorithms and the NumPy backend
    the references (no compiled held solve), one object per backend; both solve a QP whose answer is known."""
    c, numpy, _ = pair
    names = ("qp_identity", "qp_identity_warm", "qp_cone_batch", "held_kernel")
    assert not any(hasattr(b, name) for b in (c, numpy) for name in names)
    compiled, reference = accelerators(c), accelerators(numpy)
    assert compiled is accelerators(c) and reference is accelerators(NumpyBackend(numpy.model))
    assert compiled.qp_identity is not reference.qp_identity
    assert reference.held_kernel(np.arange(8), np.zeros((8, 3)), np.zeros((8, 3)), np.zeros((8, 4)), np.zeros(7),
                                 max_jump=0.5, singular=1e-9, halvings=8, converged_step=1e-10) is None
    C, b, d = np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, -2.0]), np.array([0.5, -1.0])
    for acc in (compiled, reference):  # min 1/2 |x|^2 - d.x, x0 >= 1, x1 >= -2: x = (1, -1)
        np.testing.assert_allclose(acc.qp_identity(C, b, d, 0), [1.0, -1.0], atol=1e-12)
        x, active, _ = acc.qp_identity_warm(C, b, d, 0, [])
        np.testing.assert_allclose(x, [1.0, -1.0], atol=1e-12)
        assert active == [0]


def _table_inputs(call, model, rng, n):
    """Random inputs of a kernel of the table, ``n`` items: rigid poses, unit normals, joints inside the limits, points
    and angles of a leg's size."""
    out = []
    for a, item in call.plan(model.n_legs).inputs:
        if item == (4, 4):
            out.append(random_poses(rng, n))
        elif a.name.startswith("normal"):
            out.append(unit(rng, n))
        elif a.name in ("q", "Q"):
            out.append(rng.uniform(model.lower, model.upper, (n, *item)))
        else:
            out.append(rng.uniform(-0.3, 0.3, (n, *item)))
    return out


@requires_cc
def test_every_kernel_of_the_table_runs_through_one_helper_on_both_backends(pair, rng):
    """Every batch form of the signature table, called by its name (Backend.kernel), gives the same outputs of the
    row's shapes on the C and NumPy backends: the C loop printed from the row against the NumPy kernel read off it."""
    from spidersym.backends.kernel_calls import kernel_call, names

    c, numpy, model = pair
    assert {"leg_fk", "legs_approach", "stance_tangents", "contact_ik", "robot_fk"} <= set(names())
    for name in names():
        call = kernel_call(name)
        legs = rng.permutation(model.n_legs)[:5].astype(np.intc)
        head = (legs,) if call.over_legs else (3,) * call.head
        n = len(legs) if call.over_legs else 40
        inputs = _table_inputs(call, model, rng, n)
        got = [x if isinstance(x, tuple) else (x,) for x in (c.kernel(name, *head, *inputs), numpy.kernel(name, *head, *inputs))]
        assert len(got[0]) == len(got[1]) == len(call.outputs), name
        for (a, item, _), x, y in zip(call.plan(model.n_legs).outputs, *got):
            assert x.shape == y.shape == (n, *item), (name, a.name)
            if a.flag or a.is_int:
                assert x.dtype == y.dtype and np.array_equal(x, y), (name, a.name)
            elif call.base.kernel:  # (the contact IK's candidates are compared where they reach, above)
                close = np.isclose(x, y, rtol=1e-9, atol=1e-9) | angle_close(x, y, 1e-9)  # (they agree to 2e-11)
                assert close.all(), (name, a.name, np.abs(x - y).max())


def test_a_kernel_call_broadcasts_and_names_a_bad_input():
    backend = NumpyBackend(SpiderModel.default())
    q = np.zeros((5, 4))
    beta, grad_q, _ = backend.kernel("leg_approach", 2, q, [0.0, 0.0, 1.0])  # one normal for five joint vectors
    assert beta.shape == (5,) and grad_q.shape == (5, 4)
    np.testing.assert_allclose(beta, backend.leg_approach(2, q[0], [0.0, 0.0, 1.0])[0])
    with pytest.raises(ValidationError, match=r"leg_fk: q must have shape \(\.\.\., 4\), got \(3,\)"):
        backend.kernel("leg_fk", 0, np.zeros(3))
    with pytest.raises(ValidationError, match="no kernel of the signature table is called 'leg_fq'; the kernels: leg_fk"):
        backend.kernel("leg_fq", 0, q)
    with pytest.raises(ValidationError, match="leg_approach: the inputs' leading shapes"):
        backend.kernel("leg_approach", 0, q, np.zeros((3, 3)))


@requires_cc
@pytest.mark.parametrize("leg", [8, -1, 2.0, 2**31, 2**32], ids=["past-the-last", "negative", "float", "past-a-C-int", "wraps-to-0"])
def test_a_bad_leg_index_is_the_same_clear_error_on_both_backends(pair, leg):
    """A leg index outside 0 … 7 (or no integer) is a ValidationError naming the call and the valid range, on the C
    backend's one-item fast paths and its batches as on NumPy: never leg 7 for -1, an IndexError or a C status."""
    c, numpy, _ = pair
    one, many = np.zeros(4), np.zeros((3, 4))
    z = np.tile([0.0, 0.0, 1.0], (2, 1))
    calls = {"leg_fk": lambda b: b.leg_fk(leg, one), "leg_fk ": lambda b: b.leg_fk(leg, many),
             "leg_jacobian": lambda b: b.leg_jacobian(leg, one), "leg_ik": lambda b: b.leg_ik(leg, np.array([0.1, 0, 0.0]), 0.5),
             "contact_ik": lambda b: b.contact_ik(leg, np.eye(4), np.array([0.1, 0.0, -0.04]), 0.5, np.array([0, 0, 1.0])),
             "legs_approach": lambda b: b.legs_approach([0, leg], np.zeros((2, 4)), z),
             "stance_tangents": lambda b: b.stance_tangents([0, leg], np.zeros((2, 4)), z),
             "stance_legs": lambda b: b.stance_legs([0, leg], [0, 0], np.eye(4), np.zeros((2, 3)), [0.5, 0.5], z)}
    for name, call in calls.items():
        for backend in (c, numpy):
            with pytest.raises(ValidationError, match=rf"{name.strip()}: a leg index must be an integer in 0 … 7"):
                call(backend)
