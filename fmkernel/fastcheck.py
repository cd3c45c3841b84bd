"""Exact feasibility proofs of a rational point with a rigorous floating-point filter.

Certified mode (``plugins/certifier_flint.py``) has to prove that a candidate rational point
``x = num / den`` satisfies every row of an LP (:mod:`fmkernel.lp`).  Checking all
``m_eq + m_ub`` rows in rational arithmetic costs far more than the float solve; but a row
whose float slack exceeds a *rigorous bound on its rounding error* is proved satisfied by
that float computation.  Only the remaining rows (the equalities and the rows that are active
or nearly active at ``x``, usually at most ``n``) are checked in exact integer arithmetic.
This is a proof, not a tolerance: a row is never accepted because it is "nearly" satisfied.

The error bound (for one inequality row ``a·x <= b``)
------------------------------------------------------
Let ``â = fl(a)``, ``b̂ = fl(b)`` be the float data, ``x̂ = fl(x)`` the float point (each
coordinate ``num_j / den`` correctly rounded by Python's integer true division), and
``ŝ = fl(b̂ − fl(â·x̂))`` the computed slack (numpy's ``b − A @ x``, any summation order, with
or without FMA).  With the unit roundoff ``u = 2⁻⁵³``, ``γ_k = k u / (1 − k u)`` and the
smallest subnormal ``η = 2⁻¹⁰⁷⁴``, the standard model of floating-point arithmetic gives
(Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §2.2 and §3.1, eq. (3.5):
``|fl(âᵀx̂) − âᵀx̂| <= γ_n |â|ᵀ|x̂|`` for any order of evaluation; plus one rounding for the
subtraction, and an absolute ``η`` per product to cover underflow, which (3.5) excludes)::

    |(b̂ − â·x̂) − ŝ| <= γ_{n+1} (|b̂| + |â|·|x̂|) + (n + 1) η

The representation errors are ``|b − b̂| <= ρ|b̂| + η``, ``|a_j − â_j| <= ρ|â_j| + η``
(``ρ = 0`` when the problem *is* its float data — float-mode problems, taken at the exact
values of their binary floats — and ``ρ = 2u`` for exact-mode data rounded to nearest), and
``|x_j − x̂_j| <= e_j`` with ``e_j = 2u|x̂_j| + η`` (``e = 0`` when ``x̂`` is ``x`` exactly).
With ``w = |x̂| + e >= |x|`` the true slack ``s = b − a·x`` satisfies ``|s − ŝ| <= E`` where::

    E = (γ_{n+1} + ρ)(|b̂| + |â|·w) + |â|·e + η (‖w‖₁ + n + 2)

``E`` is evaluated in floating point (all terms are nonnegative, so the computed value is at
least ``(1 − γ_{n+4}) E``) and multiplied by the safety factor :data:`SAFETY` ``= 4``.  A row
with finite ``ŝ > SAFETY · fl(E)`` (and finite ``fl(E)``: no overflow anywhere) therefore has
``s > 0``: it is proved satisfied.  Every other row is checked exactly.

Bounds ``lo_j <= x_j <= hi_j`` need no error bound: rounding to nearest is monotone, so
``x_j < lo_j`` implies ``fl(x_j) <= fl(lo_j)``; hence ``fl(x_j) > fl(lo_j)`` proves
``x_j >= lo_j`` (and likewise for ``hi_j``).  Only coordinates with ``fl(x_j) = fl(lo_j)``
(or ``fl(hi_j)``) are compared exactly.

Equality rows are always checked exactly.  The exact checks use Python integers on the rows
concerned only: float rows are turned into integers with one power-of-two denominator
(:func:`fmkernel.exactcheck.dyadic_integers`); exact-mode rows come from
:func:`fmkernel.exactcheck.exact_system`.

The trusted certificate checker (``fmkernel check-certificate``) does not use this module:
it re-verifies every row with :mod:`fmkernel.exactcheck`.
"""

from __future__ import annotations

import math
import operator
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .exactcheck import Check, dyadic_integers, exact_system, fraction_vector_to_integers
from .lp import LPProblem

__all__ = [
    "ETA",
    "SAFETY",
    "UNIT_ROUNDOFF",
    "FloatSystem",
    "bound_integers",
    "exact_rows",
    "farkas_from_rows",
    "float_system",
    "prove_point",
    "scaled_integers",
]

#: Unit roundoff of IEEE binary64, round to nearest.
UNIT_ROUNDOFF = 2.0**-53
#: The smallest positive subnormal binary64 number.
ETA = 2.0**-1074
#: Safety factor applied to the computed error bound (covers the rounding of the bound itself
#: many times over).
SAFETY = 4.0


@dataclass(frozen=True, eq=False)
class FloatSystem:
    """The float data of a problem for the filter.

    It holds no reference to its problem: :func:`float_system` caches it in a
    ``WeakKeyDictionary`` keyed by the problem, and a value that referred to its key would
    keep every problem ever checked alive.

    Attributes
    ----------
    A_eq : ndarray, shape (m_eq, n)
    b_eq : ndarray, shape (m_eq,)
    A_ub : ndarray, shape (m_ub, n)
    b_ub : ndarray, shape (m_ub,)
    abs_A_ub : ndarray, shape (m_ub, n)
        ``|A_ub|``.
    abs_b_ub : ndarray, shape (m_ub,)
    lo, hi : ndarray, shape (n,)
        The bounds rounded to nearest, ``-inf`` / ``+inf`` where absent.
    rho : float
        Relative representation error of the data: 0 for a float-mode problem (its floats are
        its exact data), ``2u`` for an exact-mode problem.
    lo_list, hi_list : tuple of float, length n
        ``lo`` and ``hi`` as Python floats (cheaper than numpy for per-coordinate tests).
    l1_ub : tuple of float, length m_ub
        Row 1-norms ``Σ_j |A_ub[i, j]|`` (float).
    """

    A_eq: np.ndarray
    b_eq: np.ndarray
    A_ub: np.ndarray
    b_ub: np.ndarray
    abs_A_ub: np.ndarray
    abs_b_ub: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rho: float
    lo_list: tuple[float, ...]
    hi_list: tuple[float, ...]
    l1_ub: tuple[float, ...]


_SYSTEMS: weakref.WeakKeyDictionary[LPProblem, FloatSystem] = weakref.WeakKeyDictionary()


def float_system(problem: LPProblem) -> FloatSystem:
    """The :class:`FloatSystem` of a problem (cached per problem object)."""
    got = _SYSTEMS.get(problem)
    if got is not None:
        return got
    f = problem.float_view
    lo = np.array([-np.inf if v is None else float(v) for v in f.lower], dtype=float)
    hi = np.array([np.inf if v is None else float(v) for v in f.upper], dtype=float)
    abs_A = np.abs(f.A_ub)
    got = FloatSystem(f.A_eq, f.b_eq, f.A_ub, f.b_ub, abs_A, np.abs(f.b_ub),
                      lo, hi, 2.0 * UNIT_ROUNDOFF if problem.is_exact else 0.0,
                      tuple(lo.tolist()), tuple(hi.tolist()), tuple(abs_A.sum(axis=1).tolist()))
    _SYSTEMS[problem] = got
    return got


def scaled_integers(F: np.ndarray) -> tuple[np.ndarray | None, int]:
    """Exact int64 integers ``N`` and ``D = 2^k`` with ``F = N / D``, or ``(None, 1)``.

    With ``k = 62 − e`` (``max |F| < 2^e``, ``k >= 0``) the products ``F·2^k`` are exact (a
    power-of-two scaling up, below ``2^62``); when they are all integers they are ``N``
    (same shape as ``F``).  None when they are not (a wide exponent range) or ``k < 0``.
    """
    top = float(np.abs(F).max(initial=0.0))
    if top == 0.0:
        return np.zeros(F.shape, dtype=np.int64), 1
    k = 62 - math.frexp(top)[1]
    if 0 <= k <= 1000:
        S = F * 2.0**k
        if np.array_equal(S, np.rint(S)):
            return S.astype(np.int64), 1 << k
    return None, 1


_ROWS: weakref.WeakKeyDictionary[LPProblem, tuple[object, int]] = weakref.WeakKeyDictionary()


def _integer_rows(problem: LPProblem) -> tuple[object, int]:
    """All rows ``D·[A | −b]`` as integers (equality rows first) and ``D``; an int64 array
    of shape (m_eq + m_ub, n + 1) when :func:`scaled_integers` applies, else a list of rows
    of Python ints.  Converted once per problem (cached); rows are made Python ints lazily."""
    got = _ROWS.get(problem)
    if got is not None:
        return got
    n, m_eq, k = problem.n, problem.m_eq, problem.m_eq + problem.m_ub
    if problem.is_exact:
        s = exact_system(problem)
        got = ([s.entries[i * (n + 1):(i + 1) * (n + 1)] for i in range(k)], s.D)
    else:
        F = np.empty((k, n + 1))
        F[:m_eq, :n] = problem.A_eq
        F[:m_eq, n] = problem.b_eq
        F[m_eq:, :n] = problem.A_ub
        F[m_eq:, n] = problem.b_ub
        F[:, n] *= -1.0                                   # exact (a sign change)
        S, D = scaled_integers(F)
        if S is not None:
            got = (S, D)
        else:
            ints, D = dyadic_integers(F)
            got = ([ints[i * (n + 1):(i + 1) * (n + 1)] for i in range(k)], D)
    _ROWS[problem] = got
    return got


def _few_rows(problem: LPProblem, idx: list[int]) -> tuple[list[list[int]], int]:
    """:func:`exact_rows` for a few rows of a float problem, without the per-problem cache."""
    n, m_eq = problem.n, problem.m_eq
    if not idx:
        return [], 1
    F = np.empty((len(idx), n + 1))
    for t, i in enumerate(idx):
        if i < m_eq:
            F[t, :n] = problem.A_eq[i]
            F[t, n] = -problem.b_eq[i]
        else:
            F[t, :n] = problem.A_ub[i - m_eq]
            F[t, n] = -problem.b_ub[i - m_eq]
    S, D = scaled_integers(F)
    if S is not None:
        return S.tolist(), D
    ints, D = dyadic_integers(F)
    return [ints[t * (n + 1):(t + 1) * (n + 1)] for t in range(len(idx))], D


def exact_rows(problem: LPProblem, rows: Sequence[int]) -> tuple[list[list[int]], int]:
    """Exact integer rows ``D·[a_i | −b_i]`` (length n + 1) with one denominator ``D > 0``.

    Parameters
    ----------
    problem : LPProblem
        Float-mode data are taken at the exact values of their binary floats (scaled by a
        power of two, :func:`scaled_integers`, or :func:`fmkernel.exactcheck.dyadic_integers`);
        exact-mode data come from :func:`fmkernel.exactcheck.exact_system`.  Cached per
        problem.
    rows : sequence of int
        Indices in the stacked order: equality rows ``0 … m_eq−1``, then the ``A_ub`` rows.
    """
    idx = list(rows)
    if not problem.is_exact and len(idx) <= 8 and problem not in _ROWS:
        return _few_rows(problem, idx)               # cheaper than converting every row
    G, D = _integer_rows(problem)
    if isinstance(G, np.ndarray):
        return (G[idx].tolist() if idx else []), D
    assert isinstance(G, list)
    return [G[i] for i in idx], D


_BOUNDS: weakref.WeakKeyDictionary[
    LPProblem, tuple[list[int | None], list[int | None], int]] = weakref.WeakKeyDictionary()


def bound_integers(problem: LPProblem) -> tuple[list[int | None], list[int | None], int]:
    """``(L, H, D)``: the finite bounds as integers over one denominator ``D > 0``
    (``lo_j = L_j / D``, ``hi_j = H_j / D``; None where absent).  Cached per problem.

    Each bound is read at its exact value, as :func:`prove_point` reads it: a float-mode
    problem's bounds may be Fractions (the lattice keeps exact bounds on float rows), which
    are not rounded here.
    """
    got = _BOUNDS.get(problem)
    if got is not None:
        return got
    if problem.is_exact:
        s = exact_system(problem)
        got = (list(s.L), list(s.H), s.D)
    else:
        ints, D = fraction_vector_to_integers(
            [v for v in (*problem.lower, *problem.upper) if v is not None])
        it = iter(ints)
        L = [None if v is None else next(it) for v in problem.lower]
        H = [None if v is None else next(it) for v in problem.upper]
        got = (L, H, D)
    _BOUNDS[problem] = got
    return got


def _ratio(v: object) -> tuple[int, int]:
    return v.as_integer_ratio()  # type: ignore[attr-defined]


def _label(m_eq: int, i: int) -> str:
    return f"eq[{i}]" if i < m_eq else f"ub[{i - m_eq}]"


def prove_point(problem: LPProblem, num: Sequence[int], den: int,
                x_hat: np.ndarray | None = None) -> Check:
    """Prove exactly that ``x = num / den`` satisfies every row and bound of ``problem``.

    The inequality rows whose float slack exceeds the rigorous error bound of the module
    docstring are proved by that float computation; all other rows, the equality rows, and
    the bounds that the monotonicity of rounding does not settle are checked in exact
    integer arithmetic.  The verdict is exact.

    Parameters
    ----------
    problem : LPProblem
    num : sequence of n int
    den : int
        Positive.
    x_hat : ndarray, shape (n,), optional
        A float array *equal* to ``num / den`` (e.g. the float point it was made from);
        when omitted, ``fl(num_j / den)`` is used with its rounding error.

    Returns
    -------
    Check
        As :func:`fmkernel.exactcheck.check_integer_point`: ``failed`` names the first
        violated row (``"eq[i]"``, ``"ub[i]"``) or bound (``"lower[j]"``, ``"upper[j]"``).
    """
    n, m_eq = problem.n, problem.m_eq
    if den <= 0 or len(num) != n:
        return Check(False, "witness", "needs n numerators and a positive denominator")
    fs = float_system(problem)
    exact_x = x_hat is not None
    if x_hat is not None:
        xl = x_hat.tolist()
    else:
        try:
            xl = [v / den for v in num]      # correctly rounded (Python int true division)
        except OverflowError:                # beyond float range: everything exactly
            chk = _exact_bounds(problem, num, den)
            return chk if not chk.ok else _exact_point(problem, num, den,
                                                       range(m_eq + problem.m_ub))
    # bounds: fl(x_j) > fl(lo_j) proves x_j >= lo_j (monotone rounding); the rest exactly
    for j, (xj, lj, hj) in enumerate(zip(xl, fs.lo_list, fs.hi_list, strict=True)):
        if not xj > lj and problem.lower[j] is not None:
            p, q = _ratio(problem.lower[j])
            if num[j] * q < p * den:
                return Check(False, f"lower[{j}]", f"{problem.variables[j]} = "
                             f"{Fraction(num[j], den)} is below its lower bound {Fraction(p, q)}")
        if not xj < hj and problem.upper[j] is not None:
            p, q = _ratio(problem.upper[j])
            if num[j] * q > p * den:
                return Check(False, f"upper[{j}]", f"{problem.variables[j]} = "
                             f"{Fraction(num[j], den)} is above its upper bound {Fraction(p, q)}")
    todo = list(range(m_eq))
    if problem.m_ub:
        bad = _unproved_rows(fs, xl, exact_x)
        todo.extend(i + m_eq for i in bad)
    return _exact_point(problem, num, den, todo)


def _unproved_rows(fs: FloatSystem, xl: list[float], exact_x: bool) -> list[int]:
    """Indices of the ``A_ub`` rows that the filter does not prove (see the module docstring).

    ``ŝ = fl(b − A x̂)`` and ``E = (γ_{n+1} + ρ)|b̂| + |Â|·v + η(‖w‖₁ + n + 2)`` with
    ``v = (γ_{n+1} + ρ) w + e`` (so ``|Â|·v = (γ_{n+1} + ρ)|Â|·w + |Â|·e``); a row is proved
    when ``ŝ`` is finite and ``ŝ > SAFETY · fl(E)``.
    """
    n = len(xl)
    k = (n + 1) * UNIT_ROUNDOFF
    coef = k / (1.0 - k) + fs.rho
    if exact_x:
        w = [abs(v) for v in xl]
        v = [coef * a for a in w]
    else:
        w = [abs(a) * (1.0 + 2.0 * UNIT_ROUNDOFF) + ETA for a in xl]   # |x̂| + e
        v = [coef * a + 2.0 * UNIT_ROUNDOFF * abs(b) + ETA for a, b in zip(w, xl, strict=True)]
    x_hat = np.array(xl)
    s_hat = fs.b_ub - fs.A_ub @ x_hat
    E = coef * fs.abs_b_ub + fs.abs_A_ub @ np.array(v) + ETA * (math.fsum(w) + n + 2)
    ok = (s_hat > SAFETY * E) & (s_hat < np.inf)
    out: list[int] = np.flatnonzero(~ok).tolist()
    return out


def _exact_point(problem: LPProblem, num: Sequence[int], den: int,
                 rows: Sequence[int]) -> Check:
    """Exact integer check of the given rows (stacked indices) at ``num / den``."""
    m_eq = problem.m_eq
    G, D = exact_rows(problem, rows)
    v = [*num, den]
    for i, r in zip(rows, G, strict=True):
        val = sum(map(operator.mul, r, v))
        if (val != 0) if i < m_eq else (val > 0):
            rel = "= 0" if i < m_eq else "<= 0"
            lab = _label(m_eq, i)
            return Check(False, lab, f"row {lab} violated: a·x − b = "
                         f"{Fraction(val, D * den)} (need {rel})")
    return Check(True)


def _exact_bounds(problem: LPProblem, num: Sequence[int], den: int) -> Check:
    for j in range(problem.n):
        lo, hi = problem.lower[j], problem.upper[j]
        if lo is not None:
            p, q = _ratio(lo)
            if num[j] * q < p * den:
                return Check(False, f"lower[{j}]", f"{problem.variables[j]} is below its "
                             f"lower bound {Fraction(p, q)}")
        if hi is not None:
            p, q = _ratio(hi)
            if num[j] * q > p * den:
                return Check(False, f"upper[{j}]", f"{problem.variables[j]} is above its "
                             f"upper bound {Fraction(p, q)}")
    return Check(True)


# --------------------------------------------------------------------------------------------
# Farkas vectors: exact arithmetic on the support rows only
# --------------------------------------------------------------------------------------------
def farkas_from_rows(problem: LPProblem, y_num: Sequence[int], y_den: int
                     ) -> tuple[list[int] | None, int, Check]:
    """Complete row multipliers to a Farkas vector and prove it, in exact integers.

    The row multipliers ``y = y_num / y_den`` (equality rows, then ``A_ub`` rows) are
    combined exactly over their support only, ``r = y_eq A_eq + y_ub A_ub``, and ``r`` is
    absorbed into the bound multipliers ``y_lower = max(r, 0)``, ``y_upper = max(−r, 0)``,
    so that ``y_eq·A_eq + y_ub·A_ub − y_lower + y_upper = 0`` holds exactly; then the signs,
    the absent bounds and ``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi < 0`` are checked.

    Returns
    -------
    (num, t, Check)
        On success ``num`` holds the integer numerators ``[eq (m_eq), ub (m_ub), lower (n),
        upper (n)]`` over ``t > 0``; otherwise ``num`` is None and the Check says what failed
        (``"farkas.ub[i]"``, ``"column <name>"``, ``"y·b"``).
    """
    n, m_eq = problem.n, problem.m_eq
    k = m_eq + problem.m_ub
    if y_den <= 0 or len(y_num) != k:
        return None, 1, Check(False, "farkas", "needs m_eq + m_ub numerators, positive den")
    for i in range(m_eq, k):
        if y_num[i] < 0:
            return None, 1, Check(False, f"farkas.ub[{i - m_eq}]",
                                  f"multiplier {Fraction(y_num[i], y_den)} is negative")
    support = [i for i in range(k) if y_num[i]]
    if not support:
        return None, 1, Check(False, "y·b", "all row multipliers are zero")
    G, D = exact_rows(problem, support)
    w = [0] * (n + 1)
    for i, r in zip(support, G, strict=True):
        yi = y_num[i]
        w = [a + yi * g for a, g in zip(w, r, strict=True)]     # = y_den·D·[r | −y·b]
    L, H, Db = bound_integers(problem)
    value = -w[n] * Db                                          # y·b − y_lo·lo + y_hi·hi,
    lower = [0] * n                                             # times y_den·D·Db
    upper = [0] * n
    for j in range(n):
        c = w[j]
        if c > 0:
            if L[j] is None:
                return None, 1, Check(False, f"column {problem.variables[j]}",
                                      "needs a multiplier on an absent lower bound")
            lower[j] = c
            value -= c * L[j]                                   # type: ignore[operator]
        elif c < 0:
            if H[j] is None:
                return None, 1, Check(False, f"column {problem.variables[j]}",
                                      "needs a multiplier on an absent upper bound")
            upper[j] = -c
            value -= c * H[j]                                   # type: ignore[operator]
    if not value < 0:
        return None, 1, Check(False, "y·b", "y_eq·b_eq + y_ub·b_ub − y_lower·lo + "
                              f"y_upper·hi = {Fraction(value, y_den * D * Db)} (need < 0)")
    return [v * D for v in y_num] + lower + upper, y_den * D, Check(True)
