"""Space and H-polytope behaviour against hand-computed answers."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from fmkernel.errors import InputError
from fmkernel.numbers import Mode
from fmkernel.polytope import HPolytope
from fmkernel.space import Space, Variable


def test_space_names_bounds_and_errors():
    s = Space.pose(bound="0.1").extend([Variable("tau_w", "-0.01", "0.01", kind="tolerance")])
    assert s.names == ("dx", "dy", "dz", "rx", "ry", "rz", "tau_w")
    assert s["tau_w"].upper == Fraction(1, 100)
    assert s.names_of_kind("tolerance") == ("tau_w",)
    lo, hi = s.bounds(Mode.EXACT)
    assert lo[0] == Fraction(-1, 10) and hi[6] == Fraction(1, 100)
    with pytest.raises(InputError, match="unknown variable 'nope'"):
        s.index("nope")
    with pytest.raises(InputError, match="appears twice"):
        Space((Variable("a"), Variable("a")))
    with pytest.raises(InputError, match="exceeds"):
        Variable("a", 1, 0)


def test_space_join_by_name():
    a = Space.from_names(["x", "y"])
    b = Space.from_names(["y", "z"])
    assert a.join(b).names == ("x", "y", "z")
    with pytest.raises(InputError, match="defined differently"):
        a.join(Space((Variable("y", 0, 1),)))


def _unit_square(space, mode):
    return HPolytope.from_rows(space, ub=[({"x": 1}, 1), ({"x": -1}, 0), ({"y": 1}, 1),
                                          ({"y": -1}, 0)], mode=mode,
                               labels_ub=["x<=1", "x>=0", "y<=1", "y>=0"])


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_membership_square(mode):
    s = Space.from_names(["x", "y"])
    sq = _unit_square(s, mode)
    assert sq.contains([0, 0]) and sq.contains({"x": 1, "y": "1/2"})
    assert not sq.contains([Fraction(11, 10), 0])
    assert not sq.contains([0, -1e-3])


def test_exact_membership_has_no_tolerance():
    s = Space.from_names(["x", "y"])
    sq = _unit_square(s, Mode.EXACT)
    assert not sq.contains([1 + Fraction(1, 10**30), 0])
    # Float mode accepts within its tolerance.
    assert _unit_square(s, Mode.FLOAT).contains([1 + 1e-12, 0])


def test_lift_and_intersect_by_name():
    s2 = Space.from_names(["x", "y"])
    sq = _unit_square(s2, Mode.EXACT)
    line = HPolytope.from_rows(Space.from_names(["z", "x"]), eq=[({"x": 1, "z": -1}, 0)],
                               mode=Mode.EXACT, labels_eq=["x=z"])
    both = sq.intersect(line)
    assert both.space.names == ("x", "y", "z")
    assert both.labels_eq == ("x=z",) and both.labels_ub[0] == "x<=1"
    assert both.contains([Fraction(1, 2), 0, Fraction(1, 2)])
    assert not both.contains([Fraction(1, 2), 0, Fraction(1, 3)])
    lifted = sq.lift(Space.from_names(["w", "y", "x"]))
    # column of x is now 2: the row x <= 1 reads (0, 0, 1)
    assert list(lifted.A_ub[0]) == [0, 0, 1]


def test_mode_conversion_round_trip_is_exact_for_binary_values():
    s = Space.from_names(["x"])
    p = HPolytope.build(s, A_ub=[[0.1]], b_ub=[0.3], mode=Mode.FLOAT)
    e = p.to_mode(Mode.EXACT)
    assert e.A_ub[0, 0] == Fraction(0.1)  # the binary value, not 1/10
    back = e.to_mode(Mode.FLOAT)
    assert back.A_ub[0, 0] == 0.1 and back.b_ub[0] == 0.3


def test_to_lp_carries_space_bounds():
    s = Space((Variable("x", -1, 2), Variable("y")))
    lp = HPolytope.whole(s, Mode.EXACT).to_lp({"y": 1})
    assert lp.lower == (Fraction(-1), None) and lp.upper == (Fraction(2), None)
    assert list(lp.c) == [0, 1]


def test_shape_errors():
    s = Space.from_names(["x", "y"])
    with pytest.raises(InputError):
        HPolytope.build(s, A_ub=[[1, 2, 3]], b_ub=[0])
    with pytest.raises(InputError):
        HPolytope.build(s, A_ub=[[1, 2]], b_ub=[0, 1])
    with pytest.raises(InputError):
        HPolytope.build(s, A_ub=np.array([[1.0, np.nan]]), b_ub=[0])
