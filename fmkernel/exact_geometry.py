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
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .numbers import parse_exact

__all__ = [
    "DEFAULT_ANGLE_TOL",
    "SNAP_DENOMINATOR",
    "SNAP_RTOL",
    "ModelChange",
    "exact_from_float",
    "exact_vector",
    "inverse_stereographic",
    "rational_sqrt",
    "rational_unit_vector",
]

DEFAULT_ANGLE_TOL = 1e-12
"""Default bound (radians) on the angle between a direction and its rational unit model."""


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

    def describe(self) -> str:
        """One line for reports: what moved and by how much."""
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


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))
    s = float(np.linalg.norm(np.cross(a, b))) if a.size == 3 else abs(a[0] * b[1] - a[1] * b[0])
    return math.atan2(s, c)


def rational_unit_vector(
    direction: Any, *, tol: float = DEFAULT_ANGLE_TOL, what: str = "direction"
) -> tuple[tuple[Fraction, ...], ModelChange | None]:
    """A rational unit vector within angle ``tol`` of ``direction`` (2-D or 3-D).

    If the direction, read exactly, has a rational length, its exact normalization is returned
    and no model change is reported.  Otherwise the direction is normalized in float, mapped to
    stereographic coordinates from the pole opposite its largest component (well conditioned:
    the denominator ``1 + |n_k|`` is at least 1), each coordinate is approximated by a rational
    with growing denominators until the inverse image is within ``tol``, and the change is
    reported.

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
    f = np.array([float(c) for c in v])
    f = f / np.linalg.norm(f)
    axis = int(np.argmax(np.abs(f)))
    sign = 1 if f[axis] > 0 else -1
    y = [f[i] / (1.0 + abs(f[axis])) for i in range(len(f)) if i != axis]
    den = 16
    while True:
        yq = [Fraction(c).limit_denominator(den) for c in y]
        n_q = inverse_stereographic(yq, axis, sign)
        ang = _angle(f, np.array([float(c) for c in n_q]))
        if ang <= tol or den > 10**15:
            break
        den *= 16
    change = ModelChange(what=what, angle=ang, original=tuple(float(c) for c in f), model=n_q)
    return n_q, change
