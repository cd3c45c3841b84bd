"""Overlap test of posed polyhedra by separating axes (ground truth for LEGAL, DESIGN §5).

A polyhedron is given as a union of convex pieces (a convex decomposition: the block with a
hole is four boxes); two polyhedra overlap iff some pair of pieces does.  Two convex pieces are
disjoint iff some axis separates their projections (the separating-axis theorem); for convex
polytopes the face normals of both and the cross products of their edge directions are enough
(3-D; in the plane the edge normals).  The **signed separation**

    s(A, B) = max over candidate axes u (unit) of  max(min_B u·y − max_A u·x,  min_A − max_B)

is ``> 0`` iff the interiors are disjoint (then ``s`` is a lower bound of their distance), ``= 0``
when they touch, and ``< 0`` iff the interiors overlap, ``−s`` then being the exact penetration
depth (the minimum translation that separates them is along a face normal of the Minkowski
difference, which is among the candidates).  For unions, ``s = min`` over piece pairs.

Everything is vectorized over a batch of N poses: vertices ``(N, n, d)``.  Float arithmetic:
``s`` is accurate to a few ulps of the coordinates' size; callers decide with a margin.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ConvexPiece",
    "box_piece",
    "convex_piece",
    "exp_map_batch",
    "planar_rotation_batch",
    "pose_pieces",
    "signed_separation",
    "union_separation",
]


@dataclass(frozen=True, eq=False)
class ConvexPiece:
    """A convex polytope (one pose or a batch of N poses).

    Attributes
    ----------
    vertices : ndarray, shape (n, d) or (N, n, d)
    normals : ndarray, shape (f, d) or (N, f, d)
        Unit face normals (3-D) or edge normals (planar); the sign does not matter.
    edges : ndarray, shape (e, 3) or (N, e, 3)
        Edge directions (3-D only; shape (0, 3) or (0, 2) in the plane).
    """

    vertices: np.ndarray
    normals: np.ndarray
    edges: np.ndarray


def _unique_dirs(v: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Unit directions of the rows of ``v``, one per line (``u`` and ``−u`` merged)."""
    out: list[np.ndarray] = []
    for x in v:
        n = float(np.linalg.norm(x))
        if n <= tol:
            continue
        u = x / n
        if not any(abs(float(u @ w)) > 1 - tol for w in out):
            out.append(u)
    d = v.shape[1] if v.ndim == 2 else 3
    return np.array(out, dtype=float).reshape(-1, d)


def convex_piece(points: Sequence[Sequence[float]] | np.ndarray) -> ConvexPiece:
    """The convex hull of points (2-D or 3-D) as a :class:`ConvexPiece`.

    Parameters
    ----------
    points : array_like, shape (n, d), d = 2 or 3

    Returns
    -------
    ConvexPiece
        Its hull vertices, face (edge) normals and, in 3-D, edge directions (the triangulation's
        diagonals are included: extra candidate axes never change ``s``).
    """
    from scipy.spatial import ConvexHull

    P = np.asarray(points, dtype=float)
    hull = ConvexHull(P)
    d = P.shape[1]
    normals = _unique_dirs(hull.equations[:, :d])
    verts = P[hull.vertices]
    if d == 2:
        return ConvexPiece(verts, normals, np.zeros((0, 2)))
    e = []
    for s in hull.simplices:
        for a, b in ((0, 1), (1, 2), (2, 0)):
            e.append(P[s[b]] - P[s[a]])
    return ConvexPiece(verts, normals, _unique_dirs(np.array(e)))


def box_piece(lo: Sequence[float], hi: Sequence[float]) -> ConvexPiece:
    """The axis-aligned box ``lo <= x <= hi`` (2-D or 3-D)."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    d = lo_a.size
    grid = np.array(np.meshgrid(*[[0, 1]] * d, indexing="ij")).reshape(d, -1).T
    verts = lo_a + grid * (hi_a - lo_a)
    eye = np.eye(d)
    return ConvexPiece(verts, eye, eye if d == 3 else np.zeros((0, 2)))


def exp_map_batch(omega: np.ndarray) -> np.ndarray:
    """Rotation matrices ``exp([ω]×)`` (Rodrigues' formula) of a batch of rotation vectors.

    Parameters
    ----------
    omega : ndarray, shape (N, 3)

    Returns
    -------
    ndarray, shape (N, 3, 3)
    """
    w = np.asarray(omega, float).reshape(-1, 3)
    th2 = np.einsum("ij,ij->i", w, w)
    th = np.sqrt(th2)
    small = th < 1e-4
    safe = np.where(small, 1.0, th)
    A = np.where(small, 1 - th2 / 6 + th2**2 / 120, np.sin(safe) / safe)
    B = np.where(small, 0.5 - th2 / 24 + th2**2 / 720, (1 - np.cos(safe)) / safe**2)
    K = np.zeros((w.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return np.eye(3) + A[:, None, None] * K + B[:, None, None] * (K @ K)


def planar_rotation_batch(theta: np.ndarray) -> np.ndarray:
    """Counter-clockwise rotations of the x–z plane (conventions.md), shape (N, 2, 2)."""
    t = np.asarray(theta, float).reshape(-1)
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def pose_pieces(pieces: Sequence[ConvexPiece], R: np.ndarray, t: np.ndarray,
                center: np.ndarray) -> list[ConvexPiece]:
    """Move pieces rigidly: ``x ↦ center + t + R (x − center)`` for a batch of N poses.

    Parameters
    ----------
    pieces : sequence of ConvexPiece
        Unbatched pieces, shape (n, d).
    R : ndarray, shape (N, d, d)
    t : ndarray, shape (N, d)
    center : ndarray, shape (d,)

    Returns
    -------
    list of ConvexPiece
        Batched, shapes (N, n, d).
    """
    c = np.asarray(center, float)
    out = []
    for p in pieces:
        v = c + t[:, None, :] + np.einsum("nij,kj->nki", R, p.vertices - c)
        nrm = np.einsum("nij,kj->nki", R, p.normals)
        e = (np.einsum("nij,kj->nki", R, p.edges) if p.edges.shape[0]
             else np.zeros((R.shape[0], 0, p.edges.shape[1])))
        out.append(ConvexPiece(v, nrm, e))
    return out


def _batched(x: np.ndarray, n: int) -> np.ndarray:
    return x if x.ndim == 3 else np.broadcast_to(x, (n, *x.shape))


def signed_separation(a: ConvexPiece, b: ConvexPiece) -> np.ndarray:
    """Signed separation ``s`` of two convex pieces (module docstring), per pose of the batch.

    Parameters
    ----------
    a, b : ConvexPiece
        Batched (N, ·, d) or unbatched (·, d); unbatched pieces are broadcast.

    Returns
    -------
    ndarray, shape (N,)
        ``> 0`` disjoint, ``0`` touching, ``< 0`` overlapping (``−s`` = penetration depth).
    """
    n = max(x.shape[0] if x.ndim == 3 else 1 for x in (a.vertices, b.vertices))
    av, bv = _batched(a.vertices, n), _batched(b.vertices, n)
    axes = [_batched(a.normals, n), _batched(b.normals, n)]
    if av.shape[2] == 3 and a.edges.shape[-2] and b.edges.shape[-2]:
        ea, eb = _batched(a.edges, n), _batched(b.edges, n)
        cr = np.cross(ea[:, :, None, :], eb[:, None, :, :]).reshape(n, -1, 3)
        norm = np.linalg.norm(cr, axis=2, keepdims=True)
        ok = norm[..., 0] > 1e-9
        cr = np.where(ok[..., None], cr / np.where(norm > 0, norm, 1.0), 0.0)
        axes.append(cr)
    else:
        ok = None
    U = np.concatenate(axes, axis=1)                     # (N, m, d)
    pa = np.einsum("nkd,nmd->nmk", av, U)
    pb = np.einsum("nkd,nmd->nmk", bv, U)
    gap = np.maximum(pb.min(2) - pa.max(2), pa.min(2) - pb.max(2))    # (N, m)
    if ok is not None:
        m_face = U.shape[1] - ok.shape[1]
        mask = np.concatenate([np.ones((n, m_face), bool), ok], axis=1)
        gap = np.where(mask, gap, -np.inf)
    result: np.ndarray = gap.max(axis=1)
    return result


def union_separation(a: Sequence[ConvexPiece], b: Sequence[ConvexPiece]) -> np.ndarray:
    """``min`` over piece pairs of :func:`signed_separation`: the unions overlap iff ``< 0``."""
    out: np.ndarray | None = None
    for pa in a:
        for pb in b:
            s = signed_separation(pa, pb)
            out = s if out is None else np.minimum(out, s)
    if out is None:
        raise ValueError("union_separation needs at least one piece on each side")
    return out
