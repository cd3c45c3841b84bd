"""Exact-mode geometry models (DESIGN §8): rational unit vectors and exact reading of coordinates.

Exact mode computes in rationals.  Coordinates given as decimals are read exactly; a unit normal
of a slanted face is in general irrational (``(1, 1, 0)/√2``) and is replaced by a nearby
*rational* unit vector: the inverse stereographic projection of a rational point is a rational
point of the unit sphere, so ``‖n_q‖ = 1`` holds exactly and the angle between ``n_q`` and the
true direction can be made as small as asked.  Every replacement is reported as a
:class:`ModelChange` with the angle by which the direction moved.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .numbers import parse_exact

__all__ = [
    "DEFAULT_ANGLE_TOL",
    "OFFSET_BITS",
    "SNAP_DENOMINATOR",
    "SNAP_RTOL",
    "ExactPartModel",
    "ExactPlane",
    "ModelChange",
    "exact_from_float",
    "exact_part_model",
    "exact_vector",
    "inverse_stereographic",
    "newell_vector",
    "primitive_direction",
    "rational_plane_offset",
    "rational_sqrt",
    "rational_unit_vector",
]

DEFAULT_ANGLE_TOL = 1e-18
"""Default bound (radians) on the angle between a direction and its rational unit model.

Far below float round-off: a vertex that the exact part model (:func:`exact_part_model`) moves
onto its faces' rational planes moves by about this angle times its distance, so its float
value stays the one read from the plan."""


@dataclass(frozen=True)
class ModelChange:
    """A change of the geometric model made by exact mode.

    Attributes
    ----------
    what : str
        The quantity replaced (for example ``"block.F3 normal"``).
    angle : float
        Angle in radians between the original direction and its rational unit model.
    original : tuple of float
        The original direction (normalized, float).
    model : tuple of Fraction
        The rational unit vector used instead.
    """

    what: str
    angle: float
    original: tuple[float, ...]
    model: tuple[Fraction, ...]
    distance: float | None = None
    """For a moved vertex (``what`` = ``"<vertex> position"``): how far it moved; ``angle`` 0."""

    def describe(self) -> str:
        """One line for reports: what moved and by how much."""
        if self.distance is not None:
            return (f"{self.what}: moved {self.distance:.3g} onto the intersection of its "
                    "faces' rational planes")
        return (f"{self.what}: irrational unit vector replaced by a rational one "
                f"{self.angle:.3g} rad away")


SNAP_DENOMINATOR = 10**6
"""Floats within ``SNAP_RTOL`` of a rational with at most this denominator are read as it."""
SNAP_RTOL = 1e-15


def exact_from_float(x: float) -> Fraction:
    """The rational a float64 coordinate stands for.

    Part geometry and derived maps (displacements from a pseudo-inverse) are stored as float64.
    A plan coordinate written ``0.1`` is the binary float nearest 1/10, whose shortest decimal
    ``repr`` is ``"0.1"``: that decimal is read exactly (DESIGN §8: decimal input is exact).  A
    float within ``SNAP_RTOL`` (relative) of a rational with denominator at most
    ``SNAP_DENOMINATOR`` — ``1/3`` or ``0.1 + 0.2`` computed in float — is read as that rational.

    Examples
    --------
    >>> exact_from_float(0.1), exact_from_float(-2.5), exact_from_float(1 / 3)
    (Fraction(1, 10), Fraction(-5, 2), Fraction(1, 3))
    """
    if not math.isfinite(x):
        raise InputError(f"non-finite coordinate {x!r}", fix="give finite numbers")
    dec = parse_exact(repr(float(x)))
    snap = dec.limit_denominator(SNAP_DENOMINATOR)
    if abs(float(snap - dec)) <= SNAP_RTOL * max(1.0, abs(float(x))):
        return snap
    return dec


def exact_vector(v: Any) -> tuple[Fraction, ...]:
    """A vector as Fractions: Fractions/ints/strings exactly, floats by :func:`exact_from_float`."""
    out = []
    for c in np.asarray(v, dtype=object).reshape(-1):
        if isinstance(c, float | np.floating):
            out.append(exact_from_float(float(c)))
        else:
            out.append(parse_exact(c))
    return tuple(out)


def rational_sqrt(q: Fraction) -> Fraction | None:
    """``√q`` if it is rational (numerator and denominator perfect squares), else ``None``.

    Examples
    --------
    >>> rational_sqrt(Fraction(9, 4)), rational_sqrt(Fraction(2))
    (Fraction(3, 2), None)
    """
    if q < 0:
        return None
    a, b = math.isqrt(q.numerator), math.isqrt(q.denominator)
    if a * a == q.numerator and b * b == q.denominator:
        return Fraction(a, b)
    return None


def inverse_stereographic(y: Sequence[Fraction], axis: int, sign: int) -> tuple[Fraction, ...]:
    """The point of the unit sphere S^{d-1} whose stereographic coordinates are ``y``.

    Projection from the pole ``-sign·e_axis``: with ``s = |y|²``, component ``axis`` is
    ``sign·(1 − s)/(1 + s)`` and the others are ``2 y_i/(1 + s)`` (in order).  For rational ``y``
    the result is rational and has norm exactly 1.

    Parameters
    ----------
    y : sequence of Fraction, length d − 1
    axis : int in [0, d)
    sign : +1 or −1
    """
    s = sum((c * c for c in y), Fraction(0))
    den = 1 + s
    rest = iter(y)
    out = []
    for i in range(len(y) + 1):
        if i == axis:
            out.append(sign * (1 - s) / den)
        else:
            out.append(2 * next(rest) / den)
    return tuple(out)


_GUARD_BITS = 160
"""Working precision (bits) of the stereographic coordinates of an irrational direction."""


def _exact_angle(n_q: Sequence[Fraction], d: Sequence[int], D: int) -> float:
    """The angle between the unit vector ``n_q`` and the integer direction ``d`` (``D = d·d``),
    from the exact ``sin² = |n_q × d|² / D`` (resolved far below float round-off)."""
    if len(d) == 3:
        cr = [n_q[1] * d[2] - n_q[2] * d[1], n_q[2] * d[0] - n_q[0] * d[2],
              n_q[0] * d[1] - n_q[1] * d[0]]
        s2 = sum((c * c for c in cr), Fraction(0)) / D
    else:
        c = n_q[0] * d[1] - n_q[1] * d[0]
        s2 = c * c / D
    dot = sum((a * b for a, b in zip(n_q, d, strict=True)), Fraction(0))
    s = math.sqrt(min(float(s2), 1.0))
    return math.asin(s) if dot > 0 else math.pi - math.asin(s)


def rational_unit_vector(
    direction: Any, *, tol: float = DEFAULT_ANGLE_TOL, what: str = "direction"
) -> tuple[tuple[Fraction, ...], ModelChange | None]:
    """A rational unit vector within angle ``tol`` of ``direction`` (2-D or 3-D).

    If the direction, read exactly, has a rational length, its exact normalization is returned
    and no model change is reported.  Otherwise the direction is scaled to coprime integers
    (so every positive multiple gets the same model, and ``-direction`` the negated one), mapped
    to stereographic coordinates ``d_i / (|d| + |d_k|)`` from the pole opposite its largest
    component ``k`` (well conditioned), computed to 160 bits with an integer square root; each
    coordinate is replaced by its best rational approximation with denominator 16, 256, ...
    until the inverse image is within ``tol`` (the angle is evaluated exactly, not in float),
    and the change is reported.

    Parameters
    ----------
    direction : array_like, shape (d,), d in {2, 3}
        Any nonzero vector (floats, Fractions, decimal strings).
    tol : float
        Largest allowed angle (radians) between the direction and the rational model.
    what : str
        Name of the quantity, used in the :class:`ModelChange`.

    Returns
    -------
    n_q : tuple of Fraction, shape (d,)
        ``sum(c*c for c in n_q) == 1`` exactly.
    change : ModelChange or None

    Examples
    --------
    >>> rational_unit_vector(["0.6", "0.8", 0])[0]
    (Fraction(3, 5), Fraction(4, 5), Fraction(0, 1))
    >>> n, ch = rational_unit_vector([1, 1, 0])
    >>> sum(c * c for c in n) == 1, ch.angle < 1e-12
    (True, True)
    """
    v = exact_vector(direction)
    if len(v) not in (2, 3):
        raise InputError(f"{what}: expected a 2-D or 3-D vector, got {len(v)} components")
    norm2 = sum((c * c for c in v), Fraction(0))
    if norm2 == 0:
        raise InputError(f"{what}: zero vector has no direction", fix="check the geometry")
    root = rational_sqrt(norm2)
    if root is not None:
        return tuple(c / root for c in v), None
    # canonical input: the same model for every positive multiple of the direction (Newell
    # vectors of one plane differ by the polygon's area) and the negated model for -direction
    ints = primitive_direction(v)
    D = sum(c * c for c in ints)
    axis = max(range(len(ints)), key=lambda i: (abs(ints[i]), -i))
    sign = 1 if ints[axis] > 0 else -1
    # stereographic coordinates y_i = d_i / (|d| + |d_axis|) to 2^-_GUARD_BITS (|d| by isqrt)
    big = 1 << _GUARD_BITS
    root_big = math.isqrt(D * big * big)
    y = [Fraction(ints[i] * big, root_big + abs(ints[axis]) * big)
         for i in range(len(ints)) if i != axis]
    den = 16
    while True:
        yq = [(1 if c >= 0 else -1) * abs(c).limit_denominator(den) for c in y]
        n_q = inverse_stereographic(yq, axis, sign)
        ang = _exact_angle(n_q, ints, D)
        if ang <= tol or den > 2**_GUARD_BITS:
            break
        den *= 16
    norm = math.sqrt(float(Fraction(D, max(c * c for c in ints))))
    top = max(abs(c) for c in ints)
    original = tuple(float(Fraction(c, top)) / norm for c in ints)
    change = ModelChange(what=what, angle=ang, original=original, model=n_q)
    return n_q, change


def primitive_direction(v: Sequence[Any]) -> tuple[int, ...]:
    """A nonzero rational vector scaled by a positive rational to coprime integers.

    Examples
    --------
    >>> primitive_direction([Fraction(1, 5), Fraction(-1, 5), 0])
    (1, -1, 0)
    """
    q = [parse_exact(c) if not isinstance(c, Fraction) else c for c in v]
    lcm = 1
    for c in q:
        lcm = lcm * c.denominator // math.gcd(lcm, c.denominator)
    ints = [int(c * lcm) for c in q]
    g = 0
    for k in ints:
        g = math.gcd(g, k)
    if g == 0:
        raise InputError("zero vector has no direction", fix="check the geometry")
    return tuple(k // g for k in ints)


def newell_vector(loop: Sequence[Sequence[Fraction]]) -> tuple[Fraction, Fraction, Fraction]:
    """Newell's area vector ``sum_i P_i × P_{i+1}`` of a closed polygon, shape (3,).

    For a planar polygon it is exactly twice the area times the unit normal (counter-clockwise
    about it), so it is an exact rational normal direction for rational vertices.
    """
    k = len(loop)
    out = [sum((loop[i][a] * loop[(i + 1) % k][b] - loop[i][b] * loop[(i + 1) % k][a]
                for i in range(k)), Fraction(0)) for a, b in ((1, 2), (2, 0), (0, 1))]
    return out[0], out[1], out[2]


OFFSET_BITS = 64
"""An irrational plane offset is rounded to a multiple of ``2**-OFFSET_BITS``."""


def rational_plane_offset(direction: Sequence[Any], point: Sequence[Any]) -> Fraction:
    """The signed distance ``d·x / |d|`` of the plane through ``point`` normal to ``direction``.

    Exact when ``|d|`` is rational; otherwise truncated towards zero to a multiple of
    ``2**-OFFSET_BITS`` (error < 5.5e-20).  Canonical: it depends only on the plane (any
    positive multiple of the direction, any point of the plane), and negating the direction
    negates it, so coincident faces of two parts get the same exact plane.
    """
    d = primitive_direction(direction)
    x = [parse_exact(c) if not isinstance(c, Fraction) else c for c in point]
    e = sum((a * b for a, b in zip(d, x, strict=True)), Fraction(0))
    D = sum(c * c for c in d)
    root = math.isqrt(D)
    if root * root == D:
        return e / root
    K = 1 << OFFSET_BITS
    mag = math.isqrt((e.numerator * e.numerator * K * K) // (e.denominator * e.denominator * D))
    return Fraction(mag if e >= 0 else -mag, K)


@dataclass(frozen=True)
class ExactPlane:
    """The exact model of a face (planar parts: an edge line): ``normal · x = offset``.

    ``normal`` is a rational unit vector (3 components; 2, in x–z, for a planar part's edge),
    ``change`` its :class:`ModelChange` (``None`` if the true normal is rational).
    """

    normal: tuple[Fraction, ...]
    offset: Fraction
    change: ModelChange | None


@dataclass(frozen=True)
class ExactPartModel:
    """A part's exact-mode geometry (DESIGN §8): the polyhedron of its faces' rational planes.

    Attributes
    ----------
    planes : mapping of str to ExactPlane
        Per face (planar part: per edge).
    positions : mapping of str to tuple of Fraction
        Per vertex, world (3,): the intersection of its faces' planes (planar: of its edges'
        lines) when they meet in one point, else the exactly read position.
    moved : mapping of str to ModelChange
        The vertices that the intersection moved off their read position (only next to a face
        with an irrational normal), with the distance.
    """

    planes: Mapping[str, ExactPlane]
    positions: Mapping[str, tuple[Fraction, ...]]
    moved: Mapping[str, ModelChange]


def _solve_exact(A: list[list[Fraction]], b: list[Fraction]) -> list[Fraction] | None:
    """The solution of the square system ``A x = b`` by Gauss–Jordan, ``None`` if singular."""
    n = len(A)
    M = [[*A[i], b[i]] for i in range(n)]
    for c in range(n):
        piv = next((r for r in range(c, n) if M[r][c] != 0), None)
        if piv is None:
            return None
        M[c], M[piv] = M[piv], M[c]
        for r in range(n):
            if r != c and M[r][c] != 0:
                f = M[r][c] / M[c][c]
                M[r] = [x - f * y for x, y in zip(M[r], M[c], strict=True)]
    return [M[i][n] / M[i][i] for i in range(n)]


def _meet(planes: Sequence[ExactPlane], dim: int) -> list[Fraction] | None:
    """The single common point of the planes (``dim`` independent ones among them, all the
    others through it), else ``None``."""
    for idx in _combinations(len(planes), dim):
        x = _solve_exact([list(planes[i].normal) for i in idx], [planes[i].offset for i in idx])
        if x is None:
            continue
        if all(sum((a * b for a, b in zip(p.normal, x, strict=True)), Fraction(0)) == p.offset
               for p in planes):
            return x
        return None
    return None


def _combinations(n: int, k: int) -> list[tuple[int, ...]]:
    import itertools
    return list(itertools.combinations(range(n), k))


_MODELS: weakref.WeakKeyDictionary[Any, ExactPartModel] = weakref.WeakKeyDictionary()


def exact_part_model(part: Any) -> ExactPartModel:
    """The exact model of a part (cached per part object).

    Every face (planar part: edge) becomes the exact plane ``n_q · x = c``: ``n_q`` the rational
    unit vector of its exact Newell normal (:func:`rational_unit_vector`), ``c`` the
    :func:`rational_plane_offset` of the true plane.  A vertex becomes the common point of its
    faces' planes: then a face's polygon lies in its exact plane and two faces meeting along an
    edge meet along that edge's exact line, as in float — rounding each face's normal on its
    own would leave them ~1e-16 apart (slivers in LEGAL).  Where the planes have no single
    common point (a vertex of more than three faces with an irrational normal among them) the
    read position is kept.

    Parameters
    ----------
    part : fmkernel.parts.Part
        Posed in the world frame; coordinates are read by :func:`exact_from_float`.
    """
    try:
        return _MODELS[part]
    except (KeyError, TypeError):
        pass
    planar = bool(getattr(part, "planar", False))
    planes: dict[str, ExactPlane] = {}
    if planar:
        for e in part.edges:
            p0, p1 = exact_vector(e.p0), exact_vector(e.p1)
            d = [p1[2] - p0[2], p0[0] - p1[0]]
            if float(d[0]) * float(e.normal[0]) + float(d[1]) * float(e.normal[2]) < 0:
                d = [-d[0], -d[1]]
            n, ch = rational_unit_vector(d, what=f"{e.name} normal")
            planes[e.name] = ExactPlane(n, rational_plane_offset(d, [p0[0], p0[2]]), ch)
    else:
        for f in part.faces:
            loop = [exact_vector(q) for q in f.polygon]
            d3 = list(newell_vector(loop))
            if sum(float(x) * float(y) for x, y in zip(d3, f.normal, strict=True)) < 0:
                d3 = [-x for x in d3]
            n, ch = rational_unit_vector(d3, what=f"{f.name} normal")
            planes[f.name] = ExactPlane(n, rational_plane_offset(d3, loop[0]), ch)
    positions: dict[str, tuple[Fraction, ...]] = {}
    moved: dict[str, ModelChange] = {}
    for v in part.vertices:
        read = exact_vector(v.position)
        names = v.edges if planar else v.faces
        own = [planes[k] for k in names if k in planes]
        pos = read
        if any(p.change is not None for p in own):
            x = _meet(own, 2 if planar else 3)
            if x is not None:
                pos = (x[0], read[1], x[1]) if planar else (x[0], x[1], x[2])
        positions[v.name] = pos
        if pos != read:
            dist = math.sqrt(sum(float(a - b) ** 2 for a, b in zip(pos, read, strict=True)))
            moved[v.name] = ModelChange(what=f"{v.name} position", angle=0.0,
                                        original=tuple(float(c) for c in read), model=pos,
                                        distance=dist)
    model = ExactPartModel(planes, positions, moved)
    try:
        _MODELS[part] = model
    except TypeError:
        pass
    return model
