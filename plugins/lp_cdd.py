"""LP backends ``"cdd"`` (float, ``cdd``) and ``"cdd-gmp"`` (exact, ``cdd.gmp``) (DESIGN §9).

The canonical problem (see :mod:`fmkernel.lp`) becomes cddlib's H-representation
``[b | -A]`` (each row reads ``b - A x >= 0``)::

    rows  [ b_eq | -A_eq ]   (in lin_set: b_eq - A_eq x = 0)
          [ b_ub | -A_ub ]
          [ -lo_j |  e_j ]   for every present lower bound   (x_j >= lo_j)
          [  hi_j | -e_j ]   for every present upper bound   (x_j <= hi_j)

with objective ``[0 | c]`` (zeros for feasibility), minimized by ``linprog_solve``.

Farkas vectors: cddlib's ``dual_solution`` of an inconsistent LP lists only some nonbasic
multipliers of its phase-1 problem and is not a certificate in general (``x >= 1, x <= 0``
yields one multiplier).  So on INFEASIBLE both backends solve the *Farkas LP* in the same
arithmetic::

    find  y_eq (free), z = (z_ub, z_lo, z_hi) >= 0
    with  y_eq A_eq + z_ub A_ub - z_lo + z_hi = 0          (n equations)
          y_eq b_eq + z_ub b_ub - z_lo lo + z_hi hi = -1    (normalization)

which is feasible exactly when the problem is infeasible.  A cheaper route is tried first: the
*max-slack LP* ``max t : b − A x − t·s >= 0, t <= 1`` (``s`` = 1 on inequality and bound rows),
whose optimal duals are a Farkas vector when ``t* < 0`` (about 3 ms instead of 50 ms in exact
arithmetic on the benchmark problems).  Either result is checked: exactly with
Fractions for ``cdd-gmp`` (``exact=True``); for ``cdd`` the multipliers of rounding-level
negative sign are clipped, the bound multipliers are recomputed from the column combination
(``y_lower - y_upper = y_eq A_eq + y_ub A_ub``), and the identity is checked within a float
tolerance.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from fmkernel.hookspecs import hookimpl
from fmkernel.lp import Farkas, LPProblem, LPResult, LPStatus
from fmkernel.numbers import to_fmpq

__all__ = [
    "CDD_STATUS_MAP",
    "CddBackend",
    "check_farkas_exact",
    "fmkernel_register_lp_backends",
    "h_rows",
]

_MISSING = ("pycddlib not installed: pip install pycddlib "
            "(needs apt-get install libcdd-dev libgmp-dev)")

try:
    import cdd as _cdd
    import cdd.gmp as _cdd_gmp
except ImportError:  # pragma: no cover - exercised by the availability test
    _cdd = None  # type: ignore[assignment]
    _cdd_gmp = None  # type: ignore[assignment]

if _cdd is not None:
    _ST = _cdd.LPStatusType
    #: cddlib LP status → canonical status (explicit; anything not listed → ERROR).
    #: OPTIMAL becomes FEASIBLE or OPTIMAL depending on whether the problem has an objective;
    #: the "structurally" variants are cddlib's own proofs of the same facts.
    CDD_STATUS_MAP: dict[Any, LPStatus] = {
        _ST.OPTIMAL: LPStatus.OPTIMAL,
        _ST.INCONSISTENT: LPStatus.INFEASIBLE,
        _ST.STRUC_INCONSISTENT: LPStatus.INFEASIBLE,
        _ST.DUAL_INCONSISTENT: LPStatus.UNBOUNDED,
        _ST.STRUC_DUAL_INCONSISTENT: LPStatus.UNBOUNDED,
        _ST.UNDECIDED: LPStatus.ERROR,
        _ST.UNBOUNDED: LPStatus.ERROR,       # dual unbounded/primal: not produced for our LPs
        _ST.DUAL_UNBOUNDED: LPStatus.ERROR,
    }
else:  # pragma: no cover
    CDD_STATUS_MAP = {}

#: Relative tolerance of the float check of a ``cdd`` Farkas vector.
_FLOAT_TOL = 1e-9


def h_rows(p: LPProblem) -> tuple[np.ndarray, list[int], np.ndarray, np.ndarray]:
    """cddlib H-rows ``[b | -A]`` of a problem, in the problem's number type.

    Parameters
    ----------
    p : LPProblem
        ``n`` variables; float64 arrays or object arrays of Fractions.

    Returns
    -------
    rows : ndarray, shape (m_eq + m_ub + #lo + #hi, n + 1)
        Equality rows, inequality rows, present lower bounds, present upper bounds.
    lin_set : list of int
        Indices of the equality rows (``0 .. m_eq-1``).
    lo_idx, hi_idx : ndarray of int
        Variables whose lower / upper bound is present (order of the bound rows).
    """
    n = p.n
    dtype = object if p.is_exact else float
    zero: Any = Fraction(0) if p.is_exact else 0.0
    one: Any = Fraction(1) if p.is_exact else 1.0
    lo_idx = np.array([j for j, v in enumerate(p.lower) if v is not None], dtype=int)
    hi_idx = np.array([j for j, v in enumerate(p.upper) if v is not None], dtype=int)
    m = p.m_eq + p.m_ub + lo_idx.size + hi_idx.size
    rows = np.full((m, n + 1), zero, dtype=dtype)
    k = p.m_eq
    rows[:k, 0] = p.b_eq
    rows[:k, 1:] = -p.A_eq
    rows[k:k + p.m_ub, 0] = p.b_ub
    rows[k:k + p.m_ub, 1:] = -p.A_ub
    k += p.m_ub
    for j in lo_idx:
        rows[k, 0] = -p.lower[j]
        rows[k, 1 + j] = one
        k += 1
    for j in hi_idx:
        rows[k, 0] = p.upper[j]
        rows[k, 1 + j] = -one
        k += 1
    return rows, list(range(p.m_eq)), lo_idx, hi_idx


def _row(values: Sequence[Any]) -> Any:
    """A 1×k ``flint.fmpq_mat`` of Fractions (exact)."""
    return flint.fmpq_mat(1, len(values), [to_fmpq(v) for v in values])


def check_farkas_exact(p: LPProblem, f: Farkas) -> bool:
    """Exact check of the Farkas identity (module docstring of :mod:`fmkernel.lp`).

    Parameters
    ----------
    p : LPProblem
        Exact problem (object arrays of Fractions).
    f : Farkas
        Multipliers as Fractions: ``eq`` (m_eq,), ``ub`` (m_ub,), ``lower``, ``upper`` (n,).

    Notes
    -----
    Signs are compared as Fractions; the identity ``y_eq A_eq + y_ub A_ub − y_lower + y_upper
    = 0`` and the value are evaluated with ``flint.fmpq_mat`` products on the problem's cached
    ``flint_data`` (Fraction sums are ~10× slower for the large denominators of LP duals).
    """
    if any(v < 0 for v in f.ub) or any(v < 0 for v in f.lower) or any(v < 0 for v in f.upper):
        return False
    n = p.n
    for j in range(n):
        if (p.lower[j] is None and f.lower[j] != 0) or (p.upper[j] is None and f.upper[j] != 0):
            return False
    A_eq, b_eq, A_ub, b_ub = p.flint_data
    col = _row(list(f.upper)) - _row(list(f.lower))
    lo = [Fraction(0) if v is None else v for v in p.lower]
    hi = [Fraction(0) if v is None else v for v in p.upper]
    value = ((_row(list(f.upper)) * _row(hi).transpose())[0, 0]
             - (_row(list(f.lower)) * _row(lo).transpose())[0, 0])
    if p.m_eq:
        y = _row(list(f.eq))
        col += y * A_eq
        value += (y * b_eq)[0, 0]
    if p.m_ub:
        y = _row(list(f.ub))
        col += y * A_ub
        value += (y * b_ub)[0, 0]
    return bool(all(col[0, j] == 0 for j in range(n)) and value < 0)


def _check_farkas_float(p: LPProblem, f: Farkas) -> bool:
    lo = np.array([0.0 if v is None else v for v in p.lower])
    hi = np.array([0.0 if v is None else v for v in p.upper])
    resid = f.eq @ p.A_eq + f.ub @ p.A_ub - f.lower + f.upper
    scale = 1.0 + float(np.abs(np.concatenate([f.eq, f.ub, f.lower, f.upper])).max(initial=0.0))
    value = f.eq @ p.b_eq + f.ub @ p.b_ub - f.lower @ lo + f.upper @ hi
    return bool(np.abs(resid).max(initial=0.0) <= _FLOAT_TOL * scale and value < 0
                and min(f.ub.min(initial=0.0), f.lower.min(initial=0.0),
                        f.upper.min(initial=0.0)) >= -_FLOAT_TOL * scale)


class CddBackend:
    """cddlib LP backend: ``"cdd"`` (float) or ``"cdd-gmp"`` (exact rationals).

    Parameters
    ----------
    exact : bool
        True for ``cdd.gmp`` (Fractions in and out; float problems are converted exactly
        through ``problem.exact_view``), False for float ``cdd``.
    """

    def __init__(self, exact: bool) -> None:
        self.exact = exact
        self.name = "cdd-gmp" if exact else "cdd"

    def available(self) -> tuple[bool, str]:
        """``(True, "")`` when pycddlib imports, else the reason and the fix."""
        if _cdd is None:
            return False, _MISSING
        return True, ""

    def _module(self) -> Any:
        if _cdd is None:
            raise RuntimeError(_MISSING)
        return _cdd_gmp if self.exact else _cdd

    def _view(self, problem: LPProblem) -> LPProblem:
        return problem.exact_view if self.exact else problem.float_view

    def solve(self, problem: LPProblem) -> LPResult:
        """Solve one problem; never raises (status ERROR with the reason instead).

        Returns
        -------
        LPResult
            FEASIBLE/OPTIMAL with ``witness`` (shape (n,); Fractions for ``cdd-gmp``),
            INFEASIBLE with a checked ``farkas`` (or None and a message if the Farkas LP did
            not give one), UNBOUNDED with a feasible ``witness`` when one is known, ERROR.
        """
        try:
            return self._solve(self._view(problem))
        except Exception as exc:
            return LPResult(LPStatus.ERROR, backend=self.name, exact=self.exact,
                            native_status="exception", message=f"{type(exc).__name__}: {exc}")

    def solve_many(self, problems: Sequence[LPProblem]) -> list[LPResult]:
        """Solve problems one after another."""
        return [self.solve(p) for p in problems]

    # -- internals ----------------------------------------------------------------------------
    def _number(self, v: Any) -> Any:
        return Fraction(v) if self.exact else float(v)

    def _linprog(self, rows: np.ndarray, lin_set: list[int], obj: list[Any],
                 maximize: bool = False) -> Any:
        mod = self._module()
        mat = mod.matrix_from_array(rows.tolist(), lin_set=lin_set,
                                    rep_type=_cdd.RepType.INEQUALITY,
                                    obj_type=_cdd.LPObjType.MAX if maximize
                                    else _cdd.LPObjType.MIN, obj_func=obj)
        lp = mod.linprog_from_matrix(mat)
        mod.linprog_solve(lp)
        return lp

    def _point(self, values: Sequence[Any]) -> np.ndarray:
        if self.exact:
            out = np.empty(len(values), dtype=object)
            out[:] = [Fraction(v) for v in values]
            return out
        return np.array(values, dtype=float)

    def _solve(self, p: LPProblem) -> LPResult:
        rows, lin_set, _, _ = h_rows(p)
        zero = self._number(0)
        if rows.shape[0] == 0 or p.n == 0:
            return self._solve_trivial(p)
        obj = [zero] + ([zero] * p.n if p.c is None else [self._number(v) for v in p.c])
        lp = self._linprog(rows, lin_set, obj)
        native = lp.status.name if hasattr(lp.status, "name") else str(lp.status)
        status = CDD_STATUS_MAP.get(lp.status, LPStatus.ERROR)
        if status is LPStatus.OPTIMAL:
            x = self._point(lp.primal_solution)
            if p.c is None:
                return LPResult(LPStatus.FEASIBLE, witness=x, backend=self.name,
                                exact=self.exact, native_status=native)
            return LPResult(LPStatus.OPTIMAL, witness=x, backend=self.name, exact=self.exact,
                            native_status=native, objective=self._number(lp.obj_value))
        if status is LPStatus.INFEASIBLE:
            farkas = self._farkas(p)
            msg = "" if farkas is not None else "the Farkas LP gave no checked certificate"
            return LPResult(LPStatus.INFEASIBLE, farkas=farkas, backend=self.name,
                            exact=self.exact, native_status=native, message=msg)
        if status is LPStatus.UNBOUNDED:
            feas = self._linprog(rows, lin_set, [zero] * (p.n + 1))
            xu: np.ndarray | None = (
                self._point(feas.primal_solution)
                if CDD_STATUS_MAP.get(feas.status) is LPStatus.OPTIMAL else None)
            return LPResult(LPStatus.UNBOUNDED, witness=xu, backend=self.name, exact=self.exact,
                            native_status=native)
        return LPResult(LPStatus.ERROR, backend=self.name, exact=self.exact,
                        native_status=native, message=f"cddlib LP status: {native}")

    def _solve_trivial(self, p: LPProblem) -> LPResult:
        """No constraint rows at all, or no variables (every row reads 0 = b / 0 <= b)."""
        zero = self._number(0)
        bad_eq = [i for i in range(p.m_eq) if p.b_eq[i] != 0]
        bad_ub = [i for i in range(p.m_ub) if p.b_ub[i] < 0]
        if p.n == 0 and (bad_eq or bad_ub):
            y_eq = self._point([zero] * p.m_eq)
            y_ub = self._point([zero] * p.m_ub)
            if bad_ub:
                y_ub[bad_ub[0]] = self._number(1)
            else:
                y_eq[bad_eq[0]] = self._number(-1 if p.b_eq[bad_eq[0]] > 0 else 1)
            empty = self._point([])
            return LPResult(LPStatus.INFEASIBLE, backend=self.name, exact=self.exact,
                            farkas=Farkas(y_eq, y_ub, empty, empty, exact=self.exact),
                            native_status="trivial")
        x = self._point([zero] * p.n)
        if p.c is None:
            return LPResult(LPStatus.FEASIBLE, witness=x, backend=self.name, exact=self.exact,
                            native_status="trivial")
        if any(v != 0 for v in p.c):  # free variables (no rows, no bounds), nonzero cost
            return LPResult(LPStatus.UNBOUNDED, witness=x, backend=self.name, exact=self.exact,
                            native_status="trivial")
        return LPResult(LPStatus.OPTIMAL, witness=x, backend=self.name, exact=self.exact,
                        native_status="trivial", objective=zero)

    def _farkas(self, p: LPProblem) -> Farkas | None:
        """A checked Farkas vector: from the max-slack LP's duals, else from the Farkas LP."""
        rows, _, lo_idx, hi_idx = h_rows(p)
        for route in (self._multipliers_max_slack, self._multipliers_farkas_lp):
            u = route(p, rows)
            if u is not None:
                f = self._package(p, u, lo_idx, hi_idx)
                if f is not None:
                    return f
        return None

    def _multipliers_max_slack(self, p: LPProblem, rows: np.ndarray) -> np.ndarray | None:
        """Row multipliers from the dual of ``max t : b - A x - t s >= 0, t <= 1``.

        ``s`` is 1 on inequality and bound rows, 0 on equality rows.  For an infeasible problem
        whose equalities are consistent the optimum is ``t* < 0`` and the optimal duals ``u``
        (one per H-row, >= 0 off the equalities) satisfy ``G^T u = 0`` and ``h·u = t*``: a
        Farkas vector.  cddlib lists duals of nonbasic rows only, by LP row index: rows
        ``0..R-1`` are ours, ``R..R+m_eq-1`` the negated copies of the equality rows (cddlib
        splits each equality into two inequalities), then its objective row.
        """
        n, m_eq, N = p.n, p.m_eq, rows.shape[0]
        zero, one = self._number(0), self._number(1)
        dtype = object if self.exact else float
        M = np.full((N + 1, n + 2), zero, dtype=dtype)
        M[:N, : n + 1] = rows
        M[m_eq:N, n + 1] = -one
        M[N, 0] = one                          # 1 - t >= 0
        M[N, n + 1] = -one
        lp = self._linprog(M, list(range(m_eq)), [zero] * (n + 1) + [one], maximize=True)
        if CDD_STATUS_MAP.get(lp.status) is not LPStatus.OPTIMAL or not lp.obj_value < 0:
            return None
        R = N + 1
        u = self._point([zero] * N)
        for i, v in lp.dual_solution:
            if i < N:
                u[i] += self._number(v)
            elif R <= i < R + m_eq:
                u[i - R] -= self._number(v)
        return u

    def _multipliers_farkas_lp(self, p: LPProblem, rows: np.ndarray) -> np.ndarray | None:
        """Row multipliers from the Farkas LP of the module docstring (the general path)."""
        n, m_eq, N = p.n, p.m_eq, rows.shape[0]
        # H-row k reads b_k - A_k x >= 0, i.e. A_k x <= b_k with A_k = -rows[k, 1:].
        G = -rows[:, 1:]                   # (N, n)
        h = rows[:, 0]                     # (N,)
        zero, one = self._number(0), self._number(1)
        dtype = object if self.exact else float
        # Farkas-LP rows over v = (u_0..u_{N-1}):  G^T u = 0 ;  h u = -1 ;  u_k >= 0 (k >= m_eq)
        F = np.full((n + 1 + N - m_eq, N + 1), zero, dtype=dtype)
        F[:n, 1:] = -G.T
        F[n, 0] = -one
        F[n, 1:] = -h
        for r, k in enumerate(range(m_eq, N)):
            F[n + 1 + r, 1 + k] = one
        lp = self._linprog(F, list(range(n + 1)), [zero] * (N + 1))
        if CDD_STATUS_MAP.get(lp.status) is not LPStatus.OPTIMAL:
            return None
        return self._point(lp.primal_solution)

    def _package(self, p: LPProblem, u: np.ndarray, lo_idx: np.ndarray, hi_idx: np.ndarray
                 ) -> Farkas | None:
        """Split H-row multipliers into a :class:`Farkas` vector and check it."""
        n, m_eq, m_ub = p.n, p.m_eq, p.m_ub
        zero = self._number(0)
        y_lower = self._point([zero] * n)
        y_upper = self._point([zero] * n)
        k = m_eq + m_ub
        y_lower[lo_idx] = u[k:k + lo_idx.size]
        y_upper[hi_idx] = u[k + lo_idx.size:]
        if self.exact:
            f = Farkas(eq=u[:m_eq], ub=u[m_eq:k], lower=y_lower, upper=y_upper, exact=True)
            return f if check_farkas_exact(p, f) else None
        # float: clip the rounding-level negative multipliers and let the bounds absorb the
        # column combination r = y_eq A_eq + y_ub A_ub (y_lower - y_upper = r), as for HiGHS
        y_eq = u[:m_eq]
        y_ub = np.maximum(u[m_eq:k], 0.0)
        r = y_eq @ p.A_eq + y_ub @ p.A_ub
        y_lower = np.maximum(r, 0.0)
        y_upper = y_lower - r
        absent_lo = np.array([v is None for v in p.lower], dtype=bool)
        absent_hi = np.array([v is None for v in p.upper], dtype=bool)
        tiny = _FLOAT_TOL * (1.0 + float(np.abs(u).max(initial=0.0)))
        if np.any(y_lower[absent_lo] > tiny) or np.any(y_upper[absent_hi] > tiny):
            return None
        y_lower[absent_lo] = 0.0
        y_upper[absent_hi] = 0.0
        f = Farkas(eq=y_eq, ub=y_ub, lower=y_lower, upper=y_upper, exact=False)
        return f if _check_farkas_float(p, f) else None


@hookimpl
def fmkernel_register_lp_backends(register: Any) -> None:
    """Register the ``"cdd"`` and ``"cdd-gmp"`` backends."""
    register(CddBackend(exact=False))
    register(CddBackend(exact=True))
