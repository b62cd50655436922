import numpy as np
import sympy as sp

from spidersym import symbolic
from spidersym.dh import CONTACT_TABLE, FREE_FLIGHT_TABLE
from spidersym.symbolic import LENGTHS, THETA


def _R(axis, angle):
    c, s = sp.cos(angle), sp.sin(angle)
    if axis == "z":
        return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_tables_are_the_papers():
    # Tables II and III of the paper, cell by cell, as data and as the SymPy rows derived from them
    assert [r.label for r in FREE_FLIGHT_TABLE] == ["B -> 0", "0 -> 1", "1 -> 2", "2 -> 3", "3 -> 4"]
    assert all(r.d == 0 for r in FREE_FLIGHT_TABLE + CONTACT_TABLE)
    assert [r.alpha for r in FREE_FLIGHT_TABLE] == [0, np.pi / 2, 0, 0, 0]
    assert [r.alpha for r in CONTACT_TABLE] == [-np.pi / 2, np.pi / 2, 0]
    assert [r.a for r in FREE_FLIGHT_TABLE] == ["len_hip", 0, "len_f", "len_t", "len_m"]
    rows = [symbolic.row_symbols(r) for r in FREE_FLIGHT_TABLE + CONTACT_TABLE]
    assert [r[0] for r in rows] == list(THETA)
    assert [r[3] for r in rows] == [0, sp.pi / 2, 0, 0, 0, -sp.pi / 2, sp.pi / 2, 0]
    assert [r[2] for r in rows[:5]] == [LENGTHS[0], 0, LENGTHS[1], LENGTHS[2], LENGTHS[3]]


def test_fixed_part_of_a_row_is_its_matrix_without_the_joint():
    lengths = dict(zip(("len_hip", "len_f", "len_t", "len_m"), (0.05, 0.06, 0.07, 0.08)))
    subs = dict(zip(LENGTHS, lengths.values()))
    for row in FREE_FLIGHT_TABLE + CONTACT_TABLE:
        theta = symbolic.row_symbols(row)[0]
        M = symbolic.dh_matrix(row).subs({theta: 0, **subs})
        np.testing.assert_allclose(np.array(M, dtype=float), np.array(row.fixed_part(lengths)), atol=1e-15)


def test_spherical_joint_is_zyz():
    T = symbolic.spherical_transform()
    expected = _R("z", THETA[5]) * _R("y", THETA[6]) * _R("z", THETA[7])
    assert sp.simplify(T[:3, :3] - expected) == sp.zeros(3, 3)
    assert T[:3, 3] == sp.zeros(3, 1)


def test_simplified_chain_equals_raw_product():
    raw = sp.eye(4)
    for row in FREE_FLIGHT_TABLE:
        raw = raw * symbolic.dh_matrix(row)
    simplified = symbolic.leg_transform()
    rng = np.random.default_rng(7)
    for _ in range(5):
        subs = dict(zip(THETA[:5], rng.uniform(-3, 3, 5))) | dict(zip(LENGTHS, rng.uniform(0.01, 0.1, 4)))
        diff = (raw - simplified).evalf(subs=subs)
        assert max(abs(float(x)) for x in diff) < 1e-13


def test_metatarsus_pitch_in_closed_form():
    # the approach vector's z component is sin(theta2 + theta3 + theta4): phi is not theta1+theta2+theta3
    a = symbolic.approach_vector()
    assert sp.simplify(a[2] - sp.sin(THETA[2] + THETA[3] + THETA[4])) == 0


def test_jacobian_shapes_and_latex():
    J = symbolic.position_jacobian()
    assert J.shape == (3, 4)
    assert J[2, 0] == 0  # the yaw joint does not move the foot vertically
    text = symbolic.latex(symbolic.foot_position())
    assert "len_{f}" in text or "len_f" in text
    assert text.startswith(r"\left[")
