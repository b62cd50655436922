"""A leg's workspace slice against the planar two-link reach, computed here from the lengths alone."""

import math

import numpy as np
import pytest

from spidersym import SpiderModel, ValidationError
from spidersym.reach import workspace_slice

MODEL = SpiderModel.default()


@pytest.mark.parametrize("phi_deg", [-30.0, 0.0, 45.0])
def test_the_slice_is_the_two_link_annulus_of_the_ankle(phi_deg):
    """With the metatarsus pitched at phi, the foot at (r, z) of the mount plane puts the ankle (P4) at
    (r, z) - len_m (cos phi, sin phi); femur and tibia reach it where its distance from the hip is in
    [|len_f - len_t|, len_f + len_t]. Cells a grid step from that boundary are left out (rounding)."""
    phi = math.radians(phi_deg)
    ws = workspace_slice(MODEL, "L2", phi, resolution=121)
    rr, zz = np.meshgrid(ws.radial, ws.height)
    # the hip at (len_hip, 0); a foot behind the hip is reached by the folded plane (theta1 = pi, the pitch
    # measured from the other side: pi - phi), whose metatarsus points the same way (cos phi, sin phi)
    d = np.hypot(rr - MODEL.len_hip - MODEL.len_m * math.cos(phi), zz - MODEL.len_m * math.sin(phi))
    lo, hi = abs(MODEL.len_f - MODEL.len_t), MODEL.len_f + MODEL.len_t
    step = float(ws.radial[1] - ws.radial[0])
    sure_in = (d > lo + step) & (d < hi - step)
    sure_out = (d < lo - step) | (d > hi + step)
    assert ws.reachable[sure_in].all() and not ws.reachable[sure_out].any()
    assert not (ws.within_limits & ~ws.reachable).any()  # inside the limits only where reached at all
    assert 0 < ws.within_limits.sum() < ws.reachable.sum()


def test_every_cell_inside_the_limits_is_solved_by_the_ik_there():
    ws = workspace_slice(MODEL, 0, math.radians(-30), resolution=41)
    t0 = MODEL.mount_angles[0]
    for iz, ir in zip(*np.nonzero(ws.within_limits)):
        r, z = ws.radial[ir], ws.height[iz]
        p = np.array([r * math.cos(t0), r * math.sin(t0), z])
        q = MODEL.leg_ik(0, p, phi=math.radians(-30) if r >= MODEL.len_hip else math.pi + math.radians(30),
                         within_limits=True)
        np.testing.assert_allclose(MODEL.leg_fk(0, q[0])[:3, 3], p, atol=1e-12)


def test_bad_resolution():
    with pytest.raises(ValidationError, match="resolution must be an integer >= 2"):
        workspace_slice(MODEL, 0, 0.0, resolution=1)
