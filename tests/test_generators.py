"""Generators: geometry and aliases by hand, volumes, STL round trip, parameter validation."""

from __future__ import annotations

import numpy as np
import pytest

from fmkernel.errors import InputError
from fmkernel.generators import (
    GENERATORS,
    block_with_hole,
    box,
    build_part,
    planar_peg,
    planar_polygon,
    planar_slot,
    prism,
    prism_with_hole,
)
from fmkernel.parts import Convexity, load_part


def _pset(P):
    return {tuple(np.round(np.asarray(p, dtype=float), 9)) for p in P}


def _area(face):
    def loop(P):
        return abs(0.5 * np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0) @ face.normal)

    return loop(face.polygon) - sum(loop(h) for h in face.holes)


def _inside(q, P):
    """Even-odd ray casting (independent of the library's point-in-polygon)."""
    inside = False
    for i in range(len(P)):
        (x0, y0), (x1, y1) = P[i], P[(i + 1) % len(P)]
        if (y0 > q[1]) != (y1 > q[1]) and q[0] < x0 + (q[1] - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def test_box_aliases_by_hand():
    b = box("peg", (2, 4, 6), center=(1, 2, 3))
    expect = {
        "top": ((0, 0, 1), 6.0), "bottom": ((0, 0, -1), 0.0),
        "side_xp": ((1, 0, 0), 2.0), "side_xn": ((-1, 0, 0), 0.0),
        "side_yp": ((0, 1, 0), 4.0), "side_yn": ((0, -1, 0), 0.0),
    }
    for alias, (n, along) in expect.items():
        f = b.feature(alias)
        assert np.allclose(f.normal, n)
        assert f.offset == pytest.approx(along * np.sum(n))
    assert len(b.select("sides")) == 4
    e = b.feature("bottom_edge_xp")
    assert _pset([e.p0, e.p1]) == {(2, 0, 0), (2, 4, 0)}
    assert b.mesh.volume == pytest.approx(48)


@pytest.mark.parametrize(("depth", "chamfer"), [(None, 0.0), (1.2, 0.0), (None, 0.3), (1.5, 0.4)])
def test_block_with_hole_geometry_by_hand(depth, chamfer):
    sx, sy, sz, hx, hy = 5.0, 4.0, 2.0, 2.0, 1.5
    c = chamfer
    b = block_with_hole("blk", (sx, sy, sz), (hx, hy), depth=depth, chamfer=c)
    d = sz if depth is None else depth
    # volume: block minus hole prism minus the chamfer's extra (∫_0^c (hx+2u)(hy+2u) du - c hx hy)
    extra = c * c * (hx + hy) + 4 * c**3 / 3
    assert b.mesh.is_watertight
    assert b.mesh.volume == pytest.approx(sx * sy * sz - hx * hy * d - extra)
    rim = b.feature("rim")
    assert np.allclose(rim.normal, [0, 0, 1]) and rim.offset == pytest.approx(0)
    assert _area(rim) == pytest.approx(sx * sy - (hx + 2 * c) * (hy + 2 * c))
    assert _pset(rim.holes[0]) == _pset([(sx_, sy_, 0) for sx_ in (hx / 2 + c, -hx / 2 - c)
                                         for sy_ in (hy / 2 + c, -hy / 2 - c)])
    walls = {"wall_xp": ((-1, 0, 0), hx / 2), "wall_xn": ((1, 0, 0), hx / 2),
             "wall_yp": ((0, -1, 0), hy / 2), "wall_yn": ((0, 1, 0), hy / 2)}
    for alias, (n, dist) in walls.items():
        f = b.feature(alias)
        assert np.allclose(f.normal, n)
        assert f.offset == pytest.approx(-dist)  # plane at distance dist from the axis
        # the outward normal points into the hole void
        q = f.point + 0.1 * f.normal
        assert abs(q[0]) < hx / 2 and abs(q[1]) < hy / 2
        assert _area(f) == pytest.approx((d - c) * (hy if "x" in alias else hx))
    if depth is None:
        assert "blk.hole_bottom" not in b.aliases
        assert len(b.feature("bottom").holes) == 1
    else:
        hb = b.feature("hole_bottom")
        assert np.allclose(hb.normal, [0, 0, 1]) and hb.offset == pytest.approx(-depth)
        assert b.feature("bottom").holes == ()
    if c > 0:
        f = b.feature("chamfer_xp")
        assert np.allclose(f.normal, np.array([-1, 0, 1]) / np.sqrt(2))
        e = b.feature("chamfer_edge_xp")
        assert _pset([e.p0, e.p1]) == {(hx / 2, -hy / 2, -c), (hx / 2, hy / 2, -c)}
        assert e.convexity is Convexity.CONVEX
        assert len(b.select("chamfers")) == 4
    else:
        assert not any("chamfer" in a for a in b.aliases)
    e = b.feature("rim_edge_xp")
    assert _pset([e.p0, e.p1]) == {(hx / 2 + c, -hy / 2 - c, 0), (hx / 2 + c, hy / 2 + c, 0)}
    assert e.convexity is Convexity.CONVEX


def test_block_center_moves_the_rim_plane():
    b = block_with_hole("blk", (4, 4, 2), (2, 2), center=(1, 2, 3))
    assert b.feature("rim").offset == pytest.approx(3)
    assert b.feature("wall_xp").offset == pytest.approx(-2)  # x = 1 + 1, normal -x
    assert np.allclose(b.mesh.bounds, [[-1, 0, 1], [3, 4, 3]])


def test_box_peg_at_the_rim_critical_point():
    # paper fig. 1b / 3a: the peg base in the rim plane, over a hole of equal width
    hx, hy, h = 2.0, 1.5, 3.0
    blk = block_with_hole("block", (5, 4, 2), (hx, hy))
    peg = box("peg", (hx, hy, h), center=(0, 0, h / 2))
    base, rim = peg.feature("bottom"), blk.feature("rim")
    assert np.allclose(base.normal, -rim.normal)
    assert base.offset == pytest.approx(-rim.offset)
    assert _pset(base.polygon) == _pset(rim.holes[0])


@pytest.mark.parametrize("make", [
    lambda: box("a", (1, 2, 3)),
    lambda: block_with_hole("a", (4, 4, 2), (2, 1), depth=1.0, chamfer=0.2),
    lambda: prism("a", [[0, 0], [2, 0], [2, 2], [1, 1], [0, 2]], 1.5),
    lambda: prism_with_hole("a", [[2, 2], [-2, 2], [-2, -2], [2, -2]],
                            [[1, 1], [-1, 1], [-1, -1], [1, -1]], 1.0),
])
def test_stl_round_trip(tmp_path, make):
    part = make()
    path = tmp_path / "a.stl"
    part.mesh.export(path)
    back = load_part(path, "a")
    assert (len(back.vertices), len(back.edges), len(back.faces)) == (
        len(part.vertices), len(part.edges), len(part.faces))
    for f, g in zip(part.faces, back.faces, strict=True):
        assert f.name == g.name
        assert np.allclose(f.normal, g.normal, atol=1e-6)
        assert _pset(np.round(f.polygon, 5)) == _pset(np.round(g.polygon, 5))
    for v, w in zip(part.vertices, back.vertices, strict=True):
        assert v.convexity is w.convexity and np.allclose(v.position, w.position, atol=1e-6)


@pytest.mark.parametrize("reverse", [False, True])
def test_prism_side_aliases(reverse):
    P = np.array([[0, 0], [2, 0], [2, 2], [1, 1], [0, 2]], dtype=float)
    if reverse:
        P = P[::-1]
    part = prism("p", P, 1.5, z0=-1)
    assert part.feature("top").offset == pytest.approx(0.5)
    assert part.feature("bottom").offset == pytest.approx(1)  # z = -1, normal -z
    for i in range(len(P)):
        f = part.feature(f"side_{i}")
        a, b = P[i], P[(i + 1) % len(P)]
        assert _pset([q[:2] for q in f.polygon]) == _pset([a, b])
        # outward: just beyond the side's midpoint is outside the polygon, just before inside
        mid = (a + b) / 2
        assert not _inside(mid + 1e-3 * f.normal[:2], P)
        assert _inside(mid - 1e-3 * f.normal[:2], P)
    assert _area(part.feature("top")) == pytest.approx(3.0)


def test_prism_with_hole_aliases_and_validation():
    n = 12
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    part = prism_with_hole("t", 2 * ring, ring, 1.0, z0=-1.0)
    assert len(part.faces) == 2 * n + 2
    w0 = part.feature("wall_0")
    mid = (ring[0] + ring[1]) / 2
    assert np.allclose(w0.normal[:2], -mid / np.linalg.norm(mid))  # into the hole
    top = part.feature("top")
    assert len(top.holes) == 1 and top.offset == pytest.approx(0)
    area = 0.5 * n * np.sin(2 * np.pi / n)  # unit regular n-gon
    assert _area(top) == pytest.approx(4 * area - area)
    with pytest.raises(InputError, match="corners"):
        prism_with_hole("t", 2 * ring, ring[:-1], 1.0)
    with pytest.raises(InputError, match="opposite"):
        prism_with_hole("t", 2 * ring, ring[::-1], 1.0)
    with pytest.raises(InputError, match="not convex"):
        prism_with_hole("t", ring, 2 * ring, 1.0)


def test_planar_peg_and_slot_by_hand():
    peg = planar_peg("peg", 2, 3)
    assert _pset(v.position for v in peg.vertices) == {(-1, 0, 0), (1, 0, 0), (1, 0, 3),
                                                       (-1, 0, 3)}
    assert np.allclose(peg.feature("bottom").normal, [0, 0, -1])
    assert np.allclose(peg.feature("side_xp").normal, [1, 0, 0])
    assert all(v.convexity is Convexity.CONVEX for v in peg.vertices)
    slot = planar_slot("slot", width=2, depth=1.5, outer_width=6, outer_depth=3)
    assert len(slot.vertices) == 8
    assert np.allclose(slot.feature("wall_xp").normal, [-1, 0, 0])  # into the slot
    assert np.allclose(slot.feature("rim_xp").normal, [0, 0, 1])
    assert np.allclose(slot.feature("slot_bottom").normal, [0, 0, 1])
    assert np.allclose(slot.feature("rim_corner_xp").position, [1, 0, 0])
    assert slot.feature("rim_corner_xp").convexity is Convexity.CONVEX
    assert slot.feature("slot_corner_xp").convexity is Convexity.CONCAVE
    ch = planar_slot("slot", width=2, depth=1.5, outer_width=6, outer_depth=3, chamfer=0.25)
    assert len(ch.vertices) == 10
    e = ch.feature("chamfer_xp")
    assert _pset([e.p0, e.p1]) == {(1.25, 0, 0), (1, 0, -0.25)}
    assert np.allclose(e.normal, np.array([-1, 0, 1]) / np.sqrt(2))
    assert np.allclose(ch.feature("rim_corner_xp").position, [1.25, 0, 0])
    # area: 6 x 3 minus the slot 2 x 1.5 minus the chamfer triangles 2 * 0.25^2 / 2
    assert ch.mesh.volume / (0.1 * ch.scale) == pytest.approx(18 - 3 - 0.0625)


def test_planar_polygon_aliases_in_given_order():
    P = [[0, 0], [0, 2], [2, 0]]  # clockwise in (x, z)
    part = planar_polygon("tri", P)
    s0 = part.feature("side_0")
    assert _pset([s0.p0, s0.p1]) == {(0, 0, 0), (0, 0, 2)}
    assert np.allclose(s0.normal, [-1, 0, 0])
    assert np.allclose(part.feature("corner_2").position, [2, 0, 0])


# ---------------------------------------------------------------------------------------------
# build_part: the plan-file entry point
# ---------------------------------------------------------------------------------------------


def test_build_part_matches_direct_call_and_reads_exact_strings():
    p = build_part("block_with_hole", {"size": ["4", "4", "2"], "hole": ["1/1", 2],
                                       "chamfer": "0.25"}, "blk", "parts.blk")
    q = block_with_hole("blk", (4, 4, 2), (1, 2), chamfer=0.25)
    assert [f.name for f in p.faces] == [f.name for f in q.faces]
    assert all(np.allclose(f.polygon, g.polygon) for f, g in zip(p.faces, q.faces, strict=True))
    assert set(GENERATORS) >= {"box", "block_with_hole", "prism", "planar_polygon",
                               "planar_peg", "planar_slot"}


@pytest.mark.parametrize(
    ("kind", "params", "field", "msg"),
    [
        ("boxx", {"size": [1, 1, 1]}, "parts.p.generator", "did you mean box"),
        ("box", {"sise": [1, 1, 1]}, "parts.p.sise", "did you mean size"),
        ("box", {}, "parts.p.size", "missing parameter"),
        ("box", {"size": [1, 1]}, "parts.p.size", "3 numbers"),
        ("box", {"size": "big"}, "parts.p.size", "list of 3"),
        ("box", {"size": [1, "abc", 1]}, "parts.p.size[1]", "not a number"),
        ("box", {"size": [1, 0, 1]}, "parts.p.size[1]", "positive"),
        ("box", {"size": [1, -2, 1]}, "parts.p.size[1]", "positive"),
        ("box", {"size": [1, float("nan"), 1]}, "parts.p.size[1]", "finite"),
        ("block_with_hole", {"size": [4, 4, 2], "hole": [4, 1]}, "parts.p.hole",
         "less than the block x size"),
        ("block_with_hole", {"size": [4, 4, 2], "hole": [1, 1], "depth": 2},
         "parts.p.depth", "less than the block height"),
        ("block_with_hole", {"size": [4, 4, 2], "hole": [1, 1], "chamfer": 1.6},
         "parts.p.hole", "chamfer"),
        ("block_with_hole", {"size": [4, 4, 2], "hole": [1, 1], "depth": 0.5, "chamfer": 0.5},
         "parts.p.chamfer", "less than the hole depth"),
        ("block_with_hole", {"size": [4, 4, 2], "hole": [1, 1], "chamfer": -0.1},
         "parts.p.chamfer", "negative"),
        ("prism", {"polygon": [[0, 0], [1, 1], [1, 0], [0, 1]], "height": 1},
         "parts.p.polygon", "intersect"),
        ("prism", {"polygon": [[0, 0], [1, 0], [0, 1]], "height": 0}, "parts.p.height",
         "positive"),
        ("planar_slot", {"width": 2, "depth": 3, "outer_width": 6, "outer_depth": 3},
         "parts.p.depth", "less than the outer depth"),
        ("planar_slot", {"width": 6, "depth": 1, "outer_width": 6, "outer_depth": 3},
         "parts.p.width", "less than the outer width"),
        ("planar_polygon", {"vertices": [[0, 0], [1, 0]]}, "parts.p.vertices", "at least 3"),
    ],
)
def test_build_part_errors_name_the_field(kind, params, field, msg):
    with pytest.raises(InputError) as exc:
        build_part(kind, params, "p", "parts.p")
    assert exc.value.field == field
    assert msg in str(exc.value)
    assert exc.value.fix
