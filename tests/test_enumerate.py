"""Enumeration of primitive contacts (paper §2) against lists derived by hand from the geometry.

Each expected list below is written out from the coordinates of the parts: which peg corner lies
in which block face, which edges overlap or cross.  Moving vertices and edges are named by their
coordinates, stationary faces and edges by the generator's aliases, so the expectation does not
come from the enumeration code.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest
import trimesh

from fmkernel.enumerate import FeaturePair, enumerate_contacts
from fmkernel.errors import InputError
from fmkernel.generators import (
    block_with_hole,
    box,
    planar_peg,
    planar_slot,
    prism,
    prism_with_hole,
)
from fmkernel.parts import Edge, Face, Part, Vertex, load_part, part_from_trimesh

S2 = np.sqrt(2.0)


def _vertex(part: Part, xyz) -> str:
    hits = [v.name for v in part.vertices if np.allclose(v.position, xyz, atol=1e-9)]
    assert len(hits) == 1, (xyz, hits)
    return hits[0]


def _edge(part: Part, a, b) -> str:
    want = {tuple(np.round(a, 9)), tuple(np.round(b, 9))}
    hits = [e.name for e in part.edges
            if {tuple(np.round(e.p0, 9)), tuple(np.round(e.p1, 9))} == want]
    assert len(hits) == 1, (a, b, hits)
    return hits[0]


def _resolve(part: Part, ref) -> str:
    """A feature given by alias (str), vertex position (3-tuple) or edge end points (pair)."""
    if isinstance(ref, str):
        return part.feature(ref).name
    if len(ref) == 3 and np.isscalar(ref[0]):
        return _vertex(part, ref)
    return _edge(part, *ref)


def _expected(moving: Part, stationary: Part, rows) -> set[FeaturePair]:
    return {FeaturePair(t, _resolve(moving, m), _resolve(stationary, s)) for t, m, s in rows}


def _check(moving, stationary, rows, **kw):
    got = enumerate_contacts(moving, stationary, **kw)
    assert len(got) == len(set(got)), "duplicates"
    assert set(got) == _expected(moving, stationary, rows)
    return got


# ---------------------------------------------------------------------------------------------
# 3-D: box peg at the rim of a rectangular hole (paper fig. 1b / 3a)
# ---------------------------------------------------------------------------------------------

HX, HY = 2.0, 1.5  # hole = peg cross-section (clearance-free)


def _rim_parts():
    block = block_with_hole("block", (5, 4, 2), (HX, HY))
    peg = box("peg", (HX, HY, 1.0), center=(0, 0, 0.5))
    return peg, block


# Each base corner of the peg lies in the rim face (on its hole boundary) and in the two hole
# walls meeting below it (at their top corners).  Each base edge lies on the rim edge above the
# wall on its side: parallel edge-edge.  The hole's rim corners are saddles (two convex rim edges,
# one concave wall-wall edge): no face-vertex.  Edge pairs meeting only at a corner are covered
# by the corner's vertex-face contacts (base edge x rim edge: both in the rim plane; vertical
# peg edge x rim edge: both in a wall plane) and are not listed.
RIM_CONTACTS = [
    *[("vertex_face", (sx * HX / 2, sy * HY / 2, 0.0), face)
      for sx in (1, -1) for sy in (1, -1)
      for face in ("rim", "wall_xp" if sx > 0 else "wall_xn", "wall_yp" if sy > 0 else "wall_yn")],
    ("parallel_edge_edge", "bottom_edge_xp", "rim_edge_xp"),
    ("parallel_edge_edge", "bottom_edge_xn", "rim_edge_xn"),
    ("parallel_edge_edge", "bottom_edge_yp", "rim_edge_yp"),
    ("parallel_edge_edge", "bottom_edge_yn", "rim_edge_yn"),
]


def test_box_peg_at_rim_matches_hand_list():
    peg, block = _rim_parts()
    got = _check(peg, block, RIM_CONTACTS)
    assert collections.Counter(p.type for p in got) == {"vertex_face": 12,
                                                        "parallel_edge_edge": 4}
    # sorted by type, then feature order
    assert [p.type for p in got] == ["vertex_face"] * 12 + ["parallel_edge_edge"] * 4


def test_rotated_peg_edges_cross_rim_edges():
    # the peg turned 45° about z: its base corners (±√2, 0), (0, ±√2) lie on the rim face and
    # each base edge crosses two rim edges in their interiors (e.g. the edge (√2,0)-(0,√2)
    # crosses x = 1 at y = √2 - 1 and y = 1 at x = √2 - 1)
    block = block_with_hole("block", (6, 6, 2), (2, 2))
    c = np.cos(np.pi / 4)
    R = np.array([[c, -c, 0], [c, c, 0], [0, 0, 1.0]])
    peg = box("peg", (2, 2, 1), center=(0, 0, 0.5)).transformed(R, [0, 0, 0])
    corners = [(S2, 0.0, 0.0), (0.0, S2, 0.0), (-S2, 0.0, 0.0), (0.0, -S2, 0.0)]
    rows = [("vertex_face", p, "rim") for p in corners]
    crossings = {0: ("rim_edge_xp", "rim_edge_yp"), 1: ("rim_edge_yp", "rim_edge_xn"),
                 2: ("rim_edge_xn", "rim_edge_yn"), 3: ("rim_edge_yn", "rim_edge_xp")}
    for i, rims in crossings.items():
        for rim in rims:
            rows.append(("edge_edge", (corners[i], corners[(i + 1) % 4]), rim))
    got = _check(peg, block, rows)
    assert collections.Counter(p.type for p in got) == {"vertex_face": 4, "edge_edge": 8}


def test_edges_meeting_at_a_vertex_not_in_a_face_plane_are_kept():
    # a tetrahedron standing on its apex V = (1, 0, 0), in the interior of the rim edge x = 1:
    # V lies in the rim face and in the wall x = 1; its three edges leave V upward, none in the
    # rim plane (z = 0) or the wall plane (x = 1), so the skip rule does not apply
    block = block_with_hole("block", (6, 6, 2), (2, 2))
    pts = np.array([[1, 0, 0], [1.5, 0.5, 1], [0.5, 0.5, 1], [1.2, -0.5, 1]])
    tet = part_from_trimesh(trimesh.convex.convex_hull(pts), "tet")
    apex = tuple(pts[0])
    rows = [("vertex_face", apex, "rim"), ("vertex_face", apex, "wall_xp")]
    rows += [("edge_edge", (apex, tuple(p)), "rim_edge_xp") for p in pts[1:]]
    _check(tet, block, rows)


def test_peg_fully_inserted_in_blind_hole():
    # clearance-free peg filling a blind hole: base on the hole bottom, sides on the walls, top
    # flush with the rim.  Bottom corners: in the hole bottom and two walls (the hole bottom's
    # corners are concave, so no face-vertex).  Top corners: in the rim face and two walls.
    # Top edges: on the rim edges (parallel).  Bottom edges lie on concave bottom-wall edges
    # (not convex: no edge contact).  The rim corners (saddles) give nothing.
    block = block_with_hole("block", (5, 4, 2), (HX, HY), depth=1.0)
    peg = box("peg", (HX, HY, 1.0), center=(0, 0, -0.5))
    rows = []
    for sx in (1, -1):
        for sy in (1, -1):
            walls = ("wall_xp" if sx > 0 else "wall_xn", "wall_yp" if sy > 0 else "wall_yn")
            for z, face in ((-1.0, "hole_bottom"), (0.0, "rim")):
                p = (sx * HX / 2, sy * HY / 2, z)
                rows += [("vertex_face", p, face)] + [("vertex_face", p, w) for w in walls]
    rows += [("parallel_edge_edge", f"top_edge_{k}", f"rim_edge_{k}")
             for k in ("xp", "xn", "yp", "yn")]
    _check(peg, block, rows)


def test_ngon_peg_in_tube_counts_by_hand():
    # n-gon peg over an n-gon hole: each of the n base corners is in the rim and two walls,
    # each base edge on a rim edge; the rim corners are saddles
    n = 48
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    peg = prism("peg", ring, 1.0)
    block = prism_with_hole("block", 2 * ring, ring, 1.0, z0=-1.0)
    rows = []
    for i in range(n):
        p = (ring[i, 0], ring[i, 1], 0.0)
        rows += [("vertex_face", p, "top"), ("vertex_face", p, f"wall_{i}"),
                 ("vertex_face", p, f"wall_{(i - 1) % n}")]
        q = (ring[(i + 1) % n, 0], ring[(i + 1) % n, 1], 0.0)
        # the rim edge of the hole has the same end points as the peg's base edge
        rows.append(("parallel_edge_edge", (p, q), (p, q)))
    _check(peg, block, rows)


# ---------------------------------------------------------------------------------------------
# Planar peg in slot
# ---------------------------------------------------------------------------------------------


def test_planar_peg_at_slot_mouth_matches_hand_list():
    # peg |x| <= 1, 0 <= z <= 2 over a slot of width 2: each bottom corner of the peg coincides
    # with a slot mouth corner.  Peg corner on the rim edge and on the wall edge (vertex-edge);
    # the slot's mouth corner (convex, 90°) on the peg's bottom edge and on its side edge
    # (edge-vertex).  The slot bottom corners are concave.
    peg = planar_peg("peg", 2, 2)
    slot = planar_slot("slot", width=2, depth=2, outer_width=6, outer_depth=3)
    rows = [
        ("vertex_edge", "corner_bottom_xp", "rim_xp"),
        ("vertex_edge", "corner_bottom_xp", "wall_xp"),
        ("vertex_edge", "corner_bottom_xn", "rim_xn"),
        ("vertex_edge", "corner_bottom_xn", "wall_xn"),
        ("edge_vertex", "bottom", "rim_corner_xp"),
        ("edge_vertex", "side_xp", "rim_corner_xp"),
        ("edge_vertex", "bottom", "rim_corner_xn"),
        ("edge_vertex", "side_xn", "rim_corner_xn"),
    ]
    got = _check(peg, slot, rows)
    assert [p.type for p in got] == ["vertex_edge"] * 4 + ["edge_vertex"] * 4


def test_planar_narrow_peg_against_wall():
    # a peg of width 1 inside the slot, against the +x wall, 1 deep: its bottom +x corner is on
    # the wall, the slot's +x mouth corner is on the peg's +x side
    peg = planar_peg("peg", 1, 2).transformed(np.eye(3), [0.5, 0, -1])
    slot = planar_slot("slot", width=2, depth=2, outer_width=6, outer_depth=3)
    rows = [("vertex_edge", "corner_bottom_xp", "wall_xp"),
            ("edge_vertex", "side_xp", "rim_corner_xp")]
    _check(peg, slot, rows)


# ---------------------------------------------------------------------------------------------
# STL round trip, pruning vs all pairs, errors, progress
# ---------------------------------------------------------------------------------------------


def _geom_key(part: Part, name: str):
    f = part.feature(name)
    r = lambda a: tuple(np.round(np.asarray(a, dtype=float), 5).ravel())  # noqa: E731
    if isinstance(f, Vertex):
        return ("V", r(f.position))
    if isinstance(f, Edge):
        return ("E", frozenset({r(f.p0), r(f.p1)}))
    assert isinstance(f, Face)
    return ("F", r(f.normal), round(f.offset, 5), frozenset(r(p) for p in f.polygon))


def _geometric(pairs, moving, stationary):
    return {(p.type, _geom_key(moving, p.moving), _geom_key(stationary, p.stationary))
            for p in pairs}


@pytest.mark.parametrize("rotated", [False, True])
def test_stl_reload_gives_the_same_contacts(tmp_path, rotated):
    peg, block = _rim_parts()
    if rotated:
        c = np.cos(np.pi / 4)
        peg = box("peg", (2, 2, 1), center=(0, 0, 0.5)).transformed(
            np.array([[c, -c, 0], [c, c, 0], [0, 0, 1.0]]), [0, 0, 0])
        block = block_with_hole("block", (6, 6, 2), (2, 2))
    paths = {}
    for part in (peg, block):
        paths[part.name] = tmp_path / f"{part.name}.stl"
        part.mesh.export(paths[part.name])
    peg2, block2 = load_part(paths["peg"], "peg"), load_part(paths["block"], "block")
    a = enumerate_contacts(peg, block)
    b = enumerate_contacts(peg2, block2)
    assert len(a) == len(b) > 0
    assert _geometric(a, peg, block) == _geometric(b, peg2, block2)


def test_pruned_equals_all_pairs():
    cases = [_rim_parts()]
    c = np.cos(np.pi / 4)
    cases.append((box("peg", (2, 2, 1), center=(0, 0, 0.5)).transformed(
        np.array([[c, -c, 0], [c, c, 0], [0, 0, 1.0]]), [0.3, -0.1, 0]),
        block_with_hole("block", (6, 6, 2), (2, 2), chamfer=0.2)))
    n = 30
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    cases.append((prism("peg", ring, 1.0, z0=-0.5),
                  prism_with_hole("block", 2 * ring, ring, 1.0, z0=-1.0)))
    cases.append((planar_peg("peg", 1, 2).transformed(np.eye(3), [0.5, 0, -1]),
                  planar_slot("slot", 2, 2, 6, 3, chamfer=0.5)))
    for moving, stationary in cases:
        fast = enumerate_contacts(moving, stationary)
        slow = enumerate_contacts(moving, stationary, pruning=False)
        assert fast == slow and len(fast) > 0


def test_separated_parts_have_no_contacts():
    peg, block = _rim_parts()
    lifted = peg.transformed(np.eye(3), [0, 0, 1e-3])
    assert enumerate_contacts(lifted, block) == []
    # within the tolerance (1e-6 of the size) the contacts are still found
    nudged = peg.transformed(np.eye(3), [0, 0, 1e-9])
    assert len(enumerate_contacts(nudged, block)) == len(RIM_CONTACTS)


def test_errors():
    peg, block = _rim_parts()
    with pytest.raises(InputError, match="planar"):
        enumerate_contacts(planar_peg("p", 1, 1), block)
    with pytest.raises(InputError, match="tolerance"):
        enumerate_contacts(peg, block, tol=-1.0)
    with pytest.raises(InputError, match="tolerance"):
        enumerate_contacts(peg, block, tol=float("nan"))


def test_progress_goes_to_stderr_only_when_asked(capsys):
    peg, block = _rim_parts()
    enumerate_contacts(peg, block, progress=True)
    out, err = capsys.readouterr()
    assert out == "" and "enumerating contacts" in err
    enumerate_contacts(peg, block)  # not a TTY: quiet
    out, err = capsys.readouterr()
    assert out == "" and err == ""


def test_randomly_rotated_assembly_through_stl(tmp_path):
    # the fig. 1b assembly turned by a generic rotation (no axis-aligned faces, float32 STL
    # coordinates): the same contacts as the generated, rotated parts
    rng = np.random.default_rng(11)
    R = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
    t = rng.normal(size=3)
    peg, block = (p.transformed(R, t) for p in _rim_parts())
    for part in (peg, block):
        part.mesh.export(tmp_path / f"{part.name}.stl")
    peg2 = load_part(tmp_path / "peg.stl", "peg")
    block2 = load_part(tmp_path / "block.stl", "block")
    a = enumerate_contacts(peg, block)
    b = enumerate_contacts(peg2, block2)
    assert collections.Counter(p.type for p in b) == {"vertex_face": 12,
                                                      "parallel_edge_edge": 4}
    key = lambda part, n: np.round(  # noqa: E731
        np.linalg.solve(R, np.asarray(_geom_point(part, n)) - t), 4).tolist()
    assert sorted((p.type, key(peg, p.moving), key(block, p.stationary)) for p in a) == sorted(
        (p.type, key(peg2, p.moving), key(block2, p.stationary)) for p in b)


def _geom_point(part: Part, name: str):
    """A characteristic point of a feature: vertex position, edge midpoint, face centroid."""
    f = part.feature(name)
    if isinstance(f, Vertex):
        return f.position
    if isinstance(f, Edge):
        return (f.p0 + f.p1) / 2
    assert isinstance(f, Face)
    return f.polygon.mean(axis=0)


@pytest.mark.slow
def test_mesh_of_12k_triangles_enumerates_under_2_seconds(tmp_path):
    import time

    n = 1000
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    prism("peg", ring, 1.0).mesh.export(tmp_path / "peg.stl")
    prism_with_hole("block", 2 * ring, ring, 1.0, z0=-1.0).mesh.export(tmp_path / "block.stl")
    peg, block = load_part(tmp_path / "peg.stl", "peg"), load_part(tmp_path / "block.stl", "block")
    assert len(peg.mesh.faces) + len(block.mesh.faces) >= 5000
    # CPU time of this process: the shared test machine's other load does not count
    t0 = time.process_time()
    got = enumerate_contacts(peg, block)
    elapsed = time.process_time() - t0
    assert collections.Counter(p.type for p in got) == {"vertex_face": 3 * n,
                                                        "parallel_edge_edge": n}
    assert elapsed < 2.0, f"enumeration took {elapsed:.2f} s of CPU time"
