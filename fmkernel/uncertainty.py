"""Uncertainty model of paper §6: the initial region R_0 and the velocity error ε_v(u).

* :func:`initial_region` — R_0, a hyperrectangle of pose error bounds about a pose, lifted into
  the generalized space ``[pose | tolerance]`` with the tolerance bounds ``|τ_k| <= ε_k`` (the
  planes Γ^+ and Γ^- of fig. 6b).
* :class:`VelocityError` — the maximum angular deviation ε_v(u) of a control velocity from the
  command velocity v as a function of the unit lateral direction u ⊥ v (fig. 5b); a constant
  half-angle is the common case, any Python callable is accepted.
* :func:`tangent_basis` / :func:`tangent_velocity` — velocities move pose variables only, and in
  a contact state with C-surfaces ``N_i · X = D_i`` they keep the contacts: tolerance variables
  are fixed along a trajectory, so ``d/ds N_i · (x + s w) = N_i^pose · w_pose = 0``; the
  tangent space is the nullspace of the pose parts of N_1..N_k.
* :func:`velocity_cone` — a polyhedral cone K (generators) that contains every admissible
  velocity: the outer approximation used by the sound forward projection (DESIGN §6).
* Exact linear algebra helpers shared with :mod:`fmkernel.forward_proj` (nullspace through
  ``flint.fmpz_mat.nullspace`` after clearing denominators, unnormalized Gram–Schmidt) and
  outward rational bounds of ``tan``, ``sin``, ``cos`` and ``sqrt`` (DESIGN §8).

Vectors are numpy float64 arrays in ``Mode.FLOAT`` and object arrays of
:class:`~fractions.Fraction` in ``Mode.EXACT``.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import flint
import mpmath  # type: ignore[import-untyped]
import numpy as np

from .errors import InputError
from .numbers import Mode, as_exact_array, as_float_array, parse_exact
from .polytope import HPolytope
from .space import Space

__all__ = [
    "VelocityCone",
    "VelocityError",
    "as_vector",
    "dot",
    "gram_schmidt",
    "initial_region",
    "nullspace",
    "pose_indices",
    "primitive",
    "sqrt_upper",
    "tan_upper",
    "tangent_basis",
    "tangent_velocity",
    "to_float",
    "trig_outward",
    "velocity_cone",
]


# ---------------------------------------------------------------------------------------------
# small vector helpers (float or exact)
# ---------------------------------------------------------------------------------------------
def as_vector(x: Any, mode: Mode) -> np.ndarray:
    """A 1-D float64 array (``Mode.FLOAT``) or object array of Fractions (``Mode.EXACT``)."""
    if mode is Mode.FLOAT:
        return np.array(as_float_array(x), dtype=float).reshape(-1)
    return np.array(as_exact_array(x), dtype=object).reshape(-1)


def dot(a: np.ndarray, b: np.ndarray) -> Any:
    """Inner product, exact for object arrays of Fractions."""
    if a.dtype == object or b.dtype == object:
        return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))
    return float(np.dot(a, b))


def pose_indices(space: Space) -> list[int]:
    """Columns of the pose variables of ``space`` (kind ``"pose"``), in order."""
    idx = [i for i, v in enumerate(space.variables) if v.kind == "pose"]
    if not idx:
        raise InputError("the space has no pose variables",
                         fix='declare the pose variables with kind="pose"')
    return idx


def tolerance_indices(space: Space) -> list[int]:
    return [i for i, v in enumerate(space.variables) if v.kind == "tolerance"]


def _rows(vectors: Sequence[Any] | np.ndarray, n: int, mode: Mode) -> np.ndarray:
    rows = [as_vector(v, mode) for v in vectors]
    for r in rows:
        if r.shape != (n,):
            raise InputError(f"vector of length {r.shape[0]} in a {n}-D space",
                             fix=f"give {n} coordinates")
    if not rows:
        return np.zeros((0, n), dtype=float if mode is Mode.FLOAT else object)
    return np.array(rows, dtype=float if mode is Mode.FLOAT else object).reshape(len(rows), n)


def nullspace(rows: Sequence[Any] | np.ndarray, n: int, mode: Mode,
              *, tol: float = 1e-10) -> np.ndarray:
    """Basis of ``{x in R^n : r · x = 0 for every row r}``, one basis vector per row of the result.

    Parameters
    ----------
    rows : sequence of vectors of length n (may be empty)
    n : int
    mode : Mode
        ``EXACT``: rows are scaled to integers and ``flint.fmpz_mat.nullspace`` gives an integer
        basis (``fmpq_mat`` has no nullspace); ``FLOAT``: SVD with relative tolerance ``tol``.

    Returns
    -------
    ndarray of shape (n - rank, n)
        Orthogonal (Gram–Schmidt, unnormalized in exact mode, orthonormal in float mode).
    """
    A = _rows(rows, n, mode)
    if A.shape[0] == 0:
        eye = np.eye(n) if mode is Mode.FLOAT else np.array(
            [[Fraction(int(i == j)) for j in range(n)] for i in range(n)], dtype=object)
        return eye.reshape(n, n)
    if mode is Mode.FLOAT:
        _, s, vt = np.linalg.svd(A)
        scale = s[0] if s.size and s[0] > 0 else 1.0
        rank = int(np.sum(s > tol * scale))
        return np.array(vt[rank:], dtype=float).reshape(n - rank, n)
    int_rows = []
    for r in A:
        den = math.lcm(*(Fraction(q).denominator for q in r)) if len(r) else 1
        int_rows.append([int(Fraction(q) * den) for q in r])
    X, nullity = flint.fmpz_mat(int_rows).nullspace()
    basis = [[Fraction(int(X[i, j])) for i in range(n)] for j in range(int(nullity))]
    if not basis:
        return np.zeros((0, n), dtype=object)
    return gram_schmidt(np.array(basis, dtype=object).reshape(len(basis), n), mode)


def primitive(vec: np.ndarray) -> np.ndarray:
    """The positive multiple of a rational vector with coprime integer entries (exact mode).

    Scaling keeps directions and orthogonality and stops the entries of chained exact
    computations from growing without bound.
    """
    vals = [Fraction(q) for q in vec]
    nz = [q for q in vals if q != 0]
    if not nz:
        return np.array(vals, dtype=object)
    den = math.lcm(*(q.denominator for q in nz))
    ints = [int(q * den) for q in vals]
    g = math.gcd(*ints)
    return np.array([Fraction(i // g) for i in ints], dtype=object)


def to_float(vec: np.ndarray) -> np.ndarray:
    """Float copy of a rational vector; a vector with huge entries is first divided by its
    largest entry (the direction is kept, the length is not)."""
    if vec.dtype != object:
        return np.asarray(vec, dtype=float)
    vals = [Fraction(q) for q in vec]
    m = max((abs(q) for q in vals), default=Fraction(0))
    if m == 0:
        return np.zeros(len(vals))
    if m > Fraction(10) ** 100 or m < Fraction(1, 10 ** 100):
        return np.array([float(q / m) for q in vals])
    return np.array([float(q) for q in vals])


def _int_primitive(vals: list[Fraction]) -> list[int]:
    nz = [q for q in vals if q != 0]
    if not nz:
        return [0] * len(vals)
    den = math.lcm(*(q.denominator for q in nz))
    ints = [q.numerator * (den // q.denominator) for q in vals]
    g = math.gcd(*ints)
    return [i // g for i in ints]


def gram_schmidt(vectors: np.ndarray, mode: Mode, *, tol: float = 1e-12) -> np.ndarray:
    """Gram–Schmidt orthogonalization of the rows; dependent rows are dropped.

    Exact mode is unnormalized (orthogonal, not orthonormal: DESIGN §8) and fraction-free:
    every vector is a primitive integer vector and ``r ← (q·q) r − (r·q) q`` keeps the
    arithmetic in integers.  Float mode normalizes.
    """
    n = vectors.shape[1] if vectors.ndim == 2 else 0
    if mode is Mode.EXACT:
        basis: list[list[int]] = []
        norms: list[int] = []
        for v in vectors:
            r = _int_primitive([Fraction(q) for q in v])
            for qi, qq in zip(basis, norms, strict=True):
                rq = sum(a * b for a, b in zip(r, qi, strict=True))
                if rq:
                    r = [qq * a - rq * b for a, b in zip(r, qi, strict=True)]
                    g = math.gcd(*r)
                    if g > 1:
                        r = [a // g for a in r]
            nr = sum(a * a for a in r)
            if nr:
                basis.append(r)
                norms.append(nr)
        if not basis:
            return np.zeros((0, n), dtype=object)
        return np.array([[Fraction(a) for a in r] for r in basis],
                        dtype=object).reshape(len(basis), n)
    out: list[np.ndarray] = []
    for v in vectors:
        rf = np.array(v, dtype=float)
        for qf in out:
            rf = rf - qf * float(np.dot(rf, qf))
        nrf = float(np.dot(rf, rf))
        if nrf > tol * max(1.0, float(np.dot(np.asarray(v, float), np.asarray(v, float)))):
            out.append(rf / math.sqrt(nrf))
    if not out:
        return np.zeros((0, n))
    return np.array(out, dtype=float).reshape(len(out), n)


# ---------------------------------------------------------------------------------------------
# outward rational bounds (DESIGN §8: "a cone angle is rounded outward")
# ---------------------------------------------------------------------------------------------
def _raw_to_fraction(raw: tuple[int, int, int, int]) -> Fraction:
    sign, man, exp, _ = raw
    q = Fraction(int(man)) * (Fraction(2) ** int(exp))
    return -q if sign else q


def _upper(x: Any) -> Fraction:
    """Exact upper endpoint of an mpmath interval (no re-rounding)."""
    return _raw_to_fraction(x._mpi_[1])


def _lower(x: Any) -> Fraction:
    return _raw_to_fraction(x._mpi_[0])


def _iv(q: Fraction) -> Any:
    return mpmath.iv.mpf(q.numerator) / mpmath.iv.mpf(q.denominator)


@contextlib.contextmanager
def _iv_prec(bits: int) -> Iterator[None]:
    old = mpmath.iv.prec
    mpmath.iv.prec = bits
    try:
        yield
    finally:
        mpmath.iv.prec = old


def tan_upper(angle: Any) -> Fraction:
    """A rational upper bound of ``tan(angle)``, ``0 <= angle < π/2`` (interval arithmetic).

    Examples
    --------
    >>> t = tan_upper("0.3"); 0 <= t - Fraction(math.tan(0.3)) < Fraction(1, 10**14)
    True
    """
    a = parse_exact(angle, field="half_angle")
    if a == 0:
        return Fraction(0)
    with _iv_prec(80):
        t = mpmath.iv.tan(_iv(a))
        if not (_lower(t) > 0):
            raise InputError(f"half-angle {float(a)} is not in [0, π/2)",
                             field="half_angle", fix="give an angle in radians below π/2")
        return _upper(t)


def trig_outward(angle: Any) -> tuple[Fraction, Fraction]:
    """Rational ``(sin_hi, cos_lo)``: ``sin(angle) <= sin_hi`` and ``cos(angle) >= cos_lo``.

    Used by the exact mode of the paper's projdir so that the tilted direction w_g leans at
    least as far out as the true cone edge.
    """
    a = parse_exact(angle, field="half_angle")
    if a == 0:
        return Fraction(0), Fraction(1)
    with _iv_prec(80):
        x = _iv(a)
        s, c = mpmath.iv.sin(x), mpmath.iv.cos(x)
        return _upper(s), _lower(c)


def sqrt_upper(q: Fraction, *, bits: int = 60) -> Fraction:
    """A rational upper bound of ``sqrt(q)`` (q >= 0) with relative error about 2^-bits."""
    q = Fraction(q)
    if q < 0:
        raise ValueError("sqrt of a negative number")
    if q == 0:
        return Fraction(0)
    scale = 2 ** (2 * bits)
    num = q.numerator * scale
    den = q.denominator
    # sqrt(num/den) = sqrt(num*den)/den; ceil of the integer square root gives an upper bound
    r = math.isqrt(num * den)
    if r * r < num * den:
        r += 1
    return Fraction(r, den * 2 ** bits)


# ---------------------------------------------------------------------------------------------
# R_0 and the velocity error
# ---------------------------------------------------------------------------------------------
def initial_region(space: Space, half_widths: Sequence[Any] | np.ndarray,
                   center: Sequence[Any] | np.ndarray | None = None,
                   mode: Mode = Mode.FLOAT) -> HPolytope:
    """The initial uncertainty region R_0 of paper §6: a hyperrectangle in R^{t+6}.

    ``R_0 = {X : |X_pose - center| <= half_widths, lower_k <= τ_k <= upper_k}``.  The pose bounds
    are the 12 (6 in planar mode) pose-uncertainty-related facets, the tolerance bounds the 2t
    facets Γ^± associated with the tolerance limits; every row is labelled (``"dx+"``,
    ``"tau-"``, ...).

    Parameters
    ----------
    space : Space
        Pose variables (kind ``"pose"``) and tolerance variables (kind ``"tolerance"``, each
        with both bounds).
    half_widths : sequence of length n_pose
        Pose error bounds (non-negative).
    center : sequence of length n_pose, optional
        The approach pose dX_0 (default 0).
    """
    pidx = pose_indices(space)
    h = as_vector(half_widths, mode)
    c = as_vector([0] * len(pidx) if center is None else center, mode)
    if h.shape != (len(pidx),) or c.shape != (len(pidx),):
        raise InputError(f"give {len(pidx)} pose half-widths and center coordinates",
                         field="half_widths", fix=f"one value per pose variable {pidx}")
    if any(x < 0 for x in h):
        raise InputError("pose error bounds must be non-negative", field="half_widths")
    n = space.dim
    zero: Any = 0.0 if mode is Mode.FLOAT else Fraction(0)
    A: list[list[Any]] = []
    b: list[Any] = []
    labels: list[str] = []
    for j, col in enumerate(pidx):
        for sgn, tag in ((1, "+"), (-1, "-")):
            row = [zero] * n
            row[col] = zero + sgn
            A.append(row)
            b.append(sgn * c[j] + h[j])
            labels.append(space.names[col] + tag)
    for col in tolerance_indices(space):
        var = space.variables[col]
        if var.lower is None or var.upper is None:
            raise InputError(f"tolerance variable {var.name} needs both bounds",
                             field=var.name, fix="give |τ| <= ε bounds")
        for sgn, bound, tag in ((1, var.upper, "+"), (-1, -var.lower, "-")):
            row = [zero] * n
            row[col] = zero + sgn
            A.append(row)
            b.append(float(bound) if mode is Mode.FLOAT else Fraction(bound))
            labels.append(var.name + tag)
    return HPolytope.build(space, A_ub=A, b_ub=b, mode=mode, labels_ub=labels)


@dataclass(frozen=True)
class VelocityError:
    """The maximum angular deviation ε_v(u) of a control velocity from v (paper §6, fig. 5b).

    Parameters
    ----------
    half_angle : number, optional
        Constant half-angle in radians (the common case: a circular cone).
    func : callable, optional
        ``func(u) -> angle`` for a unit lateral direction u ⊥ v (an array over the pose
        variables).  Used as given by the paper's projdir.
    max_half_angle : number, optional
        An upper bound of ``func`` over every lateral direction, required by the sound method
        when ``func`` is given (a callable cannot be bounded soundly by sampling).

    Examples
    --------
    >>> VelocityError(half_angle="0.1").epsilon(np.array([1.0, 0.0]))
    0.1
    """

    half_angle: Any = None
    func: Callable[[np.ndarray], float] | None = None
    max_half_angle: Any = None

    def __post_init__(self) -> None:
        if (self.half_angle is None) == (self.func is None):
            raise InputError("give exactly one of a constant half-angle or a function ε_v(u)",
                             field="velocity_error", fix="set half_angle or func")
        for name in ("half_angle", "max_half_angle"):
            val = getattr(self, name)
            if val is not None:
                q = parse_exact(val, field=f"velocity_error.{name}")
                if not (0 <= q < Fraction(314159, 200000)):
                    raise InputError(f"{name} {float(q)} is not in [0, π/2)",
                                     field=f"velocity_error.{name}",
                                     fix="give a half-angle in radians below π/2")
                object.__setattr__(self, name, q)

    def epsilon(self, u: np.ndarray) -> float:
        """ε_v(u) in radians (float)."""
        if self.func is not None:
            val = float(self.func(np.asarray(u, dtype=float)))
            if not (0 <= val < math.pi / 2):
                raise InputError(f"ε_v(u) = {val} is not in [0, π/2)",
                                 field="velocity_error.func")
            return val
        return float(self.half_angle)

    def epsilon_exact(self, u: np.ndarray) -> Fraction:
        """ε_v(u) as a rational (the constant exactly; the callable's float value)."""
        if self.func is not None:
            return Fraction(self.epsilon(u))
        return Fraction(self.half_angle)

    def bound(self) -> Fraction:
        """An upper bound of ε_v over every lateral direction (sound method)."""
        if self.func is None:
            return Fraction(self.half_angle)
        if self.max_half_angle is None:
            raise InputError("the sound method needs an upper bound of ε_v(u)",
                             field="velocity_error.max_half_angle",
                             fix="give max_half_angle >= ε_v(u) for every lateral u")
        return Fraction(self.max_half_angle)


def tangent_basis(space: Space, normals: Sequence[Any] | np.ndarray,
                  mode: Mode = Mode.FLOAT) -> np.ndarray:
    """Basis (rows, in the full generalized space) of the velocities allowed in a contact state.

    ``{w : w_tolerance = 0, N_i^pose · w_pose = 0 for i = 1..k}`` — the tolerance variables are
    fixed along a trajectory, so a velocity keeps ``N_i · X = D_i`` iff the pose part of N_i is
    orthogonal to it.

    Returns
    -------
    ndarray of shape (m, space.dim)
        Orthogonal basis (orthonormal in float mode).
    """
    pidx = pose_indices(space)
    N = _rows(normals, space.dim, mode)
    Np = N[:, pidx] if N.shape[0] else N[:, :0].reshape(0, len(pidx))
    B = nullspace(list(Np), len(pidx), mode)
    zero: Any = 0.0 if mode is Mode.FLOAT else Fraction(0)
    out = np.empty((B.shape[0], space.dim), dtype=float if mode is Mode.FLOAT else object)
    out[:] = zero
    if B.shape[0]:
        out[:, pidx] = B
    return out


def tangent_velocity(space: Space, v: Any, normals: Sequence[Any] | np.ndarray = (),
                     mode: Mode = Mode.FLOAT) -> np.ndarray:
    """The orthogonal projection of a command velocity onto the tangent space of a contact state.

    ``v`` is given over the pose variables or over the whole space (its tolerance part must then
    be 0).  Returns a vector of the whole space.
    """
    pidx = pose_indices(space)
    vv = as_vector(v, mode)
    if vv.shape == (len(pidx),):
        full = np.empty(space.dim, dtype=vv.dtype)
        full[:] = 0.0 if mode is Mode.FLOAT else Fraction(0)
        full[pidx] = vv
        vv = full
    if vv.shape != (space.dim,):
        raise InputError(f"velocity has {vv.shape[0]} coordinates",
                         field="velocity", fix=f"give {len(pidx)} pose coordinates")
    others = [i for i in range(space.dim) if i not in pidx]
    if any(vv[i] != 0 for i in others):
        raise InputError("a velocity moves pose variables only", field="velocity",
                         fix="set the tolerance components to 0")
    B = tangent_basis(space, normals, mode)
    out = np.zeros(space.dim, dtype=vv.dtype)
    if mode is Mode.EXACT:
        out[:] = Fraction(0)
    for q in B:
        out = out + q * (dot(vv, q) / dot(q, q))
    return out


@dataclass(frozen=True, eq=False)
class VelocityCone:
    """A polyhedral cone ``K = cone{k_1..k_m}`` containing every admissible velocity.

    Attributes
    ----------
    generators : ndarray of shape (m, n)
        Rows in the generalized space (tolerance components 0).
    v : ndarray of shape (n,)
        The command velocity (in the tangent space).
    tan_bound : Fraction or float
        The value used for ``tan ε`` (an outward rational bound in exact mode).
    note : str
        How the cone was built and rounded (for reports).
    """

    generators: np.ndarray
    v: np.ndarray
    tan_bound: Any
    mode: Mode
    note: str


def velocity_cone(space: Space, v: Any, error: VelocityError,
                  normals: Sequence[Any] | np.ndarray = (),
                  mode: Mode = Mode.FLOAT) -> VelocityCone:
    """Outer polyhedral approximation K of the admissible velocity cone (DESIGN §6).

    The admissible velocities in a contact state are ``C = {w in T : angle(w, v) <= ε}`` with T
    the tangent space (:func:`tangent_basis`) and ε = :meth:`VelocityError.bound`.  Write
    ``w = s v + Σ y_j b_j`` with ``b_1..b_n`` an orthogonal basis of the lateral space
    ``T ∩ v^⊥`` (n = dim T − 1); then ``w ∈ C`` iff ``s >= 0`` and
    ``|Σ y_j b_j| <= s |v| tan ε``.  K is generated by the 2n vectors ``v ± ρ_j b_j`` (a
    cross-polytope cross-section) with::

        ρ_j >= |v| tan ε sqrt(n / |b_j|^2).

    Soundness (C ⊂ K): K = {s v + Σ y_j b_j : Σ |y_j| / ρ_j <= s}; by Cauchy–Schwarz
    ``Σ |y_j|/ρ_j <= |l| sqrt(Σ 1/(ρ_j^2 |b_j|^2)) <= |l| / (|v| tan ε) <= s`` for
    ``l = Σ y_j b_j`` with ``|l| <= s |v| tan ε``.  For n = 1 the cone is exactly C (up to the
    outward rounding).  In exact mode tan ε and the square root are rational upper bounds, so the
    inclusion still holds.

    Returns
    -------
    VelocityCone
    """
    vt = tangent_velocity(space, v, normals, mode)
    vv = dot(vt, vt)
    if vv == 0 or (mode is Mode.FLOAT and vv < 1e-24):
        raise InputError("the command velocity has no component in the tangent space of the "
                         "contact state", field="velocity",
                         fix="choose a velocity that slides along the active C-surfaces")
    T = tangent_basis(space, normals, mode)
    lateral = nullspace([vt, *[r for r in _complement_rows(space, T, mode)]], space.dim, mode)
    n = lateral.shape[0]
    eps = error.bound()
    gens: list[np.ndarray] = [vt] if n == 0 else []
    if mode is Mode.EXACT:
        t = tan_upper(eps)
        note = (f"tan ε rounded outward to {t} (ε = {float(eps)!r}); "
                f"cross-polytope of {2 * n} generators widened by sqrt({n})")
        for b in lateral:
            bb = dot(b, b)
            rho = sqrt_upper(Fraction(n) * vv * t * t / bb)
            gens += [vt + b * rho, vt - b * rho]
        tb: Any = t
    else:
        tf = math.tan(float(eps))
        note = f"cross-polytope of {2 * n} generators widened by sqrt({n}) (float)"
        for b in lateral:
            rho_f = math.sqrt(vv) * tf * math.sqrt(n / float(np.dot(b, b))) * (1 + 1e-12)
            gens += [vt + b * rho_f, vt - b * rho_f]
        tb = tf
    G = np.array(gens, dtype=object if mode is Mode.EXACT else float).reshape(len(gens), space.dim)
    return VelocityCone(G, vt, tb, mode, note)


def _complement_rows(space: Space, T: np.ndarray, mode: Mode) -> np.ndarray:
    """Rows spanning the orthogonal complement of the tangent space T (so that nullspace of
    ``[v; complement]`` is the lateral space ``T ∩ v^⊥``)."""
    return nullspace(list(T), space.dim, mode)
