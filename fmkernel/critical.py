"""Critical points of a nominal trajectory and the interpenetration check of poses (paper §2).

A *critical point* is a pose of the moving part at which the set of touching surface features
changes (paper §2, fig. 1a).  A plan gives them explicitly (a pose, or a trajectory parameter
``at``) or asks for ``critical_points = "auto"``: then :func:`find_critical_points` searches every
pure-translation segment of the nominal trajectory.  Along such a segment, with parameter
s ∈ [0, 1], the moving part is translated by ``s·Δ``; the touching set S(s) is given by the
contact enumeration (:func:`fmkernel.enumerate.enumerate_contacts`, the oracle).  S is sampled on
a grid together with the *events* at which some vertex of one part crosses the plane of a face
of the other, or two edge lines of the parts meet (both linear in s for a translation); between
samples with different S the change is located by bisection, and the located parameter is
snapped to the nearest event (so a contact that starts where a vertex reaches a plane is found
at exactly that s, rationalized when a simple fraction lies within 1e-12).

:func:`interpenetration` tests whether two placed parts overlap in volume (not merely touch):
points sampled on each part's surface and pushed a small depth δ inside it are tested against
the other part with the generalized winding number, and counted only when they are deeper than
δ inside it too.  Touching configurations (face on face, edge on face, exact fits) never count.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .plan import Assembly, CriticalPoint, Pose

__all__ = [
    "check_critical_points",
    "check_trajectory",
    "contact_set",
    "critical_points_of",
    "find_critical_points",
    "interpenetration",
    "pose_at",
    "translation_events",
]


# ------------------------------------------------------------------------------------------------
# Trajectory parameters
# ------------------------------------------------------------------------------------------------
def pose_at(trajectory: Sequence[Pose], s: Fraction) -> Pose:
    """The pose at trajectory parameter ``s`` ∈ [0, n − 1] (pose i at s = i).

    Between poses i and i + 1 the translation is interpolated linearly and the rotation by the
    geodesic (slerp); on a pure-translation segment the result is exact.
    """
    s = Fraction(s)
    n = len(trajectory)
    if not 0 <= s <= n - 1:
        raise InputError(f"trajectory parameter {s} outside 0 .. {n - 1}",
                         fix="give a parameter within the trajectory")
    i = min(math.floor(s), n - 2) if n > 1 else 0
    u = s - i
    if u == 0 or n == 1:
        return trajectory[int(s)] if n > 1 else trajectory[0]
    a, b = trajectory[i], trajectory[i + 1]
    t = tuple(a.translation[k] + u * (b.translation[k] - a.translation[k]) for k in range(3))
    if a.same_rotation(b):
        return Pose(rotation=a.rotation, translation=t,  # type: ignore[arg-type]
                    rotation_exact=a.rotation_exact)
    from scipy.spatial.transform import Rotation, Slerp

    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a.R, b.R])))
    r = slerp([float(u)]).as_matrix()[0]
    rot = tuple(tuple(Fraction(float(v)) for v in row) for row in r)
    return Pose(rotation=rot, translation=t, rotation_exact=False)  # type: ignore[arg-type]


def _snap_fraction(x: float) -> Fraction:
    """A simple fraction within 1e-12 of ``x`` if there is one, else x's exact value."""
    q = Fraction(x).limit_denominator(10**6)
    if abs(float(q) - x) <= 1e-12:
        return q
    return Fraction(x)


# ------------------------------------------------------------------------------------------------
# Contact sets and events
# ------------------------------------------------------------------------------------------------
def contact_set(asm: Assembly, pose: Pose, *, tol: float | None = None) -> frozenset[Any]:
    """The set of touching feature pairs (the enumeration's FeaturePairs) with the moving part at
    ``pose``, on the clearance-free models."""
    from .enumerate import enumerate_contacts

    return frozenset(enumerate_contacts(asm.moving_at(pose), asm.stationary, tol=tol))


def _face_planes(part: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Normals (k, 3), offsets (k,) and bounding boxes lo, hi (k, 3) of the faces (planar
    parts: of the edges)."""
    if part.planar:
        feats = [e for e in part.edges if np.any(np.asarray(e.normal) != 0)]
        normals = np.array([np.asarray(e.normal, dtype=float) for e in feats]).reshape(-1, 3)
        pts = [np.array([e.p0, e.p1], dtype=float) for e in feats]
    else:
        normals = np.array([np.asarray(f.normal, dtype=float) for f in part.faces]).reshape(-1, 3)
        pts = [np.asarray(f.polygon, dtype=float) for f in part.faces]
    lo = np.array([q.min(axis=0) for q in pts]).reshape(-1, 3)
    hi = np.array([q.max(axis=0) for q in pts]).reshape(-1, 3)
    points = np.array([q[0] for q in pts]).reshape(-1, 3)
    return normals, np.einsum("ij,ij->i", normals, points), lo, hi


def _vertices(part: Any) -> np.ndarray:
    return np.array([np.asarray(v.position, dtype=float) for v in part.vertices]).reshape(-1, 3)


def _chunks(n: int, per: int, budget: int = 1_000_000) -> list[slice]:
    step = max(1, budget // max(per, 1))
    return [slice(i, min(n, i + step)) for i in range(0, n, step)]


def translation_events(moving: Any, stationary: Any, delta: np.ndarray) -> np.ndarray:
    """Parameters s ∈ [0, 1] at which a translation by ``s·delta`` of ``moving`` brings a vertex
    onto a face of the other part (either way round), or two edges into contact.

    A vertex ``v`` meets the plane ``n·x = c`` at ``s = (c − n·v) / (n·delta)`` (a moving face
    plane is ``n·x = c + s n·delta``); the event is kept when the meeting point lies in the face
    polygon's bounding box.  Two edge lines meet where ``(v1 × v2)·(a1 + s·delta − a2) = 0``;
    kept when the translated segments' bounding boxes overlap.  Pairs are processed in chunks.

    Parameters
    ----------
    moving, stationary : Part
        Both in the world frame, the moving part at s = 0.
    delta : (3,) array
        The translation of the segment.

    Returns
    -------
    (k,) array, sorted, unique to 1e-12.
    """
    d = np.asarray(delta, dtype=float)
    pad = 1e-6 * float(max(moving.scale, stationary.scale))
    out: list[np.ndarray] = []
    for verts, (normals, offsets, lo, hi), sign in (
        (_vertices(moving), _face_planes(stationary), 1.0),
        (_vertices(stationary), _face_planes(moving), -1.0),
    ):
        if len(verts) == 0 or len(normals) == 0:
            continue
        nd = normals @ (sign * d)
        ok = np.abs(nd) > 1e-15
        normals, offsets, lo, hi, nd = normals[ok], offsets[ok], lo[ok], hi[ok], nd[ok]
        for sl in _chunks(len(verts), 3 * len(normals)):
            v = verts[sl]
            s = (offsets[None, :] - v @ normals.T) / nd[None, :]            # (m, k)
            P = v[:, None, :] + (sign * s)[..., None] * d                  # meeting points
            inbox = np.all((P >= lo[None] - pad) & (P <= hi[None] + pad), axis=2)
            out.append(s[inbox & (s >= -1e-12) & (s <= 1 + 1e-12)])
    if not moving.planar and len(moving.edges) and len(stationary.edges):
        a1 = np.array([e.p0 for e in moving.edges], dtype=float)
        b1 = np.array([e.p1 for e in moving.edges], dtype=float)
        u1 = np.array([e.direction for e in moving.edges], dtype=float)
        a2 = np.array([e.p0 for e in stationary.edges], dtype=float)
        b2 = np.array([e.p1 for e in stationary.edges], dtype=float)
        u2 = np.array([e.direction for e in stationary.edges], dtype=float)
        lo2, hi2 = np.minimum(a2, b2) - pad, np.maximum(a2, b2) + pad
        for sl in _chunks(len(a1), 9 * len(a2)):
            w = np.cross(u1[sl, None, :], u2[None, :, :])                 # (m, n, 3)
            wd = w @ d
            num = np.einsum("mnk,mnk->mn", w, a2[None, :, :] - a1[sl, None, :])
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.where(np.abs(wd) > 1e-15, num / wd, np.nan)
            lo1 = np.minimum(a1[sl], b1[sl])[:, None, :] + s[..., None] * d
            hi1 = np.maximum(a1[sl], b1[sl])[:, None, :] + s[..., None] * d
            overlap = np.all((lo1 <= hi2[None]) & (hi1 >= lo2[None]), axis=2)
            keep = overlap & np.isfinite(s) & (s >= -1e-12) & (s <= 1 + 1e-12)
            out.append(s[keep])
    if not out:
        return np.zeros(0)
    s_all = np.concatenate(out)
    s_all = np.clip(np.sort(s_all[np.isfinite(s_all)]), 0.0, 1.0)
    if len(s_all) == 0:
        return s_all
    keep_u = np.concatenate([[True], np.diff(s_all) > 1e-12])
    return s_all[keep_u]


# ------------------------------------------------------------------------------------------------
# Critical points
# ------------------------------------------------------------------------------------------------
def critical_points_of(asm: Assembly) -> list[CriticalPoint]:
    """The plan's critical points: the given ones, or those found by
    :func:`find_critical_points` when the plan says ``critical_points = "auto"``."""
    plan = asm.plan
    if plan.critical_auto:
        found = find_critical_points(asm)
        if not found:
            segs = _translation_segments(plan.trajectory)
            raise plan.error(
                "critical_points",
                'critical_points = "auto" found no change of the touching features along the '
                f"trajectory ({len(segs)} of {len(plan.trajectory) - 1} segments are pure "
                "translations and were searched)",
                fix="check the trajectory reaches the stationary part, or give "
                "[[critical_points]] explicitly")
        return found
    out = []
    for c in plan.critical_points:
        if c.pose is not None:
            out.append(CriticalPoint(id=c.id, pose=c.pose, origin="given"))
        else:
            assert c.at is not None
            out.append(CriticalPoint(id=c.id, pose=pose_at(plan.trajectory, c.at),
                                     origin="trajectory", parameter=c.at))
    return out


def _translation_segments(trajectory: Sequence[Pose]) -> list[int]:
    return [i for i in range(len(trajectory) - 1)
            if trajectory[i].same_rotation(trajectory[i + 1])
            and trajectory[i].translation != trajectory[i + 1].translation]


def find_critical_points(
    asm: Assembly,
    *,
    grid: int = 32,
    tol: float | None = None,
    oracle: Callable[[Pose], frozenset[Any]] | None = None,
) -> list[CriticalPoint]:
    """Critical points along the pure-translation segments of the plan's trajectory.

    Parameters
    ----------
    asm : Assembly
    grid : int
        Number of uniform sub-intervals sampled per segment (the translation events are sampled
        as well).
    tol : float, optional
        Enumeration tolerance (relative to part size), passed to the oracle.
    oracle : callable, optional
        ``pose -> frozenset`` of touching feature pairs; default :func:`contact_set`.

    Returns
    -------
    list of CriticalPoint
        In trajectory order, ids ``cp1, cp2, ...``, each where the touching set at the point
        differs from the set just before or just after it.  Segment ends count (a contact that
        starts at the last pose is a critical point); the trajectory's first pose is one only if
        the set changes right after it.
    """
    traj = asm.plan.trajectory
    if oracle is None:
        def oracle(pose: Pose) -> frozenset[Any]:
            return contact_set(asm, pose, tol=tol)

    scale = float(max(asm.moving.scale, asm.stationary.scale))
    found: list[Fraction] = []
    for i in _translation_segments(traj):
        a, b = traj[i], traj[i + 1]
        delta = b.t - a.t
        length = float(np.linalg.norm(delta))
        events = translation_events(asm.moving_at(a), asm.stationary, delta)
        eps = max(1e-13, 1e-11 * scale / length)
        window = max(eps, 1e-5 * scale / length)
        cache: dict[float, frozenset[Any]] = {}

        def at(s: float, i: int = i, cache: dict[float, frozenset[Any]] = cache
               ) -> frozenset[Any]:
            if s not in cache:
                cache[s] = oracle(pose_at(traj, i + _snap_fraction(s)))
            return cache[s]

        changes = _segment_changes(at, events, grid, eps, window)
        for s in sorted(set(changes)):
            q = i + _snap_fraction(s)
            if i > 0 and q == i and found and found[-1] == q:
                continue
            if not found or found[-1] != q:
                found.append(q)
    return [CriticalPoint(id=f"cp{k + 1}", pose=pose_at(traj, q), origin="auto", parameter=q)
            for k, q in enumerate(found)]


def _segment_changes(at: Callable[[float], frozenset[Any]], events: np.ndarray, grid: int,
                     eps: float, window: float) -> list[float]:
    """Parameters in [0, 1] where the touching set ``at(s)`` changes: sample the grid and the
    events, bisect every sample interval whose ends differ, snap each located change."""
    pts = np.unique(np.concatenate([np.linspace(0.0, 1.0, grid + 1), events]))
    changes: list[float] = []

    def bisect(lo: float, hi: float, depth: int = 0) -> None:
        if hi - lo <= eps or depth > 200:
            changes.append(_snap(lo, hi, events, window, at))
            return
        mid = 0.5 * (lo + hi)
        if at(mid) != at(lo):
            bisect(lo, mid, depth + 1)
        if at(mid) != at(hi):
            bisect(mid, hi, depth + 1)

    for lo_, hi_ in itertools.pairwise(pts):
        lo, hi = float(lo_), float(hi_)
        if at(lo) == at(hi):
            continue
        # a single change at an event inside [lo, hi] needs no bisection: the set just before
        # the event is the one at lo and the set just after it the one at hi
        done = False
        for e in events[(events >= lo) & (events <= hi)]:
            e = float(e)
            w = min(window, 0.5 * (hi - lo))
            left, right = max(lo, e - w), min(hi, e + w)
            if at(left) == at(lo) and at(right) == at(hi):   # the change is within w of e
                changes.append(e)
                done = True
                break
        if not done:
            bisect(lo, hi)
    return changes


def _snap(lo: float, hi: float, events: np.ndarray, window: float,
          at: Callable[[float], frozenset[Any]]) -> float:
    """The event nearest the located change [lo, hi] (within ``window``) if the touching set at
    it differs from a side, else the end of [lo, hi] where the new set begins."""
    mid = 0.5 * (lo + hi)
    if len(events):
        near = events[np.abs(events - mid) <= window + (hi - lo)]
        for e in sorted(near, key=lambda x: abs(x - mid)):
            e = float(e)
            if at(e) != at(lo) or at(e) != at(hi):
                return e
    # no event: the first parameter with the later set (or the last with the earlier one)
    return hi if at(hi) else lo


# ------------------------------------------------------------------------------------------------
# Interpenetration
# ------------------------------------------------------------------------------------------------
def _triangles(part: Any) -> np.ndarray:
    mesh = part.mesh
    tris = np.asarray(mesh.vertices, dtype=float)[np.asarray(mesh.faces)]
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    vol = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0
    if vol < 0:
        tris = tris[:, [0, 2, 1]]
    return tris


def _winding(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Generalized winding number (m,) of points (m, 3) w.r.t. a closed outward-oriented
    triangle mesh (n, 3, 3): ≈ 1 inside, ≈ 0 outside (Van Oosterom–Strackee solid angles)."""
    out = np.zeros(len(points))
    chunk = max(1, 250_000 // max(len(tris), 1))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk, None, :]
        A, B, C = tris[None, :, 0] - p, tris[None, :, 1] - p, tris[None, :, 2] - p
        la, lb, lc = (np.linalg.norm(X, axis=2) for X in (A, B, C))
        num = np.einsum("mnk,mnk->mn", A, np.cross(B, C))
        den = (la * lb * lc + np.einsum("mnk,mnk->mn", A, B) * lc
               + np.einsum("mnk,mnk->mn", A, C) * lb + np.einsum("mnk,mnk->mn", B, C) * la)
        out[s:s + chunk] = (2.0 * np.arctan2(num, den)).sum(axis=1) / (4.0 * np.pi)
    return out


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.einsum("mnk,mnk->mn", p - a, ab) / np.maximum(np.einsum("mnk,mnk->mn", ab, ab), 1e-300)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=2)


def _surface_distance(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Euclidean distance (m,) from points to the triangle mesh."""
    out = np.full(len(points), np.inf)
    chunk = max(1, 250_000 // max(len(tris), 1))
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    n = np.cross(b - a, c - a)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk, None, :]
        h = np.einsum("mnk,nk->mn", p - a[None], n)
        q = p - h[..., None] * n[None]
        # inside test by edge signs
        def side(u: np.ndarray, v: np.ndarray, q: np.ndarray = q) -> np.ndarray:
            return np.einsum("mnk,nk->mn", np.cross(v[None] - u[None], q - u[None]), n)
        inside = (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)
        d_plane = np.where(inside, np.abs(h), np.inf)
        d_edge = np.minimum(np.minimum(_seg_dist(p, a[None], b[None]),
                                       _seg_dist(p, b[None], c[None])),
                            _seg_dist(p, c[None], a[None]))
        out[s:s + chunk] = np.minimum(d_plane, d_edge).min(axis=1)
    return out


_BARY_CACHE: dict[int, np.ndarray] = {}


def _bary(k: int) -> np.ndarray:
    """Barycentric coordinates (k², 3) of the centroids of a k-fold subdivided triangle."""
    if k not in _BARY_CACHE:
        pts = []
        for i in range(k):
            for j in range(k - i):
                pts.append(((i + 1 / 3) / k, (j + 1 / 3) / k))
                if i + j < k - 1:
                    pts.append(((i + 2 / 3) / k, (j + 2 / 3) / k))
        uv = np.array(pts)
        _BARY_CACHE[k] = np.column_stack([1 - uv.sum(axis=1), uv])
    return _BARY_CACHE[k]


def _inner_samples(tris: np.ndarray, h: float, delta: float, max_points: int) -> np.ndarray:
    """Points on every triangle at spacing about h, pushed δ inside (against the normal)."""
    edge = np.max(np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2), axis=1)
    ks = np.maximum(1, np.ceil(edge / h)).astype(int)
    while int((ks ** 2).sum()) > max_points and ks.max() > 1:
        ks = np.maximum(1, ks // 2)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    chunks = []
    for k in np.unique(ks):
        sel = ks == k
        w = _bary(int(k))
        pts = np.einsum("bj,tjk->tbk", w, tris[sel]) - delta * n[sel][:, None, :]
        chunks.append(pts.reshape(-1, 3))
    return np.concatenate(chunks) if chunks else np.zeros((0, 3))


def _polygon_edges(part: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planar part: edge endpoints (k, 2) x–z and outward normals (k, 2)."""
    p0 = np.array([[e.p0[0], e.p0[2]] for e in part.edges], dtype=float).reshape(-1, 2)
    p1 = np.array([[e.p1[0], e.p1[2]] for e in part.edges], dtype=float).reshape(-1, 2)
    nm = np.array([[e.normal[0], e.normal[2]] for e in part.edges], dtype=float).reshape(-1, 2)
    return p0, p1, nm


def _inside_2d(points: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Even–odd ray crossing test for points (m, 2) against a polygon's edges."""
    x, z = points[:, 0:1], points[:, 1:2]
    za, zb = p0[None, :, 1], p1[None, :, 1]
    cross = (za > z) != (zb > z)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = p0[None, :, 0] + (z - za) * (p1[None, :, 0] - p0[None, :, 0]) / (zb - za)
    return ((cross & (xi > x)).sum(axis=1) % 2) == 1


def _dist_2d(points: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    p = points[:, None, :]
    ab = (p1 - p0)[None]
    t = np.clip(np.einsum("mnk,mnk->mn", p - p0[None], ab)
                / np.maximum(np.einsum("mnk,mnk->mn", ab, ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (p0[None] + t[..., None] * ab), axis=2).min(axis=1)


def interpenetration(a: Any, b: Any, *, rel_depth: float = 1e-7,
                     max_points: int = 200_000) -> tuple[np.ndarray, float] | None:
    """A point deep inside both placed parts, or None if they only touch or are apart.

    Parameters
    ----------
    a, b : Part
        Both in the world frame.
    rel_depth : float
        δ as a fraction of the larger part's size: sample points are δ inside one part, and count
        only when more than δ inside the other.
    max_points : int
        Cap on the number of surface samples per part.

    Returns
    -------
    (point (3,), depth) or None
        ``depth`` is the witness point's distance to the other part's surface.  Overlaps thinner
        than about 2δ, or narrower than the sample spacing (1/50 of the smaller part's size, or
        one sample per triangle on fine meshes), are not seen.
    """
    scale = float(max(a.scale, b.scale))
    delta = rel_depth * scale
    h = float(min(a.scale, b.scale)) / 50.0
    if a.planar:
        pa, pb = _polygon_edges(a), _polygon_edges(b)
        for (p0, p1, nm), (q0, q1, _) in ((pa, pb), (pb, pa)):
            pts = []
            for s, e, n in zip(p0, p1, nm, strict=True):
                k = max(1, math.ceil(float(np.linalg.norm(e - s)) / h))
                u = (np.arange(k) + 0.5) / k
                pts.append(s + u[:, None] * (e - s) - delta * n)
            if not pts:
                continue
            P = np.concatenate(pts)
            inside = _inside_2d(P, q0, q1)
            if np.any(inside):
                P = P[inside]
                d = _dist_2d(P, q0, q1)
                j = int(np.argmax(d))
                if d[j] > delta:
                    return np.array([P[j, 0], 0.0, P[j, 1]]), float(d[j])
        return None
    ta, tb = _triangles(a), _triangles(b)
    for tx, ty in ((ta, tb), (tb, ta)):
        lo, hi = ty.reshape(-1, 3).min(axis=0), ty.reshape(-1, 3).max(axis=0)
        P = _inner_samples(tx, h, delta, max_points)
        P = P[np.all((P > lo + delta) & (P < hi - delta), axis=1)]
        if len(P) == 0:
            continue
        w = _winding(P, ty)
        P = P[np.abs(w) > 0.5]
        if len(P) == 0:
            continue
        d = _surface_distance(P, ty)
        j = int(np.argmax(d))
        if d[j] > delta:
            return P[j], float(d[j])
    return None


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in p) + ")"


def check_trajectory(asm: Assembly) -> None:
    """InputError if a trajectory pose interpenetrates the parts."""
    for i, pose in enumerate(asm.plan.trajectory):
        hit = interpenetration(asm.moving_at(pose), asm.stationary)
        if hit is not None:
            raise asm.plan.error(
                f"trajectory.poses[{i}]",
                f"trajectory pose {i} interpenetrates the parts: the point {_fmt(hit[0])} is "
                f"{hit[1]:.3g} deep inside both {asm.moving.name} and {asm.stationary.name}",
                fix="move the pose so the parts touch or are apart")


def check_critical_points(asm: Assembly) -> None:
    """InputError if a critical point's pose interpenetrates the parts."""
    for k, cp in enumerate(asm.critical_points):
        hit = interpenetration(asm.moving_at(cp.pose), asm.stationary)
        if hit is not None:
            if cp.origin == "auto":
                where = "critical_points"
            else:
                where = f"critical_points[{k}].{'pose' if cp.origin == 'given' else 'at'}"
            raise asm.plan.error(
                where,
                f"critical point {cp.id!r} interpenetrates the parts: the point {_fmt(hit[0])} "
                f"is {hit[1]:.3g} deep inside both {asm.moving.name} and {asm.stationary.name}",
                fix="a critical point is a pose where the parts touch without overlapping")
