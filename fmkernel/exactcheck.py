"""The trusted base: check a witness or a Farkas vector of an LP with rational arithmetic only.

Nothing here calls an LP solver or makes a floating-point decision: every verdict is a sign
test on exact integers.  This module is what a reader has to trust for a certified verdict
(DESIGN §9) and for ``fmkernel check-certificate``.

For an :class:`~fmkernel.lp.LPProblem` in canonical form (see :mod:`fmkernel.lp`) the rows
``A_eq x = b_eq`` and ``A_ub x <= b_ub`` are stacked into one integer matrix::

    G = D · [ A_eq  −b_eq ]          shape (m_eq + m_ub, n + 1)
            [ A_ub  −b_ub ]

and the finite bounds into integers ``L_j = D·lo_j``, ``H_j = D·hi_j``, where ``D > 0`` is one
common denominator of all data (a power of two for binary floats).  Then:

* **witness** ``x = p / q`` (integers ``p``, ``q > 0``) is feasible exactly when
  ``(G·[p; q])_i = 0`` for the equality rows, ``<= 0`` for the inequality rows, and
  ``L_j q <= D p_j <= H_j q`` for every finite bound;
* **Farkas vector** ``(y_eq, y_ub, y_lower, y_upper) = (u, v, l, h) / t`` (integers, ``t > 0``,
  ``v, l, h >= 0``, ``l_j = 0`` / ``h_j = 0`` where the bound is absent) proves infeasibility
  exactly when, with ``w = [u, v]ᵀ G`` (a row of ``n + 1`` integers),
  ``w_j − D l_j + D h_j = 0`` for every column ``j < n`` (that is
  ``y_eq·A_eq + y_ub·A_ub − y_lower + y_upper = 0``) and
  ``−w_n − Σ l_j L_j + Σ h_j H_j < 0`` (that is
  ``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi < 0``).

Each check is one ``flint.fmpz_mat`` product plus integer comparisons.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from .errors import InputError
from .lp import Farkas, LPProblem
from .numbers import exact_values, parse_exact

__all__ = [
    "Check",
    "ExactSystem",
    "check_bound",
    "check_farkas",
    "check_integer_farkas",
    "check_integer_point",
    "check_witness",
    "dyadic_integers",
    "exact_system",
    "fraction_vector_to_integers",
]


@dataclass(frozen=True)
class Check:
    """Outcome of an exact check.

    Attributes
    ----------
    ok : bool
    failed : str or None
        What failed: a row ``"eq[i]"`` / ``"ub[i]"``, a bound ``"lower[j]"`` / ``"upper[j]"``,
        ``"witness"``, a multiplier ``"farkas.<part>[k]"``, ``"column <variable>"`` or ``"y·b"``.
    reason : str
        What is wrong, with the exact values involved.
    """

    ok: bool
    failed: str | None = None
    reason: str = ""


@dataclass(frozen=True, eq=False)
class ExactSystem:
    """The constraints of a problem as exact integers (see the module docstring).

    Attributes
    ----------
    variables : tuple of str, length n
    G : flint.fmpz_mat, shape (m_eq + m_ub, n + 1)
        ``D·[A | −b]``, equality rows first.
    entries : list of int, length (m_eq + m_ub)·(n + 1)
        The entries of ``G`` in row-major order (for building sub-systems).
    D : int
        The positive common denominator.
    m_eq, m_ub : int
    L, H : tuple of (int or None), length n
        ``D·lo_j`` and ``D·hi_j`` (None where the bound is absent).
    """

    variables: tuple[str, ...]
    G: Any
    entries: list[int]
    D: int
    m_eq: int
    m_ub: int
    L: tuple[int | None, ...]
    H: tuple[int | None, ...]

    @property
    def n(self) -> int:
        return len(self.variables)

    def bound(self, side: str, j: int) -> Fraction | None:
        """The exact bound ``lo_j`` (``side="lower"``) or ``hi_j`` (``"upper"``), or None."""
        v = (self.L if side == "lower" else self.H)[j]
        return None if v is None else Fraction(v, self.D)

    def label(self, i: int) -> str:
        """Label of row ``i`` of ``G``: ``"eq[i]"`` or ``"ub[i]"``."""
        return f"eq[{i}]" if i < self.m_eq else f"ub[{i - self.m_eq}]"


_CACHE: weakref.WeakKeyDictionary[LPProblem, ExactSystem] = weakref.WeakKeyDictionary()


def dyadic_integers(F: np.ndarray) -> tuple[list[int], int]:
    """Exact integers ``N`` and ``D = 2^s`` with ``F = N / D`` (finite binary floats).

    Examples
    --------
    >>> dyadic_integers(np.array([0.5, -3.0, 0.0]))
    ([1, -6, 0], 2)
    """
    flat = np.ascontiguousarray(F, dtype=float).reshape(-1)
    if flat.size <= 64:                                # short vectors: plain Python is faster
        ratios = [v.as_integer_ratio() for v in flat.tolist()]
        D = max((q for _, q in ratios), default=1)     # powers of two: the lcm is the max
        return [p * (D // q) for p, q in ratios], D
    mant, ex = np.frexp(flat)
    mint = (mant * 9007199254740992.0).astype(np.int64)        # exact: 53-bit mantissas
    tz = np.frexp((mint & -mint).astype(np.float64))[1].astype(np.int64) - 1  # trailing 0s
    np.maximum(tz, 0, out=tz)                                    # (zeros give −1)
    mint >>= tz                                                  # F = mint · 2^e, mint odd
    e = ex.astype(np.int64) + (tz - 53)
    nz = mint != 0
    if not nz.any():
        return [0] * flat.size, 1
    low = int(e[nz].min())
    shift = e - low
    shift[~nz] = 0
    width = shift + np.frexp(mint.astype(np.float64))[1]         # bits of each mint << shift
    if int(width.max()) <= 62:                                   # fits in int64
        ints = (mint << shift).tolist()
    else:
        ints = (mint.astype(object) << shift.astype(object)).tolist()
    if low >= 0:
        return [v << low for v in ints], 1
    return ints, 1 << (-low)


def _ratio_integers(nums: Sequence[int], dens: Sequence[int]) -> tuple[list[int], int]:
    """Integers ``N`` and ``D = lcm(dens) > 0`` with ``nums_i / dens_i = N_i / D``."""
    D = math.lcm(*dens) if dens else 1
    return [p * (D // q) for p, q in zip(nums, dens, strict=True)], D


def _fraction_integers(values: Sequence[Fraction]) -> tuple[list[int], int]:
    """Exact integers ``N`` and a common denominator ``D > 0`` with ``values = N / D``."""
    return _ratio_integers([v.numerator for v in values], [v.denominator for v in values])


def fraction_vector_to_integers(values: Sequence[Any]) -> tuple[list[int], int]:
    """Exact numerators and one positive common denominator of a vector of rationals.

    Examples
    --------
    >>> fraction_vector_to_integers([Fraction(1, 2), Fraction(-1, 3), 2])
    ([3, -2, 12], 6)
    """
    return _fraction_integers([parse_exact(v) for v in values])


def exact_system(problem: LPProblem) -> ExactSystem:
    """The :class:`ExactSystem` of a problem (cached per problem object).

    Float problems are taken at the exact values of their binary floats, exact problems at
    their Fractions.

    Parameters
    ----------
    problem : LPProblem
        ``n`` variables, ``m_eq`` equality and ``m_ub`` inequality rows.
    """
    cached = _CACHE.get(problem)
    if cached is not None:
        return cached
    n, k = problem.n, problem.m_eq + problem.m_ub
    lo_idx = [j for j, v in enumerate(problem.lower) if v is not None]
    hi_idx = [j for j, v in enumerate(problem.upper) if v is not None]
    if problem.is_exact:
        # [A | −b] row by row, then the bounds, as (numerator, denominator) pairs read
        # exactly (Fractions as they are); −b by the numerator's sign
        nums: list[int] = []
        dens: list[int] = []
        for A, b in ((problem.A_eq, problem.b_eq), (problem.A_ub, problem.b_ub)):
            av = exact_values(np.asarray(A, dtype=object).reshape(-1).tolist())
            bv = exact_values(np.asarray(b, dtype=object).reshape(-1).tolist())
            for i, bi in enumerate(bv):
                row = av[i * n:(i + 1) * n]
                nums.extend([q.numerator for q in row])
                dens.extend([q.denominator for q in row])
                nums.append(-bi.numerator)
                dens.append(bi.denominator)
        for q in [*(parse_exact(problem.lower[j]) for j in lo_idx),
                  *(parse_exact(problem.upper[j]) for j in hi_idx)]:
            nums.append(q.numerator)
            dens.append(q.denominator)
        ints, D = _ratio_integers(nums, dens)
    else:
        F = np.zeros(k * (n + 1))
        top = F[:k * (n + 1)].reshape(k, n + 1)
        top[:problem.m_eq, :n] = problem.A_eq
        top[:problem.m_eq, n] = -problem.b_eq
        top[problem.m_eq:, :n] = problem.A_ub
        top[problem.m_eq:, n] = -problem.b_ub
        if not np.all(np.isfinite(F[:k * (n + 1)])):
            raise InputError("NaN or infinite value in the problem data",
                             fix="give finite numbers")
        # the bounds at their exact values: a float-mode problem may carry exact (Fraction)
        # bounds, e.g. -1/100, which rounding would move (and so accept a false certificate)
        bnds = ([parse_exact(problem.lower[j]) for j in lo_idx]
                + [parse_exact(problem.upper[j]) for j in hi_idx])
        ints, D = dyadic_integers(F[:k * (n + 1)])
        Db = math.lcm(*(v.denominator for v in bnds)) if bnds else 1
        D2 = math.lcm(D, Db)
        if D2 != D:
            ints = [v * (D2 // D) for v in ints]
        ints = ints + [v.numerator * (D2 // v.denominator) for v in bnds]
        D = D2
    cut = k * (n + 1)
    L: list[int | None] = [None] * n
    H: list[int | None] = [None] * n
    for t, j in enumerate(lo_idx):
        L[j] = ints[cut + t]
    for t, j in enumerate(hi_idx):
        H[j] = ints[cut + len(lo_idx) + t]
    entries = ints[:cut]
    G = flint.fmpz_mat(k, n + 1, entries) if k else flint.fmpz_mat(0, n + 1)
    system = ExactSystem(problem.variables, G, entries, D, problem.m_eq, problem.m_ub,
                         tuple(L), tuple(H))
    _CACHE[problem] = system
    return system


def _as_system(obj: LPProblem | ExactSystem) -> ExactSystem:
    return obj if isinstance(obj, ExactSystem) else exact_system(obj)


def check_witness(problem: LPProblem | ExactSystem, x: Sequence[Any]) -> Check:
    """Check exactly that ``x`` satisfies every row and bound (equalities with equality).

    Parameters
    ----------
    problem : LPProblem or ExactSystem
    x : sequence of n rationals (Fraction, int, ``flint.fmpq`` or exact strings)

    Returns
    -------
    Check
        ``failed`` names the first violated row (``"eq[i]"``, ``"ub[i]"``) or bound
        (``"lower[j]"``, ``"upper[j]"``); ``reason`` gives the exact violation.
    """
    s = _as_system(problem)
    if len(x) != s.n:
        return Check(False, "witness", f"has {len(x)} entries for {s.n} variables")
    num, den = fraction_vector_to_integers(x)
    return check_integer_point(s, num, den)


def check_integer_point(s: ExactSystem, num: Sequence[int], den: int) -> Check:
    """:func:`check_witness` for the point ``x = num / den`` (n integers, ``den > 0``)."""
    if den <= 0 or len(num) != s.n:
        return Check(False, "witness", "needs n numerators and a positive denominator")
    for j in range(s.n):
        Lj, Hj = s.L[j], s.H[j]
        if Lj is not None and s.D * num[j] < Lj * den:
            return Check(False, f"lower[{j}]", f"{s.variables[j]} = {Fraction(num[j], den)} "
                         f"is below its lower bound {Fraction(Lj, s.D)}")
        if Hj is not None and s.D * num[j] > Hj * den:
            return Check(False, f"upper[{j}]", f"{s.variables[j]} = {Fraction(num[j], den)} "
                         f"is above its upper bound {Fraction(Hj, s.D)}")
    if s.m_eq + s.m_ub == 0:
        return Check(True)
    R = (s.G * flint.fmpz_mat(s.n + 1, 1, [*num, den])).entries()
    for i, r in enumerate(R):
        if (r != 0) if i < s.m_eq else (r > 0):
            rel = "= 0" if i < s.m_eq else "<= 0"
            return Check(False, s.label(i), f"row {s.label(i)} violated: a·x − b = "
                         f"{Fraction(int(r), s.D * den)} (need {rel})")
    return Check(True)


def check_farkas(problem: LPProblem | ExactSystem, farkas: Farkas) -> Check:
    """Check exactly that ``farkas`` proves infeasibility (the identity of :mod:`fmkernel.lp`).

    Parameters
    ----------
    problem : LPProblem or ExactSystem
    farkas : Farkas
        ``eq`` (m_eq,), ``ub`` (m_ub,), ``lower`` (n,), ``upper`` (n,); rational entries.

    Returns
    -------
    Check
        ``failed`` is ``"farkas.<part>"`` for a wrong length, ``"farkas.<part>[k]"`` for a
        negative multiplier or one on an absent bound, ``"column <variable>"`` where
        ``y_eq·A_eq + y_ub·A_ub − y_lower + y_upper ≠ 0``, or ``"y·b"`` when
        ``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi`` is not negative.
    """
    s = _as_system(problem)
    sizes = {"eq": s.m_eq, "ub": s.m_ub, "lower": s.n, "upper": s.n}
    vals: list[Fraction] = []
    for key in ("eq", "ub", "lower", "upper"):
        arr = getattr(farkas, key)
        part = [parse_exact(a) for a in (arr if arr is not None else [])]
        if len(part) != sizes[key]:
            return Check(False, f"farkas.{key}", f"has {len(part)} entries, needs {sizes[key]}")
        vals.extend(part)
    num, t = _fraction_integers(vals)
    return check_integer_farkas(s, num, t)


def check_integer_farkas(s: ExactSystem, num: Sequence[int], t: int) -> Check:
    """:func:`check_farkas` for multipliers ``num / t`` (integers, ``t > 0``), stacked as
    ``[eq (m_eq), ub (m_ub), lower (n), upper (n)]``."""
    k, n = s.m_eq + s.m_ub, s.n
    if t <= 0 or len(num) != k + 2 * n:
        return Check(False, "farkas", "needs m_eq + m_ub + 2n numerators and a positive "
                     "denominator")
    u, lo_m, hi_m = num[:k], num[k:k + n], num[k + n:]
    for name, part, off in (("ub", u, s.m_eq), ("lower", lo_m, 0), ("upper", hi_m, 0)):
        for idx in range(off, len(part)):
            if part[idx] < 0:
                return Check(False, f"farkas.{name}[{idx - off}]",
                             f"multiplier {Fraction(part[idx], t)} is negative")
    for name, part, bounds in (("lower", lo_m, s.L), ("upper", hi_m, s.H)):
        for j in range(n):
            if part[j] != 0 and bounds[j] is None:
                return Check(False, f"farkas.{name}[{j}]",
                             f"multiplier {Fraction(part[j], t)} on the absent {name} bound "
                             f"of {s.variables[j]}")
    w = (flint.fmpz_mat(1, k, list(u)) * s.G).entries() if k else [0] * (n + 1)
    for j in range(n):
        c = int(w[j]) - s.D * lo_m[j] + s.D * hi_m[j]
        if c != 0:
            return Check(False, f"column {s.variables[j]}",
                         "y_eq·A_eq + y_ub·A_ub − y_lower + y_upper = "
                         f"{Fraction(c, s.D * t)} in column {s.variables[j]} (need 0)")
    value = -int(w[n])
    for j in range(n):
        if lo_m[j]:
            value -= lo_m[j] * s.L[j]                    # type: ignore[operator]
        if hi_m[j]:
            value += hi_m[j] * s.H[j]                    # type: ignore[operator]
    if not value < 0:
        return Check(False, "y·b", "y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi = "
                     f"{Fraction(value, s.D * t)} (need < 0)")
    return Check(True)


def check_bound(problem: LPProblem, objective: Sequence[Any], bound: Any, dual: Farkas
                ) -> Check:
    """Check exactly that ``max objective·x`` over the problem's polytope is ``<= bound``.

    The proof is a dual vector ``y = (y_eq, y_ub, y_lower, y_upper)`` (``y_eq`` free, the
    others ``>= 0``, 0 on absent bounds) with

        y_eq·A_eq + y_ub·A_ub − y_lower + y_upper = objective          (every column)
        y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi <= bound

    (weak LP duality: for every feasible x, ``objective·x = y·(rows at x) <= y·b``).

    Parameters
    ----------
    problem : LPProblem
        The polytope (exact entries).
    objective : sequence of rationals, length n
    bound : rational
    dual : Farkas
        ``eq`` (m_eq,), ``ub`` (m_ub,), ``lower`` (n,), ``upper`` (n,).

    Returns
    -------
    Check
        ``failed`` is ``"dual.<part>"`` for a wrong length, ``"dual.<part>[k]"`` for a
        negative multiplier or one on an absent bound, ``"column <variable>"`` where the
        combination differs from the objective, ``"y·b"`` when the dual value exceeds
        ``bound``.
    """
    e = problem.exact_view
    n = len(e.variables)
    c = [parse_exact(x) for x in objective]
    if len(c) != n:
        return Check(False, "objective", f"has {len(c)} entries, needs {n}")
    beta = parse_exact(bound)
    sizes = {"eq": len(e.b_eq), "ub": len(e.b_ub), "lower": n, "upper": n}
    y: dict[str, list[Fraction]] = {}
    for key, size in sizes.items():
        arr = getattr(dual, key)
        y[key] = [parse_exact(a) for a in (arr if arr is not None else [])]
        if len(y[key]) != size:
            return Check(False, f"dual.{key}", f"has {len(y[key])} entries, needs {size}")
    for key in ("ub", "lower", "upper"):
        for k, v in enumerate(y[key]):
            if v < 0:
                return Check(False, f"dual.{key}[{k}]", f"multiplier {v} is negative")
    for key, side in (("lower", e.lower), ("upper", e.upper)):
        for j, v in enumerate(y[key]):
            if v != 0 and side[j] is None:
                return Check(False, f"dual.{key}[{j}]", f"multiplier {v} on the absent {key} "
                             f"bound of {e.variables[j]}")
    col = [y["upper"][j] - y["lower"][j] for j in range(n)]
    value = Fraction(0)
    for A, b, mult in ((e.A_eq, e.b_eq, y["eq"]), (e.A_ub, e.b_ub, y["ub"])):
        for i, yi in enumerate(mult):
            if yi:
                for j in range(n):
                    col[j] += yi * Fraction(A[i][j])
                value += yi * Fraction(b[i])
    for j in range(n):
        if col[j] != c[j]:
            return Check(False, f"column {e.variables[j]}",
                         f"y_eq·A_eq + y_ub·A_ub − y_lower + y_upper = {col[j]} in column "
                         f"{e.variables[j]}, the objective has {c[j]}")
        if y["lower"][j]:
            value -= y["lower"][j] * Fraction(e.lower[j])
        if y["upper"][j]:
            value += y["upper"][j] * Fraction(e.upper[j])
    if not value <= beta:
        return Check(False, "y·b", f"y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi = {value}"
                     f" (need <= {beta})")
    return Check(True)
