"""PNT (paper §6): target poses from virtual constraints, ray shooting, one value type."""

from __future__ import annotations

from fractions import Fraction as Fr

import numpy as np
import pytest

from fmkernel.errors import InputError
from fmkernel.numbers import Mode
from fmkernel.pnt import (
    PNT,
    first_contact,
    pnt_from_rays,
    pnt_from_targets,
    pnt_from_virtual_constraints,
    ray_shoot,
    target_pose,
)
from fmkernel.polytope import HPolytope
from fmkernel.space import Space, Variable

PLANAR = Space.pose(planar=True).extend([Variable("tau", "-1/100", "1/100", kind="tolerance")])


def planar_contacts(mode: Mode) -> dict[str, HPolytope]:
    # A: a vertex at offset (1, 0) on the floor: dz + dtheta·1 − tau = 0, vertex in |dx| <= 1
    A = HPolytope.from_rows(PLANAR, eq=[({"dz": 1, "dtheta": 1, "tau": -1}, 0)],
                            ub=[({"dx": 1}, 1), ({"dx": -1}, 1)], mode=mode,
                            labels_ub=["A: dx <= 1", "A: dx >= -1"])
    # B: a side wall: dx − dtheta·2 = 0
    B = HPolytope.from_rows(PLANAR, eq=[({"dx": 1, "dtheta": -2}, 0)],
                            ub=[({"dz": 1}, 5)], mode=mode, labels_ub=["B: dz <= 5"])
    return {"A": A, "B": B}


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_target_pose_from_virtual_constraints(mode: Mode) -> None:
    """State {A} (rank 1): 2 virtual constraints dx = 1/2, dtheta = 1/10 pin the pose;
    by hand dz = −dtheta = −1/10."""
    C = planar_contacts(mode)
    x = target_pose(PLANAR, C, ["A"], [({"dx": 1}, "1/2"), ({"dtheta": 1}, "1/10")], mode=mode)
    expected = [Fr(1, 2), Fr(-1, 10), Fr(1, 10)]
    if mode is Mode.EXACT:
        assert list(x) == expected
    else:
        assert np.allclose(x, [float(q) for q in expected], atol=1e-12)
    # state {A, B} (rank 2): one more constraint; dx − 2 dθ = 0, dz + dθ = 0, dθ = 1/4
    y = target_pose(PLANAR, C, ["A", "B"], [([0, 0, 1], "1/4")], mode=mode)
    assert [float(q) for q in y] == pytest.approx([0.5, -0.25, 0.25])


def test_target_pose_errors() -> None:
    C = planar_contacts(Mode.EXACT)
    with pytest.raises(InputError, match="2 virtual constraints"):
        target_pose(PLANAR, C, ["A"], [({"dx": 1}, 0)], mode=Mode.EXACT)
    with pytest.raises(InputError, match="virtual constraint 1 is dependent"):
        # dz + dθ is the contact's own normal: dependent
        target_pose(PLANAR, C, ["A"], [({"dx": 1}, 0), ({"dz": 1, "dtheta": 1}, 3)],
                    mode=Mode.EXACT)
    with pytest.raises(InputError, match=r"outside contact A.*A: dx <= 1"):
        target_pose(PLANAR, C, ["A"], [({"dx": 1}, 2), ({"dtheta": 1}, 0)], mode=Mode.EXACT)
    region = HPolytope.from_rows(PLANAR, ub=[({"dtheta": 1}, "1/20")], mode=Mode.EXACT,
                                 labels_ub=["cell: dtheta <= 1/20"])
    with pytest.raises(InputError, match=r"outside the region.*cell"):
        target_pose(PLANAR, C, ["A"], [({"dx": 1}, 0), ({"dtheta": 1}, "1/10")],
                    region=region, mode=Mode.EXACT)
    with pytest.raises(InputError, match="non-pose variable"):
        target_pose(PLANAR, C, ["A"], [({"tau": 1}, 0), ({"dtheta": 1}, 0)], mode=Mode.EXACT)


def test_pnt_from_virtual_constraints() -> None:
    C = planar_contacts(Mode.EXACT)
    pnt = pnt_from_virtual_constraints(
        PLANAR, C, [(), ("A",), ("A", "B")],
        [[([1, 0, 0], 0), ([0, 1, 0], 1), ([0, 0, 1], 0)],
         [({"dx": 1}, "1/2"), ({"dtheta": 1}, "1/10")],
         [([0, 0, 1], "1/4")]], mode=Mode.EXACT)
    assert isinstance(pnt, PNT) and pnt.source == "virtual constraints"
    assert pnt.new_contacts == ("A", "B")
    assert list(pnt.velocities[0]) == [Fr(1, 2), Fr(-11, 10), Fr(1, 10)]   # dX_1 − dX_0
    assert list(pnt.target_points()[2]) == [Fr(1, 2), Fr(-1, 4), Fr(1, 4), 0]


XZ = Space((Variable("x", kind="pose"), Variable("z", kind="pose")))


def xz_contacts(mode: Mode) -> dict[str, HPolytope]:
    floor = HPolytope.from_rows(XZ, eq=[({"z": 1}, 0)], ub=[({"x": 1}, 5), ({"x": -1}, 5)],
                                mode=mode)
    wall = HPolytope.from_rows(XZ, eq=[({"x": 1}, 2)], ub=[({"z": -1}, 0), ({"z": 1}, 10)],
                               mode=mode)
    return {"floor": floor, "wall": wall}


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_ray_shooting_by_hand(mode: Mode) -> None:
    """From (0, 3) along (1, −1): the wall x = 2 at s = 2 (z = 1), the floor at s = 3 (x = 3):
    the wall comes first.  Then down the wall along (0, −1): the floor at s = 1."""
    C = xz_contacts(mode)
    x0 = np.array([Fr(0), Fr(3)], dtype=object) if mode is Mode.EXACT else np.array([0.0, 3.0])
    assert ray_shoot(C["wall"], x0, np.array([1, -1])) == (2, 2)
    assert ray_shoot(C["floor"], x0, np.array([1, -1])) == (3, 3)
    assert ray_shoot(C["floor"], x0, np.array([1, 1])) is None
    s, labs = first_contact(C, x0, np.array([1, -1]))
    assert (s, labs) == (2, ("wall",))
    pnt = pnt_from_rays(XZ, C, [0, 3], [[1, -1], [0, -1]], mode=mode)
    assert pnt.states == ((), ("wall",), ("wall", "floor"))
    assert [list(t) for t in pnt.targets] == [[0, 3], [2, 1], [2, 0]]
    assert list(pnt.steps) == [2, 1]
    if mode is Mode.EXACT:
        assert all(isinstance(q, Fr) for t in pnt.targets for q in t)
    # the same PNT from its target poses: v_i = dX_{i+1} − dX_i = s_i · velocity_i
    again = pnt_from_targets(XZ, pnt.states, pnt.targets, mode=mode)
    assert again.new_contacts == pnt.new_contacts
    for a, b, s in zip(again.velocities, pnt.velocities, pnt.steps, strict=True):
        assert list(a) == [q * s for q in b]


def test_ray_shooting_interval_of_a_box() -> None:
    box = HPolytope.from_rows(XZ, ub=[({"x": 1}, 1), ({"x": -1}, 1), ({"z": 1}, 1),
                                      ({"z": -1}, 1)], mode=Mode.EXACT)
    lo, hi = ray_shoot(box, np.array([Fr(-3), Fr(0)], dtype=object),
                       np.array([Fr(1), Fr(1, 4)], dtype=object))
    assert (lo, hi) == (2, 4)        # x ∈ [-1, 1] for s ∈ [2, 4]; z = s/4 ∈ [1/2, 1]


def test_ray_shooting_errors() -> None:
    C = xz_contacts(Mode.EXACT)
    with pytest.raises(InputError, match="same time"):        # aims at the corner (2, 0)
        pnt_from_rays(XZ, C, [0, 3], [[2, -3]], mode=Mode.EXACT)
    with pytest.raises(InputError, match="leaves the C-surface"):
        pnt_from_rays(XZ, C, [0, 3], [[1, -1], [-1, -1]], mode=Mode.EXACT)
    with pytest.raises(InputError, match="reaches no new primitive contact"):
        pnt_from_rays(XZ, C, [0, 3], [[-1, 1]], mode=Mode.EXACT)
    with pytest.raises(InputError, match="exactly one contact"):
        pnt_from_targets(XZ, [(), ("wall", "floor")], [[0, 3], [2, 0]])
