"""LP backend ``"highs"``: HiGHS through ``highspy`` (float, the fast default; DESIGN §9).

One :class:`highspy.Highs` object per backend instance, created lazily and reused for every
solve (presolve off, one thread, no output).  A problem is handed to HiGHS in a single
``passModel`` call with numpy CSR arrays built without Python loops over matrix entries.

Row order inside HiGHS (and in ``LPResult.basis["row_status"]`` and the dual ray) is: the
equality rows ``A_eq x = b_eq`` first, then the inequality rows ``A_ub x <= b_ub``.

Farkas vector from the dual ray: HiGHS' ray ``ρ`` (one entry per row) satisfies, with our sign
convention ``y = -ρ`` for the rows, ``y_ub >= 0`` and ``y·(row bounds) < 0`` once the column
bounds take the rest: with ``r = y_eq A_eq + y_ub A_ub`` we set ``y_lower = max(r, 0)`` and
``y_upper = max(-r, 0)``, so that ``r − y_lower + y_upper = 0`` holds by construction and
``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi < 0`` is checked (see :mod:`fmkernel.lp`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from fmkernel.hookspecs import hookimpl
from fmkernel.io import stdout_silenced
from fmkernel.lp import Farkas, LPProblem, LPResult, LPStatus
from fmkernel.numbers import Mode

__all__ = [
    "BASIS_STATUS_NAMES",
    "DEFAULT_OPTIONS",
    "HIGHS_STATUS_MAP",
    "HighsBackend",
    "farkas_from_dual_ray",
    "fmkernel_register_lp_backends",
    "with_extra_rows",
]

try:  # pragma: no cover - exercised by the availability test when highspy is missing
    import highspy as _highspy
except ImportError:  # pragma: no cover
    _highspy = None  # type: ignore[assignment]

if _highspy is not None:
    _MS = _highspy.HighsModelStatus
    #: HiGHS model status → canonical status (cvxpy style: explicit; anything else → ERROR).
    #: ``kOptimal`` becomes FEASIBLE or OPTIMAL depending on whether the problem has an
    #: objective; ``kUnboundedOrInfeasible`` is resolved by a second, pure feasibility solve.
    HIGHS_STATUS_MAP: dict[Any, LPStatus] = {
        _MS.kOptimal: LPStatus.OPTIMAL,
        _MS.kInfeasible: LPStatus.INFEASIBLE,
        _MS.kUnbounded: LPStatus.UNBOUNDED,
        _MS.kUnboundedOrInfeasible: LPStatus.INFEASIBLE,  # refined, see _solve_loaded
        _MS.kNotset: LPStatus.ERROR,
        _MS.kLoadError: LPStatus.ERROR,
        _MS.kModelError: LPStatus.ERROR,
        _MS.kPresolveError: LPStatus.ERROR,
        _MS.kSolveError: LPStatus.ERROR,
        _MS.kPostsolveError: LPStatus.ERROR,
        _MS.kModelEmpty: LPStatus.ERROR,
        _MS.kObjectiveBound: LPStatus.ERROR,
        _MS.kObjectiveTarget: LPStatus.ERROR,
        _MS.kTimeLimit: LPStatus.ERROR,
        _MS.kIterationLimit: LPStatus.ERROR,
        _MS.kUnknown: LPStatus.ERROR,
        _MS.kSolutionLimit: LPStatus.ERROR,
        _MS.kInterrupt: LPStatus.ERROR,
        _MS.kMemoryLimit: LPStatus.ERROR,
    }
    _BS = _highspy.HighsBasisStatus
    #: HiGHS basis status → the strings of ``LPResult.basis`` (documented in docs/lp.md).
    BASIS_STATUS_NAMES: dict[Any, str] = {
        _BS.kLower: "lower", _BS.kUpper: "upper", _BS.kBasic: "basic",
        _BS.kZero: "zero", _BS.kNonbasic: "nonbasic",
    }
else:  # pragma: no cover
    HIGHS_STATUS_MAP = {}
    BASIS_STATUS_NAMES = {}

#: HiGHS options of the shared ``Highs`` object, tuned for many tiny dense LPs: no output,
#: no presolve, one thread (no scheduler hand-offs), no scaling and Dantzig pricing (the
#: LPs are small and well scaled; these save ~25% of simplex time on the benchmark suite).
#: Pure feasibility problems (zero costs) are also solved without dual cost perturbation.
DEFAULT_OPTIONS: dict[str, Any] = {
    "output_flag": False,
    "presolve": "off",
    "threads": 1,
    "simplex_scale_strategy": 0,
    "simplex_dual_edge_weight_strategy": 0,
}
#: The options :meth:`HighsBackend._retry_scaled` changes, set to HiGHS' own defaults
#: (scaling strategy 2, pricing chosen by HiGHS) for the retry.
_RETRY_OPTIONS: dict[str, Any] = {"simplex_scale_strategy": 2,
                                  "simplex_dual_edge_weight_strategy": -1}
_INF = float("inf")
_ZEROS: dict[int, tuple[np.ndarray, np.ndarray]] = {}   # zero costs, integrality by n
_MINUS_INF: dict[int, np.ndarray] = {}                  # lower sides of A_ub rows by m_ub
#: Relative tolerance of the float sanity check of a Farkas vector built from a dual ray.
_FARKAS_RTOL = 1e-9


def with_extra_rows(base: LPProblem, A_extra: Any, b_extra: Any) -> LPProblem:
    """``base`` with the inequality rows ``A_extra x <= b_extra`` appended after its ``A_ub``.

    Parameters
    ----------
    base : LPProblem
        Float problem with ``n`` variables and ``m_ub`` inequality rows.
    A_extra : array_like, shape (k, n)
    b_extra : array_like, shape (k,)

    Returns
    -------
    LPProblem
        Float problem with ``m_ub + k`` inequality rows (the row order of
        :meth:`HighsBackend.solve_with_extra_rows` results).
    """
    f = _float(base)
    Ax = np.asarray(A_extra, dtype=float).reshape(-1, f.n)
    bx = np.asarray(b_extra, dtype=float).reshape(Ax.shape[0])
    A_ub = np.vstack([f.A_ub, Ax]) if f.m_ub else Ax.copy()
    b_ub = np.concatenate([f.b_ub, bx])
    A_ub.flags.writeable = False
    b_ub.flags.writeable = False
    labels = f.labels_ub + tuple(f"extra[{i}]" for i in range(Ax.shape[0])) if f.labels_ub else ()
    return LPProblem(f.variables, f.A_eq, f.b_eq, A_ub, b_ub, f.lower, f.upper, Mode.FLOAT, f.c,
                     f.labels_eq, labels)


def _bound_arrays(p: LPProblem) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of shape (n,) as float arrays, ∓inf where a bound is absent."""
    lo = (np.array(p.lower, dtype=float) if None not in p.lower
          else np.array([-_INF if v is None else v for v in p.lower], dtype=float))
    hi = (np.array(p.upper, dtype=float) if None not in p.upper
          else np.array([_INF if v is None else v for v in p.upper], dtype=float))
    return lo, hi


def _float(problem: LPProblem) -> LPProblem:
    return problem if problem.mode is Mode.FLOAT else problem.float_view


_DENSE_INDEX: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _dense_rowwise(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row-wise arrays ``(start, index, value)`` of a dense (m, n) matrix, zeros included.

    ``start`` and ``index`` depend only on the shape and are cached; ``value`` is the
    row-major buffer itself.  HiGHS drops the zero entries (and, as for any entry, those
    with ``|a| <= small_matrix_value``, 1e-9 by default) when it assesses the matrix.
    """
    m, n = A.shape
    cached = _DENSE_INDEX.get((m, n))
    if cached is None:
        cached = (np.arange(0, m * n, n, dtype=np.int32),
                  np.tile(np.arange(n, dtype=np.int32), m))
        _DENSE_INDEX[(m, n)] = cached
    return cached[0], cached[1], np.ascontiguousarray(A, dtype=float).reshape(-1)


def farkas_from_dual_ray(p: LPProblem, ray: np.ndarray,
                         bounds: tuple[np.ndarray, np.ndarray] | None = None) -> Farkas | None:
    """Farkas vector (float) from a HiGHS dual ray, or None if the ray does not certify.

    Parameters
    ----------
    p : LPProblem
        Float problem (``n`` variables, ``m_eq`` + ``m_ub`` rows).
    ray : ndarray, shape (m_eq + m_ub,)
        ``Highs.getDualRay()[2]``: equality rows first, then inequality rows.
    bounds : (ndarray, ndarray), optional
        ``(lo, hi)`` of shape (n,) with ∓inf for absent bounds (computed when omitted).

    Returns
    -------
    Farkas or None
        ``y_eq = -ray[:m_eq]``, ``y_ub = max(-ray[m_eq:], 0)``, ``r = y_eq A_eq + y_ub A_ub``,
        ``y_lower = max(r, 0)``, ``y_upper = max(-r, 0)``; None when a needed bound is absent
        or ``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi`` is not negative.
    """
    lo, hi = _bound_arrays(p) if bounds is None else bounds
    y = -np.asarray(ray, dtype=float)
    y_eq, y_ub = y[:p.m_eq], y[p.m_eq:]
    np.maximum(y_ub, 0.0, out=y_ub)
    r = y_eq @ p.A_eq + y_ub @ p.A_ub
    y_lower = np.maximum(r, 0.0)
    y_upper = y_lower - r                  # = max(-r, 0), exactly
    has_lo, has_hi = lo > -_INF, hi < _INF
    if not (has_lo.all() and has_hi.all()):
        scale = float(np.abs(r).max(initial=0.0)) + float(np.abs(y).max(initial=0.0))
        tiny = _FARKAS_RTOL * max(scale, 1e-300)
        # A multiplier on an absent bound: the ray does not close the identity.
        if np.any(y_lower[~has_lo] > tiny) or np.any(y_upper[~has_hi] > tiny):
            return None
        y_lower[~has_lo] = 0.0
        y_upper[~has_hi] = 0.0
        lo = np.where(has_lo, lo, 0.0)
        hi = np.where(has_hi, hi, 0.0)
    value = y_eq @ p.b_eq + y_ub @ p.b_ub - y_lower @ lo + y_upper @ hi
    if not value < 0:
        return None
    return Farkas(eq=y_eq, ub=y_ub, lower=y_lower, upper=y_upper, exact=False)


def _solve_without_variables(p: LPProblem, name: str) -> LPResult:
    """A problem with no variables: every row reads ``0 = b_eq`` or ``0 <= b_ub``."""
    bad_eq = np.flatnonzero(p.b_eq != 0)
    bad_ub = np.flatnonzero(p.b_ub < 0)
    empty = np.zeros(0)
    if bad_eq.size == 0 and bad_ub.size == 0:
        status = LPStatus.FEASIBLE if p.c is None else LPStatus.OPTIMAL
        return LPResult(status, witness=empty, backend=name, native_status="no variables",
                        objective=None if p.c is None else 0.0)
    y_eq = np.zeros(p.m_eq)
    y_ub = np.zeros(p.m_ub)
    if bad_ub.size:
        y_ub[bad_ub[0]] = 1.0          # 1·b_ub[i] < 0
    else:
        i = bad_eq[0]
        y_eq[i] = -np.sign(p.b_eq[i])  # -sign(b)·b = -|b| < 0
    return LPResult(LPStatus.INFEASIBLE, farkas=Farkas(y_eq, y_ub, empty, empty), backend=name,
                    native_status="no variables")


class HighsBackend:
    """The ``"highs"`` LP backend (float).

    Parameters
    ----------
    options : dict, optional
        HiGHS options overriding :data:`DEFAULT_OPTIONS` on the shared ``Highs`` object.

    Attributes
    ----------
    name : str
        ``"highs"``.
    exact : bool
        False.
    timings : dict
        Cumulative seconds spent in ``passModel`` (``"pass"``), ``run`` (``"run"``) and in
        reading results (``"read"``); for profiling.
    """

    name = "highs"
    exact = False

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        self._options = dict(options or {})
        self._highs: Any = None
        self._bounds: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._perturbation: float = 1.0
        self._perturbation_default: float = 1.0
        self.timings: dict[str, float] = {"pass": 0.0, "run": 0.0, "read": 0.0}

    # -- plugin protocol ----------------------------------------------------------------------
    def available(self) -> tuple[bool, str]:
        """``(True, "")`` when highspy imports, else the reason and the fix."""
        if _highspy is None:
            return False, "highspy not installed: pip install highspy"
        return True, ""

    def solve(self, problem: LPProblem) -> LPResult:
        """Solve one problem (float view of exact problems); never raises.

        Returns
        -------
        LPResult
            FEASIBLE/OPTIMAL with ``witness`` (shape (n,)) and ``basis``; INFEASIBLE with a
            float ``farkas`` when HiGHS' dual ray certifies; UNBOUNDED; ERROR with the native
            text in ``native_status`` and ``message``.
        """
        try:
            p = _float(problem)
            if p.n == 0:
                return _solve_without_variables(p, self.name)
            self._load(p)
            return self._solve_loaded(p)
        except Exception as exc:  # any highspy failure is a result, not an exception
            return LPResult(LPStatus.ERROR, backend=self.name, native_status="exception",
                            message=f"{type(exc).__name__}: {exc}")

    def solve_many(self, problems: Sequence[LPProblem]) -> list[LPResult]:
        """Solve problems one after another on the one reused ``Highs`` object."""
        return [self.solve(p) for p in problems]

    def solve_with_extra_rows(
        self, base: LPProblem, extras: Sequence[tuple[Any, Any]]
    ) -> list[LPResult]:
        """Solve ``base`` plus each of several blocks of extra inequality rows (warm path).

        ``base`` is passed to HiGHS once; for each ``(A_extra, b_extra)`` (shapes (k, n) and
        (k,)) the rows ``A_extra x <= b_extra`` are added after the base rows, the model is
        solved from the previous basis, and the rows are deleted again.

        Returns
        -------
        list of LPResult
            One per block, in the row order of :func:`with_extra_rows` (``basis`` and
            ``farkas.ub`` have ``m_ub + k`` inequality entries).
        """
        results: list[LPResult] = []
        try:
            b = _float(base)
            if b.n == 0:
                return [self.solve(with_extra_rows(b, A, r)) for A, r in extras]
            self._load(b)
            h = self._highs
            m0 = b.m_eq + b.m_ub
        except Exception as exc:
            err = LPResult(LPStatus.ERROR, backend=self.name, native_status="exception",
                           message=f"{type(exc).__name__}: {exc}")
            return [err for _ in extras]
        for A_extra, b_extra in extras:
            try:
                p = with_extra_rows(b, A_extra, b_extra)
                Ax = p.A_ub[b.m_ub:]
                k = Ax.shape[0]
                if k:
                    start, index, value = _dense_rowwise(Ax)
                    h.addRows(k, np.full(k, -_INF), np.ascontiguousarray(p.b_ub[b.m_ub:]),
                              len(value), start, index, value)
                try:
                    results.append(self._solve_loaded(p))
                finally:
                    if k:
                        h.deleteRows(k, np.arange(m0, m0 + k, dtype=np.int32))
            except Exception as exc:
                results.append(LPResult(LPStatus.ERROR, backend=self.name,
                                        native_status="exception",
                                        message=f"{type(exc).__name__}: {exc}"))
        return results

    # -- internals ----------------------------------------------------------------------------
    def _get_highs(self) -> Any:
        if self._highs is None:
            if _highspy is None:
                raise RuntimeError("highspy not installed: pip install highspy")
            with stdout_silenced():  # the banner of the first Highs() goes to fd 1
                h = _highspy.Highs()
            for key, value in {**DEFAULT_OPTIONS, **self._options}.items():
                h.setOptionValue(key, value)
            _, default = h.getOptionValue("dual_simplex_cost_perturbation_multiplier")
            self._perturbation_default = float(default)
            self._perturbation = self._perturbation_default
            self._highs = h
        return self._highs

    def _load(self, p: LPProblem) -> None:
        """Pass ``p`` (float, n > 0) to the shared ``Highs`` object in one ``passModel``."""
        h = self._get_highs()
        t0 = time.perf_counter()
        n = p.n
        A = np.concatenate((p.A_eq, p.A_ub)) if p.m_eq and p.m_ub else (
            p.A_eq if p.m_eq else p.A_ub)
        m = A.shape[0]
        minus_inf = _MINUS_INF.get(p.m_ub)
        if minus_inf is None:
            minus_inf = _MINUS_INF[p.m_ub] = np.full(p.m_ub, -_INF)
        row_lo = np.concatenate((p.b_eq, minus_inf))
        row_hi = np.concatenate((p.b_eq, p.b_ub))
        start, index, value = _dense_rowwise(A)
        lo, hi = self._bounds = _bound_arrays(p)
        zeros = _ZEROS.get(n)
        if zeros is None:
            zeros = _ZEROS[n] = (np.zeros(n), np.zeros(n, dtype=np.int32))
        if p.c is None:
            cost = zeros[0]
            self._set_perturbation(0.0)
        else:
            cost = np.asarray(p.c, dtype=float)
            self._set_perturbation(None)
        status = h.passModel(n, m, len(value), 2, 1, 0.0, cost, lo, hi, row_lo, row_hi,
                             start, index, value, zeros[1])
        self.timings["pass"] += time.perf_counter() - t0
        if status == _highspy.HighsStatus.kError:
            raise RuntimeError("HiGHS rejected the model (passModel returned kError)")

    def _set_perturbation(self, value: float | None) -> None:
        """Cost perturbation off for feasibility problems (zero costs), default otherwise."""
        want = self._perturbation_default if value is None else value
        if want != self._perturbation:
            self._highs.setOptionValue("dual_simplex_cost_perturbation_multiplier", want)
            self._perturbation = want

    def _run(self) -> Any:
        h = self._highs
        t0 = time.perf_counter()
        status = h.run()
        if status == _highspy.HighsStatus.kError and h.getModelStatus() == _MS.kNotset:
            # threads=1 is refused when HiGHS' global scheduler already runs with more
            # threads (another Highs in this process); fall back to the scheduler's count.
            h.setOptionValue("threads", 0)
            status = h.run()
        self.timings["run"] += time.perf_counter() - t0
        return status

    def _basis(self, p: LPProblem, x: np.ndarray) -> dict[str, list[str]]:
        """The simplex basis as strings (docs/lp.md), from ``getBasicVariables``.

        Equivalent to converting ``getBasis()`` (which costs ~20 µs in pybind enum objects
        here): a basic column or row is "basic"; a nonbasic column sits at the bound nearest
        its value ("lower"/"upper"; "zero" when free); a nonbasic inequality row is at its
        upper side ``b_ub`` ("upper"), a nonbasic equality row at ``b_eq`` ("lower").
        """
        _, basic = self._highs.getBasicVariables()
        lo, hi = self._bounds
        col = [("lower" if l_ > -_INF and (h_ == _INF or v - l_ <= h_ - v)
                else "upper" if h_ < _INF else "zero")
               for v, l_, h_ in zip(x.tolist(), lo.tolist(), hi.tolist(), strict=True)]
        row = ["lower"] * p.m_eq + ["upper"] * p.m_ub
        for k in basic.tolist():
            if k >= 0:
                col[k] = "basic"
            else:
                row[-1 - k] = "basic"
        return {"col_status": col, "row_status": row}

    def _basis_from_get_basis(self) -> dict[str, list[str]]:
        """The basis converted from ``Highs.getBasis()`` (slow reference path)."""
        basis = self._highs.getBasis()
        names = BASIS_STATUS_NAMES
        return {"col_status": [names[s] for s in basis.col_status],
                "row_status": [names[s] for s in basis.row_status]}

    def _solve_loaded(self, p: LPProblem) -> LPResult:
        h = self._highs
        self._run()
        ms = h.getModelStatus()
        if ms == _MS.kUnknown:
            ms = self._retry_scaled()
        t0 = time.perf_counter()
        native = h.modelStatusToString(ms)
        status = HIGHS_STATUS_MAP.get(ms, LPStatus.ERROR)
        try:
            if ms == _MS.kUnboundedOrInfeasible:
                return self._resolve_unbounded_or_infeasible(p, native)
            if status is LPStatus.OPTIMAL:
                x = np.array(h.getSolution().col_value, dtype=float)
                if p.c is None:
                    return LPResult(LPStatus.FEASIBLE, witness=x, backend=self.name,
                                    native_status=native, basis=self._basis(p, x))
                return LPResult(LPStatus.OPTIMAL, witness=x, backend=self.name,
                                native_status=native, objective=float(p.c @ x),
                                basis=self._basis(p, x))
            if status is LPStatus.INFEASIBLE:
                _, has_ray, ray = h.getDualRay()
                farkas = farkas_from_dual_ray(p, ray, self._bounds) if has_ray else None
                msg = "" if farkas is not None else "HiGHS gave no usable dual ray"
                return LPResult(LPStatus.INFEASIBLE, farkas=farkas, backend=self.name,
                                native_status=native, message=msg)
            if status is LPStatus.UNBOUNDED:
                feasible = h.getInfo().primal_solution_status == 2  # kSolutionStatusFeasible
                xu: np.ndarray | None = (np.array(h.getSolution().col_value, dtype=float)
                                         if feasible else None)
                return LPResult(LPStatus.UNBOUNDED, witness=xu, backend=self.name,
                                native_status=native)
            return LPResult(LPStatus.ERROR, backend=self.name, native_status=native,
                            message=f"HiGHS model status: {native}")
        finally:
            self.timings["read"] += time.perf_counter() - t0

    def _retry_scaled(self) -> Any:
        """One more solve from scratch with HiGHS' own scaling and pricing after it gave up
        ("Unknown") under the tiny-LP options (no scaling, Dantzig pricing); the options are
        set back afterwards.  Badly scaled rows (integer-scaled decimal geometry, entries up
        to 1e6) need it: 164 of the 2,751 affine-hull LPs of the 16-contact box lattice, all
        of which then solve."""
        h = self._highs
        h.clearSolver()
        for key, value in _RETRY_OPTIONS.items():
            h.setOptionValue(key, value)
        try:
            self._run()
        finally:
            options = {**_RETRY_OPTIONS, **DEFAULT_OPTIONS, **self._options}
            for key in _RETRY_OPTIONS:
                h.setOptionValue(key, options[key])
        return h.getModelStatus()

    def _resolve_unbounded_or_infeasible(self, p: LPProblem, native: str) -> LPResult:
        """Decide HiGHS' "unbounded or infeasible" by a pure feasibility solve.

        The costs of the loaded model are set to zero in place for that solve and restored
        afterwards, so the model (rows, bounds, objective) is the same before and after —
        :meth:`solve_with_extra_rows` keeps solving the same base problem for its later
        blocks (it used to be reloaded without its objective here).
        """
        feas = LPProblem(p.variables, p.A_eq, p.b_eq, p.A_ub, p.b_ub, p.lower, p.upper,
                         Mode.FLOAT, None, p.labels_eq, p.labels_ub)
        h = self._highs
        cols = np.arange(p.n, dtype=np.int32)
        cost = np.zeros(p.n) if p.c is None else np.ascontiguousarray(p.c, dtype=float)
        h.changeColsCost(p.n, cols, np.zeros(p.n))
        self._set_perturbation(0.0)
        try:
            r = self._solve_loaded(feas)
        finally:
            h.changeColsCost(p.n, cols, cost)
            self._set_perturbation(None if p.c is not None else 0.0)
        if r.status is LPStatus.FEASIBLE:
            return LPResult(LPStatus.UNBOUNDED, witness=r.witness, backend=self.name,
                            native_status=native, message="feasible, so unbounded")
        if r.status is LPStatus.INFEASIBLE:
            return LPResult(LPStatus.INFEASIBLE, farkas=r.farkas, backend=self.name,
                            native_status=native, message=r.message)
        return r


@hookimpl
def fmkernel_register_lp_backends(register: Any) -> None:
    """Register the ``"highs"`` backend."""
    register(HighsBackend())
