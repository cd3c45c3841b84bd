"""Part model: closed polyhedral solids with planar polygonal faces (paper §2).

A :class:`Part` is the boundary model the paper's enumeration of primitive contacts works on
(§2: "vertex-face, face-vertex, or edge-edge pairs ... involving convex vertices and edges"):

* **faces** are maximal planar polygons: coplanar adjacent mesh triangles are merged (a face may
  have holes, such as the annular rim face of a block with a through-hole);
* **edges** are the maximal straight segments between two non-coplanar faces, each with its
  :class:`Convexity` from the dihedral angle and the outward normals;
* **vertices** are the points where three or more faces meet, with their convexity (convex when
  the solid near them is a convex cone, concave when its complement is, mixed for a saddle).

Feature names are ``<part>.V<i>``, ``<part>.E<i>`` and ``<part>.F<i>``.  The numbering is derived
from the geometry only (lexicographic order of rounded coordinates), never from the order of the
triangles in the file, so reloading the same file gives the same names.  Generators
(:mod:`fmkernel.generators`) add alias names such as ``block.wall_xp``; both names resolve.

Planar parts (``planar=True``) are polygons in the x–z plane (y = 0, see ``docs/conventions.md``).
Their vertices and edges are the polygon's; they have no faces: for contact purposes an edge plays
the part of a face and carries an outward in-plane normal :attr:`Edge.normal`.

All arrays are float64 and read-only.  Lengths are in the units of the source; tolerances are
relative to the part size :attr:`Part.scale` (the length of the bounding-box diagonal).
"""

from __future__ import annotations

import difflib
import enum
import fnmatch
import math
import os
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import InputError

__all__ = [
    "DEFAULT_TOL",
    "Convexity",
    "Edge",
    "Face",
    "Feature",
    "Part",
    "Vertex",
    "check_coordinates",
    "face_offset_displacements",
    "load_part",
    "part_from_trimesh",
    "planar_part",
    "points_in_face",
    "triangulate_simple_polygon",
]

DEFAULT_TOL = 1e-6
"""Default length tolerance, relative to the part size (bounding-box diagonal)."""

_ROUND = 1e6  # naming: coordinates are rounded to 1e-6 of the part size before sorting


class Convexity(enum.Enum):
    """Convexity of a vertex or an edge.

    ``CONVEX``: the solid near the feature is a convex cone (edge: interior dihedral angle < π).
    ``CONCAVE``: the complement of the solid near the feature is a convex cone.
    ``FLAT``: an edge between coplanar faces (merged away in a :class:`Part`); planar parts' edges.
    ``MIXED``: a saddle vertex, with both convex and concave incident edges.
    """

    CONVEX = "convex"
    CONCAVE = "concave"
    FLAT = "flat"
    MIXED = "mixed"


def _ro(a: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Vertex:
    """A vertex of a part.

    Attributes
    ----------
    name : str
        ``<part>.V<i>``.
    position : ndarray, shape (3,)
        World (or part-frame) coordinates.
    convexity : Convexity
        CONVEX, CONCAVE or MIXED.
    faces, edges : tuple of str
        Names of the incident faces and edges (planar parts: no faces, the two polygon edges).
    """

    name: str
    position: np.ndarray
    convexity: Convexity
    faces: tuple[str, ...]
    edges: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class Edge:
    """An edge: a maximal straight segment between two non-coplanar faces.

    Attributes
    ----------
    name : str
        ``<part>.E<i>``.
    p0, p1 : ndarray, shape (3,)
        End points.  3-D parts: ``p0`` is the lexicographically smaller end.  Planar parts: the
        polygon is counter-clockwise (x right, z up) and the edge runs from ``p0`` to ``p1``
        along it, so the solid lies to the left of ``p1 - p0``.
    faces : tuple of str
        The two faces meeting at the edge, in name order (planar parts: empty).
    convexity : Convexity
        CONVEX or CONCAVE (FLAT for planar parts' edges).
    vertices : tuple of str
        Names of the end vertices ``(at p0, at p1)``.
    normal : ndarray, shape (3,)
        Planar parts: the outward unit normal in the x–z plane; 3-D parts: zero.
    """

    name: str
    p0: np.ndarray
    p1: np.ndarray
    faces: tuple[str, ...]
    convexity: Convexity
    vertices: tuple[str, str]
    normal: np.ndarray = field(default_factory=lambda: _ro(np.zeros(3)))

    @property
    def direction(self) -> np.ndarray:
        """Unit vector along ``p1 - p0``, shape (3,)."""
        d = self.p1 - self.p0
        return d / np.linalg.norm(d)

    @property
    def length(self) -> float:
        """Length of the segment."""
        return float(np.linalg.norm(self.p1 - self.p0))


@dataclass(frozen=True, eq=False)
class Face:
    """A planar polygonal face, possibly with holes.

    Attributes
    ----------
    name : str
        ``<part>.F<i>``.
    normal : ndarray, shape (3,)
        Unit outward normal ``n``.
    point : ndarray, shape (3,)
        A point of the face plane (the mean of the outer loop's vertices).
    polygon : ndarray, shape (k, 3)
        Outer loop, counter-clockwise seen from outside (right-hand rule about ``normal``).
    holes : tuple of ndarray, each shape (k_i, 3)
        Inner loops, clockwise seen from outside (the face lies to the left of every loop).
    vertices : tuple of str
        Vertex names of the outer loop in order, then those of each hole.
    edges : tuple of str
        Names of the bounding edges.
    """

    name: str
    normal: np.ndarray
    point: np.ndarray
    polygon: np.ndarray
    holes: tuple[np.ndarray, ...]
    vertices: tuple[str, ...]
    edges: tuple[str, ...]

    @property
    def offset(self) -> float:
        """Plane offset ``n · point`` (the plane is ``n · x = offset``)."""
        return float(self.normal @ self.point)

    @property
    def loops(self) -> tuple[np.ndarray, ...]:
        """The outer loop followed by the holes."""
        return (self.polygon, *self.holes)


Feature = Vertex | Edge | Face


@dataclass(frozen=True, eq=False)
class Part:
    """A closed polyhedral part (or a planar polygon part).

    Attributes
    ----------
    name : str
        Part name, the prefix of every feature name.
    vertices, edges, faces : tuple
        The features, in name order (``V0, V1, ...``).
    planar : bool
        True for a polygon in the x–z plane.
    source : str
        File or generator the part came from (used in error messages).
    aliases : Mapping[str, str]
        Alias full name (``block.wall_xp``) → canonical full name (``block.F7``).
    groups : Mapping[str, tuple[str, ...]]
        Group full name (``block.walls``) → canonical feature names.
    repairs : tuple of str
        What ``repair=True`` changed in the source mesh (empty if nothing).
    """

    name: str
    vertices: tuple[Vertex, ...]
    edges: tuple[Edge, ...]
    faces: tuple[Face, ...]
    planar: bool
    source: str
    aliases: Mapping[str, str] = field(default_factory=dict)
    groups: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    repairs: tuple[str, ...] = ()
    source_mesh: trimesh.Trimesh | None = field(default=None, repr=False)

    @cached_property
    def _index(self) -> dict[str, Feature]:
        out: dict[str, Feature] = {}
        for feats in (self.vertices, self.edges, self.faces):
            for f in feats:
                out[f.name] = f
        for alias, canonical in self.aliases.items():
            out[alias] = out[canonical]
        return out

    def _full(self, name: str) -> str:
        return name if name.startswith(self.name + ".") else f"{self.name}.{name}"

    def feature(self, name: str) -> Feature:
        """Look a feature up by canonical or alias name (with or without the part prefix).

        Raises
        ------
        InputError
            Unknown name; the message lists close names.
        """
        idx = self._index
        full = self._full(name)
        if full in idx:
            return idx[full]
        close = difflib.get_close_matches(full, list(idx), n=5, cutoff=0.6)
        hint = f"; close names: {', '.join(close)}" if close else ""
        raise InputError(
            f"part {self.name!r} has no feature {name!r}{hint}",
            source=self.source or None,
            fix=f"use a name such as {self.name}.V0, {self.name}.E0, {self.name}.F0 or an alias "
            f"({', '.join(sorted(self.aliases)[:6]) or 'none defined'})",
        )

    def names_of(self, feature_name: str) -> tuple[str, ...]:
        """All names (canonical first, then aliases) of a feature."""
        canonical = self.feature(feature_name).name
        return (canonical, *sorted(a for a, c in self.aliases.items() if c == canonical))

    def select(self, selector: str | Sequence[str]) -> tuple[str, ...]:
        """Canonical names matched by a selector.

        A selector is an exact name, an alias, a group name (``block.walls``) or a glob pattern
        (``block.wall_*``, ``peg.F*``), with or without the part prefix; a list of selectors
        selects the union.  The result is in name order without duplicates.

        Raises
        ------
        InputError
            A selector matches nothing.
        """
        sels = [selector] if isinstance(selector, str) else list(selector)
        idx = self._index
        found: set[str] = set()
        for sel in sels:
            full = self._full(sel)
            if full in self.groups:
                found.update(self.groups[full])
            elif full in idx:
                found.add(idx[full].name)
            elif any(ch in full for ch in "*?["):
                hits = {idx[n].name for n in idx if fnmatch.fnmatchcase(n, full)}
                for g, members in self.groups.items():
                    if fnmatch.fnmatchcase(g, full):
                        hits.update(members)
                if not hits:
                    raise InputError(
                        f"selector {sel!r} matches no feature of part {self.name!r}",
                        source=self.source or None,
                        fix="check the pattern; names are like "
                        f"{self.name}.F3 or aliases such as "
                        f"{', '.join(sorted(self.aliases)[:4]) or '(none)'}",
                    )
                found.update(hits)
            else:
                self.feature(sel)  # raises with close names
        order = {n: i for i, n in enumerate(f.name for f in self.all_features())}
        return tuple(sorted(found, key=lambda n: order[n]))

    def all_features(self) -> tuple[Feature, ...]:
        """Vertices, then edges, then faces."""
        return (*self.vertices, *self.edges, *self.faces)

    @cached_property
    def scale(self) -> float:
        """Length of the bounding-box diagonal."""
        pts = np.array([v.position for v in self.vertices])
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))

    @cached_property
    def mesh(self) -> trimesh.Trimesh:
        """A triangle mesh of the part (planar parts: the polygon extruded along y)."""
        if self.source_mesh is not None:
            return self.source_mesh
        return _extrude_planar(self)

    def transformed(self, R: Any, t: Any) -> Part:
        """The part moved rigidly by ``x -> R x + t`` (names, aliases and groups kept).

        Parameters
        ----------
        R : array_like, shape (3, 3)
            A rotation matrix (orthonormal, det +1).  Planar parts: must keep the y axis.
        t : array_like, shape (3,)
            Translation (planar parts: t_y = 0).
        """
        R = np.asarray(R, dtype=np.float64).reshape(3, 3)
        t = np.asarray(t, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            raise InputError("pose contains NaN or infinity", source=self.source or None,
                             fix="give finite numbers")
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise InputError("pose rotation is not a rotation matrix", source=self.source or None,
                             fix="give an orthonormal matrix with determinant +1")
        if self.planar and (not np.allclose(R[:, 1], [0, 1, 0], atol=1e-12) or abs(t[1]) > 0):
            raise InputError("a planar part can only move in the x–z plane",
                             source=self.source or None,
                             fix="rotate about y only and give t_y = 0")

        def P(p: np.ndarray) -> np.ndarray:
            return _ro(p @ R.T + t)

        def N(n: np.ndarray) -> np.ndarray:
            return _ro(n @ R.T)

        verts = tuple(Vertex(v.name, P(v.position), v.convexity, v.faces, v.edges)
                      for v in self.vertices)
        edges = tuple(Edge(e.name, P(e.p0), P(e.p1), e.faces, e.convexity, e.vertices, N(e.normal))
                      for e in self.edges)
        faces = tuple(Face(f.name, N(f.normal), P(f.point), P(f.polygon),
                           tuple(P(h) for h in f.holes), f.vertices, f.edges) for f in self.faces)
        mesh = None
        if self.source_mesh is not None:
            mesh = self.source_mesh.copy()
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = t
            mesh.apply_transform(T)
        return Part(self.name, verts, edges, faces, self.planar, self.source, self.aliases,
                    self.groups, self.repairs, mesh)

    def with_aliases(
        self, aliases: Mapping[str, str], groups: Mapping[str, Sequence[str]] | None = None
    ) -> Part:
        """A copy with alias names (short or full) → feature names added, and groups."""
        al = dict(self.aliases)
        for a, c in aliases.items():
            al[self._full(a)] = self.feature(c).name
        gr = dict(self.groups)
        for g, members in (groups or {}).items():
            gr[self._full(g)] = tuple(self.feature(m).name for m in members)
        return Part(self.name, self.vertices, self.edges, self.faces, self.planar, self.source,
                    al, gr, self.repairs, self.source_mesh)


# --------------------------------------------------------------------------------------------
# Building a Part from a triangle mesh
# --------------------------------------------------------------------------------------------


def _check_name(name: str, source: str) -> None:
    if not isinstance(name, str) or not name or "." in name or not name.replace("_", "a").replace(
        "-", "a"
    ).isalnum():
        raise InputError(f"bad part name {name!r}", source=source or None,
                         fix="use letters, digits, '_' or '-' (no dots), e.g. 'peg'")


def _validate_mesh(mesh: trimesh.Trimesh, src: str, repair: bool, tol_len: float) -> list[str]:
    """Reject (or repair) meshes that are not closed 2-manifolds with consistent outward winding.

    Returns the list of repairs made.
    """
    changes: list[str] = []
    if len(mesh.faces) == 0:
        raise InputError("the mesh has no triangles", source=src,
                         fix="check the file; export the solid as a closed triangle mesh")
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError("the mesh has NaN or infinite vertex coordinates", source=src,
                         fix="re-export the mesh from the CAD tool")

    def fix_hint(what: str) -> str:
        return f"{what}, or pass repair=True (plan: repair = true) to let trimesh try"

    # degenerate triangles and zero-length edges
    edge_len = np.linalg.norm(
        mesh.vertices[mesh.edges_unique[:, 0]] - mesh.vertices[mesh.edges_unique[:, 1]], axis=1
    )
    short = np.flatnonzero(edge_len <= tol_len)
    if short.size:
        if not repair:
            p = mesh.vertices[mesh.edges_unique[short[0]]][0]
            raise InputError(
                f"{short.size} zero-length edge(s) (shorter than {tol_len:.3g}), e.g. at "
                f"({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g})",
                source=src, fix=fix_hint("merge the duplicate vertices in the CAD export"),
            )
        n0 = len(mesh.vertices)
        digits = max(0, int(-math.floor(math.log10(max(tol_len, 1e-300)))))
        mesh.merge_vertices(digits_vertex=digits)
        changes.append(f"merged {n0 - len(mesh.vertices)} vertices closer than {tol_len:.3g}")
    area = mesh.area_faces
    tiny = np.flatnonzero(area <= tol_len * tol_len)
    if tiny.size:
        if not repair:
            raise InputError(
                f"{tiny.size} zero-area triangle(s), e.g. triangle {int(tiny[0])}",
                source=src, fix=fix_hint("remove the degenerate triangles"),
            )
        mesh.update_faces(area > tol_len * tol_len)
        mesh.remove_unreferenced_vertices()
        changes.append(f"removed {tiny.size} zero-area triangles")
    if repair:
        uniq = mesh.unique_faces()
        if not np.all(uniq):
            mesh.update_faces(uniq)
            changes.append(f"removed {int((~uniq).sum())} duplicate triangles")
    # manifold and closed
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    if np.any(counts > 2):
        raise InputError(
            f"the mesh is not manifold: {int((counts > 2).sum())} edge(s) are shared by more "
            "than two triangles",
            source=src, fix="split the touching solids into separate parts (repair cannot fix "
            "this)",
        )
    if not np.any(counts == 1):
        _check_vertex_fans(mesh, src)
    if np.any(counts == 1):
        if not repair:
            raise InputError(
                f"the mesh is not closed (not watertight): {int((counts == 1).sum())} boundary "
                "edge(s)",
                source=src, fix=fix_hint("export a closed solid"),
            )
        n0 = len(mesh.faces)
        trimesh.repair.fill_holes(mesh)
        changes.append(f"filled holes with {len(mesh.faces) - n0} triangles")
        if not mesh.is_watertight:
            raise InputError("the mesh is not closed and trimesh could not fill its holes",
                             source=src, fix="export a closed solid")
    if not mesh.is_winding_consistent:
        if not repair:
            raise InputError("the triangles' winding is inconsistent", source=src,
                             fix=fix_hint("re-export with consistent outward normals"))
        trimesh.repair.fix_winding(mesh)
        changes.append("made the triangle winding consistent")
        if not mesh.is_winding_consistent:
            raise InputError("trimesh could not make the winding consistent", source=src,
                             fix="re-export with consistent outward normals")
    if mesh.volume < 0:
        if not repair:
            raise InputError("the mesh is inside out (normals point inward)", source=src,
                             fix=fix_hint("flip the normals"))
        mesh.invert()
        changes.append("inverted the mesh (normals pointed inward)")
    return changes


def _check_vertex_fans(mesh: trimesh.Trimesh, src: str) -> None:
    """Reject non-manifold vertices: the triangles around every vertex must form one fan
    (two solids touching at a single vertex do not)."""
    T = np.asarray(mesh.faces)
    adj = np.asarray(mesh.face_adjacency)
    shared = np.asarray(mesh.face_adjacency_edges)
    if len(adj) == 0:
        return
    # corner id = 3 * triangle + position of the vertex in it
    nodes = []
    for col in (0, 1):
        v = shared[:, col]
        k1 = np.argmax(T[adj[:, 0]] == v[:, None], axis=1)
        k2 = np.argmax(T[adj[:, 1]] == v[:, None], axis=1)
        nodes.append((3 * adj[:, 0] + k1, 3 * adj[:, 1] + k2))
    rows = np.concatenate([a for a, _ in nodes])
    cols = np.concatenate([b for _, b in nodes])
    n = 3 * len(T)
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    vert_of_corner = T.reshape(-1)
    pairs = np.unique(np.column_stack([vert_of_corner, label]), axis=0)
    fans = np.bincount(pairs[:, 0], minlength=len(mesh.vertices))
    bad = np.flatnonzero(fans > 1)
    if bad.size:
        p = mesh.vertices[bad[0]]
        raise InputError(
            f"the mesh is not manifold at {bad.size} vertex(es), e.g. ({p[0]:.6g}, {p[1]:.6g}, "
            f"{p[2]:.6g}): solids touch at a single vertex",
            source=src, fix="split the touching solids into separate parts or move them apart "
            "(repair cannot fix this)",
        )


def _key(p: np.ndarray, scale: float) -> tuple[int, ...]:
    return tuple(int(x) for x in np.round(np.asarray(p) / scale * _ROUND))


#: Smallest ratio of a part's size to its distance from the origin: below it float64 keeps
#: fewer than ~7 significant digits of the geometry and the merged faces become noise.
MIN_SIZE_TO_OFFSET = 1e-9


def check_coordinates(vertices: np.ndarray, src: str) -> None:
    """Reject non-finite coordinates and parts whose size is lost in their offset."""
    if vertices.size == 0:
        return
    if not np.all(np.isfinite(vertices)):
        raise InputError("the mesh has a NaN or infinite vertex coordinate", source=src,
                         fix="check the file (every coordinate must be a finite number)")
    size = float(np.max(vertices.max(axis=0) - vertices.min(axis=0)))
    offset = float(np.max(np.abs(vertices)))
    if offset > 0 and size < MIN_SIZE_TO_OFFSET * offset:
        raise InputError(
            f"the part is {offset:.3g} from the origin but only {size:.3g} in size: float64 "
            "coordinates cannot resolve its geometry", source=src,
            fix="place the part near the origin (move the plan's frame), or change the units")


def part_from_trimesh(
    mesh: trimesh.Trimesh,
    name: str,
    *,
    repair: bool = False,
    source: str = "",
    tol: float = DEFAULT_TOL,
) -> Part:
    """Build a :class:`Part` from a closed triangle mesh.

    Coplanar adjacent triangles are merged into planar polygonal faces (single-triangle faces
    included, holes allowed), edges between non-coplanar faces get their convexity from the
    dihedral angle, and features are named in an order derived from the geometry only.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The solid (not modified).
    name : str
        Part name (letters, digits, ``_``, ``-``).
    repair : bool
        Try trimesh's repair utilities on a defective mesh; :attr:`Part.repairs` says what
        changed.  Without it a defective mesh raises.
    source : str
        File or generator name for messages.
    tol : float
        Length tolerance relative to the bounding-box diagonal: adjacent triangles whose
        vertices lie within ``tol·scale`` of a face's plane (that of its largest triangle) are
        merged into that face.

    Raises
    ------
    InputError
        Not closed, not manifold, zero-area triangles, zero-length edges, inconsistent winding,
        inside out, or a face whose boundary pinches; the message names the source and the fix.
    """
    src = source or f"mesh of part {name!r}"
    _check_name(name, src)
    check_coordinates(np.asarray(mesh.vertices, dtype=np.float64), src)
    mesh = trimesh.Trimesh(vertices=np.asarray(mesh.vertices, dtype=np.float64),
                           faces=np.asarray(mesh.faces), process=True)
    if len(mesh.vertices) == 0:
        raise InputError("the mesh is empty", source=src, fix="check the file")
    scale = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    if not scale > 0:
        raise InputError("the mesh has zero size", source=src, fix="check the file and units")
    tol_len = tol * scale
    changes = _validate_mesh(mesh, src, repair, tol_len)

    V = np.asarray(mesh.vertices)
    T = np.asarray(mesh.faces)
    tri_n = np.asarray(mesh.face_normals)
    # --- merge coplanar adjacent triangles -------------------------------------------------
    # Region growing from the largest triangles: a neighbour joins a face when its three
    # vertices lie within tol_len of the seed triangle's plane (a large triangle's plane is
    # well conditioned; sliver triangles' normals are not).
    adj = np.asarray(mesh.face_adjacency)
    adj_edges = np.asarray(mesh.face_adjacency_edges)
    areas = np.asarray(mesh.area_faces)
    nbrs: list[list[int]] = [[] for _ in range(len(T))]
    for a, b in adj:
        nbrs[int(a)].append(int(b))
        nbrs[int(b)].append(int(a))
    group = np.full(len(T), -1, dtype=np.int64)
    n_groups = 0
    Vt = V[T]  # (m, 3, 3)
    for seed in np.argsort(-areas, kind="stable"):
        if group[seed] >= 0:
            continue
        g = n_groups
        n_groups += 1
        n_seed = tri_n[seed]
        off = float(n_seed @ V[T[seed, 0]])
        group[seed] = g
        stack = [int(seed)]
        while stack:
            tri_cur = stack.pop()
            for u in nbrs[tri_cur]:
                if group[u] >= 0 or tri_n[u] @ n_seed <= 0:
                    continue
                if np.max(np.abs(Vt[u] @ n_seed - off)) <= tol_len:
                    group[u] = g
                    stack.append(u)
    members: list[list[int]] = [[] for _ in range(n_groups)]
    for ti, g_of in enumerate(group):
        members[int(g_of)].append(ti)

    # face planes: area-weighted normal
    g_normal = np.zeros((n_groups, 3))
    np.add.at(g_normal, group, tri_n * areas[:, None])
    g_normal /= np.linalg.norm(g_normal, axis=1)[:, None]
    # snap components that are zero within rounding (axis-aligned faces come out exact)
    g_normal[np.abs(g_normal) < 1e-15] = 0.0
    g_normal /= np.linalg.norm(g_normal, axis=1)[:, None]

    vert_groups: list[set[int]] = [set() for _ in range(len(V))]
    for ti, tri in enumerate(T):
        for vi in tri:
            vert_groups[vi].add(int(group[ti]))

    solid_vertex = np.array([len(s) >= 3 for s in vert_groups])

    # --- face boundary loops -----------------------------------------------------------------
    loops_of: list[list[list[int]]] = []
    for g in range(n_groups):
        directed: set[tuple[int, int]] = set()
        for ti in members[g]:
            a, b, c = (int(x) for x in T[ti])
            directed.update({(a, b), (b, c), (c, a)})
        nxt: dict[int, int] = {}
        for a, b in directed:
            if (b, a) in directed:
                continue
            if a in nxt:
                p = V[a]
                raise InputError(
                    f"a face boundary pinches at ({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g}) (two "
                    "boundary loops touch at a vertex)",
                    source=src, fix="model the touching regions as separate faces or move the "
                    "vertex apart",
                )
            nxt[a] = b
        loops: list[list[int]] = []
        seen: set[int] = set()
        for start in sorted(nxt):
            if start in seen:
                continue
            loop = [start]
            seen.add(start)
            cur = nxt[start]
            while cur != start:
                loop.append(cur)
                seen.add(cur)
                cur = nxt[cur]
            kept = [v for v in loop if solid_vertex[v]]
            if len(kept) < 3:
                raise InputError("a face boundary has fewer than three corners", source=src,
                                 fix="check the mesh for slivers")
            loops.append(kept)
        loops_of.append(loops)

    # --- edges: chains of mesh edges between two different faces, split at solid vertices ---
    dir_group: dict[tuple[int, int], int] = {}
    for ti, tri in enumerate(T):
        a, b, c = (int(x) for x in tri)
        g = int(group[ti])
        dir_group[(a, b)] = dir_group[(b, c)] = dir_group[(c, a)] = g
    between = group[adj[:, 0]] != group[adj[:, 1]]
    chains: dict[tuple[int, int], dict[int, list[int]]] = defaultdict(lambda: defaultdict(list))
    for k in np.flatnonzero(between):
        ga, gb = int(group[adj[k, 0]]), int(group[adj[k, 1]])
        u, v = int(adj_edges[k, 0]), int(adj_edges[k, 1])
        key = (min(ga, gb), max(ga, gb))
        chains[key][u].append(v)
        chains[key][v].append(u)
    # (ga, gb, min end, max end) -> (ga, gb, v0, v1, convexity); each chain is walked from
    # both of its ends and kept once
    uniq: dict[tuple[int, int, int, int], tuple[int, int, int, int, Convexity]] = {}
    for (ga, gb), graph in chains.items():
        for start in sorted(graph):
            if not solid_vertex[start]:
                continue
            for first in graph[start]:
                prev, cur = start, first
                while not solid_vertex[cur]:
                    nxt_v = [w for w in graph[cur] if w != prev]
                    if len(nxt_v) != 1:
                        raise InputError("an edge between two faces branches", source=src,
                                         fix="check the mesh for non-manifold geometry")
                    prev, cur = cur, nxt_v[0]
                ekey = (ga, gb, min(start, cur), max(start, cur))
                if ekey in uniq:
                    continue
                # direction of the first mesh edge as traversed by the face ga (solid on its
                # left); convex iff (n_a x n_b) . e_a > 0
                if dir_group.get((start, first)) == ga:
                    e_a = V[first] - V[start]
                else:
                    e_a = V[start] - V[first]
                s_conv = float(np.cross(g_normal[ga], g_normal[gb]) @ e_a)
                conv = Convexity.CONVEX if s_conv > 0 else Convexity.CONCAVE
                uniq[ekey] = (ga, gb, start, cur, conv)

    # --- canonical ordering and names ------------------------------------------------------
    v_order = sorted((int(i) for i in np.flatnonzero(solid_vertex)),
                     key=lambda i: _key(V[i], scale))
    v_name = {int(i): f"{name}.V{k}" for k, i in enumerate(v_order)}

    def face_key(g: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
        outer = [lp for lp in loops_of[g] if _loop_area(V[lp], g_normal[g]) > 0]
        pts = V[outer[0]] if outer else V[loops_of[g][0]]
        return (_key(pts.mean(axis=0), scale), _key(g_normal[g], 1.0))

    f_order = sorted(range(n_groups), key=face_key)
    f_name = {g: f"{name}.F{k}" for k, g in enumerate(f_order)}

    edge_items = []
    for ga, gb, a, b in uniq:
        conv = uniq[(ga, gb, a, b)][4]
        ka, kb = _key(V[a], scale), _key(V[b], scale)
        if kb < ka:
            a, b, ka, kb = b, a, kb, ka
        mid = _key((V[a] + V[b]) / 2, scale)
        edge_items.append(((mid, ka, kb), ga, gb, a, b, conv))
    edge_items.sort(key=lambda it: it[0])

    edges: list[Edge] = []
    v_edges: dict[int, list[str]] = defaultdict(list)
    f_edges: dict[int, list[str]] = defaultdict(list)
    for j, (_, ga, gb, a, b, conv) in enumerate(edge_items):
        en = f"{name}.E{j}"
        fa, fb = sorted((f_name[ga], f_name[gb]), key=_name_index)
        edges.append(Edge(en, _ro(V[a]), _ro(V[b]), (fa, fb), conv, (v_name[a], v_name[b])))
        v_edges[a].append(en)
        v_edges[b].append(en)
        f_edges[ga].append(en)
        f_edges[gb].append(en)

    vertices: list[Vertex] = []
    edge_by_name = {e.name: e for e in edges}
    for i in v_order:
        convs = {edge_by_name[en].convexity for en in v_edges[i]}
        if convs == {Convexity.CONVEX}:
            vc = Convexity.CONVEX
        elif convs == {Convexity.CONCAVE}:
            vc = Convexity.CONCAVE
        else:
            vc = Convexity.MIXED
        vfaces = tuple(sorted((f_name[g] for g in vert_groups[i]), key=_name_index))
        vertices.append(Vertex(v_name[i], _ro(V[i]), vc, vfaces,
                               tuple(sorted(v_edges[i], key=_name_index))))

    faces: list[Face] = []
    for g in f_order:
        n = g_normal[g]
        outer_loops: list[list[int]] = []
        hole_loops: list[list[int]] = []
        for lp in loops_of[g]:
            (outer_loops if _loop_area(V[lp], n) > 0 else hole_loops).append(lp)
        if len(outer_loops) != 1:
            raise InputError(
                f"a planar face has {len(outer_loops)} outer boundaries", source=src,
                fix="check the mesh: coplanar regions must be connected through their interior",
            )
        outer = _rotate_min(outer_loops[0], V, scale)
        holes = sorted((_rotate_min(h, V, scale) for h in hole_loops),
                       key=lambda h: _key(V[h[0]], scale))
        names = tuple(v_name[i] for lp in (outer, *holes) for i in lp)
        faces.append(Face(
            f_name[g], _ro(n), _ro(V[outer].mean(axis=0)), _ro(V[outer]),
            tuple(_ro(V[h]) for h in holes), names,
            tuple(sorted(f_edges[g], key=_name_index)),
        ))
    return Part(name, tuple(vertices), tuple(edges), tuple(faces), False, src, {}, {},
                tuple(changes), mesh)


def _name_index(n: str) -> int:
    return int(n.rsplit(".", 1)[1][1:])


def _rotate_min(loop: list[int], V: np.ndarray, scale: float) -> list[int]:
    """Start a loop at its lexicographically smallest vertex (deterministic)."""
    k = min(range(len(loop)), key=lambda i: _key(V[loop[i]], scale))
    return loop[k:] + loop[:k]


def _loop_area(P: np.ndarray, n: np.ndarray) -> float:
    """Signed area of a closed 3-D loop about normal n (positive = counter-clockwise)."""
    P = np.asarray(P)
    return float(0.5 * np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0) @ n)


def load_part(
    path: str | os.PathLike[str],
    name: str,
    *,
    scale: float = 1.0,
    repair: bool = False,
    tol: float = DEFAULT_TOL,
) -> Part:
    """Load a part from any mesh file trimesh reads (STL, OBJ, PLY, OFF, GLB, ...).

    Parameters
    ----------
    path : path-like
        The mesh file.  Scenes (GLB, multi-object OBJ) are concatenated into one mesh.
    name : str
        Part name.
    scale : float
        Multiply coordinates by this (unit conversion), > 0.
    repair : bool
        See :func:`part_from_trimesh`.
    tol : float
        Relative length tolerance.

    Raises
    ------
    InputError
        Missing or unreadable file, bad scale, or a defective mesh (see
        :func:`part_from_trimesh`); the message names the file and the fix.
    """
    src = os.fspath(path)
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be a positive finite number, got {scale!r}", source=src,
                         field="scale", fix="give e.g. scale = 0.001 for millimetres to metres")
    if not os.path.isfile(src):
        raise InputError("mesh file not found", source=src, fix="check the path (relative paths "
                         "are relative to the plan file)")
    try:
        mesh = trimesh.load(src, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for bad files
        raise InputError(f"cannot read the mesh: {exc}", source=src,
                         fix="give an STL, OBJ, PLY, OFF or GLB file") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError("the file contains no triangle mesh", source=src,
                         fix="give an STL, OBJ, PLY, OFF or GLB file with a closed solid")
    if scale != 1.0:
        mesh = trimesh.Trimesh(vertices=np.asarray(mesh.vertices) * scale, faces=mesh.faces,
                               process=False)
    return part_from_trimesh(mesh, name, repair=repair, source=src, tol=tol)


# --------------------------------------------------------------------------------------------
# Planar parts
# --------------------------------------------------------------------------------------------


def _signed_area_2d(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return float(0.5 * (x @ np.roll(y, -1) - np.roll(x, -1) @ y))


def _check_simple_polygon(P: np.ndarray, src: str, fld: str, tol_len: float) -> None:
    k = len(P)
    if k < 3:
        raise InputError(f"a polygon needs at least 3 vertices, got {k}", source=src, field=fld,
                         fix="give (k, 2) coordinates with k >= 3")
    if not np.all(np.isfinite(P)):
        raise InputError("polygon coordinates contain NaN or infinity", source=src, field=fld,
                         fix="give finite numbers")
    for i in range(k):
        a, b, c = P[i - 1], P[i], P[(i + 1) % k]
        if np.linalg.norm(c - b) <= tol_len:
            raise InputError(f"polygon side {i} has zero length", source=src, field=fld,
                             fix="remove the repeated vertex")
        cr = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if abs(cr) <= tol_len * max(np.linalg.norm(b - a), np.linalg.norm(c - b)):
            raise InputError(f"polygon vertex {i} is collinear with its neighbours", source=src,
                             field=fld, fix=f"remove vertex {i}: it is not a corner")
    A, B = P, np.roll(P, -1, axis=0)
    eps = tol_len * tol_len

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0])

    for i in range(k - 2):
        js = np.arange(i + 2, k if i > 0 else k - 1)
        if js.size == 0:
            continue
        a, b, c, d = A[i], B[i], A[js], B[js]
        o1, o2 = orient(a, b, c), orient(a, b, d)
        o3, o4 = orient(c, d, a[None]), orient(c, d, b[None])
        proper = (o1 * o2 < -eps) & (o3 * o4 < -eps)
        touching = np.zeros(js.size, dtype=bool)
        for p_, q_, r_, o in ((a, b, c, o1), (a, b, d, o2), (c, d, a[None], o3),
                              (c, d, b[None], o4)):
            lo = np.minimum(p_, q_) - tol_len
            hi = np.maximum(p_, q_) + tol_len
            touching |= (np.abs(o) <= eps) & np.all((r_ >= lo) & (r_ <= hi), axis=-1)
        bad = np.flatnonzero(proper | touching)
        if bad.size:
            j = int(js[bad[0]])
            raise InputError(f"polygon sides {i} and {j} intersect (the polygon is not "
                             "simple)", source=src, field=fld,
                             fix="order the vertices along the boundary without crossings")


def triangulate_simple_polygon(P: Any) -> np.ndarray:
    """Ear-clipping triangulation of a simple counter-clockwise polygon.

    Parameters
    ----------
    P : array_like, shape (k, 2)
        Vertices, counter-clockwise, no repeated or collinear vertices.

    Returns
    -------
    ndarray of int, shape (k - 2, 3)
        Counter-clockwise triangles as indices into ``P``.
    """
    P = np.asarray(P, dtype=np.float64)
    idx = list(range(len(P)))
    tris: list[tuple[int, int, int]] = []

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
            b[..., 0] - o[..., 0])

    while len(idx) > 3:
        cur = np.array(idx)
        Q = P[cur]
        prev, nxt = np.roll(Q, 1, axis=0), np.roll(Q, -1, axis=0)
        turn = cross(prev, Q, nxt)
        reflex = Q[turn <= 0]
        clipped = False
        for k in np.flatnonzero(turn > 0):
            a, b, c = prev[k], Q[k], nxt[k]
            if len(reflex):
                inside = (cross(a, b, reflex) >= 0) & (cross(b, c, reflex) >= 0) & (
                    cross(c, a, reflex) >= 0)
                # the ear's own corners are not "inside"
                own = (np.all(reflex == a, axis=1) | np.all(reflex == c, axis=1))
                if np.any(inside & ~own):
                    continue
            m = len(idx)
            tris.append((idx[(k - 1) % m], idx[k], idx[(k + 1) % m]))
            idx.pop(int(k))
            clipped = True
            break
        if not clipped:
            raise InputError("cannot triangulate the polygon (is it simple?)",
                             fix="give a simple polygon without repeated corners")
    tris.append((idx[0], idx[1], idx[2]))
    return np.array(tris, dtype=np.int64)


def planar_part(
    name: str,
    vertices: Any,
    *,
    source: str = "",
    field_name: str = "vertices",
    tol: float = DEFAULT_TOL,
) -> Part:
    """A planar part: a simple polygon in the x–z plane.

    Parameters
    ----------
    name : str
        Part name.
    vertices : array_like, shape (k, 2)
        ``(x, z)`` corners in boundary order, either orientation (stored counter-clockwise
        with x to the right and z up).
    source, field_name : str
        For error messages.
    tol : float
        Relative length tolerance.

    Returns
    -------
    Part
        ``planar=True``; edges carry their outward normal, vertices are CONVEX (interior angle
        < π) or CONCAVE; no faces.
    """
    src = source or f"planar part {name!r}"
    _check_name(name, src)
    try:
        P = np.array(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("polygon vertices must be numbers", source=src, field=field_name,
                         fix="give a list of [x, z] pairs") from None
    if P.ndim != 2 or P.shape[1] != 2:
        raise InputError(f"polygon vertices must have shape (k, 2), got {P.shape}", source=src,
                         field=field_name, fix="give a list of [x, z] pairs")
    if not np.all(np.isfinite(P)):
        raise InputError("polygon coordinates contain NaN or infinity", source=src,
                         field=field_name, fix="give finite numbers")
    scale = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))) if len(P) else 0.0
    if not scale > 0:
        raise InputError("the polygon has zero size", source=src, field=field_name,
                         fix="give at least three distinct corners")
    tol_len = tol * scale
    _check_simple_polygon(P, src, field_name, tol_len)
    # x right, z up: counter-clockwise means positive signed area in (x, z)
    if _signed_area_2d(P) < 0:
        P = P[::-1].copy()
    k = len(P)
    P3 = np.column_stack([P[:, 0], np.zeros(k), P[:, 1]])
    v_order = sorted(range(k), key=lambda i: _key(P3[i], scale))
    v_name = {i: f"{name}.V{j}" for j, i in enumerate(v_order)}
    mids = [(P3[i] + P3[(i + 1) % k]) / 2 for i in range(k)]
    e_order = sorted(range(k), key=lambda i: (_key(mids[i], scale), _key(P3[i], scale)))
    e_name = {i: f"{name}.E{j}" for j, i in enumerate(e_order)}  # edge i: P[i] -> P[i+1]
    edges = []
    for i in e_order:
        a, b = P3[i], P3[(i + 1) % k]
        d = b - a
        n = np.array([d[2], 0.0, -d[0]]) / np.linalg.norm(d)
        edges.append(Edge(e_name[i], _ro(a), _ro(b), (), Convexity.FLAT,
                          (v_name[i], v_name[(i + 1) % k]), _ro(n)))
    verts = []
    for i in v_order:
        a, b, c = P[i - 1], P[i], P[(i + 1) % k]
        turn = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        conv = Convexity.CONVEX if turn > 0 else Convexity.CONCAVE
        verts.append(Vertex(v_name[i], _ro(P3[i]), conv, (),
                            tuple(sorted((e_name[(i - 1) % k], e_name[i]), key=_name_index))))
    return Part(name, tuple(verts), tuple(edges), (), True, src)


def _extrude_planar(part: Part) -> trimesh.Trimesh:
    """The planar polygon extruded along y over [-w/2, w/2], w = 10% of its size (display)."""
    # recover the counter-clockwise loop from the edges
    by_start = {e.vertices[0]: e for e in part.edges}
    first = part.edges[0]
    loop = [first.p0]
    cur = by_start[first.vertices[1]]
    while cur is not first:
        loop.append(cur.p0)
        cur = by_start[cur.vertices[1]]
    P = np.array(loop)[:, [0, 2]]
    k = len(P)
    w = 0.05 * part.scale
    tris = triangulate_simple_polygon(P)
    verts = np.vstack([np.column_stack([P[:, 0], np.full(k, -w), P[:, 1]]),
                       np.column_stack([P[:, 0], np.full(k, w), P[:, 1]])])
    # polygon CCW in (x, z) seen from -y: front cap (y = -w) has outward normal -y
    faces = [[a, b, c] for a, b, c in tris]
    faces += [[c + k, b + k, a + k] for a, b, c in tris]
    for i in range(k):
        j = (i + 1) % k
        faces += [[i, i + k, j + k], [i, j + k, j]]
    mesh = trimesh.Trimesh(vertices=verts, faces=np.array(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


# --------------------------------------------------------------------------------------------
# Point-in-face test
# --------------------------------------------------------------------------------------------


def points_in_face(face: Face, points: Any, tol_len: float) -> np.ndarray:
    """Which points lie in a face polygon (holes excluded, boundary included within tol).

    Parameters
    ----------
    face : Face
    points : array_like, shape (p, 3)
    tol_len : float
        Absolute length tolerance: a point within ``tol_len`` of the plane counts as on it, and
        within ``tol_len`` of the boundary as inside.

    Returns
    -------
    ndarray of bool, shape (p,)
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    on_plane = np.abs((pts - face.point) @ face.normal) <= tol_len
    result = np.zeros(len(pts), dtype=bool)
    idx = np.flatnonzero(on_plane)
    if idx.size == 0:
        return result
    a = np.vstack(face.loops)
    b = np.vstack([np.roll(lp, -1, axis=0) for lp in face.loops])
    drop = int(np.argmax(np.abs(face.normal)))
    keep = [i for i in range(3) if i != drop]
    a2, b2 = a[:, keep], b[:, keep]
    chunk = max(1, 2_000_000 // max(1, len(a)))
    for s0 in range(0, idx.size, chunk):
        sel = idx[s0:s0 + chunk]
        P = pts[sel]
        # distance to the boundary segments (3-D)
        ab = b - a
        ab2 = np.einsum("ij,ij->i", ab, ab)
        tpar = np.clip(np.einsum("pij,ij->pi", P[:, None, :] - a[None], ab) / ab2, 0.0, 1.0)
        closest = a[None] + tpar[..., None] * ab[None]
        near = (np.linalg.norm(P[:, None, :] - closest, axis=2) <= tol_len).any(axis=1)
        # even-odd crossing number in the projection
        q = P[:, keep]
        ya, yb = a2[None, :, 1], b2[None, :, 1]
        straddle = (ya > q[:, None, 1]) != (yb > q[:, None, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = a2[None, :, 0] + (q[:, None, 1] - ya) * (b2[None, :, 0] - a2[None, :, 0]) / (
                yb - ya)
        crossings = (straddle & (xint > q[:, None, 0])).sum(axis=1)
        result[sel] = near | (crossings % 2 == 1)
    return result


# --------------------------------------------------------------------------------------------
# First-order feature displacements from face offsets (paper §2: dr, dr_w)
# --------------------------------------------------------------------------------------------


def face_offset_displacements(
    part: Part, offsets: Mapping[str, Any]
) -> dict[str, np.ndarray]:
    """First-order displacements of the features affected by face offsets.

    Each face named in ``offsets`` moves along its outward normal by ``m·τ`` (``m`` of shape
    (t,)); the other faces stay.  The paper's model errors (§2: ``dr`` of a vertex, ``dr_w`` of a
    face) then follow consistently:

    * a face: its normal offset ``dr_w = m·τ`` → the (t,) vector ``m``;
    * a vertex: ``dr = M τ`` with ``M`` (3, t) solving ``n_i · dr = m_i · τ`` for every incident
      face ``i`` (exact when three independent planes meet, least squares / minimum norm
      otherwise, ``M = pinv(N) [m_i]``);
    * an edge: ``dr = M τ`` (3, t), the minimum-norm (perpendicular to the edge) displacement of
      the edge line from its two faces.

    Planar parts: the edges are the faces; an offset edge's entry is its (3, t) displacement
    ``normal ⊗ m`` (its normal offset is ``edge.normal @ M``), a vertex's comes from its two
    edges.  A constant clearance offset is the case t = 1.

    Parameters
    ----------
    part : Part
    offsets : Mapping[str, array_like]
        Face name (canonical or alias; planar: edge name) → ``m``, shape (t,).

    Returns
    -------
    dict[str, ndarray]
        Canonical feature name → (t,) for faces, (3, t) for vertices and edges; only features
        touched by a nonzero offset appear.
    """
    ms: dict[str, np.ndarray] = {}
    t_dim: int | None = None
    for key, m in offsets.items():
        feat = part.feature(key)
        ok = isinstance(feat, Edge) if part.planar else isinstance(feat, Face)
        if not ok:
            raise InputError(
                f"{key!r} is not a {'edge' if part.planar else 'face'} of part {part.name!r}",
                source=part.source or None,
                fix="offsets apply to faces (planar parts: to edges)",
            )
        arr = np.atleast_1d(np.asarray(m, dtype=np.float64))
        if arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise InputError(f"offset of {key!r} must be a finite vector", fix="give t numbers")
        if t_dim is None:
            t_dim = arr.size
        elif arr.size != t_dim:
            raise InputError(f"offset of {key!r} has {arr.size} columns, others {t_dim}",
                             fix="give every offset the same number of tolerance variables")
        ms[feat.name] = ms.get(feat.name, 0) + arr
    out: dict[str, np.ndarray] = {}
    if t_dim is None:
        return out
    zero = np.zeros(t_dim)
    if part.planar:
        normal = {e.name: e.normal for e in part.edges}
        for en, m in ms.items():
            out[en] = np.outer(normal[en], m)
        for v in part.vertices:
            if not any(en in ms for en in v.edges):
                continue
            N = np.array([normal[en] for en in v.edges])
            rhs = np.array([ms.get(en, zero) for en in v.edges])
            out[v.name] = np.linalg.pinv(N) @ rhs
        return out
    fnormal = {f.name: f.normal for f in part.faces}
    out.update({fn: m.copy() for fn, m in ms.items()})
    for v in part.vertices:
        if not any(fn in ms for fn in v.faces):
            continue
        N = np.array([fnormal[fn] for fn in v.faces])
        rhs = np.array([ms.get(fn, zero) for fn in v.faces])
        out[v.name] = np.linalg.pinv(N) @ rhs
    for e in part.edges:
        if not any(fn in ms for fn in e.faces):
            continue
        N = np.array([fnormal[fn] for fn in e.faces])
        rhs = np.array([ms.get(fn, zero) for fn in e.faces])
        out[e.name] = np.linalg.pinv(N) @ rhs
    return out
