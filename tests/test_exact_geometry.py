"""Rational unit vectors (inverse stereographic projection) and exact reading of coordinates."""

from __future__ import annotations

import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import lattice as bench  # benchmarks/lattice.py: the prism plan text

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
    """The plan of ``benchmarks/lattice.py::prism_plan_text`` for any ring."""
    return bench.prism_plan_from_ring(ring(sides), depth)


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


def test_rational_unit_vector_is_canonical():
    # one model per direction: Newell vectors of one plane differ by the area, and the two
    # parts' faces of a peg-in-hole contact have opposite normals
    n, _ = rational_unit_vector([1, 1, 0])
    assert rational_unit_vector([Fraction(1, 5), Fraction(1, 5), 0])[0] == n
    assert rational_unit_vector([-3, -3, 0])[0] == tuple(-c for c in n)
    m, _ = rational_unit_vector([3, 1, 0])
    assert rational_unit_vector([Fraction(-3, 7), Fraction(-1, 7), 0])[0] == tuple(-c for c in m)


# Pell numbers: a/b = 1311738121/3166815962 is a convergent of sqrt(2) - 1 (b^2 - 2ab - a^2 = -1).
PELL_A, PELL_B = 1311738121, 3166815962


def test_twelve_gon_wall_by_hand():
    """block.F6 of the 12-gon hole, the wall from (-0.8, -0.6) to (-0.6, -0.8), z in [-1, 0].

    Its true normal (1, 1, 0)/sqrt 2 is irrational.  From the pole -e_x its stereographic
    coordinate is y = sqrt 2 - 1; the denominators 16, 256, ... of the approximations of y grow
    until the inverse image is within 1e-18 rad: at 16^8 the best approximation is the Pell
    convergent a/b (at 16^7 it is 93222358/225058681, 1.2e-17 rad away), so
    n = ((b^2 - a^2), 2ab, 0)/(a^2 + b^2), and since b^2 - a^2 = 2ab - 1,
    n_y - n_x = 1/(a^2 + b^2).  The plane is n·x = c with c the distance 1.4/sqrt 2 = 0.7 sqrt 2
    of the wall from the axis, negative (the normal points into the hole), truncated to
    64 bits: c = -floor(2^64 sqrt(0.98))/2^64.  Both peg corners on the wall lie in that plane
    exactly (the peg's wall is the same plane), so their vertex-face contacts have the
    clearance alone as the gap at X = 0: rhs = -dc = -1/50 (before the exact part model the
    plane through the first polygon vertex missed the corner (-0.6, -0.8) by
    0.2 (n_y - n_x): rhs = -1/50 + 1/(5 (a^2 + b^2)), a sliver).
    """
    import math

    from fmkernel.numbers import Mode
    from fmkernel.plan import contacts_at, loads_plan

    a, b = PELL_A, PELL_B
    assert b * b - 2 * a * b - a * a == -1
    s = a * a + b * b
    n = (Fraction(b * b - a * a, s), Fraction(2 * a * b, s), Fraction(0))
    assert sum(c * c for c in n) == 1 and n[1] - n[0] == Fraction(1, s)
    # within 1e-18 rad of (1, 1, 0)/sqrt 2 (the angle is about (n_y - n_x)/sqrt 2)
    assert 0 < (n[1] - n[0]) / math.sqrt(2) < 1e-18
    c = Fraction(-math.isqrt(98 * 2**128 // 100), 2**64)
    assert abs(float(c) + 0.7 * math.sqrt(2)) < 1e-15

    plan = loads_plan(prism_plan(12), source="<12-gon prism>")
    wall = [p for p in contacts_at(plan, "inserted", mode=Mode.EXACT)
            if p.stationary == "block.F6"]
    assert sorted(p.moving for p in wall) == ["peg.V2", "peg.V6"]
    for p in wall:
        face = p.features["stationary"]
        assert tuple(face["normal"]) == n
        assert sum((x * y for x, y in zip(n, face["point"], strict=True)), Fraction(0)) == c
        # the whole polygon lies in the plane, and so does the touching peg corner
        for P in face["polygon"]:
            assert sum((x * y for x, y in zip(n, P, strict=True)), Fraction(0)) == c
        V = p.features["moving"]["position"]
        assert sum((x * y for x, y in zip(n, V, strict=True)), Fraction(0)) == c
        near = (-0.8, -0.6, -0.5) if p.moving == "peg.V2" else (-0.6, -0.8, -0.5)
        # moved onto the three planes by ~ (angle 1e-18) x (arm 1) / sin 30 deg: the same floats
        assert np.max(np.abs(_floats(V) - near)) == 0
        # row = [n; r × n] (r = V - p, p = (0, 0, -1/2) the posed reference point), rhs = -dc
        r = [V[0], V[1], V[2] + Fraction(1, 2)]
        rxn = (r[1] * n[2] - r[2] * n[1], r[2] * n[0] - r[0] * n[2], r[0] * n[1] - r[1] * n[0])
        row = dict(zip(p.space.names, p.row, strict=True))
        assert (row["dx"], row["dy"], row["dz"]) == n
        assert (row["rx"], row["ry"], row["rz"]) == rxn
        assert p.rhs == Fraction(-1, 50)
        assert {m.what for m in p.model_changes} >= {"block.F6 normal", f"{p.moving} position"}


def test_exact_part_model_faces_meet_along_their_edges():
    """Every polygon vertex lies in its face's exact plane, every edge in both its faces'
    planes, and the peg's walls are the hole's walls (negated): no slivers between them."""
    from fmkernel.exact_geometry import exact_part_model
    from fmkernel.plan import load_assembly, loads_plan

    asm = load_assembly(loads_plan(prism_plan(7), source="<7-gon prism>"))
    peg, block = asm.moving_at(asm.critical_point("inserted").pose), asm.stationary
    for part in (peg, block):
        model = exact_part_model(part)
        for f in part.faces:
            pl = model.planes[f.name]
            assert sum(c * c for c in pl.normal) == 1
            for v in f.vertices:
                P = model.positions[v]
                assert sum((x * y for x, y in zip(pl.normal, P, strict=True)),
                           Fraction(0)) == pl.offset, (f.name, v)
        for e in part.edges:
            for fn in e.faces:
                pl = model.planes[fn]
                for v in e.vertices:
                    assert sum((x * y for x, y in zip(pl.normal, model.positions[v],
                                                      strict=True)), Fraction(0)) == pl.offset
        assert model.moved and max(m.distance or 0.0 for m in model.moved.values()) < 1e-17
    pm, bm = exact_part_model(peg), exact_part_model(block)
    walls = 0
    for f in peg.faces:
        for g in block.faces:
            if np.allclose(f.normal, -g.normal) and abs(f.normal @ (f.point - g.point)) < 1e-12:
                walls += 1
                p, q = pm.planes[f.name], bm.planes[g.name]
                assert p.normal == tuple(-c for c in q.normal) and p.offset == -q.offset
    assert walls == 7


def test_prism_legal_has_no_slivers():
    """LEGAL of the inserted 8-gon peg is one cell in both modes (the exact one had 43 cells
    ~1e-16 wide when each face's rational normal was rounded on its own)."""
    from fmkernel.legal import legal_at
    from fmkernel.numbers import Mode
    from fmkernel.plan import loads_plan

    plan = loads_plan(prism_plan(8), source="<8-gon prism>")
    assert len(legal_at(plan, "inserted", Mode.FLOAT).cells) == 1
    assert len(legal_at(plan, "inserted", Mode.EXACT).cells) == 1


def test_planar_exact_model_keeps_the_chamfer_on_its_line():
    """Planar part (x–z): the chamfers of examples/planar_peg_chamfer_descent.toml (x − z = 1.5
    and its mirror image) have the irrational normals (±1, −1)/√2.  Each exact line
    n_q·x = c passes through both its (moved) end vertices, and so does each neighbouring
    edge's line; the moves are below float round-off, so the vertices print as the plan's
    (1, −0.5) and (1.5, 0)."""

    from pathlib import Path

    from fmkernel.exact_geometry import exact_part_model
    from fmkernel.plan import load_assembly, load_plan

    ex = Path(__file__).resolve().parent.parent / "examples" / "planar_peg_chamfer_descent.toml"
    block = load_assembly(load_plan(ex)).stationary
    assert block.planar
    model = exact_part_model(block)
    for e in block.edges:
        pl = model.planes[e.name]
        assert len(pl.normal) == 2 and sum(c * c for c in pl.normal) == 1
        for v in e.vertices:
            P = model.positions[v]
            assert pl.normal[0] * P[0] + pl.normal[1] * P[2] == pl.offset, (e.name, v)
    # the slot has two chamfers, x − z = 1.5 and its mirror image −x − z = 1.5
    chamfers = [e for e in block.edges if model.planes[e.name].change is not None]
    ends = sorted(sorted(tuple(float(c) for c in model.positions[v][::2]) for v in e.vertices)
                  for e in chamfers)
    assert ends == [[(-1.5, 0.0), (-1.0, -0.5)], [(1.0, -0.5), (1.5, 0.0)]]
    assert model.moved
    assert all(m.distance is not None and 0 < m.distance < 1e-17 for m in model.moved.values())
    assert set(model.moved) <= {v for e in chamfers for v in e.vertices}
