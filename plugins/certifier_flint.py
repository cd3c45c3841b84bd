"""Certifier ``"flint"``: certified mode (DESIGN §9, issue 2 deliverable 6).

Solve in float, then prove the verdict in exact arithmetic; the verdict returned is never a
float verdict.  A candidate point is proved by :func:`fmkernel.fastcheck.prove_point`: rows
whose float slack exceeds a rigorous bound on its rounding error (Higham, *Accuracy and
Stability of Numerical Algorithms*, §3.1) are proved by that float computation, every other
row, every equality and every bound tie exactly in integers.  A Farkas candidate is completed
and proved in integers over its support rows by :func:`fmkernel.fastcheck.farkas_from_rows`.

Feasible (float), tried in order:

0. **Farkas from basis (float λ)**: when the float point violates a row or bound by more than
   rounding, the float solver accepted a point infeasible by less than its tolerance; ``a_r``
   written in the active rows by a float solve gives ``y = e_r − λ``, rounded, completed and
   proved exactly;
1. **witness from float point**: the float point at its exact binary value (only tried when
   its float slacks are all >= 0 and it has no equality rows to break);
2. **witness from float point (moved inside)**: the float solution is a vertex, so rounding
   breaks its active rows half of the time.  From the basis we take the direction ``d`` that
   keeps the equalities and leaves every active row ``i`` with slope ``−|a_i|₁`` and every
   active bound with slope −1 (one small float solve), step ``x + ε d`` half-way to the
   nearest blocking row or bound (skipped at degenerate vertices), round to a binary grid,
   and, if there are equality rows, re-solve them exactly for ``m_eq`` well-chosen
   coordinates (pivot columns of ``A_eq``) with the others fixed (an ``m_eq × m_eq`` exact
   solve);
3. **witness from basis**: fix the active set (nonbasic columns at their bound, nonbasic rows
   at their right-hand side, all equalities), solve that square system for the basic columns
   exactly with python-flint (``fmpz_mat.solve``; ``rref`` when it is rank deficient);
4. **Farkas from basis**: when the exact basic solution violates a row ``r``, ``a_r`` written
   in the active rows (an exact transposed solve) gives row multipliers that are turned into a
   Farkas vector as below;
5. **exact simplex from the float basis**: :func:`fmkernel.exact_simplex.decide_feasibility`,
   a phase-1 simplex in exact integers on the problem's Farkas system, started from the
   float basis's active rows (or the float ray's support); its witness or Farkas vector is
   checked by :mod:`fmkernel.exactcheck`;
6. **fallback cdd-gmp**: the exact cddlib solver, its answer checked by
   :mod:`fmkernel.exactcheck` (when the simplex hits its pivot limit, or there is no float
   answer to start from).

Infeasible (float): **Farkas from dual ray**.  ``y_eq``, ``y_ub`` (negatives clipped to 0) of
the float Farkas vector are rounded to a binary grid, ``r = y_eq A_eq + y_ub A_ub`` is
computed exactly over the support rows and absorbed into the bound multipliers
(``y_lower = max(r, 0)``, ``y_upper = max(−r, 0)``, which needs a finite bound wherever
``r_j ≠ 0``), so the column identity holds by construction and only ``y·b < 0`` can fail; a
second try snaps the scaled ray to simple fractions (float noise on columns without bounds);
if both fail: the exact simplex started from the ray's support, then fallback cdd-gmp.

Problems with an objective are solved by cdd-gmp directly (optimality is not certified from a
float basis here) and its point is checked exactly.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import flint
import numpy as np
from scipy.linalg import lapack

from fmkernel.errors import FmkernelError
from fmkernel.exactcheck import check_farkas, check_witness, dyadic_integers
from fmkernel.fastcheck import (
    bound_integers,
    exact_rows,
    farkas_from_rows,
    float_system,
    prove_point,
)
from fmkernel.hookspecs import hookimpl
from fmkernel.lp import Farkas, LPProblem, LPResult, LPStatus
from fmkernel.numbers import fmpq_to_fraction, parse_exact

__all__ = [
    "FALLBACK_BACKEND",
    "PATH_BASIS",
    "PATH_CDD",
    "PATH_FARKAS",
    "PATH_FARKAS_BASIS",
    "PATH_FLOAT",
    "PATH_INSIDE",
    "PATH_SIMPLEX",
    "FlintCertifier",
    "certify",
    "certify_float_result",
    "certify_many",
    "farkas_from_basis",
    "farkas_from_float",
    "farkas_from_float_basis",
    "fmkernel_register_certifiers",
    "witness_from_basis",
    "witness_moved_inside",
]

FALLBACK_BACKEND = "cdd-gmp"
PATH_FLOAT = "witness from float point"
PATH_INSIDE = "witness from float point (moved inside)"
PATH_BASIS = "witness from basis"
PATH_FARKAS = "Farkas from dual ray"
PATH_FARKAS_BASIS = "Farkas from basis"
PATH_SIMPLEX = "exact simplex from the float basis"
PATH_CDD = "fallback cdd-gmp"


Point = tuple[list[int], int]
"""An exact point ``x = num / den`` as ``(num, den)``: n integers and a positive integer."""

IntFarkas = tuple[list[int], int]
"""An exact Farkas vector as integer numerators ``[eq, ub, lower, upper]`` over one ``t > 0``."""


def _fractions(pt: Point) -> list[Fraction]:
    num, den = pt
    return [Fraction(v, den) if v else _ZERO for v in num]


_ZERO = Fraction(0)


def _active(p: LPProblem, result: LPResult) -> tuple[list[int], list[int]]:
    """Basic columns ``B`` and active rows ``R`` (all equality rows, then the nonbasic
    ``A_ub`` rows, as stacked row indices) of a float basis."""
    assert result.basis is not None
    col = result.basis["col_status"]
    row = result.basis["row_status"]
    B = [j for j, c in enumerate(col) if c == "basic"]
    R = [*range(p.m_eq), *(i for i in range(p.m_eq, p.m_eq + p.m_ub) if row[i] != "basic")]
    return B, R


def _scaled_columns(G: list[list[int]], B: list[int]) -> tuple[list[list[int]], list[int]]:
    """The ``B`` columns of the integer rows ``G``, each row divided by its gcd ``g_i``
    (smaller integers make the exact solve faster); returns the rows and the ``g_i``."""
    out = []
    gs = []
    for r in G:
        sub = [r[j] for j in B]
        g = math.gcd(*sub) or 1
        gs.append(g)
        out.append(sub if g == 1 else [v // g for v in sub])
    return out, gs


def _qvector(z: Any) -> tuple[list[int], int]:
    """Numerators over one common denominator of a column ``fmpq_mat``."""
    zs = z.entries()
    qs = [int(c.q) for c in zs]
    q = math.lcm(*qs)
    return [int(c.p) * (q // qc) for c, qc in zip(zs, qs, strict=True)], q


# --------------------------------------------------------------------------------------------
# Feasible: exact witnesses
# --------------------------------------------------------------------------------------------
def _float_point(p: LPProblem, x: np.ndarray) -> Point | None:
    """Candidate 1: the float point itself, if it has no equalities and looks feasible."""
    if p.m_eq:
        return None
    fs = float_system(p)
    if p.m_ub and not np.all(fs.A_ub @ x <= fs.b_ub):
        return None
    if not (np.all(x >= fs.lo) and np.all(x <= fs.hi)):
        return None
    return dyadic_integers(x)


_GEQP3 = lapack.get_lapack_funcs("geqp3", (np.zeros((1, 1)),))
_GESV = lapack.get_lapack_funcs("gesv", (np.zeros((1, 1)),))


def _pivot_columns(A_eq: np.ndarray) -> list[int] | None:
    """``m_eq`` well-conditioned columns of ``A_eq`` (float QR with column pivoting, LAPACK
    ``geqp3``), or None if ``A_eq`` looks rank deficient."""
    k = A_eq.shape[0]
    if A_eq.shape[1] < k:
        return None
    qr, jpvt, _, _, info = _GEQP3(np.array(A_eq, dtype=float, order="F"))
    diag = np.abs(np.diagonal(qr)[:k])
    if info != 0 or not diag[-1] > 1e-10 * diag[0]:
        return None
    return [int(j) - 1 for j in jpvt[:k]]


def _grid_point(x: np.ndarray) -> Point:
    """``x`` rounded to the grid ``2^-K`` with ``max |x| · 2^K < 2^48`` (a relative move of at
    most ``2^-49``; small integers keep the exact work cheap), as ``(num, 2^K)``."""
    top = float(np.abs(x).max(initial=0.0))
    K = 48 - math.frexp(top)[1] if top > 0.0 else 0
    if not 0 <= K <= 1000:
        return dyadic_integers(x)
    return np.rint(x * 2.0**K).astype(np.int64).tolist(), 1 << K


def _solve_eq_exactly(p: LPProblem, x: np.ndarray) -> Point | None:
    """Keep ``x`` (float, rounded by :func:`_grid_point`) but re-solve the equality rows
    exactly for ``m_eq`` coordinates.

    The coordinates ``J`` are pivot columns of ``A_eq``; the others stay at their grid values
    and ``G_eq[:, J] x_J = −(G_eq[:, ~J] x_~J + G_eq[:, n])`` is solved exactly
    (``m_eq × m_eq``; ``G_eq`` the exact integer equality rows).
    """
    num, den = _grid_point(x)
    k = p.m_eq
    if not k:
        return num, den
    if k == 1:                                  # one row: solve for its largest coefficient
        row, _ = exact_rows(p, [0])
        r = row[0]
        j = max(range(p.n), key=lambda c: abs(r[c]))
        g = r[j]
        if g == 0:
            return None
        v = [*num, den]
        v[j] = 0
        rhs = -sum(map(operator.mul, r, v))     # = g · den · x_j
        out = [u * abs(g) for u in num]
        out[j] = rhs if g > 0 else -rhs
        return out, den * abs(g)
    J = _pivot_columns(float_system(p).A_eq)
    if J is None:
        return None
    rows, _ = exact_rows(p, range(k))
    v = [*num, den]
    for j in J:
        v[j] = 0
    rhs = [-sum(map(operator.mul, r, v)) for r in rows]            # = den·(G_eq rhs)
    try:
        z = flint.fmpz_mat(k, k, [r[j] for r in rows for j in J]).solve(
            flint.fmpz_mat(k, 1, rhs))                                # = den · x_J
    except ZeroDivisionError:
        return None
    zn, q = _qvector(z)
    out = [v_ * q for v_ in num]
    for t, j in enumerate(J):
        out[j] = zn[t]
    return out, den * q


def witness_moved_inside(p: LPProblem, result: LPResult,
                         s_ub: np.ndarray | None = None) -> Point | None:
    """Candidate 2: step from the float vertex into the interior, then fix the equalities.

    Parameters
    ----------
    p : LPProblem
    result : LPResult
        A float FEASIBLE result with ``witness`` (n,) and ``basis``
        (``{"col_status": n strings, "row_status": m_eq + m_ub strings}``).
    s_ub : ndarray, shape (m_ub,), optional
        The float slacks ``b_ub − A_ub x`` at the float point, if already computed.

    Returns
    -------
    (num, den) or None
        A candidate point ``num / den`` (not yet checked), or None when no inward direction
        was found.
    """
    if result.basis is None or result.witness is None:
        return None
    x = np.asarray(result.witness, dtype=float)
    xl = x.tolist()
    fs = float_system(p)
    lo_l, hi_l = fs.lo_list, fs.hi_list
    m_eq = p.m_eq
    col = result.basis["col_status"]
    row = result.basis["row_status"]
    B: list[int] = []
    dl = [0.0] * p.n
    for j, c in enumerate(col):                 # off the active bounds, into the box
        if c == "basic":
            B.append(j)
        elif hi_l[j] > lo_l[j]:
            dl[j] = 1.0 if xl[j] - lo_l[j] <= hi_l[j] - xl[j] else -1.0
    R_ub = [i for i in range(p.m_ub) if row[m_eq + i] != "basic"]
    tol = 1e-9 * (1.0 + max(map(abs, xl)))
    if p.m_ub:
        if s_ub is None:
            s_ub = fs.b_ub - fs.A_ub @ x
        if int(np.count_nonzero(s_ub <= tol * (1.0 + fs.abs_b_ub))) > len(R_ub):
            return None                         # degenerate vertex: leave it to the basis path
    d = np.array(dl)
    if B:
        AR = fs.A_ub[R_ub] if not m_eq else np.concatenate((fs.A_eq, fs.A_ub[R_ub]))
        l1 = fs.l1_ub
        t = [0.0] * m_eq + [-l1[i] for i in R_ub]   # slope −|a_i|₁ for active rows, 0 for eqs
        M = AR[:, B]
        rhs = np.array(t) - AR @ d
        if M.shape[0] == M.shape[1]:
            _, _, dB, info = _GESV(M, rhs)
            if info != 0:
                return None
        else:
            dB = np.linalg.lstsq(M, rhs, rcond=None)[0]
        d[B] = dB
    eps = 1.0
    if s_ub is not None and p.m_ub:             # rows: slack s_i, rate of change −(a_i·d)
        rate = fs.A_ub @ d
        grow = rate > 0
        if grow.any():
            eps = min(eps, float((s_ub[grow] / rate[grow]).min()))
        if not float(s_ub.min()) >= -tol * (1.0 + float(fs.abs_b_ub.max())):
            return None
    for xj, dj, lj, hj in zip(xl, d.tolist(), lo_l, hi_l, strict=True):   # bounds
        if dj > 0:
            eps = min(eps, (hj - xj) / dj)
        elif dj < 0:
            eps = min(eps, (lj - xj) / dj)
    if not eps > 1e-4 * tol:
        return None                             # a degenerate active row would be crossed
    return _solve_eq_exactly(p, x + (0.5 * eps) * d)   # half-way to the first block


def _nonbasic_values(p: LPProblem, result: LPResult) -> tuple[list[int], int]:
    """Exact values ``v / Db`` of the nonbasic columns (0 on the basic ones): at their bound
    ("lower"/"upper"; "zero" → 0; "nonbasic" → the finite bound nearest the float value)."""
    assert result.basis is not None
    L, H, Db = bound_integers(p)
    x = None if result.witness is None else np.asarray(result.witness, dtype=float)
    out = [0] * p.n
    for j, c in enumerate(result.basis["col_status"]):
        if c == "basic" or c == "zero":
            continue
        lo, hi = L[j], H[j]
        if c == "lower" and lo is not None:
            out[j] = lo
        elif c == "upper" and hi is not None:
            out[j] = hi
        else:
            near = [v for v in (lo, hi) if v is not None]
            xj = 0.0 if x is None else float(x[j])
            out[j] = min(near, key=lambda v: abs(v / Db - xj)) if near else 0
    return out, Db


def _particular_solution(M: Any, rhs: Any) -> list[Fraction] | None:
    """A solution of ``M z = rhs`` (fmpz matrices), free variables 0, or None if none."""
    k = M.ncols()
    aug = flint.fmpq_mat(M.nrows(), k + 1,
                         [v for i in range(M.nrows())
                          for v in [*(M[i, j] for j in range(k)), rhs[i, 0]]])
    R, _rank = aug.rref()
    z = [Fraction(0)] * k
    for i in range(R.nrows()):
        lead = next((j for j in range(k + 1) if R[i, j] != 0), None)
        if lead is None:
            continue
        if lead == k:
            return None                         # 0 = nonzero: the active set is inconsistent
        z[lead] = fmpq_to_fraction(R[i, k])
    return z


def witness_from_basis(p: LPProblem, result: LPResult) -> Point | None:
    """Candidate 3: the exact basic solution of the float basis (not yet checked).

    Nonbasic columns sit at their bound ("lower"/"upper"; "zero" → 0; "nonbasic" → the
    finite bound nearest the float value), nonbasic rows hold with equality (all equality rows
    do), and the square system ``G_R[:, B] x_B = −(G_R[:, N] x_N + G_R[:, n])`` over the basic
    columns ``B`` is solved exactly (``fmpz_mat.solve`` on the rows divided by their gcds;
    ``rref`` when it is singular or not square).  Only the active rows are made exact.
    """
    if result.basis is None:
        return None
    B, R = _active(p, result)
    xN, Db = _nonbasic_values(p, result)
    if not B:
        return xN, Db
    if not R:
        return None
    G, _ = exact_rows(p, R)
    n = p.n
    v = [*xN, Db]
    rhs_raw = [-sum(map(operator.mul, r, v)) for r in G]      # = G_R[:, B] (Db·x_B)
    M, gs = _scaled_columns(G, B)
    Lg = math.lcm(*gs)
    rhs = [r * (Lg // g) for r, g in zip(rhs_raw, gs, strict=True)]  # M z = rhs, z = Lg·Db·x_B
    k = len(B)
    MB = flint.fmpz_mat(len(R), k, [a for row in M for a in row])
    RH = flint.fmpz_mat(len(R), 1, rhs)
    zn: list[int] | None = None
    q = 1
    if len(R) == k:
        try:
            zn, q = _qvector(MB.solve(RH))
        except ZeroDivisionError:
            zn = None
    if zn is None:
        fr = _particular_solution(MB, RH)
        if fr is None:
            return None
        q = math.lcm(*(f.denominator for f in fr))
        zn = [f.numerator * (q // f.denominator) for f in fr]
    scale = q * Lg
    num = [u * scale for u in xN]
    for t, j in enumerate(B):
        num[j] = zn[t]
    del n
    den = Db * scale
    g = math.gcd(den, *num)                   # smaller integers for the checks that follow
    return ([v // g for v in num], den // g) if g > 1 else (num, den)


# --------------------------------------------------------------------------------------------
# Infeasible: exact Farkas vector from the float one
# --------------------------------------------------------------------------------------------
def farkas_from_float(p: LPProblem, farkas: Farkas, *,
                      snap: int | None = None) -> IntFarkas | None:
    """Round a float Farkas vector to an exact one ``(num, t)``, proved, or None.

    ``y_eq`` and ``max(y_ub, 0)`` are rounded to the grid ``2^-K`` with ``max |y| · 2^K <
    2^48`` (a relative change of at most ``2^-49`` of the largest multiplier; or, with ``snap``,
    scaled to ``max |y| = 1`` and rounded to the nearest fractions with denominators at most
    ``snap``, which removes float noise when the true multipliers are simple rationals); the
    column combination ``r = y_eq A_eq + y_ub A_ub`` is computed exactly over the support rows
    and absorbed into ``y_lower = max(r, 0)``, ``y_upper = max(−r, 0)``
    (:func:`fmkernel.fastcheck.farkas_from_rows`, which also checks ``y·b < 0`` exactly).
    Returns None when some ``r_j ≠ 0`` has no finite bound on the side that would absorb it,
    or when ``y·b < 0`` fails.
    """
    y = np.concatenate([np.asarray(farkas.eq, dtype=float).reshape(p.m_eq),
                        np.maximum(np.asarray(farkas.ub, dtype=float).reshape(p.m_ub), 0.0)])
    if y.size == 0 or not np.all(np.isfinite(y)) or not np.any(y):
        return None
    if snap is not None:
        top = float(np.abs(y).max())
        fr = [Fraction(v / top).limit_denominator(snap) for v in y.tolist()]
        num, scale = _fraction_ints(fr)
    else:
        num, scale = _grid_point(y)                        # y rounded to 2^-49 of max |y|
    got, t, _ = farkas_from_rows(p, num, scale)
    return None if got is None else (got, t)


def _fraction_ints(values: list[Fraction]) -> tuple[list[int], int]:
    den = math.lcm(*(v.denominator for v in values))
    return [v.numerator * (den // v.denominator) for v in values], den


def _farkas(p: LPProblem, cand: IntFarkas) -> Farkas:
    """The :class:`~fmkernel.lp.Farkas` (Fraction arrays) of an integer candidate."""
    num, t = cand
    q = [Fraction(v, t) if v else _ZERO for v in num]
    k = p.m_eq + p.m_ub
    return Farkas(eq=_vec(q[:p.m_eq]), ub=_vec(q[p.m_eq:k]), lower=_vec(q[k:k + p.n]),
                  upper=_vec(q[k + p.n:]), exact=True)


def farkas_from_basis(p: LPProblem, result: LPResult, failed: str) -> IntFarkas | None:
    """Farkas vector (proved) when the exact basic solution violates the row ``failed``.

    The float solver accepted a point that is infeasible by less than its tolerance.  At the
    basis (active rows ``R``, basic columns ``B``) write the violated row ``a_r`` as a
    combination of the active rows on the basic columns, ``G_R[:, B]ᵀ λ = a_r[B]`` (exact
    solve); then ``y = e_r − λ`` (negative inequality multipliers clipped to 0) combines to
    zero on ``B``, the remaining columns are absorbed into bound multipliers as in
    :func:`farkas_from_float`, and ``y·b = b_r − a_r·x_B < 0`` when the signs are right.

    Parameters
    ----------
    failed : str
        ``"ub[i]"``, ``"lower[j]"`` or ``"upper[j]"`` from
        :func:`fmkernel.fastcheck.prove_point`.
    """
    if result.basis is None or not failed.endswith("]"):
        return None
    B, R = _active(p, result)
    if not B or len(R) != len(B):
        return None
    kind, idx = failed[:-1].split("[")
    k = int(idx)
    m = p.m_eq + p.m_ub
    if kind == "ub":
        G, D = exact_rows(p, [*R, p.m_eq + k])
        a = G.pop()
        start_row = p.m_eq + k
    elif kind in ("lower", "upper"):
        G, D = exact_rows(p, R)
        a = [0] * (p.n + 1)
        a[k] = -D if kind == "lower" else D
        start_row = -1
    else:
        return None
    M, gs = _scaled_columns(G, B)                               # M_i = G_R,i[B] / g_i
    MT = flint.fmpz_mat(len(B), len(R), [M[i][t] for t in range(len(B)) for i in range(len(R))])
    try:
        lam, q = _qvector(MT.solve(flint.fmpz_mat(len(B), 1, [a[j] for j in B])))
    except ZeroDivisionError:
        return None
    # Σ λ'_i M_i = a[B]  ⇒  multipliers λ'_i / g_i on the rows G_R,i; bring to one denominator
    Lg = math.lcm(*gs)
    num = [0] * m
    if start_row >= 0:
        num[start_row] = q * Lg
    for t, i in enumerate(R):
        num[i] -= lam[t] * (Lg // gs[t])
    for i in range(p.m_eq, m):
        num[i] = max(num[i], 0)
    got, tt, _ = farkas_from_rows(p, num, q * Lg)
    return None if got is None else (got, tt)


def _violated_row(p: LPProblem, x: np.ndarray, s_ub: np.ndarray) -> str | None:
    """The row or bound most violated by the float point (a cue, not a proof), or None.

    HiGHS accepts points that violate rows by up to its feasibility tolerance (1e-7); a row
    violated by more than rounding suggests that the problem is infeasible by a hair, so a
    Farkas vector from the basis is tried first (and proved exactly)."""
    fs = float_system(p)
    for j, (xj, lj, hj) in enumerate(zip(x.tolist(), fs.lo_list, fs.hi_list, strict=True)):
        if xj < lj:
            return f"lower[{j}]"
        if xj > hj:
            return f"upper[{j}]"
    if not p.m_ub:
        return None
    i = int(np.argmin(s_ub))
    if s_ub[i] < -1e-13 * (1.0 + fs.abs_b_ub[i]):
        return f"ub[{i}]"
    return None


def farkas_from_float_basis(p: LPProblem, result: LPResult, failed: str) -> IntFarkas | None:
    """:func:`farkas_from_basis` with ``λ`` from a float solve (LAPACK ``gesv``).

    ``y = e_r − λ`` is rounded to its binary values and completed and proved exactly by
    :func:`fmkernel.fastcheck.farkas_from_rows`; the float noise in ``λ`` only leaves tiny
    column residuals, which the bound multipliers absorb.  Returns None when that proof
    fails (then the exact :func:`farkas_from_basis` is the next try)."""
    if result.basis is None or not failed.endswith("]"):
        return None
    B, R = _active(p, result)
    if not B or len(R) != len(B):
        return None
    kind, idx = failed[:-1].split("[")
    k = int(idx)
    fs = float_system(p)
    m_eq = p.m_eq
    AR = np.concatenate((fs.A_eq, fs.A_ub[[i - m_eq for i in R[m_eq:]]]))
    MT = np.array(AR[:, B].T, order="C")
    if kind == "ub":
        a = fs.A_ub[k, B]
    else:
        a = np.zeros(len(B))
        if k in B:
            a[B.index(k)] = -1.0 if kind == "lower" else 1.0
    _, _, lam, info = _GESV(MT, np.array(a, dtype=float))
    if info != 0 or not np.all(np.isfinite(lam)):
        return None
    y = np.zeros(m_eq + p.m_ub)
    y[R] = -lam
    if kind == "ub":
        y[m_eq + k] += 1.0
    np.maximum(y[m_eq:], 0.0, out=y[m_eq:])
    if not np.any(y):
        return None
    num, den = _grid_point(y)
    got, t, _ = farkas_from_rows(p, num, den)
    return None if got is None else (got, t)


# --------------------------------------------------------------------------------------------
# certify
# --------------------------------------------------------------------------------------------
def _vec(values: list[Fraction]) -> np.ndarray:
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _exact_farkas(f: Farkas) -> Farkas:
    """The same multipliers as Fraction object arrays (``exact=True``)."""
    def ex(part: Any) -> np.ndarray:
        return _vec([parse_exact(v) for v in part])

    return Farkas(ex(f.eq), ex(f.ub), ex(f.lower), ex(f.upper), exact=True)


def _certified(status: LPStatus, name: str, native: str, path: str, *,
               witness: list[Fraction] | None = None, farkas: Farkas | None = None,
               p: LPProblem | None = None) -> LPResult:
    objective = None
    c = None if p is None else p.exact_view.c
    if witness is not None and c is not None:
        objective = sum((parse_exact(cj) * w for cj, w in zip(c, witness, strict=True)),
                        Fraction(0))
    return LPResult(status, witness=None if witness is None else _vec(witness), farkas=farkas,
                    backend=f"certified({name})", exact=True, certified=True,
                    native_status=native, objective=objective, message=path)


def _fallback(p: LPProblem, name: str, native: str, why: str,
              float_result: LPResult | None = None) -> LPResult:
    """Decide ``p`` exactly and check the answer: the exact simplex started from
    ``float_result``'s basis or ray (feasibility problems with a float answer), else, or when
    that gives no checked answer, cdd-gmp."""
    from fmkernel.registry import get_registry

    def error(msg: str) -> LPResult:
        return LPResult(LPStatus.ERROR, backend=f"certified({name})", exact=False,
                        certified=False, native_status=native, message=msg)

    if p.c is None and float_result is not None:
        from fmkernel.exact_simplex import decide_feasibility, hint_from_result

        hint = hint_from_result(p, float_result)
        out = decide_feasibility(p, hint) if hint else None
        if out is not None:
            spath = f"{PATH_SIMPLEX} ({why}; {out.pivots} pivots)"
            if out.witness is not None and check_witness(p, out.witness).ok:
                return _certified(LPStatus.FEASIBLE, name, native, spath, witness=out.witness,
                                  p=p)
            if out.farkas is not None and check_farkas(p, out.farkas).ok:
                return _certified(LPStatus.INFEASIBLE, name, native, spath, farkas=out.farkas)

    try:
        be = get_registry().lp_backend(FALLBACK_BACKEND)
    except FmkernelError as exc:
        return error(f"{why}; the exact fallback is not usable: {exc}")
    r = be.solve(p)
    path = f"{PATH_CDD} ({why})"
    if r.status.has_point and r.witness is not None:
        x = [parse_exact(v) for v in r.witness]
        chk = check_witness(p, x)
        if chk.ok:
            status = LPStatus.FEASIBLE if p.c is None else r.status
            return _certified(status, name, native, path, witness=x, p=p)
        return error(f"{why}; cdd-gmp's point fails the exact check: {chk.reason}")
    if r.status is LPStatus.INFEASIBLE:
        if r.farkas is None:
            return error(f"{why}; cdd-gmp says infeasible but gave no Farkas vector")
        chk = check_farkas(p, r.farkas)
        if chk.ok:
            f = r.farkas
            return _certified(LPStatus.INFEASIBLE, name, native, path, farkas=_exact_farkas(f))
        return error(f"{why}; cdd-gmp's Farkas vector fails the exact check: {chk.reason}")
    return error(f"{why}; cdd-gmp: {r.status.value} {r.message}".rstrip())


def certify(problem: LPProblem, backend: str | None = None) -> LPResult:
    """Certified mode: a float solve whose verdict is then proved in exact arithmetic.

    Parameters
    ----------
    problem : LPProblem
        Float or exact; the exact problem is the exact value of its data.
    backend : str, optional
        The float backend (default ``"highs"``).

    Returns
    -------
    LPResult
        FEASIBLE with an exact witness (object array of Fractions, shape (n,)) or INFEASIBLE
        with an exact :class:`~fmkernel.lp.Farkas` vector, both proved exactly
        (:mod:`fmkernel.fastcheck`; the fallback's by :mod:`fmkernel.exactcheck`);
        ``exact = certified = True``, ``backend =
        "certified(<float backend>)"`` and ``message`` names the path that certified it.
        ERROR (``certified = False``) only if even the exact fallback could not decide.

    Raises
    ------
    BackendUnavailableError
        If the float backend is unknown or not usable here.
    """
    from fmkernel.registry import get_registry

    name = backend or "highs"
    be = get_registry().lp_backend(name)
    if problem.c is not None:
        return _fallback(problem, name, "", "objective given: optimum from the exact solver")
    return certify_float_result(problem, be.solve(problem), name, exact_backend=be.exact)


def certify_many(problems: Sequence[LPProblem], backend: str | None = None) -> list[LPResult]:
    """Certified mode for a batch: every float solve first, then every exact proof.

    The verdicts are exactly those of :func:`certify` on each problem (the same float solve,
    the same proof paths); only the order of the work differs.  Solving the whole batch in
    one loop keeps the float solver's code and data hot in the caches, which makes a tiny LP's
    solve about 40% cheaper than when exact checking runs between two solves.

    Parameters
    ----------
    problems : sequence of LPProblem
    backend : str, optional
        The float backend (default ``"highs"``); its ``solve_many`` is used when it has one.

    Returns
    -------
    list of LPResult
        One certified result per problem, in order (see :func:`certify`).
    """
    from fmkernel.registry import get_registry

    name = backend or "highs"
    be = get_registry().lp_backend(name)
    todo = [p for p in problems if p.c is None]
    solve_many = getattr(be, "solve_many", None)
    floats = iter(solve_many(todo) if solve_many is not None else [be.solve(p) for p in todo])
    return [
        _fallback(p, name, "", "objective given: optimum from the exact solver")
        if p.c is not None
        else certify_float_result(p, next(floats), name, exact_backend=be.exact)
        for p in problems
    ]


def certify_float_result(problem: LPProblem, r: LPResult, name: str, *,
                         exact_backend: bool = False) -> LPResult:
    """Prove (or refute) the verdict of a float solve ``r`` of ``problem`` exactly.

    Parameters
    ----------
    problem : LPProblem
        The problem ``r`` solved (no objective).
    r : LPResult
        The float backend's result, with its ``witness``/``basis`` or ``farkas``.
    name : str
        The backend's name (recorded in the result).
    exact_backend : bool
        True when ``r`` came from an exact backend (its numbers are taken as exact).

    Returns
    -------
    LPResult
        As :func:`certify`.
    """
    if problem.c is not None:
        return _fallback(problem, name, "", "objective given: optimum from the exact solver")
    native = r.native_status
    if r.status.has_point and r.witness is not None:
        if exact_backend:
            x = [parse_exact(v) for v in r.witness]
            if check_witness(problem, x).ok:
                return _certified(LPStatus.FEASIBLE, name, native,
                                  f"witness from exact backend {name}", witness=x)
        else:
            x_f = np.asarray(r.witness, dtype=float)
            fs = float_system(problem)
            s_ub = fs.b_ub - fs.A_ub @ x_f
            cue = _violated_row(problem, x_f, s_ub)
            if cue is not None:
                fc = farkas_from_float_basis(problem, r, cue)
                if fc is not None:
                    return _certified(LPStatus.INFEASIBLE, name, native, PATH_FARKAS_BASIS,
                                      farkas=_farkas(problem, fc))
            for path, make in ((PATH_FLOAT, lambda: _float_point(problem, x_f)),
                               (PATH_INSIDE, lambda: witness_moved_inside(problem, r, s_ub)),
                               (PATH_BASIS, lambda: witness_from_basis(problem, r))):
                cand = make()
                if cand is None:
                    continue
                chk = prove_point(problem, *cand, x_f if path == PATH_FLOAT else None)
                if chk.ok:
                    return _certified(LPStatus.FEASIBLE, name, native, path,
                                      witness=_fractions(cand))
                if path == PATH_BASIS and chk.failed:
                    # the float solver accepted a point infeasible by less than its tolerance
                    fc = farkas_from_basis(problem, r, chk.failed)
                    if fc is not None:
                        return _certified(LPStatus.INFEASIBLE, name, native, PATH_FARKAS_BASIS,
                                          farkas=_farkas(problem, fc))
        return _fallback(problem, name, native, "float point not certified", r)
    if r.status is LPStatus.INFEASIBLE and r.farkas is not None:
        if r.farkas.exact:
            f = _exact_farkas(r.farkas)
            if check_farkas(problem, f).ok:
                return _certified(LPStatus.INFEASIBLE, name, native,
                                  f"Farkas vector from exact backend {name}", farkas=f)
        else:
            for snap in (None, 10**6):
                fc = farkas_from_float(problem, r.farkas, snap=snap)
                if fc is not None:
                    return _certified(LPStatus.INFEASIBLE, name, native, PATH_FARKAS,
                                      farkas=_farkas(problem, fc))
        return _fallback(problem, name, native, "dual ray not certified", r)
    return _fallback(problem, name, native, f"float verdict {r.status.value} without proof")


class FlintCertifier:
    """The ``"flint"`` certifier (see the module docstring)."""

    name = "flint"

    def certify(self, problem: LPProblem, backend: str | None = None) -> LPResult:
        return certify(problem, backend=backend)

    def certify_many(self, problems: Sequence[LPProblem],
                     backend: str | None = None) -> list[LPResult]:
        return certify_many(problems, backend=backend)


@hookimpl
def fmkernel_register_certifiers(register: Any) -> None:
    """Register the ``"flint"`` certifier."""
    register(FlintCertifier())
