"""Certifier ``"flint"``: certified mode (DESIGN §9, issue 2 deliverable 6).

Solve in float, then prove the verdict in exact arithmetic with :mod:`fmkernel.exactcheck`;
the verdict returned is never a float verdict.

Feasible (float), tried in order, each candidate checked exactly on every row:

1. **witness from float point**: the float point at its exact binary value (only tried when
   its float slacks are all >= 0 and it has no equality rows to break);
2. **witness from float point (moved inside)**: the float solution is a vertex, so rounding
   breaks its active rows half of the time.  From the basis we take the direction ``d`` that
   keeps the equalities and leaves every active row ``i`` with slope ``−|a_i|₁`` and every
   active bound with slope −1 (one small float solve), step ``x + ε d`` half-way to the
   nearest blocking row (skipped at degenerate vertices), and, if there are equality
   rows, re-solve them exactly for ``m_eq`` well-chosen coordinates (pivot columns of
   ``A_eq``) with the others fixed at their binary values (an ``m_eq × m_eq`` exact solve);
3. **witness from basis**: fix the active set (nonbasic columns at their bound, nonbasic rows
   at their right-hand side, all equalities), solve that square system for the basic columns
   exactly with python-flint (``fmpz_mat.solve``; ``rref`` when it is rank deficient);
4. **Farkas from basis**: when the exact basic solution violates a row ``r``, the float
   solver accepted a point infeasible by less than its tolerance; ``a_r`` written in the active
   rows (an exact transposed solve) gives row multipliers that are turned into a Farkas vector
   as below;
5. **fallback cdd-gmp**: the exact cddlib solver, its answer checked exactly as well.

Infeasible (float): **Farkas from dual ray**.  ``y_eq``, ``y_ub`` (negatives clipped to 0) of
the float Farkas vector are taken at their exact binary values, ``r = y_eq A_eq + y_ub A_ub``
is computed exactly and absorbed into the bound multipliers (``y_lower = max(r, 0)``,
``y_upper = max(−r, 0)``, which needs a finite bound wherever ``r_j ≠ 0``), so the column
identity holds by construction and only ``y·b < 0`` can fail; a second try snaps the scaled ray
to simple fractions (float noise on columns without bounds); if both fail: fallback cdd-gmp.

Problems with an objective are solved by cdd-gmp directly (optimality is not certified from a
float basis here) and its point is checked exactly.
"""

from __future__ import annotations

import math
import operator
import weakref
from fractions import Fraction
from typing import Any

import flint
import numpy as np
from scipy.linalg import lapack

from fmkernel.errors import FmkernelError
from fmkernel.exactcheck import (
    ExactSystem,
    check_farkas,
    check_integer_farkas,
    check_integer_point,
    check_witness,
    dyadic_integers,
    exact_system,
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
    "FlintCertifier",
    "certify",
    "farkas_from_basis",
    "farkas_from_float",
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
PATH_CDD = "fallback cdd-gmp"


def _rows(s: ExactSystem, rows: Any = None) -> list[list[int]]:
    """Rows of ``s.G`` as lists of Python ints (all rows, or the given row indices)."""
    w = s.n + 1
    e = s.entries
    idx = range(s.m_eq + s.m_ub) if rows is None else rows
    return [e[i * w:(i + 1) * w] for i in idx]


_FLOAT: weakref.WeakKeyDictionary[LPProblem, tuple[np.ndarray, ...]] = (
    weakref.WeakKeyDictionary())

Point = tuple[list[int], int]
"""An exact point ``x = num / den`` as ``(num, den)``: n integers and a positive integer."""


def _float_arrays(p: LPProblem) -> tuple[np.ndarray, ...]:
    """``(A, b, lo, hi)`` of the float view (cached): A_eq over A_ub, bounds ±inf if absent."""
    got = _FLOAT.get(p)
    if got is None:
        f = p.float_view
        got = (np.vstack([f.A_eq, f.A_ub]), np.concatenate([f.b_eq, f.b_ub]),
               np.array([-np.inf if v is None else v for v in f.lower], dtype=float),
               np.array([np.inf if v is None else v for v in f.upper], dtype=float))
        _FLOAT[p] = got
    return got


def _fractions(pt: Point) -> list[Fraction]:
    num, den = pt
    return [Fraction(v, den) for v in num]


# --------------------------------------------------------------------------------------------
# Feasible: exact witnesses
# --------------------------------------------------------------------------------------------
def _float_point(p: LPProblem, x: np.ndarray) -> Point | None:
    """Candidate 1: the float point itself, if it has no equalities and looks feasible."""
    if p.m_eq:
        return None
    A, b, lo, hi = _float_arrays(p)
    if p.m_ub and not np.all(A @ x <= b):
        return None
    if not (np.all(x >= lo) and np.all(x <= hi)):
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


def _solve_eq_exactly(s: ExactSystem, p: LPProblem, x: np.ndarray) -> Point | None:
    """Keep ``x`` (float) but re-solve the equality rows exactly for ``m_eq`` coordinates.

    The coordinates ``J`` are pivot columns of ``A_eq``; the others stay at their binary values
    and ``G_eq[:, J] x_J = −(G_eq[:, ~J] x_~J + G_eq[:, n])`` is solved exactly
    (``m_eq × m_eq``).
    """
    num, den = dyadic_integers(x)
    k = p.m_eq
    if not k:
        return num, den
    J = _pivot_columns(p.float_view.A_eq)
    if J is None:
        return None
    rows = _rows(s, range(k))
    v = [*num, den]
    for j in J:
        v[j] = 0
    rhs = [-sum(map(operator.mul, r, v)) for r in rows]            # = den·(G_eq rhs)
    try:
        z = flint.fmpz_mat(k, k, [r[j] for r in rows for j in J]).solve(
            flint.fmpz_mat(k, 1, rhs))                                # = den · x_J
    except ZeroDivisionError:
        return None
    zs = [z[t, 0] for t in range(k)]
    q = math.lcm(*(int(c.q) for c in zs))
    out = [v_ * q for v_ in num]
    for t, j in enumerate(J):
        out[j] = int(zs[t].p) * (q // int(zs[t].q))
    return out, den * q


def witness_moved_inside(p: LPProblem, result: LPResult) -> Point | None:
    """Candidate 2: step from the float vertex into the interior, then fix the equalities.

    Parameters
    ----------
    p : LPProblem
    result : LPResult
        A float FEASIBLE result with ``witness`` (n,) and ``basis``
        (``{"col_status": n strings, "row_status": m_eq + m_ub strings}``).

    Returns
    -------
    (num, den) or None
        A candidate point ``num / den`` (not yet checked), or None when no inward direction
        was found.
    """
    if result.basis is None or result.witness is None:
        return None
    x = np.asarray(result.witness, dtype=float)
    A, b, lo, hi = _float_arrays(p)
    col = result.basis["col_status"]
    row = result.basis["row_status"]
    m_eq = p.m_eq
    xl, lol, hil = x.tolist(), lo.tolist(), hi.tolist()
    dl = [0.0] * p.n
    B: list[int] = []
    n_fixed = 0
    for j, c in enumerate(col):                 # off the active bounds, into the box
        if not hil[j] > lol[j]:
            n_fixed += 1
            if c == "basic":
                B.append(j)
        elif c == "basic":
            B.append(j)
        else:
            dl[j] = 1.0 if xl[j] - lol[j] <= hil[j] - xl[j] else -1.0
    d = np.array(dl)
    Rr = [*range(m_eq), *(i for i in range(m_eq, len(row)) if row[i] != "basic")]
    # slacks at x: inequality rows, then the bounds (a fixed column gives two zeros)
    Aub = A[m_eq:]
    slack = np.concatenate([b[m_eq:] - Aub @ x, x - lo, hi - x])
    tol = 1e-9 * (1.0 + max(map(abs, xl), default=0.0) + max(map(abs, b.tolist()), default=0.0))
    tight = int(np.count_nonzero(slack <= tol)) - 2 * n_fixed
    if tight > len(Rr) - m_eq + sum(1 for v in dl if v):
        return None                             # degenerate vertex: leave it to the basis path
    if B:
        AR = A[Rr]
        t = -np.abs(AR).sum(axis=1)             # slope −|a_i|₁ for active rows, 0 for eqs
        t[:m_eq] = 0.0
        M = AR[:, B]
        rhs = t - AR @ d
        if M.shape[0] == M.shape[1]:
            _, _, dB, info = _GESV(M, rhs)
            if info != 0:
                return None
        else:
            dB = np.linalg.lstsq(M, rhs, rcond=None)[0]
        d[B] = dB
    rate = np.concatenate([Aub @ d, -d, d])     # rates of change of the slacks along d
    block = rate > 0
    sb = slack[block]
    eps = 1.0
    if sb.size:
        if not sb.min() > 0:
            return None                         # a degenerate active row would be crossed
        eps = min(1.0, 0.5 * float((sb / rate[block]).min()))  # half-way to the first block
    if not (eps > 0 and slack.min() >= -tol):
        return None
    return _solve_eq_exactly(exact_system(p), p, x + eps * d)


def _nonbasic_value(status: str, j: int, x: float, s: ExactSystem) -> int:
    """``D·x_j`` for a nonbasic column (an integer: the bounds are ``L_j / D``, ``H_j / D``)."""
    lo, hi = s.L[j], s.H[j]
    if status == "lower" and lo is not None:
        return lo
    if status == "upper" and hi is not None:
        return hi
    if status == "zero":
        return 0
    near = [v for v in (lo, hi) if v is not None]
    return min(near, key=lambda v: abs(v / s.D - x)) if near else 0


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
    columns ``B`` is solved exactly (``fmpz_mat.solve``; ``rref`` when it is singular or not
    square).
    """
    if result.basis is None:
        return None
    s = exact_system(p)
    col = result.basis["col_status"]
    row = result.basis["row_status"]
    x = [0.0] * p.n if result.witness is None else [float(v) for v in result.witness]
    B = [j for j in range(p.n) if col[j] == "basic"]
    v = [0 if col[j] == "basic" else _nonbasic_value(col[j], j, x[j], s)
         for j in range(p.n)] + [s.D]                    # [D·x_N (0 on B); D]
    if not B:
        return v[:-1], s.D
    R = [*range(p.m_eq), *(i for i in range(p.m_eq, p.m_eq + p.m_ub) if row[i] != "basic")]
    if not R:
        return None
    rows = _rows(s, R)
    rhs = flint.fmpz_mat(len(R), 1, [-sum(map(operator.mul, r, v)) for r in rows])
    MB = flint.fmpz_mat(len(R), len(B), [r[j] for r in rows for j in B])
    zs: list[Any] | None = None
    if len(R) == len(B):
        try:
            z = MB.solve(rhs)                            # = D · x_B  (fmpq_mat)
            zs = [z[t, 0] for t in range(len(B))]
        except ZeroDivisionError:
            zs = None
    if zs is None:
        fr = _particular_solution(MB, rhs)
        if fr is None:
            return None
        zs = [flint.fmpq(f.numerator, f.denominator) for f in fr]
    q = math.lcm(*(int(c.q) for c in zs))
    num = [u * q for u in v[:-1]]
    for t, j in enumerate(B):
        num[j] = int(zs[t].p) * (q // int(zs[t].q))
    return num, s.D * q


# --------------------------------------------------------------------------------------------
# Infeasible: exact Farkas vector from the float one
# --------------------------------------------------------------------------------------------
def farkas_from_float(p: LPProblem, farkas: Farkas, *,
                      snap: int | None = None) -> IntFarkas | None:
    """Round a float Farkas vector to an exact candidate ``(num, t)`` (not yet checked).

    ``y_eq`` and ``max(y_ub, 0)`` are taken at their exact binary values (or, with ``snap``,
    scaled to ``max |y| = 1`` and rounded to the nearest fractions with denominators at most
    ``snap``, which removes float noise when the true multipliers are simple rationals); the
    column combination ``r = y_eq A_eq + y_ub A_ub`` is computed exactly and absorbed into
    ``y_lower = max(r, 0)``, ``y_upper = max(−r, 0)``.  Returns None when some ``r_j ≠ 0``
    has no finite bound on the side that would absorb it.
    """
    s = exact_system(p)
    y = np.concatenate([np.asarray(farkas.eq, dtype=float).reshape(p.m_eq),
                        np.maximum(np.asarray(farkas.ub, dtype=float).reshape(p.m_ub), 0.0)])
    if y.size == 0 or not np.all(np.isfinite(y)) or not np.any(y):
        return None
    if snap is not None:
        top = float(np.abs(y).max())
        fr = [Fraction(v / top).limit_denominator(snap) for v in y.tolist()]
        num, scale = _fraction_ints(fr)
        return _absorbed(s, num, scale)
    ex = np.frexp(y)[1]
    top_ex = int(ex[y != 0].max())
    y = np.where(ex < top_ex - 900, 0.0, y)            # keep the exponent range bounded
    num, scale = dyadic_integers(y)
    return _absorbed(s, num, scale)


def _fraction_ints(values: list[Fraction]) -> tuple[list[int], int]:
    den = math.lcm(*(v.denominator for v in values))
    return [v.numerator * (den // v.denominator) for v in values], den


IntFarkas = tuple[list[int], int]
"""An exact Farkas candidate as integer numerators ``[eq, ub, lower, upper]`` over one ``t > 0``."""


def _absorbed(s: ExactSystem, num: list[int], scale: int) -> IntFarkas | None:
    """Farkas candidate from row multipliers ``y = num / scale`` (eq rows, then ub rows):
    the column combination ``r = y·A`` is computed exactly and absorbed into the bound
    multipliers ``y_lower = max(r, 0)``, ``y_upper = max(−r, 0)``; None if a needed bound is
    absent.  Everything is returned over the denominator ``t = D·scale``."""
    if not any(num):
        return None
    w = (flint.fmpz_mat(1, len(num), num) * s.G).entries()   # D·scale·[r | −y·b]
    lower = [0] * s.n
    upper = [0] * s.n
    for j in range(s.n):
        r = int(w[j])
        if r > 0:
            if s.L[j] is None:
                return None
            lower[j] = r
        elif r < 0:
            if s.H[j] is None:
                return None
            upper[j] = -r
    return [v * s.D for v in num] + lower + upper, s.D * scale


def _farkas(s: ExactSystem, cand: IntFarkas) -> Farkas:
    """The :class:`~fmkernel.lp.Farkas` (Fraction arrays) of an integer candidate."""
    num, t = cand
    q = [Fraction(v, t) for v in num]
    k = s.m_eq + s.m_ub
    return Farkas(eq=_vec(q[:s.m_eq]), ub=_vec(q[s.m_eq:k]), lower=_vec(q[k:k + s.n]),
                  upper=_vec(q[k + s.n:]), exact=True)


def farkas_from_basis(p: LPProblem, result: LPResult, failed: str) -> IntFarkas | None:
    """Farkas candidate when the exact basic solution violates the row ``failed``.

    The float solver accepted a point that is infeasible by less than its tolerance.  At the
    basis (active rows ``R``, basic columns ``B``) write the violated row ``a_r`` as a
    combination of the active rows on the basic columns, ``G_R[:, B]ᵀ λ = a_r[B]`` (exact
    solve); then ``y = e_r − λ`` (negative inequality multipliers clipped to 0) combines to
    zero on ``B``, the remaining columns are absorbed into bound multipliers as in
    :func:`farkas_from_float`, and ``y·b = b_r − a_r·x_B < 0`` when the signs are right.

    Parameters
    ----------
    failed : str
        ``"ub[i]"``, ``"lower[j]"`` or ``"upper[j]"`` from :func:`exactcheck.check_integer_point`.
    """
    if result.basis is None or not failed.endswith("]"):
        return None
    s = exact_system(p)
    col = result.basis["col_status"]
    row = result.basis["row_status"]
    B = [j for j in range(p.n) if col[j] == "basic"]
    R = [*range(p.m_eq), *(i for i in range(p.m_eq, p.m_eq + p.m_ub) if row[i] != "basic")]
    if not B or len(R) != len(B):
        return None
    kind, idx = failed[:-1].split("[")
    k = int(idx)
    start = [0] * (p.m_eq + p.m_ub)
    if kind == "ub":
        a = _rows(s, [p.m_eq + k])[0]
        start[p.m_eq + k] = 1
    elif kind in ("lower", "upper"):
        a = [0] * (p.n + 1)
        a[k] = -s.D if kind == "lower" else s.D
    else:
        return None
    rows = _rows(s, R)
    MT = flint.fmpz_mat([[r[j] for r in rows] for j in B])      # G_R[:, B]ᵀ
    try:
        lam = MT.solve(flint.fmpz_mat(len(B), 1, [a[j] for j in B]))
    except ZeroDivisionError:
        return None
    lams = [lam[t, 0] for t in range(len(R))]
    q = math.lcm(*(int(v.q) for v in lams))
    num = [v * q for v in start]
    for t, i in enumerate(R):
        num[i] -= int(lams[t].p) * (q // int(lams[t].q))
    for i in range(p.m_eq, len(num)):
        num[i] = max(num[i], 0)
    return _absorbed(s, num, q)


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


def _fallback(p: LPProblem, name: str, native: str, why: str) -> LPResult:
    """Solve with cdd-gmp and check its answer exactly."""
    from fmkernel.registry import get_registry

    def error(msg: str) -> LPResult:
        return LPResult(LPStatus.ERROR, backend=f"certified({name})", exact=False,
                        certified=False, native_status=native, message=msg)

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
        with an exact :class:`~fmkernel.lp.Farkas` vector, both checked by
        :mod:`fmkernel.exactcheck`; ``exact = certified = True``, ``backend =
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
    s = exact_system(problem)
    if problem.c is not None:
        return _fallback(problem, name, "", "objective given: optimum from the exact solver")
    r = be.solve(problem)
    native = r.native_status
    if r.status.has_point and r.witness is not None:
        if be.exact:
            x = [parse_exact(v) for v in r.witness]
            if check_witness(s, x).ok:
                return _certified(LPStatus.FEASIBLE, name, native,
                                  f"witness from exact backend {name}", witness=x)
        else:
            x_f = np.asarray(r.witness, dtype=float)
            for path, make in ((PATH_FLOAT, lambda: _float_point(problem, x_f)),
                               (PATH_INSIDE, lambda: witness_moved_inside(problem, r)),
                               (PATH_BASIS, lambda: witness_from_basis(problem, r))):
                cand = make()
                if cand is None:
                    continue
                chk = check_integer_point(s, *cand)
                if chk.ok:
                    return _certified(LPStatus.FEASIBLE, name, native, path,
                                      witness=_fractions(cand))
                if path == PATH_BASIS and chk.failed:
                    # the float solver accepted a point infeasible by less than its tolerance
                    fc = farkas_from_basis(problem, r, chk.failed)
                    if fc is not None and check_integer_farkas(s, *fc).ok:
                        return _certified(LPStatus.INFEASIBLE, name, native, PATH_FARKAS_BASIS,
                                          farkas=_farkas(s, fc))
        return _fallback(problem, name, native, "float point not certified")
    if r.status is LPStatus.INFEASIBLE and r.farkas is not None:
        if r.farkas.exact:
            f = _exact_farkas(r.farkas)
            if check_farkas(s, f).ok:
                return _certified(LPStatus.INFEASIBLE, name, native,
                                  f"Farkas vector from exact backend {name}", farkas=f)
        else:
            for snap in (None, 10**6):
                fc = farkas_from_float(problem, r.farkas, snap=snap)
                if fc is not None and check_integer_farkas(s, *fc).ok:
                    return _certified(LPStatus.INFEASIBLE, name, native, PATH_FARKAS,
                                      farkas=_farkas(s, fc))
        return _fallback(problem, name, native, "dual ray not certified")
    return _fallback(problem, name, native, f"float verdict {r.status.value} without proof")


class FlintCertifier:
    """The ``"flint"`` certifier (see the module docstring)."""

    name = "flint"

    def certify(self, problem: LPProblem, backend: str | None = None) -> LPResult:
        return certify(problem, backend=backend)


@hookimpl
def fmkernel_register_certifiers(register: Any) -> None:
    """Register the ``"flint"`` certifier."""
    register(FlintCertifier())
