"""Enumeration of primitive contacts at a critical point (paper §2).

"The n primitive contacts P_1, ..., P_n associated with a critical point are enumerated by
detecting coincident features in the clearance-free models.  The vertex-face contacts consist of
all pairs (V, F) where convex vertex V lies within the polygon of face F.  Face-vertex contacts
are similar.  Edge-edge contacts involve pairs (E_1, E_2) of convex edges whose line segments
intersect."  Each pair lists the moving part's feature first.

Rules (lengths within ``tol · size``, size = the larger bounding-box diagonal of the two parts):

* ``vertex_face``: a CONVEX vertex of the moving part lies in a face polygon of the stationary
  part (boundary included, holes excluded); ``face_vertex`` likewise the other way round.
* ``edge_edge``: two CONVEX edges, not parallel, whose segments meet (end points included).
* ``parallel_edge_edge``: two CONVEX edges on a common line whose overlap is longer than the
  tolerance (parallel edges meeting only at an end point are not a contact of their own).
* **Skip rule.**  A non-parallel edge pair that meets at an end point ``V`` of one edge (a vertex
  of that part) is not listed when the other edge bounds a face ``G`` whose plane contains the
  whole first edge and the vertex–face (or face–vertex) pair ``(V, G)`` is listed.  Then the two
  contacts have the same linearized C-surface: eq. (3)'s normal ``v_1 × v_2`` is parallel to
  ``G``'s normal ``n`` (both edges lie in ``G``'s plane) and its contact point ``r_1`` is ``V``,
  so its row ``[v_1×v_2; r_1×(v_1×v_2)]`` equals eq. (2)'s ``[n; r×n]`` up to sign; the primitive
  contact is already represented by ``(V, G)``.  Example (fig. 1b / 3a): the peg's base edge along
  x and the rim edge along y meet only at the peg corner ``V``, which lies on the rim face ``F``
  (listed as V–F); the peg's vertical edge and the rim edge meet at ``V`` on the hole wall ``G_1``
  (listed as V–G_1).
* Planar mode (both parts planar): ``vertex_edge`` (a convex moving vertex on a stationary edge)
  and ``edge_vertex`` (a convex stationary vertex on a moving edge); edges play the faces' part.

Spatial pruning: vertex–face candidates come from a k-d tree of vertex positions queried with
each face's bounding sphere; edge–edge candidates from a k-d tree of points sampled along the
edges (spacing ``s``; two segments within the tolerance have samples within ``s + tol``).
``pruning=False`` tests all pairs (the baseline of ``benchmarks/enumerate_mesh.py``).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import click
import numpy as np
from scipy.spatial import cKDTree

from .errors import InputError
from .parts import DEFAULT_TOL, Convexity, Edge, Face, Part, points_in_face

__all__ = [
    "CONTACT_TYPES",
    "PLANAR_CONTACT_TYPES",
    "FeaturePair",
    "enumerate_contacts",
]

CONTACT_TYPES: tuple[str, ...] = ("vertex_face", "face_vertex", "edge_edge",
                                  "parallel_edge_edge")
PLANAR_CONTACT_TYPES: tuple[str, ...] = ("vertex_edge", "edge_vertex")

_PROGRESS_MIN = 2000  # show a progress bar when a loop has at least this many steps


@dataclass(frozen=True)
class FeaturePair:
    """A primitive contact candidate: its type and the moving and stationary feature names."""

    type: str
    moving: str
    stationary: str


@contextmanager
def _progress(n: int, label: str, show: bool | None) -> Iterator[Any]:
    """A click progress bar on stderr, or a no-op updater when not wanted / not a TTY."""
    want = (n >= _PROGRESS_MIN and sys.stderr.isatty()) if show is None else show
    if not want:
        class _Null:
            def update(self, k: int) -> None:
                pass

        yield _Null()
        return
    with click.progressbar(length=n, label=label, file=sys.stderr) as bar:
        yield bar


# --------------------------------------------------------------------------------------------
# Vertex in face (3-D) and vertex on edge (planar)
# --------------------------------------------------------------------------------------------


def _vertex_face_pairs(
    verts: np.ndarray, faces: tuple[Face, ...], tol_len: float, pruning: bool, bar: Any
) -> list[tuple[int, int]]:
    """(vertex index, face index) pairs with the vertex in the face polygon."""
    out: list[tuple[int, int]] = []
    if len(verts) == 0 or not faces:
        return out
    if pruning:
        tree = cKDTree(verts)
        centers = np.empty((len(faces), 3))
        radii = np.empty(len(faces))
        for j, f in enumerate(faces):
            pts = np.vstack(f.loops)
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            centers[j] = (lo + hi) / 2
            radii[j] = np.linalg.norm(hi - lo) / 2 + 2 * tol_len
        cands = tree.query_ball_point(centers, radii)
    for j, f in enumerate(faces):
        idx = np.asarray(cands[j], dtype=np.int64) if pruning else np.arange(len(verts))
        bar.update(1)
        if idx.size == 0:
            continue
        near = np.abs((verts[idx] - f.point) @ f.normal) <= tol_len
        idx = idx[near]
        if idx.size == 0:
            continue
        inside = points_in_face(f, verts[idx], tol_len)
        out.extend((int(i), j) for i in idx[inside])
    return out


def _point_segment_dist(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((P - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)


def _vertex_edge_pairs(
    verts: np.ndarray, edges: tuple[Edge, ...], tol_len: float, pruning: bool
) -> list[tuple[int, int]]:
    out: list[tuple[int, int]] = []
    if len(verts) == 0 or not edges:
        return out
    tree = cKDTree(verts) if pruning else None
    for j, e in enumerate(edges):
        if tree is not None:
            c = (e.p0 + e.p1) / 2
            idx = np.asarray(tree.query_ball_point(c, e.length / 2 + 2 * tol_len),
                             dtype=np.int64)
        else:
            idx = np.arange(len(verts))
        if idx.size == 0:
            continue
        hit = _point_segment_dist(verts[idx], e.p0, e.p1) <= tol_len
        out.extend((int(i), j) for i in idx[hit])
    return out


# --------------------------------------------------------------------------------------------
# Edge against edge
# --------------------------------------------------------------------------------------------


def _edge_candidates(
    A0: np.ndarray, A1: np.ndarray, B0: np.ndarray, B1: np.ndarray, tol_len: float
) -> tuple[np.ndarray, np.ndarray]:
    """Candidate (i, j) pairs of segments A_i, B_j that may come within tol_len (k-d tree of
    points sampled along the segments)."""
    la = np.linalg.norm(A1 - A0, axis=1)
    lb = np.linalg.norm(B1 - B0, axis=1)
    s = float(np.median(np.concatenate([la, lb])))
    s = max(s, tol_len)

    def samples(P0: np.ndarray, P1: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray,
                                                                            np.ndarray]:
        counts = np.ceil(lengths / s).astype(np.int64) + 1
        owner = np.repeat(np.arange(len(P0)), counts)
        starts = np.cumsum(counts) - counts
        k = np.arange(owner.size) - starts[owner]
        frac = k / (counts[owner] - 1)
        pts = P0[owner] + frac[:, None] * (P1[owner] - P0[owner])
        return pts, owner

    pa, oa = samples(A0, A1, la)
    pb, ob = samples(B0, B1, lb)
    ta, tb = cKDTree(pa), cKDTree(pb)
    pairs = ta.sparse_distance_matrix(tb, s + 2 * tol_len, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    ij = np.unique(np.column_stack([oa[pairs["i"]], ob[pairs["j"]]]), axis=0)
    return ij[:, 0], ij[:, 1]


def _classify_edge_pairs(
    A0: np.ndarray, A1: np.ndarray, B0: np.ndarray, B1: np.ndarray, tol_len: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vectorized over pairs (rows): returns (touch, parallel, s, t).

    ``touch``: the segments meet within tol_len (parallel ones: overlap longer than tol_len);
    ``parallel``: on a common line within tol_len; ``s``, ``t``: parameters in [0, 1] of the
    closest points on A and B (non-parallel pairs).
    """
    d1, d2, r = A1 - A0, B1 - B0, A0 - B0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    la, lb = np.sqrt(a), np.sqrt(e)
    # parallel within the length tolerance: the shorter segment's ends lie on the longer's line
    a_longer = la >= lb
    L0 = np.where(a_longer[:, None], A0, B0)
    Ld = np.where(a_longer[:, None], d1, d2)
    S0 = np.where(a_longer[:, None], B0, A0)
    S1 = np.where(a_longer[:, None], B1, A1)
    Ll = np.maximum(la, lb)
    u = Ld / Ll[:, None]

    def line_dist(P: np.ndarray) -> np.ndarray:
        w = P - L0
        return np.linalg.norm(w - np.einsum("ij,ij->i", w, u)[:, None] * u, axis=1)

    parallel = (line_dist(S0) <= tol_len) & (line_dist(S1) <= tol_len)
    s0 = np.einsum("ij,ij->i", S0 - L0, u)
    s1 = np.einsum("ij,ij->i", S1 - L0, u)
    overlap = np.minimum(Ll, np.maximum(s0, s1)) - np.maximum(0.0, np.minimum(s0, s1))
    # closest points of non-parallel segments (Ericson, Real-Time Collision Detection 5.1.9)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 0, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        lo, hi = t < 0, t > 1
        t = np.clip(t, 0.0, 1.0)
        s = np.where(lo, np.clip(-c / a, 0.0, 1.0), s)
        s = np.where(hi, np.clip((b - c) / a, 0.0, 1.0), s)
    dist = np.linalg.norm((A0 + s[:, None] * d1) - (B0 + t[:, None] * d2), axis=1)
    touch = np.where(parallel, overlap > tol_len, dist <= tol_len)
    return touch, parallel, s, t


# --------------------------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------------------------


def enumerate_contacts(
    moving: Part,
    stationary: Part,
    *,
    tol: float | None = None,
    pruning: bool = True,
    progress: bool | None = None,
) -> list[FeaturePair]:
    """Enumerate the primitive contacts of two parts posed at a critical point (paper §2).

    Parameters
    ----------
    moving, stationary : Part
        Both in the world frame at the critical pose, clearance-free; both 3-D or both planar.
    tol : float, optional
        Length tolerance relative to the larger part size (default
        :data:`fmkernel.parts.DEFAULT_TOL`).
    pruning : bool
        Use spatial pruning (k-d trees); False tests all pairs (benchmark baseline).
    progress : bool, optional
        Show a progress bar on stderr; default: only for long runs on a terminal.

    Returns
    -------
    list of FeaturePair
        Sorted by type (in the order of :data:`CONTACT_TYPES` / :data:`PLANAR_CONTACT_TYPES`),
        then by the moving and stationary features' name order.  The rules (including the skip
        rule for edge pairs meeting at a vertex) are in the module docstring.

    Raises
    ------
    InputError
        A planar part with a 3-D part, or a bad tolerance.
    """
    if moving.planar != stationary.planar:
        raise InputError(
            f"part {moving.name!r} is {'planar' if moving.planar else '3-D'} but "
            f"{stationary.name!r} is {'planar' if stationary.planar else '3-D'}",
            fix="use planar generators for both parts or 3-D parts for both",
        )
    rel = DEFAULT_TOL if tol is None else tol
    if not (isinstance(rel, int | float) and math.isfinite(rel) and 0 < rel < 0.1):
        raise InputError(f"tolerance must be a small positive number, got {tol!r}",
                         field="tol", fix="give e.g. 1e-6 (relative to the part size)")
    tol_len = rel * max(moving.scale, stationary.scale)
    if moving.planar:
        return _enumerate_planar(moving, stationary, tol_len, pruning)
    return _enumerate_3d(moving, stationary, tol_len, pruning, progress)


def _convex_vertices(part: Part) -> tuple[list[int], np.ndarray]:
    idx = [i for i, v in enumerate(part.vertices) if v.convexity is Convexity.CONVEX]
    pos = np.array([part.vertices[i].position for i in idx]).reshape(-1, 3)
    return idx, pos


def _enumerate_planar(moving: Part, stationary: Part, tol_len: float,
                      pruning: bool) -> list[FeaturePair]:
    out: list[FeaturePair] = []
    mi, mpos = _convex_vertices(moving)
    for i, j in sorted(_vertex_edge_pairs(mpos, stationary.edges, tol_len, pruning)):
        out.append(FeaturePair("vertex_edge", moving.vertices[mi[i]].name,
                               stationary.edges[j].name))
    si, spos = _convex_vertices(stationary)
    found = sorted((j, i) for i, j in _vertex_edge_pairs(spos, moving.edges, tol_len, pruning))
    for j, i in found:
        out.append(FeaturePair("edge_vertex", moving.edges[j].name,
                               stationary.vertices[si[i]].name))
    return out


def _enumerate_3d(moving: Part, stationary: Part, tol_len: float, pruning: bool,
                  progress: bool | None) -> list[FeaturePair]:
    mi, mpos = _convex_vertices(moving)
    si, spos = _convex_vertices(stationary)
    me = [e for e in moving.edges if e.convexity is Convexity.CONVEX]
    se = [e for e in stationary.edges if e.convexity is Convexity.CONVEX]
    n_steps = len(stationary.faces) + len(moving.faces) + 1
    with _progress(n_steps, "enumerating contacts", progress) as bar:
        vf = _vertex_face_pairs(mpos, stationary.faces, tol_len, pruning, bar)
        fv = _vertex_face_pairs(spos, moving.faces, tol_len, pruning, bar)
        vf_names = {(moving.vertices[mi[i]].name, stationary.faces[j].name) for i, j in vf}
        fv_names = {(moving.faces[j].name, stationary.vertices[si[i]].name) for i, j in fv}
        ee: list[tuple[int, int, bool]] = []
        if me and se:
            A0 = np.array([e.p0 for e in me])
            A1 = np.array([e.p1 for e in me])
            B0 = np.array([e.p0 for e in se])
            B1 = np.array([e.p1 for e in se])
            chunks: Iterable[tuple[np.ndarray, np.ndarray]]
            if pruning:
                chunks = [_edge_candidates(A0, A1, B0, B1, tol_len)]
            else:
                chunks = _all_pairs(len(me), len(se))
            for ii, jj in chunks:
                if ii.size == 0:
                    continue
                touch, par, s, t = _classify_edge_pairs(A0[ii], A1[ii], B0[jj], B1[jj],
                                                        tol_len)
                for k in np.flatnonzero(touch):
                    i, j = int(ii[k]), int(jj[k])
                    if par[k]:
                        ee.append((i, j, True))
                    elif not _covered(me[i], se[j], float(s[k]), float(t[k]), moving,
                                      stationary, vf_names, fv_names, tol_len):
                        ee.append((i, j, False))
            bar.update(1)
    m_order = {f.name: k for k, f in enumerate(moving.all_features())}
    s_order = {f.name: k for k, f in enumerate(stationary.all_features())}
    out = [FeaturePair("vertex_face", a, b) for a, b in vf_names]
    out += [FeaturePair("face_vertex", a, b) for a, b in fv_names]
    out += [FeaturePair("parallel_edge_edge" if p else "edge_edge", me[i].name, se[j].name)
            for i, j, p in ee]
    rank = {t: k for k, t in enumerate(CONTACT_TYPES)}
    out.sort(key=lambda fp: (rank[fp.type], m_order[fp.moving], s_order[fp.stationary]))
    return out


def _all_pairs(n: int, m: int, chunk: int = 1_000_000) -> Iterator[tuple[np.ndarray,
                                                                          np.ndarray]]:
    rows = max(1, chunk // max(1, m))
    for i0 in range(0, n, rows):
        i1 = min(n, i0 + rows)
        ii = np.repeat(np.arange(i0, i1), m)
        jj = np.tile(np.arange(m), i1 - i0)
        yield ii, jj


def _covered(e1: Edge, e2: Edge, s: float, t: float, moving: Part, stationary: Part,
             vf: set[tuple[str, str]], fv: set[tuple[str, str]], tol_len: float) -> bool:
    """The skip rule: the pair meets at an end vertex of one edge whose vertex–face (face–vertex)
    contact with a face of the other edge, whose plane contains the first edge, is listed."""
    def end(e: Edge, u: float) -> tuple[str, np.ndarray] | None:
        L = e.length
        if u * L <= tol_len:
            return e.vertices[0], e.p1
        if (1 - u) * L <= tol_len:
            return e.vertices[1], e.p0
        return None

    hit = end(e1, s)
    if hit is not None:
        vname, other = hit
        for fname in e2.faces:
            g = stationary.feature(fname)
            assert isinstance(g, Face)
            if (vname, g.name) in vf and abs((other - g.point) @ g.normal) <= tol_len:
                return True
    hit = end(e2, t)
    if hit is not None:
        wname, other = hit
        for fname in e1.faces:
            g = moving.feature(fname)
            assert isinstance(g, Face)
            if (g.name, wname) in fv and abs((other - g.point) @ g.normal) <= tol_len:
                return True
    return False
