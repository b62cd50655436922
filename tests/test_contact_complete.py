"""The complete contact IK (issue 15, section 3) against an independent enumeration.

The oracle below solves each stance leg's chain itself, from the DH rows of :mod:`spidersym.dh` and the
conventions (``docs/conventions.md``): the two yaws whose leg plane holds the target (facing, folded), the two
approach vectors in that plane with ``asin(-a . n) = beta`` (labelled out/in by ``cos(phi)`` in the facing plane),
the two knees of the planar femur-tibia pair (labelled up/down by the knee's side of the hip-ankle line). It
checks itself (its own DH product reaches the target; the joints a stance target was made from are among its
candidates) and uses nothing of the package's IK. The package (Python API, C backend, NumPy backend) must agree
with it candidate by candidate, pick the documented first choice and tell the truth when nothing reaches.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import requires_cc

from spidersym import JointLimitError, SpiderModel, UnreachableError
from spidersym.backends import CBackend, NumpyBackend, Status
from spidersym.dh import FREE_FLIGHT_TABLE
from spidersym.kinematics import Branch, Pitch, contact_ik, contact_ik_candidates

MODEL = SpiderModel.default()
#: Joint agreement with the oracle [rad] and the oracle's own round trip [m, rad].
TOL_Q = 1e-8
TOL_SELF = 1e-9
#: Targets this close to a degeneracy (two pitches or two knees coinciding, the edge of reach or of a joint
#: limit, the yaw axis) are left out of the exact comparison: there either answer is right.
EDGE = 1e-7


# ----------------------------------------------------------------------------------------- the oracle
def _wrap(x):
    return np.pi - np.mod(np.pi - x, 2 * np.pi)  # to (-pi, pi]


def _dh(theta, d, a, alpha):
    """Standard DH ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` for angles ``theta (N,)``: ``(N, 4, 4)``."""
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    A = np.zeros(theta.shape + (4, 4))
    A[..., 0, :] = np.stack([c, -s * ca, s * sa, a * c], -1)
    A[..., 1, :] = np.stack([s, c * ca, -c * sa, a * s], -1)
    A[..., 2, :] = [0.0, sa, ca, d]
    A[..., 3, 3] = 1.0
    return A


def oracle_fk(model, theta0, q):
    """``T_body_4 (N, 4, 4)`` from the DH rows of :data:`spidersym.dh.FREE_FLIGHT_TABLE`, ``theta0 (N,)``, ``q (N, 4)``."""
    lengths = dict(zip(("len_hip", "len_f", "len_t", "len_m"), model.lengths))
    angles = np.column_stack([theta0, q])
    T = np.broadcast_to(np.eye(4), theta0.shape + (4, 4))
    for i, row in enumerate(FREE_FLIGHT_TABLE):
        T = T @ _dh(angles[:, i], row.length("d", lengths), row.length("a", lengths), row.alpha)
    return T


def contact_rotation(n):
    """``R_world_7 (N, 3, 3)`` as the conventions define it: z7 = n, x7 = normalize(y_W x n) (else
    normalize(n x x_W)), y7 = z7 x x7."""
    x = np.cross([0.0, 1.0, 0.0], n)
    alt = np.cross(n, [1.0, 0.0, 0.0])
    small = np.linalg.norm(x, axis=-1) < 1e-9
    x = np.where(small[:, None], alt, x)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, np.cross(n, x), n], axis=-1)


def zyz(a, b, c):
    """``Rz(a) Ry(b) Rz(c)`` for arrays of angles: ``(..., 3, 3)``."""
    def rz(t):
        z, o = np.zeros_like(t), np.ones_like(t)
        return np.stack([np.stack([np.cos(t), -np.sin(t), z], -1), np.stack([np.sin(t), np.cos(t), z], -1), np.stack([z, z, o], -1)], -2)

    z, o = np.zeros_like(b), np.ones_like(b)
    ry = np.stack([np.stack([np.cos(b), z, np.sin(b)], -1), np.stack([z, o, z], -1), np.stack([-np.sin(b), z, np.cos(b)], -1)], -2)
    return rz(a) @ ry @ rz(c)


@dataclass
class Targets:
    """Contact-IK inputs, one row per target: leg index, body pose, contact point, approach angle, world normal."""

    leg: np.ndarray
    T: np.ndarray
    p: np.ndarray
    beta: np.ndarray
    n: np.ndarray
    q_true: np.ndarray | None = None  # the in-limit joints a stance target was made from (else NaN)

    def __len__(self) -> int:
        return len(self.leg)

    def take(self, idx):
        q = None if self.q_true is None else self.q_true[idx]
        return Targets(self.leg[idx], self.T[idx], self.p[idx], self.beta[idx], self.n[idx], q)


@dataclass
class Enumeration:
    """The oracle's eight candidates ``c = 4 * pitch + branch`` per target."""

    q: np.ndarray  # (N, 8, 4) [rad], wrapped
    reached: np.ndarray  # (N, 8)
    inside: np.ndarray  # (N, 8) reached and inside the joint limits
    R47: np.ndarray  # (N, 8, 3, 3) the contact frame in frame 4
    pitch_exists: np.ndarray  # (N,) some approach vector of the facing leg plane gives beta
    beta_bound: np.ndarray  # (N,) the largest |beta| that plane gives [rad]
    ankle: np.ndarray  # (N, 2) hip to P4 with the out / in approach vector [m]
    edge: np.ndarray  # (N,) near a degeneracy (see EDGE)

    def expected(self):
        """The documented choice per target: ``(candidate, status)``, candidate -1 where none reaches."""
        any_in, any_r = self.inside.any(1), self.reached.any(1)
        pick = np.where(any_in, np.argmax(self.inside, 1), np.where(any_r, np.argmax(self.reached, 1), -1))
        status = np.where(any_in, Status.OK, np.where(any_r, Status.LIMITS, Status.UNREACHABLE))
        return pick, status


def enumerate_candidates(model, t: Targets) -> Enumeration:
    """Every solution of the stance leg's chain, by planar geometry in the two leg planes through the target."""
    _, lf, lt, lm = model.lengths
    N = len(t)
    R, origin = t.T[:, :3, :3], t.T[:, :3, 3]
    pb = np.einsum("nji,nj->ni", R, t.p - origin)  # R^T (p - o)
    nb = np.einsum("nji,nj->ni", R, t.n)
    theta0 = np.asarray(model.mount_angles)[t.leg]
    d = pb - model.len_hip * np.column_stack([np.cos(theta0), np.sin(theta0), np.zeros(N)])
    yaw = np.arctan2(d[:, 1], d[:, 0])
    r = np.hypot(d[:, 0], d[:, 1])
    u = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(N)])  # facing radial direction x1
    # approach vectors a = cos(phi) u + sin(phi) z_B with a . n_b = -sin(beta): the normal's part in the plane
    A, B = np.einsum("ni,ni->n", u, nb), nb[:, 2]
    M = np.hypot(A, B)
    sb = np.sin(t.beta)
    pitch_exists = np.abs(sb) <= M
    edge = (np.abs(np.abs(sb) - M) < EDGE) | (r < EDGE)
    half = np.arccos(np.clip(-sb / np.maximum(M, 1e-300), -1.0, 1.0))
    edge |= pitch_exists & ((half < EDGE) | (np.pi - half < EDGE))
    phis = np.arctan2(B, A)[:, None] + np.stack([-half, half], 1)  # (N, 2) facing-plane pitches
    out_first = np.cos(phis[:, 0]) >= np.cos(phis[:, 1])
    phis = np.where(out_first[:, None], phis, phis[:, ::-1])
    q = np.zeros((N, 8, 4))
    reached = np.zeros((N, 8), bool)
    ankle = np.zeros((N, 2))
    for j in range(2):  # pitch out, in
        a = np.cos(phis[:, j, None]) * u + np.sin(phis[:, j, None]) * [0.0, 0.0, 1.0]
        for side, sign in enumerate((1.0, -1.0)):  # facing, folded
            us = sign * u
            phi_s = np.arctan2(a[:, 2], np.einsum("ni,ni->n", a, us))  # the pitch in this side's own plane
            ax, ay = sign * r - lm * np.cos(phi_s), d[:, 2] - lm * np.sin(phi_s)
            ankle[:, j] = np.hypot(ax, ay)
            c3 = (ax**2 + ay**2 - lf**2 - lt**2) / (2 * lf * lt)
            ok = pitch_exists & (np.abs(c3) <= 1.0)
            edge |= pitch_exists & ((np.abs(np.abs(c3) - 1.0) < EDGE) | (np.abs(ax) < EDGE))
            for t3 in (np.arccos(np.clip(c3, -1, 1)), -np.arccos(np.clip(c3, -1, 1))):
                t2 = np.arctan2(ay, ax) - np.arctan2(lt * np.sin(t3), lf + lt * np.cos(t3))
                knee_x, knee_y = lf * np.cos(t2), lf * np.sin(t2)
                up = (ax * knee_y - ay * knee_x) * np.where(ax >= 0, 1.0, -1.0) > 0  # knee above the hip-ankle line
                sol = np.column_stack([yaw + (0.0 if sign > 0 else np.pi) - theta0, t2, t3, phi_s - t2 - t3])
                for knee_down in (0, 1):
                    c = 4 * j + 2 * side + knee_down
                    mine = up if knee_down == 0 else ~up
                    q[mine, c] = _wrap(sol[mine])
                    reached[:, c] = ok
    margin = np.minimum(q - model.lower, model.upper - q).min(-1)
    inside = reached & (margin >= 0)
    edge |= (reached & (np.abs(margin) < EDGE)).any(1)
    Tb4 = oracle_fk(model, np.repeat(theta0, 8), q.reshape(-1, 4)).reshape(N, 8, 4, 4)
    Rb7 = np.einsum("nji,njk->nik", R, contact_rotation(t.n))
    R47 = np.einsum("ncji,njk->ncik", Tb4[..., :3, :3], Rb7)
    _self_check(Tb4, pb, nb, t.beta, reached, edge)
    beta_bound = np.arcsin(np.minimum(M, 1.0))
    return Enumeration(q, reached, inside, R47, pitch_exists, beta_bound, ankle, edge)


def _self_check(Tb4, pb, nb, beta, reached, edge):
    """Every candidate the oracle calls reached puts the foot on the target with the approach angle beta."""
    ok = reached & ~edge[:, None]
    foot_err = np.linalg.norm(Tb4[..., :3, 3] - pb[:, None], axis=-1)
    beta_err = np.abs(np.arcsin(np.clip(-np.einsum("nci,ni->nc", Tb4[..., :3, 0], nb), -1, 1)) - beta[:, None])
    assert foot_err[ok].max(initial=0) < TOL_SELF and beta_err[ok].max(initial=0) < TOL_SELF


# ----------------------------------------------------------------------------------------- the targets
def _rotations(rng, n, scale):
    """Random rotations (Rodrigues) of angle ~ |N(0, scale)| about random axes: ``(n, 3, 3)``."""
    w = rng.normal(size=(n, 3)) * scale
    th = np.linalg.norm(w, axis=1)[:, None, None]
    k = w / np.maximum(th[:, :, 0], 1e-300)
    K = np.zeros((n, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K -= np.swapaxes(K, 1, 2)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def _incline(sigma):
    """``(R_world_plane (n, 3, 3), normals (n, 3))`` of the inclines of slopes ``sigma``: Ry(-sigma)."""
    c, s, z, o = np.cos(sigma), np.sin(sigma), np.zeros_like(sigma), np.ones_like(sigma)
    Ry = np.stack([np.stack([c, z, -s], -1), np.stack([z, o, z], -1), np.stack([s, z, c], -1)], -2)
    return Ry, Ry[:, :, 2]


TILT = np.radians(8.0)


def stance_targets(model, rng, n, beta_range=None, tilt=TILT, pool=40):
    """In-limit stance poses: a body near the nominal stance over an incline (random slope, yaw about the normal,
    tilt and shift), random joints inside the limits; the contact point is that foot, beta its approach angle
    (kept where it lies in ``beta_range`` [rad])."""
    m = n * pool
    Ry, normal = _incline(rng.uniform(0, np.pi, m))
    yaw = rng.uniform(-np.pi, np.pi, m)
    cz, sz = np.cos(yaw), np.sin(yaw)
    Rz = np.zeros((m, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = cz, -sz, sz, cz, 1.0
    Rbody = _rotations(rng, m, tilt) @ Ry @ Rz
    T = np.zeros((m, 4, 4))
    T[:, :3, :3], T[:, 3, 3] = Rbody, 1.0
    T[:, :3, 3] = normal * model.nominal_height + rng.normal(size=(m, 3)) * 0.01
    leg = rng.integers(model.n_legs, size=m)
    q = rng.uniform(model.lower, model.upper, (m, 4))
    Tf = T @ oracle_fk(model, np.asarray(model.mount_angles)[leg], q)
    beta = np.arcsin(np.clip(-np.einsum("ni,ni->n", Tf[:, :3, 0], normal), -1, 1))
    keep = np.ones(m, bool) if beta_range is None else (beta >= beta_range[0]) & (beta <= beta_range[1])
    idx = np.flatnonzero(keep)[:n]
    assert len(idx) == n, "too few samples in the approach-angle window: raise pool"
    return Targets(leg[idx], T[idx], Tf[idx, :3, 3], beta[idx], normal[idx], q[idx])


def random_targets(model, rng, n):
    """Anything: random body poses, points in a box around the body, unit normals, beta in (-90, 90) deg."""
    T = np.zeros((n, 4, 4))
    T[:, :3, :3], T[:, 3, 3] = _rotations(rng, n, 2.0), 1.0
    T[:, :3, 3] = rng.normal(size=(n, 3)) * 0.02
    p = T[:, :3, 3] + rng.uniform(-0.25, 0.25, (n, 3))
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return Targets(rng.integers(model.n_legs, size=n), T, p, rng.uniform(-1.5, 1.5, n), normal)


def _join(*parts: Targets) -> Targets:
    cat = lambda name: np.concatenate([getattr(t, name) for t in parts])  # noqa: E731
    q = np.concatenate([t.q_true if t.q_true is not None else np.full((len(t), 4), np.nan) for t in parts])
    return Targets(cat("leg"), cat("T"), cat("p"), cat("beta"), cat("n"), q)


@pytest.fixture(scope="module")
def cases():
    """About 7000 targets and the oracle's enumeration of them."""
    rng = np.random.default_rng(15_2024)
    stance = stance_targets(MODEL, rng, 3000, np.radians([20.0, 40.0]))
    anyway = stance_targets(MODEL, rng, 1500, pool=1)  # the same stance poses at any approach angle
    reaimed = stance_targets(MODEL, rng, 1500, pool=1)
    reaimed.beta = rng.uniform(-np.radians(89), np.radians(89), len(reaimed))  # another beta: may leave the limits
    reaimed.q_true = None
    targets = _join(stance, anyway, reaimed, random_targets(MODEL, rng, 1500))
    return targets, enumerate_candidates(MODEL, targets), len(stance) + len(anyway)


@pytest.fixture(scope="module")
def numpy_model():
    """A default model whose backend is NumPy (chosen the public way, ``$SPIDERSYM_BACKEND``)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SPIDERSYM_BACKEND", "numpy")
        model = SpiderModel.default()
        assert isinstance(model.backend, NumpyBackend)
    return model


def angle_close(a, b, tol=TOL_Q):
    return np.abs(_wrap(a - b)) <= tol


# ----------------------------------------------------------------------------------------- the oracle is sound
def test_oracle_holds_the_joints_each_stance_target_was_made_from(cases):
    targets, enum, n_stance = cases
    assert n_stance > 4000 and len(targets) > 7000
    qt = targets.q_true[:n_stance]
    hit = angle_close(enum.q[:n_stance], qt[:, None, :]).all(-1) & enum.inside[:n_stance]
    clean = ~enum.edge[:n_stance]
    assert hit[clean].any(1).all()
    # the mix exercises every outcome: reached inside, only outside the limits, unreachable both ways
    pick, status = enum.expected()
    assert {Status.OK, Status.LIMITS, Status.UNREACHABLE} <= set(status.tolist())
    assert (pick >= 4).sum() > 20  # some targets are reached by the "in" pitch alone (today's bug)
    assert (~enum.pitch_exists).sum() > 50 and (enum.pitch_exists & ~enum.reached.any(1)).sum() > 50
    assert enum.edge.mean() < 0.01


def test_the_in_pitch_rescues_stance_poses_the_out_pitch_cannot_reach(cases):
    targets, enum, _ = cases
    stance = np.arange(3000)  # in-limit stance poses at 20-40 deg
    rescued = ~enum.inside[stance, :4].any(1) & enum.inside[stance, 4:].any(1)
    assert rescued.mean() > 0.01  # the issue measured 5.6 %; every one of them must be solved (below)


# ----------------------------------------------------------------------------------------- the backends
def _check_backend(backend, targets, enum):
    clean = ~enum.edge
    pick, status = enum.expected()
    for k in range(MODEL.n_legs):
        rows = np.flatnonzero((targets.leg == k) & clean)
        t = targets.take(rows)
        cand = backend.contact_ik_candidates(k, t.T, t.p, t.beta, t.n)
        np.testing.assert_array_equal(cand.valid, enum.reached[rows])
        np.testing.assert_array_equal(cand.inside, enum.inside[rows])
        r = enum.reached[rows]
        assert angle_close(cand.q[r], enum.q[rows][r]).all()
        np.testing.assert_allclose(zyz(*np.moveaxis(cand.spherical[r], -1, 0)), enum.R47[rows][r], atol=1e-9)
        out = backend.contact_ik(k, t.T, t.p, t.beta, t.n)
        np.testing.assert_array_equal(out.status, status[rows])
        found = pick[rows] >= 0
        np.testing.assert_array_equal(out.candidate[found], pick[rows][found])
        assert angle_close(out.q[found], enum.q[rows[found], pick[rows][found]]).all()


@requires_cc
def test_c_backend_matches_the_enumeration(cases):
    targets, enum, _ = cases
    _check_backend(CBackend(MODEL), targets, enum)


def test_numpy_backend_matches_the_enumeration(cases):
    targets, enum, _ = cases
    _check_backend(NumpyBackend(MODEL), targets, enum)


# ----------------------------------------------------------------------------------------- the Python API
def _check_api(model, targets, enum, rows):
    pick, status = enum.expected()
    for i in rows:
        if enum.edge[i]:
            continue
        args = (model, int(targets.leg[i]), targets.T[i], targets.p[i], float(targets.beta[i]), targets.n[i])
        sols = contact_ik_candidates(*args)
        assert [s.candidate for s in sols] == np.flatnonzero(enum.reached[i]).tolist()
        for s in sols:
            assert s.within_limits == enum.inside[i, s.candidate]
            assert s.candidate == 4 * s.pitch.index + s.branch.index
            assert angle_close(s.q, enum.q[i, s.candidate]).all()
        if pick[i] < 0:
            with pytest.raises(UnreachableError) as info:
                contact_ik(*args)
            _check_unreachable_message(str(info.value), info.value, model.leg_names[targets.leg[i]], enum, i)
            continue
        sol = contact_ik(*args)
        assert sol.candidate == pick[i] and sol.within_limits == (status[i] == Status.OK)
        assert angle_close(sol.q, enum.q[i, pick[i]]).all()
        assert sol.pitch is Pitch(pick[i] // 4) and sol.branch is Branch(pick[i] % 4)
        if status[i] == Status.LIMITS:
            with pytest.raises(JointLimitError, match="none inside the joint limits"):
                contact_ik(*args, within_limits=True)


def _check_unreachable_message(text, exc, name, enum, i):
    """The reason given is the true one: no pitch gives beta (and the bound quoted is right), or both pitches put
    the ankle outside the annulus (and the distances quoted are right)."""
    assert text.startswith(f"leg {name}:") and exc.leg == name and exc.distance > 0
    if not enum.pitch_exists[i]:
        bound = re.search(r"\|beta\| must be <= (\S+) deg", text)
        assert bound and float(bound.group(1)) == pytest.approx(np.degrees(enum.beta_bound[i]), rel=1e-3, abs=1e-3)
        return
    radii = re.search(r"the ankle P4 would be (\S+) or (\S+) m from the hip", text)
    assert radii, text
    np.testing.assert_allclose([float(radii.group(1)), float(radii.group(2))], enum.ankle[i], rtol=1e-5)
    lo, hi = MODEL.reach
    assert all(r > hi or r < lo for r in enum.ankle[i])


@requires_cc
def test_python_api_matches_the_enumeration(cases):
    targets, enum, _ = cases
    _check_api(MODEL, targets, enum, range(0, len(targets), 3))


def test_python_api_on_numpy_matches_the_enumeration(cases, numpy_model):
    targets, enum, _ = cases
    _check_api(numpy_model, targets, enum, range(1, len(targets), 41))


def test_restricted_pitch_and_branch_take_the_first_allowed(cases):
    targets, enum, _ = cases
    checked = 0
    for i in np.flatnonzero(enum.reached[:, 0] & enum.reached[:, 4] & ~enum.edge)[:60]:
        args = (MODEL, int(targets.leg[i]), targets.T[i], targets.p[i], float(targets.beta[i]), targets.n[i])
        for pitch in Pitch:
            allowed = np.arange(4 * pitch.index, 4 * pitch.index + 4)
            inside = allowed[enum.inside[i, allowed]]
            want = inside[0] if len(inside) else allowed[0]
            assert contact_ik(*args, pitch=pitch).candidate == want
        for branch in Branch:
            allowed = np.array([branch.index, 4 + branch.index])
            inside = allowed[enum.inside[i, allowed]]
            want = inside[0] if len(inside) else allowed[0]
            assert contact_ik(*args, branch=branch).candidate == want
        checked += 1
    assert checked == 60


# ----------------------------------------------------------------------------------------- the examples
def _nominal_floor_stance(model):
    """The body level at the nominal height, every foot at its nominal position on the floor."""
    T = np.eye(4)
    T[2, 3] = model.nominal_height
    feet = np.array([(T @ oracle_fk(model, np.array([model.mount_angles[k]]), model.nominal[None])[0])[:3, 3] for k in range(8)])
    return T, feet


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_beta_minus_30_is_flagged_outside_theta4s_limit(numpy_model, backend):
    model = MODEL if backend == "c" else numpy_model
    T, feet = _nominal_floor_stance(model)
    beta = np.radians(-30.0)
    targets = Targets(np.array([6]), T[None], feet[6][None], np.array([beta]), np.array([[0.0, 0.0, 1.0]]))
    enum = enumerate_candidates(model, targets)
    assert enum.reached[0].any() and not enum.inside[0].any()  # reachable, but only outside the limits
    sol = model.contact_ik("R2", T, feet[6], beta)
    assert not sol.within_limits and sol.candidate == int(np.argmax(enum.reached[0]))
    assert np.degrees(sol.q[3]) == pytest.approx(np.degrees(enum.q[0, sol.candidate, 3]), abs=1e-6)
    assert sol.q[3] > model.upper[3]  # theta4 = 87 deg against its 30 deg limit
    assert np.degrees(sol.q[3]) == pytest.approx(87.0, abs=1.0)
    with pytest.raises(JointLimitError, match="leg R2: .* none inside the joint limits"):
        model.contact_ik("R2", T, feet[6], beta, within_limits=True)


# ----------------------------------------------------------------------------------------- theta5 and beta
def test_theta5_is_beta_plus_90(rng):
    """The paper's theta5 = beta + 90 deg: for a body parallel to the substrate (z_B = n, every leg plane holds n)
    theta6 = 90 deg and the documented first choice (pitch out, facing) has theta5 = beta + 90 deg; the folded
    branches or the in pitch alone turn frame 4 over (theta5 = -(beta + 90 deg)). In every pose
    ``cos(theta5) sin(theta6) = -sin(beta)`` (the normal's component along the approach vector)."""
    n_done = 0
    for _ in range(300):
        sigma = rng.uniform(0, np.pi)
        Ry, normal = _incline(np.array([sigma]))
        yaw = rng.uniform(-np.pi, np.pi)
        Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        T = np.eye(4)
        T[:3, :3] = Ry[0] @ Rz
        T[:3, 3] = normal[0] * MODEL.nominal_height + rng.normal(size=3) * 0.01
        k = int(rng.integers(8))
        q = rng.uniform(MODEL.lower, MODEL.upper)
        Tf = T @ oracle_fk(MODEL, np.array([MODEL.mount_angles[k]]), q[None])[0]
        beta = float(np.arcsin(-Tf[:3, 0] @ normal[0]))
        for sol in contact_ik_candidates(MODEL, k, T, Tf[:3, 3], beta, normal[0]):
            t5, t6, _ = sol.spherical
            assert np.degrees(t6) == pytest.approx(90.0, abs=1e-6)
            flipped = (sol.pitch is Pitch.IN) != (sol.branch.index >= 2)
            want = -(beta + np.pi / 2) if flipped else beta + np.pi / 2
            assert angle_close(t5, want, 1e-9), (sol.candidate, np.degrees(t5), np.degrees(beta))
            n_done += 1
    assert n_done > 300
    # any pose: the normal's component along the approach vector
    targets = random_targets(MODEL, rng, 400)
    for i in range(len(targets)):
        for sol in contact_ik_candidates(MODEL, int(targets.leg[i]), targets.T[i], targets.p[i], float(targets.beta[i]), targets.n[i]):
            t5, t6, _ = sol.spherical
            assert np.cos(t5) * np.sin(t6) == pytest.approx(-np.sin(targets.beta[i]), abs=1e-9)


# ----------------------------------------------------------------------------------------- the one-call paths
def _plain_inputs():
    """Float64 arrays as a user holds them (the one-call fast paths take these unconverted)."""
    T, feet = _nominal_floor_stance(MODEL)
    q = np.array(MODEL.nominal)
    return q, feet[0].copy(), T, MODEL.leg_fk(0, q)[:3, 3].copy()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda q, p, T, pb: MODEL.leg_fk(0, np.array([0.0, np.nan, 0.0, 0.0])), r"q must be finite; entry \(1,\) is nan"),
        (lambda q, p, T, pb: MODEL.leg_jacobian(0, np.array([np.inf, 0.0, 0.0, 0.0])), r"q must be finite; entry \(0,\) is inf"),
        (lambda q, p, T, pb: MODEL.leg_fk(0, np.zeros(3)), r"q must have shape \(4,\) or \(\.\.\., 4\)"),
        (lambda q, p, T, pb: MODEL.leg_ik(0, pb + [np.nan, 0, 0], -0.5), r"p_body must be finite; entry \(0,\) is nan"),
        (lambda q, p, T, pb: MODEL.leg_ik(0, pb, float("inf")), "phi must be finite"),
        (lambda q, p, T, pb: MODEL.leg_ik(0, pb[:2].copy(), -0.5), r"p_body must have shape \(3,\)"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T, p, float("nan")), "beta must be finite"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T, p + [0, np.inf, 0], 0.5), r"p_world must be finite; entry \(1,\) is inf"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T, p, 0.5, np.array([0.0, 0.0, 1.5])), "normal must be a unit vector .* norm 1.5"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T * np.array([1, 2, 1, 1.0]), p, 0.5), r"T_world_body\[:3, :3\] must be a rotation"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T + np.eye(4)[3] * 0.5, p, 0.5), r"last row \(0, 0, 0, 1\)"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T, p[:2].copy(), 0.5), r"p_world must have shape \(3,\)"),
        (lambda q, p, T, pb: MODEL.contact_ik(0, T[:3, :3].copy(), p, 0.5), "4x4 transform"),
    ],
)
def test_one_call_paths_check_plain_arrays_as_before(call, message):
    from spidersym import ValidationError

    with pytest.raises(ValidationError, match=message):
        call(*_plain_inputs())


def test_one_call_paths_bad_legs():
    from spidersym import UnknownLegError

    q, p, T, pb = _plain_inputs()
    for leg, message in ((8, "out of range 0..7"), (-1, "out of range 0..7"), (True, "a leg is an index"), ("X9", "unknown leg")):
        for call, args in ((MODEL.leg_fk, (q,)), (MODEL.leg_ik, (pb, -0.5)), (MODEL.contact_ik, (T, p, 0.5))):
            with pytest.raises(UnknownLegError, match=message):
                call(leg, *args)


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_one_call_paths_agree_with_the_batch_paths_on_any_layout(numpy_model, backend, rng):
    """Non-contiguous views, other dtypes, lists and NumPy scalars give the one-item answer of the batch path."""
    model = MODEL if backend == "c" else numpy_model
    targets = stance_targets(model, rng, 40, pool=1)
    for i in range(len(targets)):
        k, q = int(targets.leg[i]), targets.q_true[i]
        wide = np.zeros((4, 3))
        wide[:, 1] = q  # a strided view
        T_batch = model.leg_fk(k, q[None])[0]
        np.testing.assert_allclose(model.leg_fk(k, q), T_batch, atol=0, rtol=0)
        np.testing.assert_allclose(model.leg_fk(k, wide[:, 1]), T_batch, atol=0, rtol=0)
        np.testing.assert_allclose(model.leg_fk(model.leg_names[k].lower(), q.tolist()), T_batch, atol=0, rtol=0)
        np.testing.assert_allclose(model.leg_jacobian(k, q), model.leg_jacobian(k, q[None])[0], atol=0, rtol=0)
        p_body, a = T_batch[:3, 3], T_batch[:3, 0]
        d = p_body[:2] - MODEL.len_hip * np.array([np.cos(MODEL.mount_angles[k]), np.sin(MODEL.mount_angles[k])])
        phi = float(np.arctan2(a[2], a[:2] @ d / np.linalg.norm(d)))  # the pitch in the leg plane facing the target
        q_batch, valid = model.leg_ik_branches(k, p_body[None], np.array([phi]))
        assert valid.all()
        for sols in (model.leg_ik(k, p_body, phi), model.leg_ik(k, p_body.tolist(), np.float64(phi))):
            np.testing.assert_allclose(sols, q_batch[0], atol=0, rtol=0)
        T, p, beta, n = targets.T[i], targets.p[i], float(targets.beta[i]), targets.n[i]
        sol = model.contact_ik(k, T, p, beta, n)
        batch = model.backend.contact_ik(k, T[None], p[None], np.array([beta]), n[None])
        assert sol.candidate == int(batch.candidate[0]) and sol.within_limits == (int(batch.status[0]) == Status.OK)
        np.testing.assert_allclose(sol.q, batch.q[0], atol=1e-14, rtol=0)  # (NumPy: the normal renormalised first)
        np.testing.assert_allclose(sol.spherical, batch.spherical[0], atol=1e-14, rtol=0)
        assert angle_close(sol.phi, np.pi - sol.q[1:].sum() if sol.branch.index >= 2 else sol.q[1:].sum(), 1e-12)
        Tf = np.asfortranarray(T)
        for other in (model.contact_ik(k, Tf, p.tolist(), np.float64(beta), tuple(n)), model.contact_ik(k, T, p, beta, n * (1 + 1e-7))):
            assert other.candidate == sol.candidate
            np.testing.assert_allclose(other.q, sol.q, atol=1e-12)
