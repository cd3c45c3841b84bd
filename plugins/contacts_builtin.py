"""Built-in primitive contact types (paper §2–4), registered through the ``fmkernel`` entry point.

Each type gives its nonlinear gap function in sympy and its extent rule; the kernel
(:mod:`fmkernel.contacts`) linearizes both.  Spatial types (6 dofs): ``vertex_face``,
``face_vertex``, ``edge_edge``, ``parallel_edge_edge``; planar types (3 dofs, x–z plane):
``vertex_edge``, ``edge_vertex``.  The gap functions, the extent rules and the choices made
(segment-parameter bounds for edge–edge, the default direction of parallel edge–edge) are
documented in ``docs/contacts.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from fractions import Fraction
from typing import Any

import numpy as np

from fmkernel.contacts import (
    Bound,
    ContactGeometry,
    GapSymbols,
    Piece,
    PolygonSide,
    SymbolicFunction,
    Term,
    convex_pieces,
    cross3,
)
from fmkernel.errors import InputError
from fmkernel.hookspecs import hookimpl
from fmkernel.numbers import Mode

__all__ = [
    "BUILTIN_TYPES",
    "EDGE_EDGE_GAP",
    "EDGE_VERTEX_GAP",
    "FACE_VERTEX_GAP",
    "PARALLEL_EDGE_EDGE_GAP",
    "VERTEX_EDGE_GAP",
    "VERTEX_FACE_GAP",
    "fmkernel_register_contact_types",
]


# ------------------------------------------------------------------------------------------------
# Gap and extent functions (sympy)
# ------------------------------------------------------------------------------------------------

def _vertex_face(s: GapSymbols) -> Any:
    # moving vertex at p + r (+ dr) against stationary plane through p + f (+ w n), normal n
    r, n, f = s.params["r"], s.params["n"], s.params["f"]
    dr, w = s.errors["dr"], s.errors["w"]
    return (s.move(r + dr) - (f + w * n)).dot(n)


def _face_vertex(s: GapSymbols) -> Any:
    # stationary vertex at p + q (+ dq) against the moving plane through p + f (+ w n), normal n
    q, n, f = s.params["q"], s.params["n"], s.params["f"]
    dq, w = s.errors["dq"], s.errors["w"]
    return (q + dq - s.move(f + w * n)).dot(s.rotate(n))


def _edge_edge(s: GapSymbols) -> Any:
    # ordinate difference of the two edge lines along their mutual perpendicular (R v1) × v2
    r1, v1, r2, v2 = (s.params[k] for k in ("r1", "v1", "r2", "v2"))
    dr1, dr2 = s.errors["dr1"], s.errors["dr2"]
    return (s.move(r1 + dr1) - (r2 + dr2)).dot(s.rotate(v1).cross(v2))


def _parallel_edge_edge(s: GapSymbols) -> Any:
    r1, r2, u = s.params["r1"], s.params["r2"], s.params["u"]
    dr1, dr2 = s.errors["dr1"], s.errors["dr2"]
    return (s.move(r1 + dr1) - (r2 + dr2)).dot(u)


def _vertex_inside_plane(s: GapSymbols) -> Any:
    # >= 0 when the moving vertex is behind the stationary barrier plane (point q, normal m)
    r, m, q = s.params["r"], s.params["m"], s.params["q"]
    return (q + s.errors["dq"] - s.move(r + s.errors["dr"])).dot(m)


def _vertex_inside_moving_plane(s: GapSymbols) -> Any:
    # >= 0 when the stationary vertex is behind the moving barrier plane (point a, normal m)
    q, m, a = s.params["q"], s.params["m"], s.params["a"]
    return (s.move(a + s.errors["da"]) - (q + s.errors["dq"])).dot(s.rotate(m))


def _closest_parameters(s: GapSymbols) -> tuple[Any, Any]:
    a1, e1, a2, e2 = (s.params[k] for k in ("a1", "e1", "a2", "e2"))
    A1 = s.move(a1 + s.errors["da1"])
    E1 = s.rotate(e1)
    w = a2 + s.errors["da2"] - A1
    c = E1.cross(e2)
    den = c.dot(c)
    return w.cross(e2).dot(c) / den, w.cross(E1).dot(c) / den


def _segment_s1(s: GapSymbols) -> Any:
    # the closest point X1 = A1 + s1 E1 of the moved edge line 1 against the moved end vertex
    # V' = dx + R(a1 + c e1 + dv) (c = 0: start, c = 1: end): (X1 − V')·E1/|E1|² = s1 − c +
    # (da1 − dv)·e1/|e1|²; h = k (that) >= 0 with k = +1 at the start, −1 at the end
    e1 = s.params["e1"]
    shift = (s.errors["da1"] - s.errors["dv"]).dot(e1) / e1.dot(e1)
    return s.params["k"] * (_closest_parameters(s)[0] + shift - s.params["c"])


def _segment_s2(s: GapSymbols) -> Any:
    e2 = s.params["e2"]
    shift = (s.errors["da2"] - s.errors["dv"]).dot(e2) / e2.dot(e2)
    return s.params["k"] * (_closest_parameters(s)[1] + shift - s.params["c"])


def _parallel_overlap(s: GapSymbols) -> Any:
    r, a, v = s.params["r"], s.params["a"], s.params["v"]
    return s.params["k"] * (s.move(r + s.errors["dr"]) - (a + s.errors["da"])).dot(v)


def _planar_vertex_on_segment(s: GapSymbols) -> Any:
    # the moved vertex against the (displaced) end vertex p + a + da of the stationary edge,
    # along the edge: k (V' − a − da)·e/|e|² >= 0 (k = +1 at the start, −1 at the end)
    r, a, e = s.params["r"], s.params["a"], s.params["e"]
    t = (s.move(r + s.errors["dr"]) - (a + s.errors["da"])).dot(e) / e.dot(e)
    return s.params["k"] * t + s.params["c"]


def _planar_vertex_on_moving_segment(s: GapSymbols) -> Any:
    q, a, e = s.params["q"], s.params["a"], s.params["e"]
    t = (q + s.errors["dq"] - s.move(a + s.errors["da"])).dot(s.rotate(e)) / e.dot(e)
    return s.params["k"] * t + s.params["c"]


VERTEX_FACE_GAP = SymbolicFunction("vertex_face", False, (("r", 3), ("n", 3), ("f", 3)),
                                   (("dr", 3), ("w", 1)), _vertex_face)
FACE_VERTEX_GAP = SymbolicFunction("face_vertex", False, (("q", 3), ("n", 3), ("f", 3)),
                                   (("dq", 3), ("w", 1)), _face_vertex)
EDGE_EDGE_GAP = SymbolicFunction("edge_edge", False,
                                 (("r1", 3), ("v1", 3), ("r2", 3), ("v2", 3)),
                                 (("dr1", 3), ("dr2", 3)), _edge_edge)
PARALLEL_EDGE_EDGE_GAP = SymbolicFunction("parallel_edge_edge", False,
                                          (("r1", 3), ("r2", 3), ("u", 3)),
                                          (("dr1", 3), ("dr2", 3)), _parallel_edge_edge)
VERTEX_INSIDE_PLANE = SymbolicFunction("vertex_inside_plane", False,
                                       (("r", 3), ("m", 3), ("q", 3)), (("dr", 3), ("dq", 3)),
                                       _vertex_inside_plane)
VERTEX_INSIDE_MOVING_PLANE = SymbolicFunction("vertex_inside_moving_plane", False,
                                              (("q", 3), ("m", 3), ("a", 3)),
                                              (("dq", 3), ("da", 3)), _vertex_inside_moving_plane)
_SEG = (("a1", 3), ("e1", 3), ("a2", 3), ("e2", 3), ("k", 1), ("c", 1))
_SEG_ERR = (("da1", 3), ("da2", 3), ("dv", 3))
SEGMENT_S1 = SymbolicFunction("edge_edge_s1", False, _SEG, _SEG_ERR, _segment_s1)
SEGMENT_S2 = SymbolicFunction("edge_edge_s2", False, _SEG, _SEG_ERR, _segment_s2)
PARALLEL_OVERLAP = SymbolicFunction("parallel_overlap", False,
                                    (("r", 3), ("a", 3), ("v", 3), ("k", 1)),
                                    (("dr", 3), ("da", 3)), _parallel_overlap)
VERTEX_EDGE_GAP = SymbolicFunction("vertex_edge", True, (("r", 2), ("n", 2), ("f", 2)),
                                   (("dr", 2), ("w", 1)), _vertex_face)
EDGE_VERTEX_GAP = SymbolicFunction("edge_vertex", True, (("q", 2), ("n", 2), ("f", 2)),
                                   (("dq", 2), ("w", 1)), _face_vertex)
PLANAR_ON_SEGMENT = SymbolicFunction("planar_vertex_on_segment", True,
                                     (("r", 2), ("a", 2), ("e", 2), ("k", 1), ("c", 1)),
                                     (("dr", 2), ("da", 2)), _planar_vertex_on_segment)
PLANAR_ON_MOVING_SEGMENT = SymbolicFunction("planar_vertex_on_moving_segment", True,
                                            (("q", 2), ("a", 2), ("e", 2), ("k", 1), ("c", 1)),
                                            (("dq", 2), ("da", 2)),
                                            _planar_vertex_on_moving_segment)


# ------------------------------------------------------------------------------------------------
# Geometry helpers (float or Fraction arrays)
# ------------------------------------------------------------------------------------------------

def _arr(v: Any, mode: Mode) -> np.ndarray:
    a = np.asarray(v, dtype=object).reshape(-1)
    if mode is Mode.FLOAT:
        return np.array([float(c) for c in a], dtype=float)
    out = np.empty(a.size, dtype=object)
    out[:] = [Fraction(c) for c in a]
    return out


def _rel(geom: ContactGeometry, point: Any) -> np.ndarray:
    return _arr(point, geom.mode) - _arr(geom.reference_point, geom.mode)


def _xz(v: np.ndarray) -> np.ndarray:
    return v[[0, 2]]


def _dot(a: Any, b: Any) -> Any:
    return sum((x * y for x, y in zip(a, b, strict=True)), 0 * a[0])


def _scaled(v: np.ndarray) -> np.ndarray:
    """A direction scaled to unit max-norm: rational in exact mode, the same numbers in float."""
    m = max(abs(c) for c in v)
    if m == 0:
        raise InputError("zero-length edge has no direction", fix="repair the mesh")
    return v / m


def _tol(geom: ContactGeometry, *points: Any) -> float:
    if geom.mode is Mode.EXACT:
        return 0.0
    scale = 1.0 + max(float(np.max(np.abs(np.asarray(p, dtype=float)))) for p in points)
    return 1e-9 * scale


def _need(feat: Mapping[str, Any], kind: str, role: str, typename: str) -> None:
    if feat.get("kind") != kind:
        raise InputError(f"contact type {typename} needs a {kind} as the {role} feature, got "
                         f"{feat.get('kind')!r} ({feat.get('name')})",
                         fix="check the feature pair's type")


def _pieces_containing(face: Mapping[str, Any], point: np.ndarray, geom: ContactGeometry
                       ) -> list[tuple[int, tuple[PolygonSide, ...]]]:
    loops = [_loop(L, geom.mode) for L in face["loops"]]
    tol = _tol(geom, *loops)
    pieces = convex_pieces(loops, _arr(face["normal"], geom.mode), tol=tol)
    hits = []
    for k, sides in enumerate(pieces):
        ok = True
        for sd in sides:
            h = _dot(sd.point - point, sd.m)
            if h < -tol * float(max(abs(c) for c in sd.m)):
                ok = False
                break
        if ok:
            hits.append((k, sides))
    if not hits:
        raise InputError(f"{face['name']}: the contact point is not inside the face polygon",
                         fix="check the feature pair (the vertex must lie in the face)")
    return hits


def _loop(L: Any, mode: Mode) -> np.ndarray:
    rows = [_arr(p, mode) for p in np.asarray(L, dtype=object)]
    out = np.empty((len(rows), 3), dtype=float if mode is Mode.FLOAT else object)
    for i, r in enumerate(rows):
        out[i] = r
    return out


def _side_label(face: Mapping[str, Any], sd: PolygonSide) -> tuple[str, str | None]:
    """Label of a polygon side and the feature whose displacement moves its barrier plane."""
    if sd.kind == "cut":
        axis = "xyz"[sd.axis]
        verts = face.get("loop_vertices")
        vname = None
        if verts is not None and sd.loop < len(verts):
            vname = verts[sd.loop][sd.index]
        through = f" through {vname}" if vname else ""
        at = f"{float(sd.point[sd.axis]):g}"
        return (f"artificial cut {axis} = {at}{through} (imaginary face) of {face['name']}",
                vname)
    names = face.get("loop_edges")
    edge = None
    if names is not None and sd.loop < len(names) and names[sd.loop] is not None:
        edge = names[sd.loop][sd.index]
    where = edge or f"{face['name']} side {sd.loop}.{sd.index}"
    return f"across {where}", edge


def _polygon_extent(geom: ContactGeometry, face: Mapping[str, Any], vertex: Mapping[str, Any],
                    moving_face: bool) -> list[Piece]:
    V = _arr(vertex["position"], geom.mode)
    pieces = []
    for k, sides in _pieces_containing(face, V, geom):
        terms = []
        for sd in sides:
            text, edge = _side_label(face, sd)
            sd = PolygonSide(sd.kind, sd.point, _scaled(sd.m), sd.loop, sd.index, sd.axis)
            label = f"{vertex['name']} inside {face['name']}: {text}"
            if moving_face:
                terms.append(Term(label, VERTEX_INSIDE_MOVING_PLANE,
                                  {"q": _rel(geom, V), "m": sd.m, "a": _rel(geom, sd.point)},
                                  {"dq": Bound(vertex["name"]),
                                   **({"da": Bound(edge)} if edge else {})}))
            else:
                terms.append(Term(label, VERTEX_INSIDE_PLANE,
                                  {"r": _rel(geom, V), "m": sd.m, "q": _rel(geom, sd.point)},
                                  {"dr": Bound(vertex["name"]),
                                   **({"dq": Bound(edge)} if edge else {})}))
        pieces.append(Piece(f"{face['name']} piece {k + 1}", tuple(terms)))
    return pieces


# ------------------------------------------------------------------------------------------------
# Contact types
# ------------------------------------------------------------------------------------------------

class VertexFace:
    """Moving convex vertex V against stationary face F (eq. (1) → eq. (2))."""

    name = "vertex_face"
    planar = False
    gap = VERTEX_FACE_GAP

    def gap_term(self, geom: ContactGeometry) -> Term:
        V, F = geom.moving, geom.stationary
        _need(V, "vertex", "moving", self.name)
        _need(F, "face", "stationary", self.name)
        n = _arr(F["normal"], geom.mode)
        return Term(f"{V['name']} against {F['name']}", self.gap,
                    {"r": _rel(geom, V["position"]), "n": n, "f": _rel(geom, F["point"])},
                    {"dr": Bound(V["name"]), "w": Bound(F["name"], normal=n)})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        return _polygon_extent(geom, geom.stationary, geom.moving, moving_face=False)


class FaceVertex:
    """Moving face F against stationary convex vertex Q."""

    name = "face_vertex"
    planar = False
    gap = FACE_VERTEX_GAP

    def gap_term(self, geom: ContactGeometry) -> Term:
        F, Q = geom.moving, geom.stationary
        _need(F, "face", "moving", self.name)
        _need(Q, "vertex", "stationary", self.name)
        n = _arr(F["normal"], geom.mode)
        return Term(f"{F['name']} against {Q['name']}", self.gap,
                    {"q": _rel(geom, Q["position"]), "n": n, "f": _rel(geom, F["point"])},
                    {"dq": Bound(Q["name"]), "w": Bound(F["name"], normal=n)})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        return _polygon_extent(geom, geom.moving, geom.stationary, moving_face=True)


def _edge_data(geom: ContactGeometry, E: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    p0, p1 = _arr(E["p0"], geom.mode), _arr(E["p1"], geom.mode)
    return p0, p1 - p0


def _end_vertex_bound(E: Mapping[str, Any], end: int, key: str = "dv") -> dict[str, Bound]:
    """The error binding of an edge's end vertex (its ends slide when adjacent faces move)."""
    names = E.get("vertices")
    if names is None or names[end] is None:
        return {}
    return {key: Bound(str(names[end]))}


def _face_normals(geom: ContactGeometry, E: Mapping[str, Any]) -> list[np.ndarray]:
    return [_arr(n, geom.mode) for n in E.get("face_normals") or ()]


class EdgeEdge:
    """Moving convex edge E1 against stationary convex edge E2 crossing it (eq. (3)).

    ``v2`` is oriented so that ``v1 × v2`` points out of the stationary part (towards the
    moving part): positive gap = separated.
    """

    name = "edge_edge"
    planar = False
    gap = EDGE_EDGE_GAP

    def _geometry(self, geom: ContactGeometry) -> dict[str, Any]:
        E1, E2 = geom.moving, geom.stationary
        _need(E1, "edge", "moving", self.name)
        _need(E2, "edge", "stationary", self.name)
        a1, e1 = _edge_data(geom, E1)
        a2, e2 = _edge_data(geom, E2)
        c = cross3(e1, e2)
        cc = _dot(c, c)
        if float(cc) <= 1e-18 * float(_dot(e1, e1) * _dot(e2, e2)):
            raise InputError(f"edges {E1['name']} and {E2['name']} are parallel",
                             fix="use the parallel_edge_edge contact type")
        s = _dot(cross3(a2 - a1, e2), c) / cc
        t = _dot(cross3(a2 - a1, e1), c) / cc
        v1, v2 = _scaled(e1), _scaled(e2)
        u = cross3(v1, v2)
        n2, n1 = _face_normals(geom, E2), _face_normals(geom, E1)
        if n2:
            flip = sum(_dot(u, n) for n in n2) < 0
        elif n1:
            flip = sum(_dot(u, n) for n in n1) > 0
        else:
            raise InputError(f"edge_edge {E1['name']}/{E2['name']}: the edges carry no face "
                             "normals, so the separating side is unknown",
                             fix="give face_normals for the edges")
        if flip:
            v2 = -v2
        p = _arr(geom.reference_point, geom.mode)
        return {"a1": a1, "e1": e1, "a2": a2, "e2": e2, "v1": v1, "v2": v2,
                "r1": a1 + s * e1 - p, "r2": a2 + t * e2 - p, "p": p}

    def gap_term(self, geom: ContactGeometry) -> Term:
        g = self._geometry(geom)
        E1, E2 = geom.moving, geom.stationary
        return Term(f"{E1['name']} against {E2['name']}", self.gap,
                    {"r1": g["r1"], "v1": g["v1"], "r2": g["r2"], "v2": g["v2"]},
                    {"dr1": Bound(E1["name"]), "dr2": Bound(E2["name"])})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        """Linearized bounds 0 <= s_i <= 1 of the closest points' segment parameters."""
        g = self._geometry(geom)
        E1, E2 = geom.moving, geom.stationary
        one, zero = (1.0, 0.0) if geom.mode is Mode.FLOAT else (Fraction(1), Fraction(0))
        base = {"a1": g["a1"] - g["p"], "e1": g["e1"], "a2": g["a2"] - g["p"], "e2": g["e2"]}
        terms = []
        for fn, E in ((SEGMENT_S1, E1), (SEGMENT_S2, E2)):
            for end, k, c in ((0, one, zero), (1, -one, one)):
                err = {"da1": Bound(E1["name"]), "da2": Bound(E2["name"]),
                       **_end_vertex_bound(E, end)}
                where = "after its end p0" if end == 0 else "before its end p1"
                terms.append(Term(f"contact point on {E['name']} {where}", fn,
                                  {**base, "k": k, "c": c}, err))
        return [Piece("", tuple(terms))]


class ParallelEdgeEdge:
    """Moving convex edge against a parallel stationary convex edge (paper §3).

    ``v1 × v2 = 0``, so the C-surface normal direction ``u`` is a parameter: the option
    ``direction`` (designer-supplied, e.g. from the target pose), by default the common normal
    of the edges' supporting faces (a stationary face normal opposite to a moving face normal),
    else the bisector of the stationary face normals minus the moving ones, made perpendicular
    to the edges.
    """

    name = "parallel_edge_edge"
    planar = False
    gap = PARALLEL_EDGE_EDGE_GAP

    def _geometry(self, geom: ContactGeometry) -> dict[str, Any]:
        E1, E2 = geom.moving, geom.stationary
        _need(E1, "edge", "moving", self.name)
        _need(E2, "edge", "stationary", self.name)
        a1, e1 = _edge_data(geom, E1)
        a2, e2 = _edge_data(geom, E2)
        ee2 = _dot(e2, e2)
        t0, t1 = _dot(a1 - a2, e2) / ee2, _dot(a1 + e1 - a2, e2) / ee2
        lo, hi = max(min(t0, t1), 0 * t0), min(max(t0, t1), 0 * t0 + 1)
        tm = (lo + hi) / 2
        q2 = a2 + tm * e2
        s = _dot(q2 - a1, e1) / _dot(e1, e1)
        q1 = a1 + s * e1
        p = _arr(geom.reference_point, geom.mode)
        far, near = (a1 + e1, a1) if t1 >= t0 else (a1, a1 + e1)
        ends = (1, 0) if t1 >= t0 else (0, 1)
        return {"a2": a2, "e2": e2, "r1": q1 - p, "r2": q2 - p, "far": far - p,
                "near": near - p, "p": p, "u": self._direction(geom, e2), "ends": ends}

    def _direction(self, geom: ContactGeometry, e2: np.ndarray) -> np.ndarray:
        if geom.options.get("direction") is not None:
            return _arr(geom.options["direction"], geom.mode)
        n1, n2 = _face_normals(geom, geom.moving), _face_normals(geom, geom.stationary)
        if not n2 and not n1:
            raise InputError(f"parallel_edge_edge {geom.moving['name']}/{geom.stationary['name']}"
                             ": no direction given and the edges carry no face normals",
                             fix="give options direction = [ux, uy, uz]")
        for b in n2:
            for a in n1:
                if float(_dot(a + b, a + b)) <= 1e-18:
                    return b
        zero = 0 * e2
        d = sum(n2, zero) - sum(n1, zero)
        d = d - e2 * (_dot(d, e2) / _dot(e2, e2))
        if float(_dot(d, d)) == 0.0:
            raise InputError("parallel_edge_edge: the default direction is undefined",
                             fix="give options direction = [ux, uy, uz]")
        return d

    def gap_term(self, geom: ContactGeometry) -> Term:
        g = self._geometry(geom)
        E1, E2 = geom.moving, geom.stationary
        return Term(f"{E1['name']} along {E2['name']}", self.gap,
                    {"r1": g["r1"], "r2": g["r2"], "u": g["u"]},
                    {"dr1": Bound(E1["name"]), "dr2": Bound(E2["name"])})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        """The segments keep overlapping along the edge direction (two linearized bounds)."""
        g = self._geometry(geom)
        E1, E2 = geom.moving, geom.stationary
        one = 1.0 if geom.mode is Mode.FLOAT else Fraction(1)
        e2 = g["e2"]
        far, near = g["ends"]

        def err(end1: int, end2: int) -> dict[str, Bound]:
            # end vertices move with their own displacement, else with the edge line's
            return {"dr": Bound(E1["name"]), "da": Bound(E2["name"]),
                    **_end_vertex_bound(E1, end1, "dr"), **_end_vertex_bound(E2, end2, "da")}

        return [Piece("", (
            Term(f"{E1['name']} reaches past the start of {E2['name']}", PARALLEL_OVERLAP,
                 {"r": g["far"], "a": g["a2"] - g["p"], "v": e2, "k": one}, err(far, 0)),
            Term(f"{E1['name']} starts before the end of {E2['name']}", PARALLEL_OVERLAP,
                 {"r": g["near"], "a": g["a2"] + e2 - g["p"], "v": e2, "k": -one},
                 err(near, 1)),
        ))]


def _planar_normal(geom: ContactGeometry, E: Mapping[str, Any]) -> np.ndarray:
    if E.get("normal") is None:
        raise InputError(f"planar edge {E['name']} has no in-plane normal",
                         fix="use a planar part (planar=True)")
    return _arr(E["normal"], geom.mode)


def _segment_terms(geom: ContactGeometry, fn: SymbolicFunction, label: str,
                   params: Mapping[str, Any], errors: Mapping[str, Bound],
                   edge: Mapping[str, Any]) -> Piece:
    """Two bounds: past the edge's start vertex p0 and before its end vertex p1 (both moving
    with their own displacement when the edge's vertex names are known)."""
    one, zero = (1.0, 0.0) if geom.mode is Mode.FLOAT else (Fraction(1), Fraction(0))
    a0 = params["a"]
    a1 = a0 + params["e"]
    return Piece("", (
        Term(f"{label} after its end p0", fn, {**params, "a": a0, "k": one, "c": zero},
             {**errors, **_end_vertex_bound(edge, 0, "da")}),
        Term(f"{label} before its end p1", fn, {**params, "a": a1, "k": -one, "c": zero},
             {**errors, **_end_vertex_bound(edge, 1, "da")}),
    ))


class VertexEdge:
    """Planar: moving convex vertex V against stationary edge E (the planar face)."""

    name = "vertex_edge"
    planar = True
    gap = VERTEX_EDGE_GAP

    def gap_term(self, geom: ContactGeometry) -> Term:
        V, E = geom.moving, geom.stationary
        _need(V, "vertex", "moving", self.name)
        _need(E, "edge", "stationary", self.name)
        n = _planar_normal(geom, E)
        return Term(f"{V['name']} against {E['name']}", self.gap,
                    {"r": _xz(_rel(geom, V["position"])), "n": _xz(n),
                     "f": _xz(_rel(geom, E["p0"]))},
                    {"dr": Bound(V["name"]), "w": Bound(E["name"], normal=n)})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        V, E = geom.moving, geom.stationary
        n = _planar_normal(geom, E)
        a, e = _edge_data(geom, E)
        return [_segment_terms(geom, PLANAR_ON_SEGMENT, f"{V['name']} on {E['name']}",
                               {"r": _xz(_rel(geom, V["position"])), "a": _xz(_rel(geom, a)),
                                "e": _xz(e)},
                               {"dr": Bound(V["name"]), "da": Bound(E["name"], normal=n)}, E)]


class EdgeVertex:
    """Planar: moving edge E against stationary convex vertex Q."""

    name = "edge_vertex"
    planar = True
    gap = EDGE_VERTEX_GAP

    def gap_term(self, geom: ContactGeometry) -> Term:
        E, Q = geom.moving, geom.stationary
        _need(E, "edge", "moving", self.name)
        _need(Q, "vertex", "stationary", self.name)
        n = _planar_normal(geom, E)
        return Term(f"{E['name']} against {Q['name']}", self.gap,
                    {"q": _xz(_rel(geom, Q["position"])), "n": _xz(n),
                     "f": _xz(_rel(geom, E["p0"]))},
                    {"dq": Bound(Q["name"]), "w": Bound(E["name"], normal=n)})

    def extent(self, geom: ContactGeometry) -> list[Piece]:
        E, Q = geom.moving, geom.stationary
        n = _planar_normal(geom, E)
        a, e = _edge_data(geom, E)
        return [_segment_terms(geom, PLANAR_ON_MOVING_SEGMENT, f"{Q['name']} on {E['name']}",
                               {"q": _xz(_rel(geom, Q["position"])), "a": _xz(_rel(geom, a)),
                                "e": _xz(e)},
                               {"dq": Bound(Q["name"]), "da": Bound(E["name"], normal=n)}, E)]


BUILTIN_TYPES: tuple[Callable[[], Any], ...] = (VertexFace, FaceVertex, EdgeEdge,
                                                  ParallelEdgeEdge, VertexEdge, EdgeVertex)


@hookimpl
def fmkernel_register_contact_types(register: Callable[[Any], None]) -> None:
    """Register the six built-in contact types."""
    for cls in BUILTIN_TYPES:
        register(cls())
