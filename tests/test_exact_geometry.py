"""Rational unit vectors (inverse stereographic projection) and exact reading of coordinates."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from fmkernel.errors import InputError
from fmkernel.exact_geometry import (
    exact_from_float,
    inverse_stereographic,
    rational_sqrt,
    rational_unit_vector,
)


def test_inverse_stereographic_lands_on_the_sphere_exactly():
    # hand example: y = (1/2,) from the pole -e_1 in 2-D: s = 1/4 -> (2y/(1+s), (1-s)/(1+s))
    assert inverse_stereographic([Fraction(1, 2)], 1, 1) == (Fraction(4, 5), Fraction(3, 5))
    rng = np.random.default_rng(3)
    for _ in range(100):
        y = [Fraction(int(rng.integers(-99, 99)), int(rng.integers(1, 99))) for _ in range(2)]
        for axis in range(3):
            n = inverse_stereographic(y, axis, int(rng.choice([-1, 1])))
            assert sum(c * c for c in n) == 1


@pytest.mark.parametrize("dim", [2, 3])
def test_rational_unit_vector_is_unit_and_close(dim):
    rng = np.random.default_rng(dim)
    for _ in range(200):
        d = rng.normal(size=dim)
        n, change = rational_unit_vector(d, tol=1e-12)
        assert all(isinstance(c, Fraction) for c in n)
        assert sum(c * c for c in n) == 1
        f = np.array([float(c) for c in n])
        u = d / np.linalg.norm(d)
        # the chord |f - u| equals the angle to first order
        assert np.linalg.norm(f - u) <= 1.5e-12
        assert change is not None and change.angle <= 1e-12
        assert np.allclose(f, u, atol=1e-12)


def test_rational_directions_are_kept_exactly():
    n, change = rational_unit_vector(["0.6", "0", "-0.8"])
    assert n == (Fraction(3, 5), 0, Fraction(-4, 5)) and change is None
    n, change = rational_unit_vector([0, 0, 7])
    assert n == (0, 0, 1) and change is None
    n, change = rational_unit_vector([1, 1, 0], what="block.F3 normal")
    assert change is not None and change.what == "block.F3 normal"
    assert "block.F3 normal" in change.describe()


def test_zero_vector_is_an_input_error():
    with pytest.raises(InputError, match="zero vector"):
        rational_unit_vector([0, 0, 0])


def test_exact_from_float_reads_the_decimal():
    assert exact_from_float(0.1) == Fraction(1, 10)
    # float round-off next to a small-denominator rational is read as that rational ...
    assert exact_from_float(0.1 + 0.2) == Fraction(3, 10)
    assert exact_from_float(1 / 3) == Fraction(1, 3)
    assert exact_from_float(0.9999999999999998) == 1
    # ... but a genuine decimal stays itself
    assert exact_from_float(0.123456789) == Fraction(123456789, 10**9)
    assert exact_from_float(1e-9) == Fraction(1, 10**9)
    assert exact_from_float(-1.25) == Fraction(-5, 4)
    with pytest.raises(InputError):
        exact_from_float(float("nan"))


def test_rational_sqrt():
    assert rational_sqrt(Fraction(25, 16)) == Fraction(5, 4)
    assert rational_sqrt(Fraction(3, 4)) is None
    assert rational_sqrt(Fraction(-1)) is None


# ------------------------------------------------------------------------------------------------
# N-gon prism peg in a matching hole: exact mode accepts what float mode accepts
# ------------------------------------------------------------------------------------------------

#: The 12-gon of ``benchmarks/lattice.py`` (rational points of the unit circle, as decimals).
RING_12 = [[1, 0], [0.8, 0.6], [0.6, 0.8], [0, 1], [-0.6, 0.8], [-0.8, 0.6], [-1, 0],
           [-0.8, -0.6], [-0.6, -0.8], [0, -1], [0.6, -0.8], [0.8, -0.6]]


def ring(sides: int) -> list[list[float]]:
    """A convex N-gon with 3-decimal coordinates (the 12-gon: :data:`RING_12`)."""
    if sides == 12:
        return RING_12
    t = [2 * np.pi * k / sides for k in range(sides)]
    return [[round(float(np.cos(a)), 3) + 0.0, round(float(np.sin(a)), 3) + 0.0] for a in t]


def prism_plan(sides: int, depth: float = 0.5) -> str:
    """The plan of ``benchmarks/lattice.py::prism_plan_text`` for any ring (written out here)."""
    r = ring(sides)
    outer = [[2 * a, 2 * b] for a, b in r]
    tol = "\n".join(
        f'[[tolerances]]\nname = "tau_{k}"\nbound = 0.01\n'
        f'displaces = [{{feature = "block.wall_{k}", offset = 1}}]\n'
        for k in (0, sides // 2))
    return f'''title = "{sides}-gon prism peg in a matching hole"
units = "mm"
reference_point = [0, 0, 0]
[parts.peg]
role = "moving"
generator = "prism"
polygon = {r}
height = 2
[parts.block]
role = "stationary"
generator = "prism_with_hole"
polygon = {outer}
hole = {r}
height = 1
z0 = -1
[trajectory]
poses = [{{translation = [0, 0, 1]}}, {{translation = [0, 0, {-depth}]}}]
[[critical_points]]
id = "inserted"
at = 1
[[clearances]]
features = "block.walls"
dc = 0.02
{tol}'''


def _floats(v):
    return np.array([float(c) for c in np.asarray(v, dtype=object).reshape(-1)])


def test_convex_pieces_keeps_exact_decimals_exact():
    # block.F6 of the 12-gon hole: the wall from (-0.8, -0.6) to (-0.6, -0.8), z in [-1, 0].
    # Projected (normal (1, 1, 0): drop x) it is the rectangle y in [-4/5, -3/5], z in [-1, 0]:
    # one convex piece, four real sides.  (A float tol=0.0 added to -4/5 gave the double
    # -0.8000000000000000444 and the slab test found no segment spanning the slab: no piece.)
    from fmkernel.contacts import convex_pieces

    F = Fraction
    L = np.array([[F(-4, 5), F(-3, 5), F(-1)], [F(-4, 5), F(-3, 5), F(0)],
                  [F(-3, 5), F(-4, 5), F(0)], [F(-3, 5), F(-4, 5), F(-1)]], dtype=object)
    for normal in ([F(1), F(1), F(0)], [F(3), F(4), F(0)], [F(4), F(3), F(0)]):
        pieces = convex_pieces([L], np.array(normal, dtype=object), tol=0.0)
        assert len(pieces) == 1
        sides = pieces[0]
        assert [sd.kind for sd in sides] == ["real"] * 4
        assert all(isinstance(c, Fraction) for sd in sides for c in sd.m)
        # every side plane contains its segment and faces the inside: the corner vertex
        # (-4/5, -3/5, -1/2) of the peg is on one side plane exactly, inside the other three
        V = np.array([F(-4, 5), F(-3, 5), F(-1, 2)], dtype=object)
        h = sorted(sum((a * b for a, b in zip(sd.point - V, sd.m, strict=True)), F(0))
                   for sd in sides)
        assert h[0] == 0 and h[1] > 0


@pytest.mark.parametrize("sides", [5, 7, 12, 16])
def test_prism_contacts_agree_float_and_exact(sides):
    """The same primitive contacts (feature pairs, pieces, extent labels) in both modes; every
    number agrees to within the reported normal change (plus float round-off)."""
    from fmkernel.numbers import Mode
    from fmkernel.plan import contacts_at, loads_plan

    plan = loads_plan(prism_plan(sides), source=f"<{sides}-gon prism>")
    fl = contacts_at(plan, "inserted", mode=Mode.FLOAT)
    ex = contacts_at(plan, "inserted", mode=Mode.EXACT)

    def key(c):
        return (c.type, c.moving, c.stationary, c.piece)

    assert [key(c) for c in fl] == [key(c) for c in ex]
    assert len(fl) >= 2 * sides  # at least the peg's bottom corners against the walls
    # every wall normal of the N-gon but the axis-aligned ones is irrational (a model change)
    changed = {m.what for c in ex for m in c.model_changes}
    assert any("normal" in w for w in changed)
    # Bounds.  A unit normal turned by theta moves by <= theta; lever arms and plane points are
    # at most R = 3 from the reference point, so a C-surface number moves by <= (1 + R) theta.
    # Displacements of vertices and edge lines solve the incident faces' normals (any face of
    # the part: theta is the largest change reported at the critical point); with adjacent
    # walls at angle alpha = 2 pi / N the solve amplifies a change by up to 1/sin(alpha), and
    # the extent rows (barrier planes through displaced edges) by (1 + 1/sin(alpha))^2.
    # Float round-off of the float-mode numbers adds a few ulps of the same scale.
    theta = max(m.angle for c in ex for m in c.model_changes) + 8 * 2.0**-52
    row_bound = (1 + 3) * theta
    ext_bound = row_bound * (1 + 1 / np.sin(2 * np.pi / sides)) ** 2
    for a, b in zip(fl, ex, strict=True):
        assert b.mode is Mode.EXACT
        assert all(isinstance(x, Fraction) for x in [*b.row, b.rhs, *b.extent_b])
        assert np.max(np.abs(_floats(b.row) - a.row)) <= row_bound, a.label
        assert abs(float(b.rhs) - a.rhs) <= row_bound, a.label
        assert sorted(a.extent_labels) == sorted(b.extent_labels), a.label
        rows_f = dict(zip(a.extent_labels, zip(a.extent_A, a.extent_b, strict=True),
                          strict=True))
        for lab, r, c in zip(b.extent_labels, b.extent_A, b.extent_b, strict=True):
            A0, b0 = rows_f[lab]
            assert np.max(np.abs(_floats(r) - A0)) <= ext_bound, lab
            assert abs(float(c) - b0) <= ext_bound, lab
