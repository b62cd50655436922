import csv
import itertools

import numpy as np
import pytest
import sympy as sp
from conftest import DATA

from spidersym import ValidationError, mobility
from spidersym.mobility import JointType


def paper_table():
    with open(DATA / "paper_table1.csv") as fh:
        rows = list(csv.reader(fh))
    return [int(g) for g in rows[0][1:]], [[int(c) for c in r] for r in rows[1:]]


def test_table_one_equals_the_paper_cell_by_cell():
    gs, rows = paper_table()
    table = mobility.mobility_table(range(3, 18), range(1, 9))
    assert list(table.g_values) == gs
    assert table.rows() == rows


def test_closed_form_is_derived_from_kutzbach():
    d, g = sp.symbols("d g", integer=True, nonnegative=True)
    expr = mobility.derive_system_mobility()
    assert sp.simplify(expr - (6 + g * (d - 6))) == 0
    # and numerically, by counting links and joints of the actual mechanism
    for dd, gg in itertools.product(range(0, 12), range(0, 9)):
        n_links = 2 + gg * (dd - 1)
        if n_links < 1:
            continue
        assert mobility.kutzbach(n_links, [1] * (gg * dd)) == mobility.system_mobility(dd, gg)


def test_paper_statements():
    d_contact = mobility.spider_leg_dof(contact=True)
    assert mobility.spider_leg_dof() == 14 and d_contact == 17
    assert mobility.system_mobility(d_contact, 8) == 94
    assert mobility.system_mobility(d_contact, 4) == 50
    assert mobility.robot_leg_dof() == 4 and mobility.robot_leg_dof(contact=True) == 7
    # d = 6 gives 6 whatever g; d > 6 grows with g; d < 6 shrinks
    assert {mobility.system_mobility(6, g) for g in range(9)} == {6}
    assert mobility.system_mobility(7, 5) > mobility.system_mobility(7, 4)
    assert mobility.system_mobility(5, 5) < mobility.system_mobility(5, 4)


def test_spider_leg_alternatives():
    dofs = [d for _, d in mobility.spider_leg_models()]
    assert len(dofs) == 8 and min(dofs) == 12 and max(dofs) == 15 and dofs.count(14) == 3
    with pytest.raises(ValidationError, match="femur-patella joint is modelled as hinge, not universal"):
        mobility.spider_leg_dof(model=(JointType.SPHERICAL, JointType.SADDLE) + (JointType.UNIVERSAL,) * 5)


def test_joint_types():
    assert [t.dof for t in JointType] == [1, 1, 2, 2, 3, 3]
    assert mobility.parse_joint("Ball_and_Socket") is JointType.BALL_AND_SOCKET
    with pytest.raises(ValidationError, match="unknown joint type 'prismatic'; valid types are revolute"):
        mobility.parse_joint("prismatic")


def test_kutzbach_textbook_cases():
    assert mobility.kutzbach(2, [JointType.REVOLUTE]) == 1
    assert mobility.kutzbach(4, [1, 1, 1, 1]) == -2  # a spatial four-bar of revolutes (over-constrained)
    assert mobility.kutzbach(1, []) == 0


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: mobility.system_mobility(7, -1), r"g \(legs in contact\) must be in 0..8, got -1"),
        (lambda: mobility.system_mobility(7, 9), "must be in 0..8, got 9"),
        (lambda: mobility.system_mobility(7, 7, n_legs=6), "must be in 0..6, got 7"),
        (lambda: mobility.system_mobility(-1, 2), r"d \(DOF per leg\) must be >= 0, got -1"),
        (lambda: mobility.system_mobility(7.5, 2), "must be an integer"),
        (lambda: mobility.kutzbach(3, [1, 7]), r"joint_dofs\[1\] must be in 0..6, got 7"),
        (lambda: mobility.kutzbach(3, [-1]), "0..6, got -1"),
        (lambda: mobility.kutzbach(0, []), "n_links must be >= 1"),
        (lambda: mobility.mobility_table([], [1]), "at least one"),
        (lambda: mobility.mobility_table([3], [33]), "0..32, got 33"),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValidationError, match=message):
        call()


def test_table_values_are_integers():
    t = mobility.mobility_table([7], [0, 8])
    assert t.values.dtype == np.int64 and t.values.tolist() == [[6, 14]]
