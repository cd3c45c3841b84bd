"""Built-in part generators with meaningful feature aliases (paper fig. 1, 3).

3-D generators build a closed triangle mesh from convex planar pieces and go through
:func:`fmkernel.parts.part_from_trimesh` (the same path a mesh file takes), then attach aliases
(``block.rim``, ``block.wall_xp``, ...) and groups (``block.walls``) to the merged faces.

Frames (z is up, the insertion direction):

* ``box``: centered at ``center``.
* ``block_with_hole``: the rim (top) face is the plane ``z = center_z`` and the hole is centered
  at ``(center_x, center_y)``; the block extends down to ``z = center_z - size_z``.  So the box
  peg at the rim critical point (paper fig. 1b / 3a) is
  ``box("peg", (hx, hy, h), center=(0, 0, h / 2))`` over ``block_with_hole("block", size,
  hole=(hx, hy))``: its base lies in the rim plane over a hole of equal width (zero clearance).
* ``prism``: the polygon in the x–y plane extruded from ``z = z0`` to ``z0 + height``.
* planar parts live in the x–z plane: ``planar_peg`` spans ``|x| <= width/2, 0 <= z <= height``;
  ``planar_slot`` spans ``|x| <= outer_width/2, -outer_depth <= z <= 0`` with the slot
  ``|x| <= width/2, -depth <= z <= 0`` (the planar peg-in-hole of the paper, fig. 3b).

Hole walls are named by the side of the hole they are on: ``wall_xp`` is the wall at
``x = +hx/2``; its outward normal is ``-x``, pointing into the hole void.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from .errors import InputError
from .numbers import parse_float
from .parts import (
    DEFAULT_TOL,
    Edge,
    Part,
    check_coordinates,
    part_from_trimesh,
    planar_part,
    points_in_face,
    triangulate_simple_polygon,
)

__all__ = [
    "GENERATORS",
    "Generator",
    "block_with_hole",
    "box",
    "build_part",
    "planar_peg",
    "planar_polygon",
    "planar_slot",
    "prism",
    "prism_with_hole",
]


# --------------------------------------------------------------------------------------------
# Parameter checks
# --------------------------------------------------------------------------------------------


def _num(value: Any, fld: str, *, positive: bool = False, nonneg: bool = False) -> float:
    x = parse_float(value, field=fld)
    if positive and not x > 0:
        raise InputError(f"must be positive, got {value!r}", field=fld,
                         fix="give a length greater than zero")
    if nonneg and x < 0:
        raise InputError(f"must not be negative, got {value!r}", field=fld,
                         fix="give zero or a positive length")
    return x


def _vec(value: Any, n: int, fld: str, *, positive: bool = False) -> np.ndarray:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise InputError(f"must be a list of {n} numbers, got {value!r}", field=fld,
                         fix=f"give [{', '.join(['1.0'] * n)}]")
    if len(value) != n:
        raise InputError(f"must have {n} numbers, got {len(value)}", field=fld,
                         fix=f"give [{', '.join(['1.0'] * n)}]")
    return np.array([_num(v, f"{fld}[{i}]", positive=positive) for i, v in enumerate(value)])


def _poly2(value: Any, fld: str) -> np.ndarray:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise InputError(f"must be a list of [x, y] pairs, got {value!r}", field=fld,
                         fix="give e.g. [[0, 0], [1, 0], [0, 1]]")
    return np.array([_vec(p, 2, f"{fld}[{i}]") for i, p in enumerate(value)]).reshape(-1, 2)


# --------------------------------------------------------------------------------------------
# Mesh assembly from convex planar pieces
# --------------------------------------------------------------------------------------------


def _newell(P: np.ndarray) -> np.ndarray:
    return np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)


def _solid(
    name: str,
    pieces: list[tuple[np.ndarray, np.ndarray]],
    source: str,
    face_aliases: Mapping[str, tuple[Any, Any]],
    groups: Mapping[str, Sequence[str]] | None = None,
    edge_aliases: Mapping[str, tuple[str, str]] | None = None,
) -> Part:
    """Build a Part from convex polygon pieces and attach aliases.

    Parameters
    ----------
    pieces : list of (ndarray (k, 3), ndarray (3,))
        Convex planar polygons (either orientation) and their outward normals.
    face_aliases : alias -> (outward normal, a point inside the face)
    groups : group -> aliases
    edge_aliases : alias -> (face alias, face alias): the edge between the two faces
    """
    verts: list[np.ndarray] = []
    tris: list[list[int]] = []
    for P, n in pieces:
        P = np.asarray(P, dtype=np.float64)
        if _newell(P) @ n < 0:
            P = P[::-1]
        base = len(verts)
        verts.extend(P)
        tris.extend([base, base + i, base + i + 1] for i in range(1, len(P) - 1))
    vertices = np.array(verts)
    check_coordinates(vertices, source)     # before trimesh merges vertices
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.array(tris), process=True)
    part = part_from_trimesh(mesh, name, source=source)
    return _attach(part, face_aliases, groups, edge_aliases)


def _attach(
    part: Part,
    face_aliases: Mapping[str, tuple[Any, Any]],
    groups: Mapping[str, Sequence[str]] | None,
    edge_aliases: Mapping[str, tuple[str, str]] | None,
) -> Part:
    tol_len = DEFAULT_TOL * part.scale
    found: dict[str, str] = {}
    normals = np.array([f.normal for f in part.faces])
    offsets = np.array([f.offset for f in part.faces])
    for alias, (n_given, p) in face_aliases.items():
        n = np.asarray(n_given, dtype=np.float64)
        n = n / np.linalg.norm(n)
        q = np.asarray(p, dtype=np.float64)
        cand = np.flatnonzero((normals @ n > 1 - 1e-9) & (np.abs(normals @ q - offsets)
                                                           <= tol_len))
        hits = [part.faces[i] for i in cand if points_in_face(part.faces[i], q, tol_len)[0]]
        if len(hits) != 1:
            raise AssertionError(f"generator alias {alias} matched {len(hits)} faces")
        found[alias] = hits[0].name
    for alias, (fa, fb) in (edge_aliases or {}).items():
        want = {found[fa], found[fb]}
        hits_e: list[Edge] = [e for e in part.edges if set(e.faces) == want]
        if len(hits_e) != 1:
            raise AssertionError(f"generator edge alias {alias} matched {len(hits_e)} edges")
        found[alias] = hits_e[0].name
    grp = {g: [found[a] for a in members] for g, members in (groups or {}).items()}
    return part.with_aliases(found, grp)


def _rect(x0: float, x1: float, y0: float, y1: float, z: float) -> np.ndarray:
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])


def _off(c: np.ndarray, x: float, y: float, z: float) -> np.ndarray:
    return c + np.array([x, y, z])


def _src(kind: str, **params: Any) -> str:
    args = ", ".join(f"{k}={v!r}" for k, v in params.items())
    return f"generator {kind}({args})"


# --------------------------------------------------------------------------------------------
# 3-D generators
# --------------------------------------------------------------------------------------------


def box(name: str, size: Any = (1.0, 1.0, 1.0), center: Any = (0.0, 0.0, 0.0)) -> Part:
    """A rectangular box.

    Parameters
    ----------
    name : str
    size : (sx, sy, sz), all > 0
    center : (cx, cy, cz)

    Returns
    -------
    Part
        Face aliases ``top`` (+z), ``bottom`` (−z), ``side_xp``, ``side_xn``, ``side_yp``,
        ``side_yn``; group ``sides``.
    """
    s = _vec(size, 3, "size", positive=True)
    c = _vec(center, 3, "center")
    h = s / 2
    lo, hi = c - h, c + h
    src = _src("box", size=tuple(s.tolist()), center=tuple(c.tolist()))
    pieces = [
        (_rect(lo[0], hi[0], lo[1], hi[1], hi[2]), np.array([0, 0, 1.0])),
        (_rect(lo[0], hi[0], lo[1], hi[1], lo[2]), np.array([0, 0, -1.0])),
    ]
    for ax in (0, 1):
        for sign, val in ((1, hi[ax]), (-1, lo[ax])):
            o = 1 - ax
            P = np.zeros((4, 3))
            P[:, ax] = val
            P[:, o] = [lo[o], hi[o], hi[o], lo[o]]
            P[:, 2] = [lo[2], lo[2], hi[2], hi[2]]
            n = np.zeros(3)
            n[ax] = sign
            pieces.append((P, n))
    aliases = {
        "top": ((0, 0, 1), _off(c, 0, 0, h[2])),
        "bottom": ((0, 0, -1), _off(c, 0, 0, -h[2])),
        "side_xp": ((1, 0, 0), _off(c, h[0], 0, 0)),
        "side_xn": ((-1, 0, 0), _off(c, -h[0], 0, 0)),
        "side_yp": ((0, 1, 0), _off(c, 0, h[1], 0)),
        "side_yn": ((0, -1, 0), _off(c, 0, -h[1], 0)),
    }
    groups = {"sides": ["side_xp", "side_xn", "side_yp", "side_yn"]}
    edge_aliases = {
        f"bottom_edge_{s_}": ("bottom", f"side_{s_}") for s_ in ("xp", "xn", "yp", "yn")
    } | {f"top_edge_{s_}": ("top", f"side_{s_}") for s_ in ("xp", "xn", "yp", "yn")}
    return _solid(name, pieces, src, aliases, groups, edge_aliases)


def block_with_hole(
    name: str,
    size: Any = (4.0, 4.0, 2.0),
    hole: Any = (2.0, 2.0),
    depth: Any = None,
    chamfer: Any = 0.0,
    center: Any = (0.0, 0.0, 0.0),
) -> Part:
    """A block with a rectangular through-hole or blind hole, optionally chamfered at the rim.

    Parameters
    ----------
    name : str
    size : (sx, sy, sz), all > 0
        Block size; the block spans ``|x - cx| <= sx/2``, ``|y - cy| <= sy/2``,
        ``cz - sz <= z <= cz``.
    hole : (hx, hy), 0 < hx + 2·chamfer < sx, likewise in y
        Hole size below the chamfer.
    depth : None or float
        None: a through-hole; otherwise a blind hole of that depth (0 < depth < sz).
    chamfer : float
        45° chamfer width at the rim (0: none; 0 <= chamfer < depth).
    center : (cx, cy, cz)
        Center of the hole in the rim plane.

    Returns
    -------
    Part
        Face aliases ``rim`` (the top face, an annulus around the hole opening), ``bottom``,
        ``side_xp/xn/yp/yn`` (outside), ``wall_xp/xn/yp/yn`` (hole walls at ``x = ±hx/2``,
        ``y = ±hy/2``, outward normals pointing into the hole void), ``hole_bottom`` (blind
        holes), ``chamfer_xp/xn/yp/yn`` (chamfered); edge aliases ``rim_edge_xp/...`` (the
        rim's edges on the hole side) and, when chamfered, ``chamfer_edge_xp/...`` (chamfer to
        wall); groups ``walls``, ``sides``, ``chamfers``, ``rim_edges``.
    """
    s = _vec(size, 3, "size", positive=True)
    hxy = _vec(hole, 2, "hole", positive=True)
    c = _vec(center, 3, "center")
    ch = _num(chamfer, "chamfer", nonneg=True)
    through = depth is None
    d = s[2] if through else _num(depth, "depth", positive=True)
    if not through and d >= s[2]:
        raise InputError(f"blind hole depth {d:g} must be less than the block height {s[2]:g}",
                         field="depth", fix="give a smaller depth, or depth = none (omit it) "
                         "for a through-hole")
    for i, ax in enumerate("xy"):
        if hxy[i] + 2 * ch >= s[i]:
            raise InputError(
                f"hole {ax} size {hxy[i]:g} (plus twice the chamfer {ch:g}) must be less than "
                f"the block {ax} size {s[i]:g}",
                field="hole", fix="make the hole (or chamfer) smaller or the block larger",
            )
    if ch >= d:
        raise InputError(f"chamfer {ch:g} must be less than the hole depth {d:g}",
                         field="chamfer", fix="give a smaller chamfer")
    X, Y = s[0] / 2, s[1] / 2
    hx, hy = hxy / 2
    ox, oy = hx + ch, hy + ch
    z0, zb = 0.0, -s[2]
    zh = zb if through else -d
    zc = z0 - ch
    src = _src("block_with_hole", size=tuple(s.tolist()), hole=tuple(hxy.tolist()),
               depth=None if through else d, chamfer=ch, center=tuple(c.tolist()))
    up, down = np.array([0, 0, 1.0]), np.array([0, 0, -1.0])

    def annulus(z: float, ix: float, iy: float, n: np.ndarray) -> list:
        return [
            (np.array([[X, -Y, z], [X, Y, z], [ix, iy, z], [ix, -iy, z]]), n),
            (np.array([[X, Y, z], [-X, Y, z], [-ix, iy, z], [ix, iy, z]]), n),
            (np.array([[-X, Y, z], [-X, -Y, z], [-ix, -iy, z], [-ix, iy, z]]), n),
            (np.array([[-X, -Y, z], [X, -Y, z], [ix, -iy, z], [-ix, -iy, z]]), n),
        ]

    pieces = annulus(z0, ox, oy, up)
    if through:
        pieces += annulus(zb, hx, hy, down)
    else:
        pieces.append((_rect(-X, X, -Y, Y, zb), down))
        pieces.append((_rect(-hx, hx, -hy, hy, zh), up))
    # outside walls
    pieces += [
        (np.array([[X, -Y, zb], [X, Y, zb], [X, Y, z0], [X, -Y, z0]]), np.array([1.0, 0, 0])),
        (np.array([[-X, -Y, zb], [-X, Y, zb], [-X, Y, z0], [-X, -Y, z0]]),
         np.array([-1.0, 0, 0])),
        (np.array([[-X, Y, zb], [X, Y, zb], [X, Y, z0], [-X, Y, z0]]), np.array([0, 1.0, 0])),
        (np.array([[-X, -Y, zb], [X, -Y, zb], [X, -Y, z0], [-X, -Y, z0]]),
         np.array([0, -1.0, 0])),
    ]
    # hole walls (normals into the void)
    pieces += [
        (np.array([[hx, -hy, zh], [hx, hy, zh], [hx, hy, zc], [hx, -hy, zc]]),
         np.array([-1.0, 0, 0])),
        (np.array([[-hx, -hy, zh], [-hx, hy, zh], [-hx, hy, zc], [-hx, -hy, zc]]),
         np.array([1.0, 0, 0])),
        (np.array([[-hx, hy, zh], [hx, hy, zh], [hx, hy, zc], [-hx, hy, zc]]),
         np.array([0, -1.0, 0])),
        (np.array([[-hx, -hy, zh], [hx, -hy, zh], [hx, -hy, zc], [-hx, -hy, zc]]),
         np.array([0, 1.0, 0])),
    ]
    if ch > 0:
        pieces += [
            (np.array([[ox, -oy, z0], [ox, oy, z0], [hx, hy, zc], [hx, -hy, zc]]),
             np.array([-1.0, 0, 1.0])),
            (np.array([[-ox, -oy, z0], [-ox, oy, z0], [-hx, hy, zc], [-hx, -hy, zc]]),
             np.array([1.0, 0, 1.0])),
            (np.array([[-ox, oy, z0], [ox, oy, z0], [hx, hy, zc], [-hx, hy, zc]]),
             np.array([0, -1.0, 1.0])),
            (np.array([[-ox, -oy, z0], [ox, -oy, z0], [hx, -hy, zc], [-hx, -hy, zc]]),
             np.array([0, 1.0, 1.0])),
        ]
    pieces = [(P + c, n) for P, n in pieces]
    zm = (zh + zc) / 2
    aliases: dict[str, tuple[Any, Any]] = {
        "rim": ((0, 0, 1), _off(c, (X + ox) / 2, 0, 0)),
        "bottom": ((0, 0, -1), _off(c, (X + hx) / 2 if through else 0, 0, zb)),
        "side_xp": ((1, 0, 0), _off(c, X, 0, zb / 2)),
        "side_xn": ((-1, 0, 0), _off(c, -X, 0, zb / 2)),
        "side_yp": ((0, 1, 0), _off(c, 0, Y, zb / 2)),
        "side_yn": ((0, -1, 0), _off(c, 0, -Y, zb / 2)),
        "wall_xp": ((-1, 0, 0), _off(c, hx, 0, zm)),
        "wall_xn": ((1, 0, 0), _off(c, -hx, 0, zm)),
        "wall_yp": ((0, -1, 0), _off(c, 0, hy, zm)),
        "wall_yn": ((0, 1, 0), _off(c, 0, -hy, zm)),
    }
    sides = ("xp", "xn", "yp", "yn")
    groups: dict[str, list[str]] = {
        "walls": [f"wall_{k}" for k in sides],
        "sides": [f"side_{k}" for k in sides],
        "rim_edges": [f"rim_edge_{k}" for k in sides],
    }
    if not through:
        aliases["hole_bottom"] = ((0, 0, 1), _off(c, 0, 0, zh))
    if ch > 0:
        zq = -ch / 2
        aliases |= {
            "chamfer_xp": ((-1, 0, 1), _off(c, hx + ch / 2, 0, zq)),
            "chamfer_xn": ((1, 0, 1), _off(c, -hx - ch / 2, 0, zq)),
            "chamfer_yp": ((0, -1, 1), _off(c, 0, hy + ch / 2, zq)),
            "chamfer_yn": ((0, 1, 1), _off(c, 0, -hy - ch / 2, zq)),
        }
        groups["chamfers"] = [f"chamfer_{k}" for k in sides]
        groups["chamfer_edges"] = [f"chamfer_edge_{k}" for k in sides]
        edge_aliases = {f"rim_edge_{k}": ("rim", f"chamfer_{k}") for k in sides}
        edge_aliases |= {f"chamfer_edge_{k}": (f"chamfer_{k}", f"wall_{k}") for k in sides}
    else:
        edge_aliases = {f"rim_edge_{k}": ("rim", f"wall_{k}") for k in sides}
    return _solid(name, pieces, src, aliases, groups, edge_aliases)


def prism(name: str, polygon: Any, height: Any, z0: Any = 0.0) -> Part:
    """A right prism: a simple polygon in the x–y plane extruded along +z.

    Parameters
    ----------
    name : str
    polygon : array_like, shape (k, 2)
        Corners in boundary order (either orientation), no collinear or repeated corners.
    height : float > 0
    z0 : float
        z of the bottom face.

    Returns
    -------
    Part
        Face aliases ``top``, ``bottom`` and ``side_<i>`` (the side through polygon corners
        ``i`` and ``i+1``, in the order given); group ``sides``.
    """
    from .parts import _check_simple_polygon, _signed_area_2d  # shared validation

    P = _poly2(polygon, "polygon")
    h = _num(height, "height", positive=True)
    zlo = _num(z0, "z0")
    scale = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))) if len(P) else 0.0
    if not scale > 0:
        raise InputError("the polygon has zero size", field="polygon",
                         fix="give at least three distinct corners")
    _check_simple_polygon(P, "", "polygon", DEFAULT_TOL * scale)
    k = len(P)
    ccw = P if _signed_area_2d(P) > 0 else P[::-1]
    src = _src("prism", polygon=P.tolist(), height=h, z0=zlo)
    verts = np.vstack([np.column_stack([ccw, np.full(k, zlo)]),
                       np.column_stack([ccw, np.full(k, zlo + h)])])
    tris = triangulate_simple_polygon(ccw)
    faces = [[c_, b_, a_] for a_, b_, c_ in tris]  # bottom, outward -z
    faces += [[a_ + k, b_ + k, c_ + k] for a_, b_, c_ in tris]  # top, outward +z
    for i in range(k):
        j = (i + 1) % k
        faces += [[i, j, j + k], [i, j + k, i + k]]
    mesh = trimesh.Trimesh(vertices=verts, faces=np.array(faces), process=True)
    part = part_from_trimesh(mesh, name, source=src)
    aliases: dict[str, tuple[Any, Any]] = {
        "top": ((0, 0, 1), np.append(ccw[tris[0]].mean(axis=0), zlo + h)),
        "bottom": ((0, 0, -1), np.append(ccw[tris[0]].mean(axis=0), zlo)),
    }
    sgn = 1.0 if _signed_area_2d(P) > 0 else -1.0
    for i in range(k):
        a, b = P[i], P[(i + 1) % k]
        d = (b - a) * sgn  # counter-clockwise direction
        n = np.array([d[1], -d[0], 0.0])
        aliases[f"side_{i}"] = (n, np.append((a + b) / 2, zlo + h / 2))
    return _attach(part, aliases, {"sides": [f"side_{i}" for i in range(k)]}, None)


def prism_with_hole(name: str, polygon: Any, hole: Any, height: Any, z0: Any = 0.0) -> Part:
    """A prism with a through-hole: an outer and an inner polygon in x–y extruded along +z.

    The two polygons have the same number of corners ``k`` and are matched corner to corner:
    every quad ``polygon[i], polygon[i+1], hole[i+1], hole[i]`` must be convex (e.g. two
    concentric regular k-gons, or a square block around a square hole), so the annular caps are
    quad strips.

    Parameters
    ----------
    name : str
    polygon, hole : array_like, shape (k, 2)
        Outer and inner corners, both in the same boundary order (either orientation).
    height : float > 0
    z0 : float
        z of the bottom face.

    Returns
    -------
    Part
        Face aliases ``top``, ``bottom`` (annuli), ``side_<i>`` (outside, through corners ``i``
        and ``i+1``), ``wall_<i>`` (hole walls, normals into the hole); groups ``sides``,
        ``walls``.
    """
    from .parts import _check_simple_polygon, _signed_area_2d

    P = _poly2(polygon, "polygon")
    H = _poly2(hole, "hole")
    h = _num(height, "height", positive=True)
    zlo = _num(z0, "z0")
    if len(P) != len(H):
        raise InputError(f"polygon has {len(P)} corners but hole has {len(H)}", field="hole",
                         fix="give the hole with one corner per outer corner")
    scale = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))) if len(P) else 0.0
    if not scale > 0:
        raise InputError("the polygon has zero size", field="polygon",
                         fix="give at least three distinct corners")
    _check_simple_polygon(P, "", "polygon", DEFAULT_TOL * scale)
    _check_simple_polygon(H, "", "hole", DEFAULT_TOL * scale)
    if (_signed_area_2d(P) > 0) != (_signed_area_2d(H) > 0):
        raise InputError("polygon and hole run in opposite directions", field="hole",
                         fix="list both in the same (counter-)clockwise order")
    k = len(P)
    if _signed_area_2d(P) < 0:
        P, H = P[::-1].copy(), H[::-1].copy()
        flipped = True
    else:
        flipped = False
    for i in range(k):
        q = np.array([P[i], P[(i + 1) % k], H[(i + 1) % k], H[i]])
        u = np.roll(q, -1, axis=0) - q
        cr = u[:, 0] * np.roll(u, -1, axis=0)[:, 1] - u[:, 1] * np.roll(u, -1, axis=0)[:, 0]
        if cr.min() <= 0:
            raise InputError(f"the cap quad between corners {i} and {i + 1} is not convex "
                             "(the hole must lie inside the polygon, corner matched to corner)",
                             field="hole", fix="give a hole similar to the polygon, e.g. a "
                             "scaled copy about an interior point")
    zt = zlo + h
    up, down = np.array([0, 0, 1.0]), np.array([0, 0, -1.0])
    pieces: list[tuple[np.ndarray, np.ndarray]] = []
    aliases: dict[str, tuple[Any, Any]] = {}
    for i in range(k):
        j = (i + 1) % k
        for z, n in ((zt, up), (zlo, down)):
            quad = np.array([[*P[i], z], [*P[j], z], [*H[j], z], [*H[i], z]])
            pieces.append((quad, n))
        d = P[j] - P[i]
        n_out = np.array([d[1], -d[0], 0.0])
        pieces.append((np.array([[*P[i], zlo], [*P[j], zlo], [*P[j], zt], [*P[i], zt]]), n_out))
        dh = H[j] - H[i]
        n_in = -np.array([dh[1], -dh[0], 0.0])
        pieces.append((np.array([[*H[i], zlo], [*H[j], zlo], [*H[j], zt], [*H[i], zt]]), n_in))
        label = (k - 1 - i - 1) % k if flipped else i  # index in the order given
        aliases[f"side_{label}"] = (n_out, [*((P[i] + P[j]) / 2), (zlo + zt) / 2])
        aliases[f"wall_{label}"] = (n_in, [*((H[i] + H[j]) / 2), (zlo + zt) / 2])
    cap = (P[0] + P[1] + H[0] + H[1]) / 4
    aliases["top"] = (up, [*cap, zt])
    aliases["bottom"] = (down, [*cap, zlo])
    src = _src("prism_with_hole", polygon=P.tolist(), hole=H.tolist(), height=h, z0=zlo)
    groups = {"sides": [f"side_{i}" for i in range(k)], "walls": [f"wall_{i}" for i in range(k)]}
    return _solid(name, pieces, src, aliases, groups)


# --------------------------------------------------------------------------------------------
# Planar generators (x–z plane)
# --------------------------------------------------------------------------------------------


def _planar_aliases(
    part: Part,
    edges: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    vertices: Mapping[str, Sequence[float]],
    groups: Mapping[str, Sequence[str]] | None = None,
) -> Part:
    """Attach aliases to a planar part: edges by (p0, p1) (x, z), vertices by (x, z)."""
    scale_tol = 1e-9 * part.scale
    found: dict[str, str] = {}
    for alias, (a, b) in edges.items():
        pa = np.array([a[0], 0.0, a[1]])
        pb = np.array([b[0], 0.0, b[1]])
        hit = [e for e in part.edges
               if {tuple(np.round(e.p0, 9)), tuple(np.round(e.p1, 9))} ==
               {tuple(np.round(pa, 9)), tuple(np.round(pb, 9))}]
        if len(hit) != 1:
            raise AssertionError(f"planar alias {alias} matched {len(hit)} edges")
        found[alias] = hit[0].name
    for alias, q in vertices.items():
        p = np.array([q[0], 0.0, q[1]])
        hitv = [v for v in part.vertices if np.linalg.norm(v.position - p) <= scale_tol]
        if len(hitv) != 1:
            raise AssertionError(f"planar alias {alias} matched {len(hitv)} vertices")
        found[alias] = hitv[0].name
    grp = {g: [found[a] for a in m] for g, m in (groups or {}).items()}
    return part.with_aliases(found, grp)


def planar_polygon(name: str, vertices: Any) -> Part:
    """A planar part from a simple polygon in the x–z plane.

    Parameters
    ----------
    name : str
    vertices : array_like, shape (k, 2)
        ``(x, z)`` corners in boundary order, either orientation.

    Returns
    -------
    Part
        ``planar=True``; edge aliases ``side_<i>`` (corners ``i`` to ``i+1`` in the order
        given), vertex aliases ``corner_<i>``.
    """
    P = _poly2(vertices, "vertices")
    part = planar_part(name, P, source=_src("planar_polygon", vertices=P.tolist()))
    k = len(P)
    return _planar_aliases(
        part,
        {f"side_{i}": (P[i], P[(i + 1) % k]) for i in range(k)},
        {f"corner_{i}": P[i] for i in range(k)},
    )


def planar_peg(name: str, width: Any = 2.0, height: Any = 2.0) -> Part:
    """A planar rectangular peg ``|x| <= width/2``, ``0 <= z <= height``.

    Returns
    -------
    Part
        Edge aliases ``bottom``, ``top``, ``side_xp``, ``side_xn``; vertex aliases
        ``corner_bottom_xp``, ``corner_bottom_xn``, ``corner_top_xp``, ``corner_top_xn``.
    """
    w = _num(width, "width", positive=True) / 2
    h = _num(height, "height", positive=True)
    P = np.array([[-w, 0.0], [w, 0.0], [w, h], [-w, h]])
    part = planar_part(name, P, source=_src("planar_peg", width=2 * w, height=h))
    return _planar_aliases(
        part,
        {"bottom": (P[0], P[1]), "side_xp": (P[1], P[2]), "top": (P[2], P[3]),
         "side_xn": (P[3], P[0])},
        {"corner_bottom_xn": P[0], "corner_bottom_xp": P[1], "corner_top_xp": P[2],
         "corner_top_xn": P[3]},
        {"sides": ["side_xp", "side_xn"]},
    )


def planar_slot(
    name: str,
    width: Any = 2.0,
    depth: Any = 2.0,
    outer_width: Any = 6.0,
    outer_depth: Any = 3.0,
    chamfer: Any = 0.0,
) -> Part:
    """A planar block with a slot (the planar hole of the paper's fig. 3b).

    The block spans ``|x| <= outer_width/2``, ``-outer_depth <= z <= 0``; the slot
    ``|x| <= width/2``, ``-depth <= z <= 0``, with an optional 45° chamfer at the mouth.

    Returns
    -------
    Part
        Edge aliases ``rim_xp``, ``rim_xn`` (the top edges beside the slot), ``wall_xp``,
        ``wall_xn`` (slot walls at ``x = ±width/2``, normals into the slot), ``slot_bottom``,
        ``bottom``, ``side_xp``, ``side_xn``, ``chamfer_xp``, ``chamfer_xn`` (chamfered);
        vertex aliases ``rim_corner_xp/xn`` (the slot mouth corners, convex; at the top of the
        chamfer when chamfered), ``chamfer_corner_xp/xn``, ``slot_corner_xp/xn`` (concave),
        ``corner_bottom_xp/xn``, ``corner_top_xp/xn``; groups ``walls``, ``rims``.
    """
    w = _num(width, "width", positive=True) / 2
    d = _num(depth, "depth", positive=True)
    W = _num(outer_width, "outer_width", positive=True) / 2
    D = _num(outer_depth, "outer_depth", positive=True)
    c = _num(chamfer, "chamfer", nonneg=True)
    if w + c >= W:
        raise InputError(
            f"slot width {2 * w:g} plus twice the chamfer {c:g} must be less than the outer "
            f"width {2 * W:g}", field="width", fix="make the slot narrower or the block wider")
    if d >= D:
        raise InputError(f"slot depth {d:g} must be less than the outer depth {D:g}",
                         field="depth", fix="make the slot shallower or the block deeper")
    if c >= d:
        raise InputError(f"chamfer {c:g} must be less than the slot depth {d:g}",
                         field="chamfer", fix="give a smaller chamfer")
    pts: list[tuple[float, float]] = [(-W, -D), (W, -D), (W, 0.0), (w + c, 0.0)]
    if c > 0:
        pts.append((w, -c))
    pts += [(w, -d), (-w, -d)]
    if c > 0:
        pts.append((-w, -c))
    pts += [(-w - c, 0.0), (-W, 0.0)]
    P = np.array(pts)
    part = planar_part(name, P, source=_src("planar_slot", width=2 * w, depth=d,
                                            outer_width=2 * W, outer_depth=D, chamfer=c))
    zc = -c
    edges: dict[str, tuple[Any, Any]] = {
        "bottom": ((-W, -D), (W, -D)), "side_xp": ((W, -D), (W, 0.0)),
        "rim_xp": ((W, 0.0), (w + c, 0.0)), "wall_xp": ((w, zc), (w, -d)),
        "slot_bottom": ((w, -d), (-w, -d)), "wall_xn": ((-w, -d), (-w, zc)),
        "rim_xn": ((-w - c, 0.0), (-W, 0.0)), "side_xn": ((-W, 0.0), (-W, -D)),
    }
    verts: dict[str, Any] = {
        "corner_bottom_xn": (-W, -D), "corner_bottom_xp": (W, -D),
        "corner_top_xp": (W, 0.0), "corner_top_xn": (-W, 0.0),
        "rim_corner_xp": (w + c, 0.0), "rim_corner_xn": (-w - c, 0.0),
        "slot_corner_xp": (w, -d), "slot_corner_xn": (-w, -d),
    }
    if c > 0:
        edges["chamfer_xp"] = ((w + c, 0.0), (w, -c))
        edges["chamfer_xn"] = ((-w, -c), (-w - c, 0.0))
        verts["chamfer_corner_xp"] = (w, -c)
        verts["chamfer_corner_xn"] = (-w, -c)
    return _planar_aliases(part, edges, verts,
                           {"walls": ["wall_xp", "wall_xn"], "rims": ["rim_xp", "rim_xn"]})


# --------------------------------------------------------------------------------------------
# Generator table and validated construction (plan files)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Generator:
    """A generator: its function, required and optional parameters, a one-line summary."""

    function: Callable[..., Part]
    required: tuple[str, ...]
    optional: tuple[str, ...]
    summary: str


GENERATORS: dict[str, Generator] = {
    "box": Generator(box, ("size",), ("center",), "box of size [sx, sy, sz] at center"),
    "block_with_hole": Generator(
        block_with_hole, ("size", "hole"), ("depth", "chamfer", "center"),
        "block [sx, sy, sz] with a rectangular hole [hx, hy]; depth (blind), chamfer",
    ),
    "prism": Generator(prism, ("polygon", "height"), ("z0",),
                       "polygon [[x, y], ...] extruded by height"),
    "prism_with_hole": Generator(
        prism_with_hole, ("polygon", "hole", "height"), ("z0",),
        "polygon [[x, y], ...] with a corner-matched hole polygon, extruded by height",
    ),
    "planar_polygon": Generator(planar_polygon, ("vertices",), (),
                                "planar polygon [[x, z], ...]"),
    "planar_peg": Generator(planar_peg, ("width", "height"), (), "planar rectangular peg"),
    "planar_slot": Generator(planar_slot, ("width", "depth", "outer_width", "outer_depth"),
                             ("chamfer",), "planar block with a slot"),
}


def build_part(kind: str, params: Mapping[str, Any], name: str, source_field: str = "") -> Part:
    """Build a part from a generator name and a parameter table (as read from a plan file).

    Parameters
    ----------
    kind : str
        A key of :data:`GENERATORS`.
    params : Mapping[str, Any]
        Parameters; numbers may be ints, floats or exact strings (``"1/4"``).
    name : str
        Part name.
    source_field : str
        Field prefix for messages, e.g. ``"parts.block"``.

    Raises
    ------
    InputError
        Unknown generator or parameter, missing parameter, wrong type, non-positive size, hole
        larger than the block, ...; the field is ``<source_field>.<parameter>``.
    """
    pre = source_field or "part"
    if kind not in GENERATORS:
        close = difflib.get_close_matches(str(kind), list(GENERATORS), n=3)
        raise InputError(
            f"unknown generator {kind!r}" + (f" (did you mean {', '.join(close)}?)" if close
                                              else ""),
            field=f"{pre}.generator",
            fix=f"use one of {', '.join(GENERATORS)}",
        )
    gen = GENERATORS[kind]
    if not isinstance(params, Mapping):
        raise InputError("generator parameters must be a table", field=pre,
                         fix="write the parameters as key = value pairs")
    allowed = gen.required + gen.optional
    for key in params:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), list(allowed), n=2)
            raise InputError(
                f"unknown parameter {key!r} for generator {kind}"
                + (f" (did you mean {', '.join(close)}?)" if close else ""),
                field=f"{pre}.{key}", fix=f"parameters of {kind}: {', '.join(allowed)}",
            )
    for key in gen.required:
        if key not in params:
            raise InputError(f"missing parameter {key!r} for generator {kind}",
                             field=f"{pre}.{key}",
                             fix=f"add {key} (parameters of {kind}: {', '.join(allowed)})")
    for key, value in params.items():
        if isinstance(value, float) and math.isnan(value):
            raise InputError("NaN is not a valid parameter", field=f"{pre}.{key}",
                             fix="give a finite number")
    try:
        return gen.function(name, **dict(params))
    except InputError as exc:
        raise exc.with_context(field_prefix=pre) from None

