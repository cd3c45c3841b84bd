"""An exact phase-1 simplex on the Farkas system of a feasibility LP (certified re-solves).

Certified mode proves a float verdict from the float solver's own data (:mod:`fmkernel.fastcheck`);
when that fails (a verdict within the float tolerance of a boundary) the problem is decided
again in exact arithmetic.  This module does it with a small simplex in ``flint.fmpq_mat``
arithmetic, started from the float solver's basis or dual ray, instead of a cold ``cdd-gmp``
solve.  Nothing here is trusted: the witness or Farkas vector it returns is checked by the
caller with :func:`fmkernel.exactcheck.check_witness` / :func:`~fmkernel.exactcheck.check_farkas`.

The method
----------
Write every constraint of the canonical problem (:mod:`fmkernel.lp`, no objective) as a row
``a_i·x <= β_i`` over ``x`` in Q^n: an inequality row as it is, an equality row as two rows of
opposite sign, a finite bound as ``−x_j <= −lo_j`` or ``x_j <= hi_j``.  By Farkas's lemma exactly
one of

* (P) ``a_i·x <= β_i`` for every ``i``,
* (F) ``y >= 0``, ``Σ y_i a_i = 0``, ``Σ y_i β_i = −1``

has a solution.  (F) is the standard-form system ``M y = r``, ``y >= 0`` with the ``m`` columns
``M_i = (a_i, β_i)`` (shape (n + 1, m)) and ``r = (0, …, 0, −1)``.  Phase 1 of the simplex
method on (F) — minimize the sum of ``n + 1`` artificial variables ``s_k e_k`` (``s_n = −1``,
otherwise ``+1``, so the all-artificial basis is feasible) — ends with

* value 0: the basic ``y`` solve (F), a Farkas vector of (P);
* value ``> 0``: the simplex multipliers ``π = (u, w)`` of the final basis have reduced costs
  ``−π·M_i >= 0`` for every column and ``π·r = −w`` = the value ``> 0``, so ``w < 0`` and
  ``x = u / (−w)`` satisfies ``a_i·x <= β_i`` for every ``i``: a witness of (P).

An artificial that leaves the basis never re-enters (both conclusions above use only the
reduced costs of the ``y`` columns and the identity ``π·r = c_B·B⁻¹r``, which holds for every
basis).  The entering column is the one of most negative reduced cost scaled by the column's
size for the first :data:`DANTZIG_PIVOTS` pivots, then Bland's rule (smallest entering index,
smallest leaving basic index on ties), which cannot cycle at the degenerate vertices these
boundary problems have, so the method terminates.  The leaving row is Bland's throughout.  A warm
start (the float basis's active rows, or the float ray's support) is used when it is a
feasible basis of (F).  The basis inverse is kept as the integer adjugate ``N`` and determinant
``d`` of the basis (``B⁻¹ = N / d``) and updated by fraction-free (Bareiss) pivots.  A pivot
limit returns None.

Examples
--------
``x <= 1`` and ``−x <= −2`` (that is ``x >= 2``) is infeasible; ``x <= 2``, ``x >= 1`` is not:

>>> from fractions import Fraction
>>> from fmkernel.lp import LPProblem
>>> from fmkernel.numbers import Mode
>>> bad = LPProblem.build(["x"], A_ub=[[1], [-1]], b_ub=[1, -2], mode=Mode.EXACT)
>>> r = decide_feasibility(bad)
>>> r.status.value, [str(v) for v in r.farkas.ub]
('infeasible', ['1', '1'])
>>> good = LPProblem.build(["x"], A_ub=[[1], [-1]], b_ub=[2, -1], mode=Mode.EXACT)
>>> r = decide_feasibility(good)
>>> r.status.value, 1 <= r.witness[0] <= 2
('feasible', True)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from .exactcheck import ExactSystem, exact_system
from .lp import Farkas, LPProblem, LPResult, LPStatus

__all__ = [
    "ColumnKey",
    "SimplexOutcome",
    "decide_feasibility",
    "hint_from_result",
]

#: A column of (F): ``(part, index, sign)`` with part ``"eq"`` (sign ±1), ``"ub"``,
#: ``"lower"`` or ``"upper"`` (sign +1).
ColumnKey = tuple[str, int, int]

#: Pivots allowed per problem before giving up (None; the caller falls back).
MAX_PIVOTS = 400
#: Pivots entering by the most negative reduced cost scaled by the column's size; Bland's
#: rule after them (termination).
DANTZIG_PIVOTS = 200


@dataclass(frozen=True)
class SimplexOutcome:
    """The answer of :func:`decide_feasibility` (unchecked: the caller proves it).

    Attributes
    ----------
    status : LPStatus
        FEASIBLE (``witness`` set) or INFEASIBLE (``farkas`` set).
    witness : list of Fraction, length n, or None
    farkas : Farkas or None
        Fractions, in the canonical parts of :mod:`fmkernel.lp`.
    pivots : int
        Simplex pivots taken.
    warm : bool
        True when the hinted basis was a feasible start.
    """

    status: LPStatus
    witness: list[Fraction] | None
    farkas: Farkas | None
    pivots: int
    warm: bool


def _columns(sys: ExactSystem) -> tuple[list[ColumnKey], list[list[int]]]:
    """The columns ``(a_i, β_i)`` of (F) as integers (every row scaled by ``D > 0``)."""
    n, D = sys.n, sys.D
    w = n + 1
    ent = sys.entries
    keys: list[ColumnKey] = []
    cols: list[list[int]] = []
    for i in range(sys.m_eq + sys.m_ub):
        row = ent[i * w:(i + 1) * w]
        col = [*row[:n], -row[n]]                  # D·(A_i, b_i)
        if i < sys.m_eq:
            keys += [("eq", i, 1), ("eq", i, -1)]
            cols += [col, [-v for v in col]]
        else:
            keys.append(("ub", i - sys.m_eq, 1))
            cols.append(col)
    for j, lo in enumerate(sys.L):
        if lo is not None:
            c = [0] * w
            c[j], c[n] = -D, -lo
            keys.append(("lower", j, 1))
            cols.append(c)
    for j, hi in enumerate(sys.H):
        if hi is not None:
            c = [0] * w
            c[j], c[n] = D, hi
            keys.append(("upper", j, 1))
            cols.append(c)
    return keys, cols


def hint_from_result(problem: LPProblem, r: LPResult) -> list[ColumnKey]:
    """Columns of (F) suggested by a float result: the rows and bounds its basis holds
    active (a point), or the support of its dual ray (infeasible), strongest first."""
    keys: list[ColumnKey] = []
    if r.farkas is not None:
        f = r.farkas
        parts: list[tuple[float, ColumnKey]] = []
        for name, arr in (("eq", f.eq), ("ub", f.ub), ("lower", f.lower), ("upper", f.upper)):
            for i, v in enumerate(np.asarray(arr, dtype=float).reshape(-1).tolist()):
                if v != 0.0 and (name == "eq" or v > 0.0):
                    parts.append((-abs(v), (name, i, 1 if v > 0.0 or name != "eq" else -1)))
        keys = [k for _, k in sorted(parts)]
    elif r.basis is not None:
        rows = r.basis.get("row_status", [])
        for i, st in enumerate(rows):
            if st != "basic":
                keys.append(("eq", i, 1) if i < problem.m_eq else ("ub", i - problem.m_eq, 1))
        for j, st in enumerate(r.basis.get("col_status", [])):
            if st in ("lower", "upper"):
                keys.append((st, j, 1))
    return keys


def decide_feasibility(problem: LPProblem, hint: Sequence[ColumnKey] = (),
                       max_pivots: int = MAX_PIVOTS) -> SimplexOutcome | None:
    """Decide exactly whether ``problem`` (no objective) is feasible (see the module doc).

    Parameters
    ----------
    problem : LPProblem
        Float (taken at its binary values) or exact; ``c`` must be None.
    hint : sequence of ColumnKey
        Columns to start from (:func:`hint_from_result`); unknown keys are ignored.
    max_pivots : int

    Returns
    -------
    SimplexOutcome or None
        None when the pivot limit is reached.  The answer is NOT checked here.
    """
    if problem.c is not None:
        raise ValueError("decide_feasibility takes feasibility problems (c = None)")
    sys = exact_system(problem)
    n = sys.n
    w = n + 1
    keys, cols = _columns(sys)
    m = len(cols)
    pos = {k: i for i, k in enumerate(keys)}
    # the whole matrix [M | artificials] column by column, artificial k = s_k e_k
    sgn = [1] * n + [-1]
    art = [[(sgn[k] if t == k else 0) for t in range(w)] for k in range(w)]
    allc = cols + art
    cost = [0] * m + [1] * w
    norms = [2.0 ** min(max(map(abs, c)).bit_length(), 1000) for c in cols]   # column sizes
    Mz = flint.fmpz_mat(w, m, [cols[i][t] for t in range(w) for i in range(m)])
    basis = list(range(m, m + w))
    d = flint.fmpz(1)                       # the artificial basis diag(s): B^-1 = diag(s)
    N = flint.fmpz_mat(w, w, [(sgn[i] if i == j else 0) for i in range(w) for j in range(w)])
    warm = False
    hinted = [pos[k] for k in dict.fromkeys(hint) if k in pos]
    if hinted:
        got = _warm_basis(hinted, allc, w, m)
        if got is not None:
            basis, N, d = got
            warm = True
    # B^-1 = N / d with N = adj(B), d = det(B) (integers); a pivot updates both exactly
    # (Bareiss: the new adjugate's rows are (g_l·N_i − g_i·N_l) / d, the new det is g_l)
    pivots = 0
    while True:
        sd = 1 if d > 0 else -1
        cB = flint.fmpz_mat(1, w, [cost[b] for b in basis])
        cBN = cB * N                                  # π = cBN / d
        piM = (cBN * Mz).entries()                    # π·M_j = piM_j / d
        inb = set(basis)
        # reduced costs −π·M_j < 0 of the y columns (an artificial that left never returns:
        # the verdicts below need only the y columns' reduced costs)
        neg = [j for j, v in enumerate(piM) if v * sd > 0 and j not in inb]
        if not neg:
            break
        if pivots >= max_pivots:
            return None
        enter = min(neg)                    # Bland's rule ...
        if pivots < DANTZIG_PIVOTS:         # ... after the most negative scaled reduced cost
            vals = [int(piM[j]) * sd for j in neg]
            sh = max(v.bit_length() for v in vals) - 60
            enter = max(zip(neg, vals, strict=True),
                        key=lambda t: (t[1] >> sh if sh > 0 else t[1]) / norms[t[0]])[0]
        g = N * flint.fmpz_mat(w, 1, allc[enter])     # B^-1 M_q = g / d
        leave = -1
        best: Fraction | None = None
        for i in range(w):
            gi = int(g[i, 0])
            if gi * sd > 0:                           # a positive direction entry
                ratio = Fraction(-int(N[i, n]), gi)   # z_i / (B^-1 M_q)_i
                if best is None or ratio < best or (ratio == best and basis[i] < basis[leave]):
                    best, leave = ratio, i
        if leave < 0:                                 # phase 1 is bounded below by 0
            return None
        gl = g[leave, 0]
        row_l = [N[leave, j] for j in range(w)]
        N = (N * gl - g * flint.fmpz_mat(1, w, row_l)) / d
        for j in range(w):
            N[leave, j] = row_l[j]
        d = gl
        basis[leave] = enter
        pivots += 1
    zB = [Fraction(-int(N[i, n]), int(d)) for i in range(w)]       # B^-1 r
    value = sum((zB[i] for i, b in enumerate(basis) if cost[b]), Fraction(0))
    if value == 0:
        return SimplexOutcome(LPStatus.INFEASIBLE, None,
                              _farkas_of(sys, keys, basis, zB, m), pivots, warm)
    wv = int(cBN[0, n])                               # π_n = wv / d must be < 0
    if not wv * (1 if d > 0 else -1) < 0:
        return None
    x = [Fraction(int(cBN[0, j]), -wv) for j in range(n)]
    return SimplexOutcome(LPStatus.FEASIBLE, x, None, pivots, warm)


def _warm_basis(hinted: list[int], allc: list[list[int]], w: int, m: int
                ) -> tuple[list[int], Any, Any] | None:
    """A feasible basis of (F) from the hinted columns, completed with artificials (the
    hinted columns first, in order, then ``e_n``, ``e_0``, …), with its adjugate and
    determinant ``(basis, N, d)``; None when it is not a feasible basis (``B⁻¹r`` has a
    negative entry)."""
    piv: list[int] = [*hinted[: w - 1], m + w - 1]      # a vertex's n rows and e_n
    if len(hinted) != w - 1 or flint.fmpz_mat(
            w, w, [allc[b][t] for t in range(w) for b in piv]).det() == 0:
        order = [*hinted[: 2 * w], m + w - 1, *range(m, m + w - 1)]
        A = flint.fmpz_mat(w, len(order), [allc[c][t] for t in range(w) for c in order])
        R, _, rank = A.rref()
        if rank < w:
            return None
        piv = []
        row = 0
        for c in range(len(order)):
            if row < w and R[row, c] != 0:
                piv.append(order[c])
                row += 1
        if len(piv) != w:
            return None
    B = [[allc[b][t] for b in piv] for t in range(w)]
    aug = flint.fmpz_mat(w, 2 * w, [v for t in range(w)
                                    for v in (*B[t], *(int(t == k) for k in range(w)))])
    R2, den, rank2 = aug.rref()             # R2 / den = [I | B^-1]
    if rank2 < w:
        return None
    d = flint.fmpz_mat(w, w, [v for row_ in B for v in row_]).det()
    N = flint.fmpz_mat(w, w, [R2[i, w + j] for i in range(w) for j in range(w)]) * d / den
    sd = 1 if d > 0 else -1
    if any(N[i, w - 1] * sd > 0 for i in range(w)):   # B^-1 r = −N[:, n] / d must be >= 0
        return None
    return piv, N, d


def _farkas_of(sys: ExactSystem, keys: list[ColumnKey], basis: list[int], zB: list[Fraction],
               m: int) -> Farkas:
    """The basic ``y`` of (F) as a Farkas vector in the canonical parts."""
    eq = [Fraction(0)] * sys.m_eq
    ub = [Fraction(0)] * sys.m_ub
    lower = [Fraction(0)] * sys.n
    upper = [Fraction(0)] * sys.n
    parts = {"eq": eq, "ub": ub, "lower": lower, "upper": upper}
    for i, b in enumerate(basis):
        if b < m:
            part, k, s = keys[b]
            parts[part][k] += s * zB[i]

    def arr(v: list[Fraction]) -> np.ndarray:
        out = np.empty(len(v), dtype=object)
        out[:] = v
        return out

    return Farkas(arr(eq), arr(ub), arr(lower), arr(upper), exact=True)
