"""Applied-wrench constraints: jamming avoidance and contact maintenance (paper §7).

For a k-point contact state with contact normals ``n_i`` (acting on the moving part), unit
velocities ``v_i`` of the moving part at the contacts, contact points ``r_i`` (from the origin the
moments are taken about) and friction coefficient ``μ``, the applied wrench that keeps the part
in quasi-static sliding is (eq. (5), (6), (9), (12), with the errata of DESIGN §12)::

    F = Σ_i f_i A_i + δ V,      A_i = −n_i + μ v_i,      V = Σ_i v_i
    M = Σ_i f_i B_i + δ W,      B_i = r_i × A_i,         W = Σ_i r_i × v_i

``f_i`` is the normal force at contact i and δ the acceleratory part (δ > 0 acceleratory sliding,
δ < 0 jamming; the paper's "−1 ≫ δ > 0" is a misprint for δ < 0).  With ``u_i = [A_i; B_i]`` and
``s = [V; W]``:

* the sliding subspace ``S = span{u_i}`` (eq. (7), (10), (13));
* the sticking region ``R = {Σ f_i u_i + δ s : f_i ≥ 0, δ < 0}`` (eq. (8), (11), (14));
* the jamming-avoidance hyperplane ``H ⊇ S`` not containing R.  Its canonical normal is the
  Gram–Schmidt residual ``η`` of s against S (and against the designer's extra vectors E, which
  H must also contain); the allowed side is the side of s: ``η · w ≥ 0``;
* contact maintenance (§7.4–7.6): for each contact the hyperplane ``H_i`` containing the other
  ``u_j``, s and E but not ``u_i``; its normal ``m_i`` is the residual of ``u_i`` against them,
  and ``m_i · w > 0`` enforces ``f_i > 0``.

Every wrench ``w`` decomposes uniquely as ``w = Σ f_i u_i + δ s + Σ g_j e_j + t`` with ``t``
orthogonal to ``span{u_i, s, e_j}`` (``t`` is the part the quasi-static model (5) leaves
unresolved); then ``η·w = δ |η|²`` and ``m_i·w = f_i |m_i|²``, so the halfspaces and the
classifier say the same thing.  The construction needs ``u_1 … u_k, s`` linearly independent,
hence ``k + 1 ≤ 6`` (6-dof) or ``k + 1 ≤ 3`` (planar).

Planar form (docs/conventions.md): vectors ``(x, z)``, wrenches ``(F_x, F_z, M)`` with
``M = x F_z − z F_x``.  6-dof form: vectors ``(x, y, z)``, wrenches ``(F_x, F_y, F_z, M_x, M_y,
M_z)`` with ``M = r × F``.  Exact mode computes in :class:`~fractions.Fraction` (Gram–Schmidt
unnormalized: orthogonal, rational); float mode in float64 with the same unnormalized vectors.
"""

from __future__ import annotations

import dataclasses
import decimal
import enum
import io
import json
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .io import write_atomic
from .numbers import Mode, format_number, load_json_exact, parse_exact, parse_float

__all__ = [
    "Classification",
    "Halfspace",
    "Sense",
    "Verdict",
    "WrenchConstraints",
    "WrenchContact",
    "WrenchProblem",
    "WrenchState",
    "classify_wrench",
    "constraints_to_json",
    "decompose_wrench",
    "gram_schmidt",
    "jamming_diagram_lines",
    "jamming_halfspace",
    "load_wrench_file",
    "maintenance_halfspaces",
    "mirror_planar_contacts",
    "plot_jamming_diagram",
    "residual",
    "wrench_constraints_for_state",
    "wrench_state",
]

#: Relative tolerance of float mode: a Gram–Schmidt residual shorter than this times the length
#: of the vector it came from counts as zero (linear dependence); also the tangency tolerance
#: ``|n̂ · v̂|`` of a velocity.
FLOAT_TOL = 1e-9

_TOP_KEYS = ("mu", "planar", "origin", "contacts", "extra_vectors", "wrenches", "radius")
_CONTACT_KEYS = ("point", "normal", "velocity")


def _freeze(obj: Any) -> None:
    """Make the ndarray fields of a value dataclass read-only (values are immutable)."""
    for f in dataclasses.fields(obj):
        x = getattr(obj, f.name)
        for a in (x if isinstance(x, tuple) else (x,)):
            if isinstance(a, np.ndarray):
                a.flags.writeable = False


class Sense(enum.Enum):
    """Sense of a halfspace ``normal · w sense offset``."""

    GE = ">="
    GT = ">"
    LE = "<="
    LT = "<"


class Verdict(enum.Enum):
    """What the moving part does under an applied wrench (see :func:`classify_wrench`)."""

    SLIDES = "slides"
    JAMS = "jams"
    BREAKS = "breaks"


@dataclass(frozen=True, eq=False)
class WrenchContact:
    """One contact of a contact state, as given by the user.

    Attributes
    ----------
    point : array_like, shape (p,)
        Contact point ``p_i`` (p = 2 planar ``(x, z)``, p = 3 in 6-dof form), in the same frame
        as the state's origin; ``r_i = point − origin``.  Numbers or number strings.
    normal : array_like, shape (p,)
        Contact normal ``n_i`` acting on the moving part (eq. (4)); normalized by the kernel.
    velocity : array_like, shape (p,)
        The moving part's velocity at the contact, tangent to the contact; normalized to the unit
        velocity ``v_i`` of eq. (4).
    """

    point: Any
    normal: Any
    velocity: Any


@dataclass(frozen=True, eq=False)
class WrenchState:
    """The vectors of eq. (5) for one k-point contact state.

    Attributes
    ----------
    mode : Mode
        Number mode; exact arrays are object arrays of Fraction.
    planar : bool
        Planar (d = 3) or 6-dof (d = 6) form.
    mu : Fraction or float
        Friction coefficient μ ≥ 0.
    r, n, v : ndarray, shape (k, p)
        Contact points relative to the origin, unit normals, unit velocities.
    A : ndarray, shape (k, p)
        ``A_i = −n_i + μ v_i``.
    B : ndarray, shape (k, q)
        ``B_i = r_i × A_i`` (q = 1 planar, 3 in 6-dof form).
    V : ndarray, shape (p,)
        ``Σ v_i``.
    W : ndarray, shape (q,)
        ``Σ r_i × v_i``.
    U : ndarray, shape (k, d)
        Rows ``u_i = [A_i; B_i]``: the sliding subspace S is their span.
    s : ndarray, shape (d,)
        ``[V; W]``, the acceleratory-sliding direction.
    E : ndarray, shape (m, d)
        The designer's extra vectors that H must contain, redundant ones dropped.
    extras_dropped : tuple of int
        Indices (into the given extra vectors) of those already in the span of S and the earlier
        extras, hence dropped.
    """

    mode: Mode
    planar: bool
    mu: Any
    r: np.ndarray
    n: np.ndarray
    v: np.ndarray
    A: np.ndarray
    B: np.ndarray
    V: np.ndarray
    W: np.ndarray
    U: np.ndarray
    s: np.ndarray
    E: np.ndarray
    extras_dropped: tuple[int, ...]

    def __post_init__(self) -> None:
        _freeze(self)

    @property
    def k(self) -> int:
        """Number of contacts."""
        return int(self.U.shape[0])

    @property
    def dimension(self) -> int:
        """Dimension d of wrench space (3 planar, 6 otherwise)."""
        return 3 if self.planar else 6


@dataclass(frozen=True, eq=False)
class Halfspace:
    """The halfspace ``normal · w sense offset`` of applied wrenches w.

    Attributes
    ----------
    normal : ndarray, shape (d,)
    offset : Fraction or float
    sense : Sense
    """

    normal: np.ndarray
    offset: Any
    sense: Sense

    def __post_init__(self) -> None:
        _freeze(self)

    def value(self, w: Any) -> Any:
        """``normal · w`` for a wrench w, array_like of shape (d,)."""
        wv = np.asarray(w)
        return _dot(self.normal, wv if wv.dtype.kind in "fiO" else np.asarray(w, dtype=object))

    def contains(self, w: np.ndarray) -> bool:
        """Whether the wrench ``w`` (shape (d,)) satisfies the halfspace."""
        x = self.value(w)
        return {Sense.GE: x >= self.offset, Sense.GT: x > self.offset,
                Sense.LE: x <= self.offset, Sense.LT: x < self.offset}[self.sense]


@dataclass(frozen=True, eq=False)
class WrenchConstraints:
    """Wrench constraints of one contact state.

    Attributes
    ----------
    state : WrenchState
    jamming : Halfspace
        ``η · w ≥ 0`` with η the residual of ``[V; W]`` against S and the extra vectors
        (§7.1–7.3): w is not in the sticking region R, i.e. δ ≥ 0.
    maintenance : tuple of Halfspace, length k
        ``m_i · w > 0`` with ``m_i`` the residual of ``u_i`` against the other ``u_j``, ``[V; W]``
        and the extras (§7.4–7.6): ``f_i > 0``.
    extra_duals : ndarray, shape (m, d)
        Residual of each kept extra vector against all other basis vectors (used to split off
        the extra-vector part of a wrench).
    """

    state: WrenchState
    jamming: Halfspace
    maintenance: tuple[Halfspace, ...]
    extra_duals: np.ndarray

    def __post_init__(self) -> None:
        _freeze(self)


@dataclass(frozen=True, eq=False)
class Classification:
    """Classification of one applied wrench (see :func:`classify_wrench`).

    Attributes
    ----------
    wrench : ndarray, shape (d,)
    result : Verdict
    contacts_lost : tuple of int
        0-based indices of the contacts with ``f_i ≤ 0`` (empty unless ``result`` is BREAKS).
    f : tuple, length k
        Normal forces ``f_i`` of the decomposition.
    delta : Fraction or float
        The δ of the decomposition.
    g : tuple, length m
        Coefficients of the kept extra vectors.
    unresolved : ndarray, shape (d,)
        The part t of w orthogonal to ``span{u_i, s, e_j}``.
    """

    wrench: np.ndarray
    result: Verdict
    contacts_lost: tuple[int, ...]
    f: tuple[Any, ...]
    delta: Any
    g: tuple[Any, ...]
    unresolved: np.ndarray

    def __post_init__(self) -> None:
        _freeze(self)


@dataclass(frozen=True, eq=False)
class WrenchProblem:
    """A parsed ``fmkernel wrench`` input file.

    Attributes
    ----------
    source : str
        The file name (used in messages).
    mode : Mode
    mu : Fraction or float
    planar : bool
    origin : ndarray, shape (p,)
    contacts : tuple of WrenchContact
    extra_vectors : tuple of ndarray, each shape (d,)
    wrenches : tuple of ndarray, each shape (d,)
    radius : Fraction, float or None
        The length r of the jamming diagram's moment axis ``M/(r F_z)`` (e.g. a peg's radius).
    """

    source: str
    mode: Mode
    mu: Any
    planar: bool
    origin: np.ndarray
    contacts: tuple[WrenchContact, ...]
    extra_vectors: tuple[np.ndarray, ...]
    wrenches: tuple[np.ndarray, ...]
    radius: Any

    def __post_init__(self) -> None:
        _freeze(self)


# --------------------------------------------------------------------------------------------
# Arithmetic helpers (float64 arrays or object arrays of Fraction)


def _array(values: Any, mode: Mode) -> np.ndarray:
    if mode is Mode.EXACT:
        src = np.asarray(values, dtype=object)
        out = np.empty(src.shape, dtype=object)
        flat = out.reshape(-1)
        for i, x in enumerate(src.reshape(-1)):
            flat[i] = parse_exact(x)
        return out
    return np.asarray(values, dtype=float).copy()


def _dot(a: np.ndarray, b: np.ndarray) -> Any:
    if a.dtype == object or b.dtype == object:
        total: Any = Fraction(0)
        for x, y in zip(a.tolist(), b.tolist(), strict=True):
            total += x * y
        return total
    return float(np.dot(a, b))


def _is_zero(r: np.ndarray, ref: np.ndarray) -> bool:
    if r.dtype == object:
        return all(x == 0 for x in r.tolist())
    scale = float(np.linalg.norm(ref))
    return bool(float(np.linalg.norm(r)) <= FLOAT_TOL * max(scale, np.finfo(float).tiny))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b``: a 3-vector for 3-vectors, the planar moment ``a_x b_z − a_z b_x`` (shape (1,))
    for ``(x, z)`` 2-vectors (docs/conventions.md)."""
    if a.shape[0] == 2:
        return np.array([a[0] * b[1] - a[1] * b[0]], dtype=a.dtype)
    return np.array([a[1] * b[2] - a[2] * b[1],
                     a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]], dtype=a.dtype)


def residual(x: np.ndarray, orthogonal: Sequence[np.ndarray]) -> np.ndarray:
    """Residual of ``x`` after projecting out an orthogonal (not necessarily normalized) basis.

    ``x − Σ_j (x·q_j)/(q_j·q_j) q_j``; float arrays get a second pass (re-orthogonalization).

    Parameters
    ----------
    x : ndarray, shape (d,)
    orthogonal : sequence of ndarray, each shape (d,), mutually orthogonal and nonzero

    Returns
    -------
    ndarray, shape (d,)
        Orthogonal to every ``q_j``; exact (rational) for object arrays of Fraction.
    """
    r = x.copy()
    for _ in range(1 if x.dtype == object else 2):
        for q in orthogonal:
            r = r - (_dot(r, q) / _dot(q, q)) * q
    return r


def gram_schmidt(vectors: Sequence[np.ndarray]) -> tuple[list[np.ndarray], list[int]]:
    """Unnormalized Gram–Schmidt (the paper's §6/§7 procedure, DESIGN §8).

    Parameters
    ----------
    vectors : sequence of ndarray, each shape (d,)

    Returns
    -------
    orthogonal : list of ndarray
        Mutually orthogonal nonzero vectors spanning the same space (one per independent input).
    dependent : list of int
        Indices of the inputs that lie in the span of the earlier ones (exactly, or within
        :data:`FLOAT_TOL` relative in float mode) and were skipped.
    """
    orth: list[np.ndarray] = []
    dependent: list[int] = []
    for i, x in enumerate(vectors):
        r = residual(x, orth)
        if _is_zero(r, x):
            dependent.append(i)
        else:
            orth.append(r)
    return orth, dependent


# --------------------------------------------------------------------------------------------
# The state (eq. (5)) and its constraints


def _unit(x: np.ndarray, mode: Mode, what: str, field: str) -> np.ndarray:
    sq = _dot(x, x)
    if sq == 0 or (mode is Mode.FLOAT and math.sqrt(sq) <= np.finfo(float).tiny):
        raise InputError(f"the {what} has length zero", field=field,
                         fix=f"give a nonzero {what} vector")
    if mode is Mode.FLOAT:
        return x / math.sqrt(sq)
    q = Fraction(sq)
    pn, pd = math.isqrt(q.numerator), math.isqrt(q.denominator)
    if pn * pn != q.numerator or pd * pd != q.denominator:
        scale = max(abs(t) for t in x.tolist())          # exact; keeps float() in range
        near = _nearby_rational_unit(np.array([float(t / scale) for t in x.tolist()]))
        raise InputError(
            f"the {what} has irrational length sqrt({q}); exact mode needs a {what} whose "
            f"length is rational (it is normalized to a unit vector)", field=field,
            fix=f"give a rational unit vector, e.g. [{', '.join(str(t) for t in near)}] "
                f"is close, or run without --exact")
    return x / Fraction(pn, pd)


def _nearby_rational_unit(u: np.ndarray) -> list[Fraction]:
    """A rational unit vector near the direction ``u`` (inverse stereographic projection)."""
    u = u / np.linalg.norm(u)
    flip = u[-1] < 0
    if flip:
        u = -u
    t = [Fraction(float(c) / (1.0 + float(u[-1]))).limit_denominator(100) for c in u[:-1]]
    n2 = sum((c * c for c in t), Fraction(0))
    out = [2 * c / (1 + n2) for c in t] + [(1 - n2) / (1 + n2)]
    return [-c for c in out] if flip else out


def _vec(values: Any, length: int, mode: Mode, field: str, form: str) -> np.ndarray:
    if isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
        raise InputError(f"expected a list of {length} numbers, got {values!r}", field=field,
                         fix=f"write it as a list of {length} numbers ({form})")
    items = list(values)
    if len(items) != length:
        raise InputError(f"has {len(items)} components, expected {length}", field=field,
                         fix=f"give {length} numbers ({form})")
    parse = _parser(mode)
    out = np.empty(length, dtype=object if mode is Mode.EXACT else float)
    for i, x in enumerate(items):
        out[i] = parse(x, field=f"{field}[{i}]")
    return out


#: Largest magnitude accepted in float mode: products of two inputs (moments r × F, dot
#: products) and their sums must stay far from float64 overflow.
FLOAT_MAX_INPUT = 1e100


def _parser(mode: Mode) -> Callable[..., Any]:
    """``parse_exact`` or ``parse_float``; a number too large for float mode is an InputError."""
    if mode is Mode.EXACT:
        return parse_exact

    def parse(value: Any, *, field: str) -> float:
        try:
            x = parse_float(value, field=field)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise InputError(f"not a finite float64 number: {value!r}", field=field,
                             fix="give a finite number (|x| < 1.8e308)")
        if abs(x) > FLOAT_MAX_INPUT:
            raise InputError(f"{value!r} is too large for float mode (|x| > 1e100: moments "
                             "and dot products would overflow)", field=field,
                             fix="rescale the input, or run with --exact")
        return x

    return parse


def _forms(planar: bool) -> tuple[int, int, str, str]:
    if planar:
        return 2, 3, "planar (x, z)", "planar wrench (F_x, F_z, M)"
    return 3, 6, "(x, y, z); set planar = true for (x, z)", "wrench (F_x, F_y, F_z, M_x, M_y, M_z)"


def wrench_state(
    contacts: Sequence[WrenchContact],
    mu: Any,
    *,
    planar: bool,
    origin: Any = None,
    extra_vectors: Sequence[Any] = (),
    mode: Mode = Mode.FLOAT,
) -> WrenchState:
    """Build the vectors of eq. (5) for a k-point contact state and validate them.

    Parameters
    ----------
    contacts : sequence of WrenchContact, length k ≥ 1
    mu : number
        Friction coefficient μ ≥ 0.
    planar : bool
        Planar form (points, normals, velocities ``(x, z)``; wrenches ``(F_x, F_z, M)``) or
        6-dof form (``(x, y, z)``; ``(F_x, F_y, F_z, M_x, M_y, M_z)``).
    origin : array_like, shape (p,), optional
        The point moments are taken about (default 0); ``r_i = point_i − origin``.
    extra_vectors : sequence of array_like, each shape (d,)
        Designer's vectors the jamming hyperplane H must also contain (e.g. pure moments).
    mode : Mode

    Returns
    -------
    WrenchState

    Raises
    ------
    InputError
        μ < 0; no contacts; k + 1 > d; wrong vector lengths; a normal or velocity of length zero
        (or of irrational length in exact mode); a velocity not tangent to its contact
        (``n̂·v̂ ≠ 0``, tolerance :data:`FLOAT_TOL` in float mode); ``u_1 … u_k, [V; W]``
        linearly dependent; an extra vector that puts ``[V; W]`` in the span of S and the
        extras (H would contain the sticking direction).
    """
    p, d, form, wform = _forms(planar)
    parse = _parser(mode)
    mu_v = parse(mu, field="mu")
    if mu_v < 0:
        raise InputError(f"friction coefficient μ = {format_number(mu_v)} is negative",
                         field="mu", fix="give μ ≥ 0")
    k = len(contacts)
    if k == 0:
        raise InputError("no contacts: wrench constraints need a contact state with k ≥ 1",
                         field="contacts", fix="list at least one contact")
    if k + 1 > d:
        raise InputError(
            f"{k} contacts in {'planar' if planar else '6-dof'} form: the construction needs "
            f"[A_1;B_1] … [A_k;B_k] and [V;W] independent, so k ≤ {d - 1} (k + 1 > {d} makes "
            f"the quasi-static decomposition (5) non-unique)", field="contacts",
            fix=f"give at most {d - 1} contacts" + ("" if not planar else
                                                   " (planar states with 3 or more contacts "
                                                   "are statically indeterminate)"))
    zero = Fraction(0) if mode is Mode.EXACT else 0.0
    o = (np.array([zero] * p, dtype=object if mode is Mode.EXACT else float) if origin is None
         else _vec(origin, p, mode, "origin", form))
    rs, ns, vs = [], [], []
    for i, c in enumerate(contacts):
        fld = f"contacts[{i}]"
        pt = _vec(c.point, p, mode, f"{fld}.point", form)
        n = _unit(_vec(c.normal, p, mode, f"{fld}.normal", form), mode, "normal", f"{fld}.normal")
        v = _unit(_vec(c.velocity, p, mode, f"{fld}.velocity", form), mode, "velocity",
                  f"{fld}.velocity")
        nv = _dot(n, v)
        if (nv != 0) if mode is Mode.EXACT else (abs(nv) > FLOAT_TOL):
            raise InputError(
                f"the velocity is not tangent to the contact (n̂·v̂ = {format_number(nv)}): "
                "a sliding contact's velocity lies in its tangent plane", field=f"{fld}.velocity",
                fix="give a velocity orthogonal to the contact normal")
        rs.append(pt - o)
        ns.append(n)
        vs.append(v)
    A = [-n + mu_v * v for n, v in zip(ns, vs, strict=True)]          # eq. (5)
    B = [_cross(r, a) for r, a in zip(rs, A, strict=True)]            # eq. (5), errata eq. (9)
    V = sum(vs[1:], vs[0].copy())                                     # §7.3 erratum: V = Σ v_i
    W = sum((_cross(r, v) for r, v in zip(rs[1:], vs[1:], strict=True)), _cross(rs[0], vs[0]))
    U = [np.concatenate([a, b]) for a, b in zip(A, B, strict=True)]
    s = np.concatenate([V, W])
    orth, dep = gram_schmidt(U)
    if dep:
        i = dep[0]
        raise InputError(
            f"the wrench vector [A;B] of contacts[{i}] lies in the span of the earlier "
            "contacts' [A_j;B_j]: the contacts' wrench vectors are linearly dependent, so the "
            "normal forces f_i are not determined", field=f"contacts[{i}]",
            fix="remove the redundant contact or fix its point/normal/velocity")
    if all(x == 0 for x in s.tolist()):
        raise InputError(
            "[V;W] = 0 (the contact velocities and their moments cancel): there is no "
            "acceleratory-sliding direction, so the sticking region is not separated from S",
            field="contacts", fix="check the contact velocities")
    if _is_zero(residual(s, orth), s):
        raise InputError(
            "[V;W] lies in the sliding subspace S = span{[A_i;B_i]}: every hyperplane "
            "containing S contains the sticking region, so jamming cannot be excluded",
            field="contacts", fix="check the contact velocities (they must not be balanced "
                                  "by the friction directions)")
    kept: list[np.ndarray] = []
    dropped: list[int] = []
    for j, e in enumerate(extra_vectors):
        ev = _vec(e, d, mode, f"extra_vectors[{j}]", wform)
        r = residual(ev, orth)
        if _is_zero(r, ev):
            dropped.append(j)
            continue
        trial = [*orth, r]
        if _is_zero(residual(s, trial), s):
            raise InputError(
                "with this extra vector, [V;W] lies in span(S ∪ extra vectors): the hyperplane "
                "H would contain the sticking direction [V;W] (and the sticking region)",
                field=f"extra_vectors[{j}]",
                fix="drop this vector or choose one independent of [V;W] and the others")
        orth = trial
        kept.append(ev)
    E = (np.array(kept, dtype=s.dtype).reshape(len(kept), d) if kept
         else np.empty((0, d), dtype=s.dtype))
    return WrenchState(mode=mode, planar=planar, mu=mu_v, r=np.array(rs), n=np.array(ns),
                       v=np.array(vs), A=np.array(A), B=np.array(B), V=V, W=W, U=np.array(U),
                       s=s, E=E, extras_dropped=tuple(dropped))


def _basis_residual(x: np.ndarray, others: list[np.ndarray]) -> np.ndarray:
    orth, dep = gram_schmidt(others)
    if dep:  # pragma: no cover - excluded by wrench_state's independence checks
        raise AssertionError("dependent basis after validation")
    return residual(x, orth)


def jamming_halfspace(state: WrenchState) -> Halfspace:
    """The canonical jamming-avoidance halfspace ``η · w ≥ 0`` (§7.1–7.3, eq. (7)–(14)).

    η is the Gram–Schmidt residual of ``s = [V; W]`` against ``S = span{u_i}`` and the kept
    extra vectors: H = {w : η·w = 0} contains S and the extras, and ``η·s = |η|² > 0``, so the
    sticking region (δ < 0) lies strictly on the side ``η·w < 0`` and the allowed side is the
    side of ``[V; W]`` (the paper's "the halfspace which contains V").

    Returns
    -------
    Halfspace
        normal η, shape (d,), unnormalized; offset 0; sense ``>=``.
    """
    eta = _basis_residual(state.s, [*state.U, *state.E])
    zero = Fraction(0) if state.mode is Mode.EXACT else 0.0
    return Halfspace(normal=eta, offset=zero, sense=Sense.GE)


def maintenance_halfspaces(state: WrenchState) -> tuple[Halfspace, ...]:
    """Contact-maintenance halfspaces ``m_i · w > 0``, one per contact (§7.4–7.6, eq. (15), (16)).

    ``m_i`` is the residual of ``u_i`` against the other ``u_j``, ``[V; W]`` and the kept extra
    vectors, so ``H_i = {m_i·w = 0}`` contains every ``u_j`` (j ≠ i) but not ``u_i`` (the §7.6
    erratum) and ``m_i·w = f_i |m_i|²`` for the decomposition of :func:`decompose_wrench`.

    Returns
    -------
    tuple of Halfspace, length k
        normal ``m_i``, shape (d,); offset 0; sense ``>``.
    """
    zero = Fraction(0) if state.mode is Mode.EXACT else 0.0
    out = []
    U = list(state.U)
    for i in range(state.k):
        others = [*U[:i], *U[i + 1:], state.s, *state.E]
        out.append(Halfspace(normal=_basis_residual(U[i], others), offset=zero,
                             sense=Sense.GT))
    return tuple(out)


def wrench_constraints_for_state(
    contacts: Sequence[WrenchContact],
    mu: Any,
    *,
    planar: bool,
    origin: Any = None,
    extra_vectors: Sequence[Any] = (),
    mode: Mode = Mode.FLOAT,
) -> WrenchConstraints:
    """Jamming-avoidance and contact-maintenance constraints of one contact state (paper §7).

    A pure function (the entry point of the ``verify`` stage): see :func:`wrench_state` for the
    parameters and errors.

    Returns
    -------
    WrenchConstraints
    """
    state = wrench_state(contacts, mu, planar=planar, origin=origin,
                         extra_vectors=extra_vectors, mode=mode)
    return _constraints(state)


def _constraints(state: WrenchState) -> WrenchConstraints:
    U, E = list(state.U), list(state.E)
    duals = [_basis_residual(E[j], [*U, state.s, *E[:j], *E[j + 1:]])
             for j in range(len(E))]
    d = state.dimension
    return WrenchConstraints(
        state=state, jamming=jamming_halfspace(state), maintenance=maintenance_halfspaces(state),
        extra_duals=(np.array(duals, dtype=state.s.dtype).reshape(len(duals), d) if duals
                     else np.empty((0, d), dtype=state.s.dtype)))


def decompose_wrench(
    constraints: WrenchConstraints, w: Any
) -> tuple[tuple[Any, ...], Any, tuple[Any, ...], np.ndarray]:
    """Quasi-static decomposition ``w = Σ f_i u_i + δ s + Σ g_j e_j + t`` (eq. (5)).

    ``t`` is orthogonal to ``span{u_i, s, e_j}``; the coefficients are read off the dual vectors
    (``f_i = m_i·w / |m_i|²``, ``δ = η·w / |η|²``).

    Parameters
    ----------
    constraints : WrenchConstraints
    w : array_like, shape (d,)

    Returns
    -------
    f : tuple, length k
    delta : scalar
    g : tuple, length m
    t : ndarray, shape (d,)
    """
    st = constraints.state
    wv = _array(w, st.mode)
    f = tuple(_dot(h.normal, wv) / _dot(h.normal, h.normal) for h in constraints.maintenance)
    eta = constraints.jamming.normal
    delta = _dot(eta, wv) / _dot(eta, eta)
    g = tuple(_dot(q, wv) / _dot(q, q) for q in constraints.extra_duals)
    t = wv - delta * st.s
    for fi, u in zip(f, st.U, strict=True):
        t = t - fi * u
    for gj, e in zip(g, st.E, strict=True):
        t = t - gj * e
    if st.k + 1 + st.E.shape[0] == st.dimension:  # the basis spans wrench space: t = 0 exactly
        t = np.zeros_like(t)
        if t.dtype == object:
            t[:] = Fraction(0)
    return f, delta, g, t


def classify_wrench(
    constraints: WrenchConstraints, w: Any, *, field: str = "wrench"
) -> Classification:
    """Say whether the moving part slides, jams or breaks contact under the applied wrench w.

    With the decomposition of :func:`decompose_wrench`:

    * **breaks** if some ``f_i ≤ 0`` (those contacts are listed; contact i is kept only by a
      strictly positive normal force, §7.4–7.6);
    * otherwise **jams** if ``δ < 0`` (w is in the sticking region R of eq. (8), (11), (14));
    * otherwise **slides** (``δ ≥ 0``: acceleratory sliding, or nonacceleratory at δ = 0).

    So w slides exactly when it satisfies the jamming halfspace and every maintenance halfspace.
    The unresolved part t (nonzero only when w is outside ``span{u_i, s, e_j}``) is reported but
    does not enter the verdict: the paper's hyperplanes split all of wrench space and assign t
    to neither side (the velocity direction is assumed constrained, §7).

    Parameters
    ----------
    constraints : WrenchConstraints
    w : array_like, shape (d,)
    field : str
        Field name used if w is malformed.

    Returns
    -------
    Classification
    """
    st = constraints.state
    _, d, _, wform = _forms(st.planar)
    wv = _vec(w, d, st.mode, field, wform)
    f, delta, g, t = decompose_wrench(constraints, wv)
    lost = tuple(i for i, fi in enumerate(f) if fi <= 0)
    if lost:
        verdict = Verdict.BREAKS
    elif delta < 0:
        verdict = Verdict.JAMS
    else:
        verdict = Verdict.SLIDES
    return Classification(wrench=wv, result=verdict, contacts_lost=lost, f=f, delta=delta,
                          g=g, unresolved=t)


# --------------------------------------------------------------------------------------------
# Input file and JSON output


def _parse_text(path: Path, text: str, source: str) -> Any:
    if path.suffix.lower() == ".toml":
        try:
            return tomllib.loads(text, parse_float=decimal.Decimal)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"malformed TOML: {exc}", source=source,
                             fix="fix the TOML syntax") from None
        except RecursionError:
            raise InputError("the TOML nests too deeply to read", source=source,
                             fix="flatten the file (see docs/wrench.md for the format)") from None
        except (decimal.InvalidOperation, ArithmeticError) as exc:
            raise InputError(f"a number cannot be read: {type(exc).__name__}", source=source,
                             fix="give numbers of ordinary size") from None
    try:
        return load_json_exact(text)
    except (json.JSONDecodeError, ValueError) as exc:
        raise InputError(f"malformed JSON: {exc}", source=source,
                         fix="fix the JSON syntax (NaN and Infinity are not allowed)") from None
    except RecursionError:
        raise InputError("the JSON nests too deeply to read", source=source,
                         fix="flatten the file (see docs/wrench.md for the format)") from None
    except (decimal.InvalidOperation, ArithmeticError) as exc:
        raise InputError(f"a number cannot be read: {type(exc).__name__}", source=source,
                         fix="give numbers of ordinary size") from None


def load_wrench_file(path: str | Path, *, mode: Mode = Mode.FLOAT) -> WrenchProblem:
    """Read an ``fmkernel wrench`` input file (JSON, or TOML for a ``.toml`` suffix).

    Format::

        {"mu": "3/10", "planar": true, "origin": [0, 0],
         "contacts": [{"point": [..], "normal": [..], "velocity": [..]}, ...],
         "extra_vectors": [[..], ...], "wrenches": [[..], ...], "radius": "1/2"}

    ``planar`` (default false), ``origin`` (default 0), ``extra_vectors``, ``wrenches`` and
    ``radius`` (needed only for the jamming diagram) are optional.

    Raises
    ------
    InputError
        Unreadable or malformed file, unknown keys, missing or malformed fields; the message
        names the file and the field.
    """
    p = Path(path)
    source = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file: {exc}", source=source,
                         fix="give a readable JSON or TOML file") from None
    data = _parse_text(p, text, source)
    try:
        return _problem(data, source, mode)
    except InputError as exc:
        raise exc.with_context(source=source) from None


def _problem(data: Any, source: str, mode: Mode) -> WrenchProblem:
    if not isinstance(data, dict):
        raise InputError("the top level must be an object/table", fix="see docs/wrench.md")
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r}", field=unknown[0],
                         fix=f"allowed keys: {', '.join(_TOP_KEYS)}")
    if "mu" not in data:
        raise InputError("missing", field="mu", fix='give the friction coefficient, e.g. "3/10"')
    planar = data.get("planar", False)
    if not isinstance(planar, bool):
        raise InputError(f"expected true or false, got {planar!r}", field="planar",
                         fix="write planar = true or false")
    pdim, d, form, wform = _forms(planar)
    parse = _parser(mode)
    mu = parse(data["mu"], field="mu")
    origin = (_vec(data["origin"], pdim, mode, "origin", form) if "origin" in data
              else _vec([0] * pdim, pdim, mode, "origin", form))
    raw = data.get("contacts")
    if not isinstance(raw, list) or not raw:
        raise InputError("missing or not a non-empty list", field="contacts",
                         fix='give a list of {"point", "normal", "velocity"} objects')
    contacts = []
    for i, c in enumerate(raw):
        fld = f"contacts[{i}]"
        if not isinstance(c, dict):
            raise InputError("expected an object with point, normal, velocity", field=fld,
                             fix='write {"point": [..], "normal": [..], "velocity": [..]}')
        bad = sorted(set(c) - set(_CONTACT_KEYS))
        if bad:
            raise InputError(f"unknown key {bad[0]!r}", field=f"{fld}.{bad[0]}",
                             fix="allowed keys: point, normal, velocity")
        vals = {}
        for key in _CONTACT_KEYS:
            if key not in c:
                raise InputError("missing", field=f"{fld}.{key}",
                                 fix=f"give the {key} as {pdim} numbers ({form})")
            vals[key] = _vec(c[key], pdim, mode, f"{fld}.{key}", form)
        contacts.append(WrenchContact(**vals))

    def vectors(key: str) -> tuple[np.ndarray, ...]:
        items = data.get(key, [])
        if not isinstance(items, list):
            raise InputError("expected a list of vectors", field=key,
                             fix=f"write a list of {d}-component lists ({wform})")
        return tuple(_vec(x, d, mode, f"{key}[{j}]", wform) for j, x in enumerate(items))

    radius = None
    if "radius" in data:
        radius = parse(data["radius"], field="radius")
        if radius <= 0:
            raise InputError(f"radius {format_number(radius)} is not positive", field="radius",
                             fix="give the positive length r of the diagram axis M/(r F_z)")
    return WrenchProblem(source=source, mode=mode, mu=mu, planar=planar, origin=origin,
                         contacts=tuple(contacts), extra_vectors=vectors("extra_vectors"),
                         wrenches=vectors("wrenches"), radius=radius)


def _numbers(x: Any) -> list[str]:
    return [format_number(t) for t in np.asarray(x, dtype=object).tolist()]


def _halfspace_json(h: Halfspace) -> dict[str, Any]:
    return {"normal": _numbers(h.normal),
            "offset": format_number(h.offset) if h.offset != 0 else "0",
            "sense": h.sense.value}


def constraints_to_json(
    constraints: WrenchConstraints, classifications: Sequence[Classification] = ()
) -> dict[str, Any]:
    """The ``fmkernel wrench --json`` object (numbers as strings, ``"p/q"`` in exact mode).

    Returns
    -------
    dict
        ``{"jamming": [halfspace], "maintenance": [halfspace per contact], "classification":
        [{"wrench", "result", "contacts_lost", "f", "delta", "unresolved"}]}``; a halfspace is
        ``{"normal", "offset", "sense"}`` meaning ``normal · w sense offset``.
    """
    return {
        "jamming": [_halfspace_json(constraints.jamming)],
        "maintenance": [_halfspace_json(h) for h in constraints.maintenance],
        "classification": [
            {"wrench": _numbers(c.wrench), "result": c.result.value,
             "contacts_lost": list(c.contacts_lost), "f": _numbers(c.f),
             "delta": format_number(c.delta), "unresolved": _numbers(c.unresolved)}
            for c in classifications],
    }


# --------------------------------------------------------------------------------------------
# The planar jamming diagram (Whitney / Simunovic peg-in-hole)


def mirror_planar_contacts(
    contacts: Sequence[WrenchContact], origin: Any
) -> tuple[WrenchContact, ...]:
    """The mirror image of a planar state in the vertical (z) axis through ``origin``.

    For a peg in a hole whose axis is that line this is the other two-point configuration:
    ``x − o_x ↦ −(x − o_x)`` for points, ``x ↦ −x`` for normals and velocities.

    Parameters
    ----------
    contacts : sequence of WrenchContact with 2-vectors ``(x, z)``
    origin : array_like, shape (2,)

    Returns
    -------
    tuple of WrenchContact
    """
    def num(x: Any) -> Any:
        return x if isinstance(x, float | int | Fraction | np.number) else parse_exact(x)

    o = [num(x) for x in list(origin)]
    out = []
    for c in contacts:
        pt, n, v = ([num(x) for x in list(y)] for y in (c.point, c.normal, c.velocity))
        out.append(WrenchContact(point=np.array([2 * o[0] - pt[0], pt[1]], dtype=object),
                                 normal=np.array([-n[0], n[1]], dtype=object),
                                 velocity=np.array([-v[0], v[1]], dtype=object)))
    return tuple(out)


def jamming_diagram_lines(
    constraints: WrenchConstraints, radius: Any
) -> tuple[float, list[tuple[str, tuple[float, float, float]]]]:
    """The constraints of a planar state in the jamming-diagram plane ``(a, b) =
    (F_x/F_z, M/(r F_z))``.

    The diagram is the slice ``F_z = σ`` of wrench space, ``w = σ (a, 1, r b)``, with σ the sign
    of ``V_z`` (the applied force pushes the part along its motion).  A halfspace
    ``n · w ≥ 0`` becomes ``σ (n_x a + r n_M b + n_z) ≥ 0``.

    Parameters
    ----------
    constraints : WrenchConstraints of a planar state
    radius : number
        The length r (e.g. the peg's radius).

    Returns
    -------
    sigma : float
    lines : list of (name, (c_a, c_b, c_0))
        ``"jamming"`` then ``"maintenance i"``: the allowed side is ``c_a a + c_b b + c_0 ≥ 0``
        (strict for maintenance).
    """
    st = constraints.state
    if not st.planar:
        raise InputError("the jamming diagram is drawn for planar states only", field="planar",
                         fix="use planar = true or drop --plot")
    vz = float(st.V[1])
    if vz == 0:
        raise InputError("V has no z component, so F_z does not normalize the diagram",
                         field="contacts", fix="the diagram needs a motion with a z component")
    sigma = 1.0 if vz > 0 else -1.0
    r = float(radius)
    out = []
    for name, h in [("jamming", constraints.jamming),
                    *((f"maintenance {i}", m) for i, m in enumerate(constraints.maintenance))]:
        nx, nz, nm = (float(x) for x in h.normal.tolist())
        out.append((name, (sigma * nx, sigma * r * nm, sigma * nz)))
    return sigma, out


def _clip(
    poly: list[tuple[float, float]], line: tuple[float, float, float]
) -> list[tuple[float, float]]:
    """Sutherland–Hodgman: keep the part of a convex polygon with ``c_a a + c_b b + c_0 ≥ 0``."""
    ca, cb, c0 = line
    out: list[tuple[float, float]] = []
    for j in range(len(poly)):
        p, q = poly[j], poly[(j + 1) % len(poly)]
        fp, fq = ca * p[0] + cb * p[1] + c0, ca * q[0] + cb * q[1] + c0
        if fp >= 0:
            out.append(p)
        if (fp >= 0) != (fq >= 0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _vertices(lines: list[tuple[float, float, float]]) -> list[tuple[float, float]]:
    pts = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            a1, b1, c1 = lines[i]
            a2, b2, c2 = lines[j]
            det = a1 * b2 - a2 * b1
            if abs(det) > 1e-12:
                pts.append(((b1 * c2 - b2 * c1) / det, (a2 * c1 - a1 * c2) / det))
    return pts


def plot_jamming_diagram(problem: WrenchProblem, path: str | Path) -> None:
    """Draw the peg-in-hole jamming diagram of a planar 2-point state (PNG or SVG by suffix).

    Axes ``F_x/F_z`` and ``M/(r F_z)`` (r = ``problem.radius``); both two-point configurations
    are drawn: the given state and its mirror image in the vertical axis through the origin
    (:func:`mirror_planar_contacts`).  For each configuration: its jamming line (the slice of H,
    i.e. of S) and its contact-maintenance lines; the region where it slides (all its
    halfspaces hold) is outlined.  The shaded region is where neither configuration can jam
    (both jamming halfspaces hold).  The file is written atomically.

    Raises
    ------
    InputError
        Not planar, k ≠ 2, no radius, unknown suffix, or V_z = 0.
    """
    out = Path(path)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg"):
        raise InputError(f"unknown plot format {out.suffix!r}", field="--plot",
                         fix="give a file name ending in .png or .svg")
    src = problem.source
    if not problem.planar or len(problem.contacts) != 2:
        raise InputError("the jamming diagram needs a planar 2-point state", source=src,
                         field="contacts",
                         fix="use planar = true with two contacts, or drop --plot")
    if problem.radius is None:
        raise InputError("missing (needed by --plot)", source=src, field="radius",
                         fix="give r, the length of the moment axis M/(r F_z), e.g. the peg radius")
    configs = []
    for label, cs in (("given", problem.contacts),
                      ("mirrored", mirror_planar_contacts(problem.contacts, problem.origin))):
        try:
            cons = wrench_constraints_for_state(cs, problem.mu, planar=True, origin=problem.origin,
                                                mode=problem.mode)
            configs.append((label, *jamming_diagram_lines(cons, problem.radius)))
        except InputError as exc:
            raise exc.with_context(source=src) from None

    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise InputError("--plot needs matplotlib, which is not installed", field="--plot",
                         fix='pip install "fmkernel[plot]"') from None

    all_lines = [ln for _, _, lines in configs for _, ln in lines]
    pts = [*_vertices(all_lines), (0.0, 0.0)]
    pts = [p for p in pts if all(math.isfinite(c) for c in p)]
    mu = float(problem.mu)
    a_half = max([2.0 / mu if mu > 0 else 4.0, *(1.2 * abs(p[0]) for p in pts)])
    a_half = min(a_half, 50.0 / mu if mu > 0 else 50.0)
    b_vals = [p[1] for p in pts if abs(p[0]) <= a_half]
    b_half = max([2.0, *(1.2 * abs(b) for b in b_vals)])
    box = [(-a_half, -b_half), (a_half, -b_half), (a_half, b_half), (-a_half, b_half)]

    fig = Figure(figsize=(7.5, 7.5))
    ax = fig.add_subplot(1, 1, 1)
    allowed = box
    for _, _, lines in configs:
        allowed = _clip(allowed, lines[0][1])
    if len(allowed) >= 3:
        ax.fill(*zip(*allowed, strict=True), color="#b7e4c7", alpha=0.8, lw=0,
                label="allowed: no jamming in either configuration")
    colors = {"given": "#1d4e89", "mirrored": "#c0392b"}
    dashes = {"given": (0, (1, 1.5)), "mirrored": (0, (5, 3))}
    hatches = {"given": "//", "mirrored": "\\\\"}
    grid_a = np.linspace(-a_half, a_half, 2)
    grid_b = np.linspace(-b_half, b_half, 2)
    for label, _, lines in configs:
        col = colors[label]
        slides = box
        for _, ln in lines:
            slides = _clip(slides, ln)
        if len(slides) >= 3:
            ax.fill(*zip(*slides, strict=True), facecolor="none", edgecolor=col,
                    hatch=hatches[label], lw=0.0, alpha=0.6,
                    label=f"{label} configuration slides (all f_i > 0, δ ≥ 0)")
        for name, (ca, cb, c0) in lines:
            style: Any = "-" if name == "jamming" else dashes[label]
            lab = (f"{label}: jamming line (H ∩ slice)" if name == "jamming"
                   else f"{label}: f = 0 at contacts[{name.split()[1]}]")
            if abs(cb) >= abs(ca):
                ax.plot(grid_a, -(ca * grid_a + c0) / cb, linestyle=style, color=col, lw=1.6,
                        label=lab)
            else:
                ax.plot(-(cb * grid_b + c0) / ca, grid_b, linestyle=style, color=col, lw=1.6,
                        label=lab)
    ax.plot([0], [0], "k+", ms=10)
    sigma = configs[0][1]
    pts_w = [(float(w[0]) / float(w[1]), float(w[2]) / (float(problem.radius) * float(w[1])))
             for w in problem.wrenches if sigma * float(w[1]) > 0]
    pts_w = [q for q in pts_w if abs(q[0]) <= a_half and abs(q[1]) <= b_half]
    if pts_w:
        ax.plot(*zip(*pts_w, strict=True), "ko", ms=5, mfc="white",
                label="wrenches of the input file")
    ax.set_xlim(-a_half, a_half)
    ax.set_ylim(-b_half, b_half)
    ax.axhline(0, color="0.6", lw=0.5)
    ax.axvline(0, color="0.6", lw=0.5)
    ax.set_xlabel(r"$F_x\,/\,F_z$")
    ax.set_ylabel(r"$M\,/\,(r\,F_z)$")
    ax.set_title(f"Two-point peg jamming diagram (μ = {format_number(problem.mu)}, "
                 f"r = {format_number(problem.radius)}, slice F_z {'<' if sigma < 0 else '>'} 0)",
                 fontsize=10)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2,
              framealpha=0.9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt)
    write_atomic(out, buf.getvalue())
