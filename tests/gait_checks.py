"""Checks of a simulated walk, tick by tick, written independently of the package's own helpers."""

import math

import numpy as np
import pytest

from spidersym.gait import Phase


def contact_runs(contact):
    """Runs of True in a mask, found independently of the package's helper."""
    runs, start = [], None
    for i, c in enumerate(contact):
        if c and start is None:
            start = i
        if not c and start is not None:
            runs.append((start, i - 1))
            start = None
    return runs + ([(start, len(contact) - 1)] if start is not None else [])


def check_kinematics(traj):
    """Every tick: stance feet fixed, feet = FK, limits, feet on the surface, window, lift-off past 70 deg."""
    model = traj.model
    for k in range(model.n_legs):
        for i, j in contact_runs(traj.contact[:, k]):
            seg = traj.foot[i : j + 1, k]
            assert np.max(np.linalg.norm(seg - seg[0], axis=1)) <= 1e-9
    for i in range(len(traj.t)):
        T = traj.T_world_body[i]
        for k in range(model.n_legs):
            np.testing.assert_allclose((T @ model.leg_fk(k, traj.q[i, k]))[:3, 3], traj.foot[i, k], atol=1e-12)
    assert model.within_limits(traj.q).all()
    d = np.asarray(traj.surface.signed_distance(traj.foot.reshape(-1, 3))).reshape(traj.contact.shape)
    assert np.all(np.abs(d[traj.contact]) < 1e-9) and np.all(d > -1e-9)  # swing feet never go through the surface
    on = (traj.phase == Phase.PRELOAD.code) | (traj.phase == Phase.DRAG.code)
    assert np.all(np.abs(d[on]) < 1e-9)  # a preloading or dragging foot is on its surface, not yet supporting
    assert not (traj.contact & on).any()
    # each foot's approach angle is measured against its own surface's normal there
    feet_n = np.asarray(traj.surface.normal_at(traj.foot[traj.contact]))
    np.testing.assert_allclose(traj.normal[traj.contact], feet_n, atol=1e-9)
    support = traj.phase == Phase.SUPPORT.code
    beta = np.degrees(traj.approach[support])
    assert beta.min() >= 25 - 1e-9 and beta.max() <= 35 + 1e-9
    for k in range(model.n_legs):
        det = traj.phase[:, k] == Phase.DETACH.code
        for i in np.flatnonzero(det[:-1] & ~det[1:]):  # the last tick before lift-off
            assert np.degrees(traj.approach[i, k]) > 70


def check_contact_sets(traj):
    sched = traj.plan.schedule
    n = traj.model.n_legs
    expected = {frozenset(range(n))} | {frozenset(set(range(n)) - set(s)) for s in sched.slots}
    seen = {frozenset(np.flatnonzero(row)) for row in traj.contact}
    assert seen <= expected and len(seen) == len(expected)


def check_statics(traj):
    """Every tick's forces balance gravity's force and moment about the centre of mass; the load factor is the
    inverse of the largest utilisation; swing feet carry nothing."""
    weight = traj.model.mass * np.array([0.0, 0.0, -9.81])
    for i in range(len(traj.t)):
        f = traj.force[i]
        assert np.abs(f.sum(axis=0) + weight).max() < 1e-9
        moment = np.cross(traj.foot[i] - traj.com[i], f).sum(axis=0)
        assert np.abs(moment).max() < 1e-9
        assert np.all(f[~traj.contact[i]] == 0.0)
        u = traj.utilisation[i].max()
        if math.isfinite(traj.load_factor[i]):
            assert traj.load_factor[i] == pytest.approx(1.0 / u, rel=1e-9)
