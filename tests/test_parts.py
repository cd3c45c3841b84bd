"""Part model: merged faces, convexity, names, loading and validation, face offsets.

Expected values are derived by hand from the geometry in each test (coordinates, normals,
counts, areas), by plane intersection (finite differences of face offsets), or by reloading
the same geometry in another triangle order / file format.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

from fmkernel.errors import InputError
from fmkernel.generators import block_with_hole, box, planar_peg, prism
from fmkernel.parts import (
    Convexity,
    Edge,
    Face,
    Vertex,
    face_offset_displacements,
    load_part,
    part_from_trimesh,
    planar_part,
    points_in_face,
)


def _by_pos(part, xyz):
    hits = [v for v in part.vertices if np.allclose(v.position, xyz, atol=1e-9)]
    assert len(hits) == 1, (xyz, hits)
    return hits[0]


def _shoelace_area(face: Face) -> float:
    """Area by the 3-D shoelace formula, outer minus holes (independent of the loop order)."""
    def loop_area(P):
        return abs(0.5 * np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0) @ face.normal)

    return loop_area(face.polygon) - sum(loop_area(h) for h in face.holes)


def _box_mesh(size=(2.0, 4.0, 6.0)):
    return trimesh.creation.box(extents=size)


# ---------------------------------------------------------------------------------------------
# Box: every feature by hand
# ---------------------------------------------------------------------------------------------


def test_box_features_by_hand():
    sx, sy, sz = 2.0, 4.0, 6.0
    part = part_from_trimesh(_box_mesh((sx, sy, sz)), "b")
    assert (len(part.vertices), len(part.edges), len(part.faces)) == (8, 12, 6)
    corners = {tuple(s * np.array([sx, sy, sz]) / 2) for s in itertools.product((-1, 1),
                                                                                 repeat=3)}
    assert {tuple(v.position) for v in part.vertices} == corners
    assert all(v.convexity is Convexity.CONVEX for v in part.vertices)
    assert all(len(v.faces) == 3 and len(v.edges) == 3 for v in part.vertices)
    assert all(e.convexity is Convexity.CONVEX for e in part.edges)
    assert sorted(round(e.length, 9) for e in part.edges) == [sx] * 4 + [sy] * 4 + [sz] * 4
    normals = {tuple(f.normal) for f in part.faces}
    assert normals == {(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)}
    for f in part.faces:
        ax = int(np.argmax(np.abs(f.normal)))
        assert f.offset == pytest.approx([sx, sy, sz][ax] / 2)
        assert len(f.polygon) == 4 and f.holes == ()
        # counter-clockwise seen from outside: Newell normal along +normal
        newell = np.cross(f.polygon, np.roll(f.polygon, -1, axis=0)).sum(axis=0)
        assert newell @ f.normal > 0
        dims = [d for i, d in enumerate((sx, sy, sz)) if i != ax]
        assert _shoelace_area(f) == pytest.approx(dims[0] * dims[1])
        # the face's vertices are the 4 corners on its plane
        on = {tuple(c) for c in corners if abs(np.array(c) @ f.normal - f.offset) < 1e-12}
        assert {tuple(part.feature(n).position) for n in f.vertices} == on
    for e in part.edges:
        # an edge's two faces are the two planes containing both end points
        fs = [f for f in part.faces
              if all(abs(p @ f.normal - f.offset) < 1e-12 for p in (e.p0, e.p1))]
        assert {f.name for f in fs} == set(e.faces)
        assert tuple(e.p0) < tuple(e.p1)
        assert np.allclose(e.direction, (e.p1 - e.p0) / e.length)
        assert np.all(e.normal == 0)


def test_features_are_read_only_and_typed():
    part = box("p", (1, 1, 1))
    v = part.vertices[0]
    assert isinstance(v, Vertex) and isinstance(part.edges[0], Edge)
    with pytest.raises(ValueError):
        v.position[0] = 5.0
    assert part.scale == pytest.approx(np.sqrt(3))


def test_single_triangle_faces_are_kept():
    # a tetrahedron: every face is a single triangle (trimesh's facets omit those)
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    mesh = trimesh.Trimesh(pts, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    part = part_from_trimesh(mesh, "t")
    assert (len(part.vertices), len(part.edges), len(part.faces)) == (4, 6, 4)
    assert all(v.convexity is Convexity.CONVEX for v in part.vertices)
    slanted = [f for f in part.faces if np.allclose(f.normal, np.ones(3) / np.sqrt(3))]
    assert len(slanted) == 1 and _shoelace_area(slanted[0]) == pytest.approx(np.sqrt(3) / 2)
    # a box with one corner cut off: 7 faces, one of them a single triangle
    corners = [c for c in itertools.product((-1.0, 1.0), repeat=3) if c != (1, 1, 1)]
    pts = np.array([*corners, (0, 1, 1), (1, 0, 1), (1, 1, 0)], dtype=float)
    part = part_from_trimesh(trimesh.convex.convex_hull(pts), "cut")
    assert len(part.faces) == 7
    tri = [f for f in part.faces if len(f.polygon) == 3]
    assert len(tri) == 1 and np.allclose(tri[0].normal, np.ones(3) / np.sqrt(3))
    # corner at (1,1,1) was cut: 7 + 3 - 1 vertices
    assert len(part.vertices) == 10


def test_block_with_hole_annulus_concave_edges_and_saddles():
    blk = block_with_hole("blk", (4, 4, 2), (2, 2))
    assert (len(blk.vertices), len(blk.edges), len(blk.faces)) == (16, 24, 10)
    rim = blk.feature("rim")
    assert np.allclose(rim.normal, [0, 0, 1]) and rim.offset == pytest.approx(0)
    assert len(rim.polygon) == 4 and len(rim.holes) == 1
    assert _shoelace_area(rim) == pytest.approx(16 - 4)
    assert {tuple(p) for p in rim.holes[0]} == {(1, 1, 0), (-1, 1, 0), (-1, -1, 0), (1, -1, 0)}
    # the hole loop runs clockwise seen from outside (the face lies to its left)
    h = rim.holes[0]
    assert np.cross(h, np.roll(h, -1, axis=0)).sum(axis=0) @ rim.normal < 0
    # vertical hole edges are concave, rim edges convex
    for e in blk.edges:
        vertical_in_hole = (abs(abs(e.p0[0]) - 1) < 1e-12 and abs(abs(e.p0[1]) - 1) < 1e-12
                            and abs(e.p0[2] - e.p1[2]) > 0)
        assert (e.convexity is Convexity.CONCAVE) == vertical_in_hole, e
    for v in blk.vertices:
        in_hole = abs(v.position[0]) == 1
        assert v.convexity is (Convexity.MIXED if in_hole else Convexity.CONVEX)


def test_blind_hole_bottom_corners_are_concave():
    blk = block_with_hole("blk", (4, 4, 2), (2, 2), depth=1)
    assert (len(blk.vertices), len(blk.faces)) == (16, 11)
    assert np.allclose(blk.feature("hole_bottom").normal, [0, 0, 1])
    for x, y in itertools.product((-1, 1), repeat=2):
        assert _by_pos(blk, (x, y, -1)).convexity is Convexity.CONCAVE
        assert _by_pos(blk, (x, y, 0)).convexity is Convexity.MIXED
    assert blk.feature("bottom").holes == ()


def test_l_prism_reflex_edge_and_mixed_vertices():
    # L-shaped polygon: the reflex corner at (1, 1) gives a concave vertical edge
    part = prism("L", [[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], 3.0)
    reflex = [e for e in part.edges if e.convexity is Convexity.CONCAVE]
    assert len(reflex) == 1
    assert {tuple(reflex[0].p0), tuple(reflex[0].p1)} == {(1, 1, 0), (1, 1, 3)}
    mixed = {tuple(v.position) for v in part.vertices if v.convexity is Convexity.MIXED}
    assert mixed == {(1, 1, 0), (1, 1, 3)}
    assert part.mesh.volume == pytest.approx(3 * 3.0)
    assert _shoelace_area(part.feature("top")) == pytest.approx(3.0)


# ---------------------------------------------------------------------------------------------
# Names: stable across triangle order and file formats
# ---------------------------------------------------------------------------------------------


def _signature(part):
    r = lambda a: tuple(np.round(np.asarray(a, dtype=float), 5).ravel())  # noqa: E731
    return (
        {v.name: (r(v.position), v.convexity) for v in part.vertices},
        {e.name: (r(e.p0), r(e.p1), e.faces, e.convexity) for e in part.edges},
        {f.name: (r(f.normal), r(f.polygon), f.vertices) for f in part.faces},
    )


def test_names_do_not_depend_on_triangle_order():
    mesh = block_with_hole("blk", (4, 4, 2), (2, 2), chamfer=0.25).mesh
    rng = np.random.default_rng(7)
    base = part_from_trimesh(mesh, "blk")
    for _ in range(3):
        perm_v = rng.permutation(len(mesh.vertices))
        inv = np.argsort(perm_v)
        faces = inv[mesh.faces][rng.permutation(len(mesh.faces))]
        faces = np.array([np.roll(f, rng.integers(3)) for f in faces])  # rotate each triangle
        shuffled = trimesh.Trimesh(mesh.vertices[perm_v], faces, process=False)
        assert _signature(part_from_trimesh(shuffled, "blk")) == _signature(base)


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "off", "glb"])
def test_reload_gives_the_same_names(tmp_path, ext):
    part = block_with_hole("blk", (4, 4, 2), (2, 2), depth=1.5, chamfer=0.25)
    path = tmp_path / f"blk.{ext}"
    part.mesh.export(path)
    a = load_part(path, "blk")
    b = load_part(path, "blk")
    assert _signature(a) == _signature(b)
    # and the same as the generated part, feature by feature (aliases aside)
    assert _signature(a) == _signature(part)


def test_load_part_scale_converts_units(tmp_path):
    path = tmp_path / "b.stl"
    _box_mesh((2, 4, 6)).export(path)
    part = load_part(path, "b", scale=0.5)
    assert sorted(round(e.length, 9) for e in part.edges)[-1] == pytest.approx(3.0)
    with pytest.raises(InputError, match="scale"):
        load_part(path, "b", scale=0.0)


# ---------------------------------------------------------------------------------------------
# Validation and repair
# ---------------------------------------------------------------------------------------------


def _write(tmp_path, mesh, name="m.stl"):
    path = tmp_path / name
    mesh.export(path)
    return path


def test_open_mesh_rejected_and_repaired(tmp_path):
    box_mesh = _box_mesh()
    open_mesh = trimesh.Trimesh(box_mesh.vertices, box_mesh.faces[1:], process=False)
    path = _write(tmp_path, open_mesh)
    with pytest.raises(InputError) as exc:
        load_part(path, "m")
    msg = str(exc.value)
    assert str(path) in msg and "not closed" in msg and "repair" in msg
    part = load_part(path, "m", repair=True)
    assert any("filled holes" in r for r in part.repairs)
    assert len(part.faces) == 6


def test_inconsistent_winding_rejected_and_repaired():
    m = _box_mesh()
    faces = m.faces.copy()
    faces[0] = faces[0][::-1]
    bad = trimesh.Trimesh(m.vertices, faces, process=False)
    with pytest.raises(InputError, match="winding"):
        part_from_trimesh(bad, "m", source="bad.stl")
    part = part_from_trimesh(bad, "m", repair=True)
    assert any("winding" in r for r in part.repairs) and len(part.faces) == 6


def test_inside_out_rejected_and_repaired():
    m = _box_mesh()
    bad = trimesh.Trimesh(m.vertices, m.faces[:, ::-1], process=False)
    with pytest.raises(InputError, match="inside out"):
        part_from_trimesh(bad, "m", source="bad.stl")
    part = part_from_trimesh(bad, "m", repair=True)
    assert any("inverted" in r for r in part.repairs)
    top = next(f for f in part.faces if f.normal[2] > 0.5)
    assert top.offset == pytest.approx(3.0)  # outward again


def test_non_manifold_rejected():
    m = _box_mesh()
    # a fin: an extra triangle on an existing edge (3 triangles share it)
    e = m.edges_unique[0]
    verts = np.vstack([m.vertices, [[10.0, 10.0, 10.0]]])
    faces = np.vstack([m.faces, [[e[0], e[1], len(m.vertices)]]])
    with pytest.raises(InputError, match="not manifold") as exc:
        part_from_trimesh(trimesh.Trimesh(verts, faces, process=False), "m", source="fin.stl")
    assert "fin.stl" in str(exc.value)


def test_solids_touching_at_a_vertex_rejected():
    a = _box_mesh((1, 1, 1))
    b = a.copy()
    b.apply_translation((1, 1, 1))  # shares only the corner (0.5, 0.5, 0.5)
    bowtie = trimesh.util.concatenate([a, b])
    bowtie.merge_vertices()
    assert bowtie.is_watertight  # every edge has two triangles: only the vertex is bad
    with pytest.raises(InputError, match="not manifold at 1 vertex") as exc:
        part_from_trimesh(bowtie, "m", source="bowtie.stl")
    assert "(0.5, 0.5, 0.5)" in str(exc.value) and "bowtie.stl" in str(exc.value)


def test_zero_length_edge_and_zero_area_face_rejected():
    m = _box_mesh()
    # split triangle 0 at a point 1e-12 from its first corner: a zero-length edge
    a, b, c = m.faces[0]
    p = m.vertices[a] + 1e-12
    verts = np.vstack([m.vertices, [p]])
    k = len(m.vertices)
    faces = np.vstack([m.faces[1:], [[a, b, k], [b, c, k], [c, a, k]]])
    with pytest.raises(InputError, match="zero-length edge"):
        part_from_trimesh(trimesh.Trimesh(verts, faces, process=False), "m", source="z.stl")
    # a degenerate (collinear) triangle inserted into a box
    mid = (m.vertices[a] + m.vertices[b]) / 2
    verts = np.vstack([m.vertices, [mid]])
    faces = np.vstack([m.faces, [[a, k, b]]])
    with pytest.raises(InputError, match="zero-area"):
        part_from_trimesh(trimesh.Trimesh(verts, faces, process=False), "m", source="z.stl")


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_part(tmp_path / "nope.stl", "m")
    junk = tmp_path / "junk.stl"
    junk.write_text("this is not a mesh")
    with pytest.raises(InputError) as exc:
        load_part(junk, "m")
    assert "junk.stl" in str(exc.value)
    with pytest.raises(InputError, match="part name"):
        part_from_trimesh(_box_mesh(), "a.b")


# ---------------------------------------------------------------------------------------------
# Lookup, selection, transforms
# ---------------------------------------------------------------------------------------------


def test_feature_lookup_aliases_and_close_names():
    blk = block_with_hole("block", (4, 4, 2), (2, 2))
    wall = blk.feature("block.wall_xp")
    assert wall is blk.feature("wall_xp") is blk.feature(wall.name)
    assert np.allclose(wall.normal, [-1, 0, 0]) and wall.offset == pytest.approx(-1.0)
    with pytest.raises(InputError) as exc:
        blk.feature("block.wal_xp")
    assert "block.wall_xp" in str(exc.value)
    assert blk.names_of(wall.name) == (wall.name, "block.wall_xp")


def test_select_globs_groups_and_lists():
    blk = block_with_hole("block", (4, 4, 2), (2, 2))
    walls = blk.select("block.wall_*")
    assert len(walls) == 4 and blk.select("walls") == walls
    normals = {tuple(blk.feature(n).normal) for n in walls}
    assert normals == {(-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0)}
    assert set(blk.select(["rim", "wall_xp", "rim"])) == {blk.feature("rim").name,
                                                         blk.feature("wall_xp").name}
    assert len(blk.select("F*")) == 10
    with pytest.raises(InputError, match="matches no feature"):
        blk.select("block.peg_*")
    with pytest.raises(InputError, match="no feature"):
        blk.select("hole_bottom")


def test_transformed_rotates_features_and_keeps_names():
    part = box("p", (2, 4, 6), center=(1, 0, 0))
    c, s = 0.0, 1.0  # 90 degrees about z
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    t = np.array([0.0, 0.0, 5.0])
    moved = part.transformed(R, t)
    for v, w in zip(part.vertices, moved.vertices, strict=True):
        assert v.name == w.name
        assert np.allclose(w.position, [-v.position[1], v.position[0], v.position[2] + 5])
    xp = moved.feature("side_xp")
    assert np.allclose(xp.normal, [0, 1, 0]) and xp.offset == pytest.approx(2.0)
    assert np.allclose(moved.mesh.bounds, [[-2, 0, 2], [2, 2, 8]])
    with pytest.raises(InputError, match="rotation"):
        part.transformed(2 * np.eye(3), t)
    with pytest.raises(InputError, match="NaN"):
        part.transformed(np.eye(3), [np.nan, 0, 0])


def test_points_in_face_with_hole_and_boundary():
    rim = block_with_hole("b", (4, 4, 2), (2, 2)).feature("rim")
    pts = np.array([[1.5, 0, 0], [0, 0, 0], [1, 0.3, 0], [2, 2, 0], [2.1, 0, 0], [1.5, 0, 0.1]])
    assert points_in_face(rim, pts, 1e-9).tolist() == [True, False, True, True, False, False]


# ---------------------------------------------------------------------------------------------
# Planar parts
# ---------------------------------------------------------------------------------------------


def test_planar_part_orientation_normals_and_convexity():
    # clockwise input (x right, z up): stored counter-clockwise
    part = planar_part("u", [[0, 0], [0, 2], [1, 2], [1, 1], [2, 1], [2, 0]])
    assert part.planar and part.faces == ()
    reflex = [v for v in part.vertices if v.convexity is Convexity.CONCAVE]
    assert [tuple(v.position) for v in reflex] == [(1, 0, 1)]
    for e in part.edges:
        d = e.p1 - e.p0
        # outward normal: to the right of the counter-clockwise direction in (x, z)
        assert np.allclose(e.normal, np.array([d[2], 0, -d[0]]) / np.linalg.norm(d))
        mid = (e.p0 + e.p1) / 2 + 1e-3 * e.normal
        # just outside: not inside the L shape (x<=2, z<=1) or (x<=1, z<=2)
        inside = (0 < mid[0] < 2 and 0 < mid[2] < 1) or (0 < mid[0] < 1 and 0 < mid[2] < 2)
        assert not inside, e
    assert part.mesh.is_watertight and part.mesh.volume > 0


@pytest.mark.parametrize(
    ("verts", "msg"),
    [
        ([[0, 0], [1, 0]], "at least 3"),
        ([[0, 0], [2, 0], [0, 2], [2, 2]], "intersect"),
        ([[0, 0], [1, 0], [2, 0], [2, 2]], "collinear"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "zero length"),
        ([[0, 0], [1, np.nan], [0, 1]], "NaN"),
    ],
)
def test_planar_polygon_validation(verts, msg):
    with pytest.raises(InputError, match=msg):
        planar_part("p", verts)


# ---------------------------------------------------------------------------------------------
# Face offsets → feature displacements
# ---------------------------------------------------------------------------------------------


def test_face_offset_box_hand_derivation():
    part = box("p", (2, 2, 2))
    xp = part.feature("side_xp")
    disp = face_offset_displacements(part, {"side_xp": [1.0, 0.0]})
    assert np.allclose(disp[xp.name], [1.0, 0.0])
    moved = [v for v in part.vertices if v.position[0] > 0]
    assert {v.name for v in moved} <= set(disp)
    for v in part.vertices:
        if v.position[0] > 0:
            assert np.allclose(disp[v.name], [[1, 0], [0, 0], [0, 0]])
        else:
            assert v.name not in disp
    for en in xp.edges:
        # edges of the +x face move with it along +x (the other face of each edge stays)
        assert np.allclose(disp[en], [[1, 0], [0, 0], [0, 0]])
    # top and +x together: the top edge of +x moves by (τ1, 0, τ2)
    disp = face_offset_displacements(part, {"side_xp": [1.0, 0.0], "top": [0.0, 1.0]})
    top_xp = part.feature("top_edge_xp")
    assert np.allclose(disp[top_xp.name], [[1, 0], [0, 0], [0, 1]])
    corner = _by_pos(part, (1, 1, 1))
    assert np.allclose(disp[corner.name], [[1, 0], [0, 0], [0, 1]])


def _plane_vertex(normals, offsets):
    return np.linalg.solve(np.array(normals), np.array(offsets))


def test_face_offset_matches_displaced_plane_intersection():
    # an irregular prism: every vertex has exactly 3 faces, none axis-aligned except the caps
    part = prism("q", [[0, 0], [3, 0.4], [2.5, 2], [0.7, 2.6], [-0.5, 1.1]], 1.7)
    rng = np.random.default_rng(3)
    t = 2
    offsets = {f.name: rng.normal(size=t) for f in part.faces}
    disp = face_offset_displacements(part, offsets)
    tau = rng.normal(size=t)
    h = 1e-6
    faces = {f.name: f for f in part.faces}
    for v in part.vertices:
        assert len(v.faces) == 3
        fs = [faces[n] for n in v.faces]
        new = _plane_vertex([f.normal for f in fs],
                            [f.offset + h * offsets[f.name] @ tau for f in fs])
        fd = (new - v.position) / h
        assert np.allclose(fd, disp[v.name] @ tau, atol=1e-6)
    for e in part.edges:
        # the displaced edge line: both displaced planes hold p0 + M τ h
        q = e.p0 + h * disp[e.name] @ tau
        for fn in e.faces:
            f = faces[fn]
            assert (q @ f.normal - f.offset) / h == pytest.approx(offsets[fn] @ tau, abs=1e-6)
        assert abs((disp[e.name] @ tau) @ e.direction) < 1e-12  # minimum norm: ⊥ the edge


def test_face_offset_rigid_translation_least_squares():
    # offsets m_f = n_f · δ of every face = a translation by δ: every vertex moves by δ,
    # including saddle vertices and apexes where more than 3 faces meet (least squares)
    pyramid = trimesh.Trimesh(
        [[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0], [0, 0, 1.5]],
        [[0, 2, 1], [0, 3, 2], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
    )
    delta = np.array([0.3, -0.2, 0.7])
    for part in (part_from_trimesh(pyramid, "pyr"), block_with_hole("b", (4, 4, 2), (2, 2),
                                                                    chamfer=0.3)):
        offs = {f.name: [f.normal @ delta] for f in part.faces}
        disp = face_offset_displacements(part, offs)
        for v in part.vertices:
            assert np.allclose(disp[v.name][:, 0], delta)
        for e in part.edges:
            perp = delta - (delta @ e.direction) * e.direction
            assert np.allclose(disp[e.name][:, 0], perp)
    apex = [v for v in part_from_trimesh(pyramid, "pyr").vertices if v.position[2] > 1]
    assert len(apex[0].faces) == 4


def test_face_offset_planar_and_errors():
    peg = planar_peg("peg", 2, 3)
    disp = face_offset_displacements(peg, {"side_xp": [0.5]})
    side = peg.feature("side_xp")
    assert np.allclose(disp[side.name], [[0.5], [0], [0]])
    for alias in ("corner_bottom_xp", "corner_top_xp"):
        assert np.allclose(disp[peg.feature(alias).name], [[0.5], [0], [0]])
    assert peg.feature("corner_bottom_xn").name not in disp
    with pytest.raises(InputError, match="no feature"):
        face_offset_displacements(peg, {"side_zz": [1.0]})
    with pytest.raises(InputError, match="not a face"):
        face_offset_displacements(box("b", (1, 1, 1)), {"b.V0": [1.0]})
    with pytest.raises(InputError, match="columns"):
        face_offset_displacements(box("b", (1, 1, 1)), {"top": [1.0], "bottom": [1.0, 2.0]})
