"""Hot-started shared HiGHS model for the max-slack LPs of one LEGAL cell (paper §5; DESIGN §9).

Every LP the lattice solves in a cell ``L_j`` (:func:`fmkernel.lattice.max_slack_problem`) has
the same variables ``(x, t)`` and draws its rows from one fixed pool:

* the cell's rows ``A_L x <= b_L`` (always on; ``t`` has coefficient 0);
* for every contact ``i``: its C-surface ``N_i x = D_i`` (eq. (2)/(3)) and its extent rows
  ``E_i x <= e_i`` — on when ``i ∈ C``;
* for every contact ``l``: its slack row ``a_l x + ‖a_l‖_∞ t <= b_l`` (its separation row in the
  cell) — on when ``l ∉ C``.

So :class:`HotCellModel` passes ALL of them to HiGHS once and switches a contact on or off by
changing row bounds only (an "off" row is free, ``[-inf, +inf]``).  A bound change keeps the
previous optimal basis dual feasible (the costs never change), so HiGHS' dual simplex restarts
hot from it and typically needs a few pivots.  Consecutive sets of a lattice level differ in
few contacts, so few rows change between solves.

Row order inside the model (the dual ray of :meth:`HotCellModel.dual_ray` follows it):
``[cell eq rows | cell ub rows | C-surface rows (one per contact) | extent rows (contact order)
| slack rows (one per contact)]``.  Column order: the space's variables, then ``t``.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .io import stdout_silenced
from .lp import LPStatus

__all__ = ["HotCellModel", "HotResult", "available"]

_INF = float("inf")

try:  # pragma: no cover - exercised when highspy is missing
    import highspy as _highspy
except ImportError:  # pragma: no cover
    _highspy = None  # type: ignore[assignment]


def available() -> bool:
    """True when ``highspy`` imports (the hot path needs HiGHS)."""
    return _highspy is not None


#: True once a ``Highs()`` of this process has printed HiGHS' one-time banner (silenced).
_BANNER_SHOWN = False

#: Options of the hot model: no output, no presolve (it would discard the basis), one thread.
_OPTIONS: dict[str, Any] = {"output_flag": False, "presolve": "off", "threads": 1}


#: Idle ``Highs`` objects, cleared, with :data:`_OPTIONS` set (at most :data:`_POOL_SIZE`).
_POOL: list[Any] = []
_POOL_SIZE = 8


def _acquire() -> Any:
    """A ``Highs`` object with no model and :data:`_OPTIONS` set: a pooled one, else new.

    Creating a ``Highs`` costs about 110 µs and its first solve another 55 µs of allocation;
    a small lattice builds one hot model per cell, so reusing the objects of the models that
    were freed is about 5% of a 5-contact lattice.  ``clearModel`` drops the model, basis and
    solution; the options are set again all the same.
    """
    global _BANNER_SHOWN
    try:
        h = _POOL.pop()
    except IndexError:
        if _BANNER_SHOWN:
            h = _highspy.Highs()
        else:
            with stdout_silenced():  # the first Highs() of a process prints a banner on fd 1
                h = _highspy.Highs()
            _BANNER_SHOWN = True
    else:
        h.clearModel()
    for k, v in _OPTIONS.items():
        h.setOptionValue(k, v)
    return h


def _release(h: Any) -> None:
    """Return ``h`` to the pool (finalizer of :class:`HotCellModel`)."""
    if len(_POOL) < _POOL_SIZE:
        _POOL.append(h)


@dataclass(frozen=True, eq=False)
class HotResult:
    """One max-slack solve of the hot model.

    Attributes
    ----------
    status : LPStatus
        OPTIMAL (feasible region; ``x``, ``t`` set), INFEASIBLE or ERROR.
    x : ndarray of shape (n,) or None
        The optimal point (space order).
    t : float or None
        ``t*`` (the largest common slack, capped at 1).
    message : str
        HiGHS' model status text.
    slack_duals : ndarray of shape (N,) or None
        Row duals of the slack rows (one per contact; 0 for the contacts of C).  At an optimum
        with ``t* = 0`` their support names the separation rows of a Motzkin certificate
        of "not exactly C" (``yA + zB = 0``, ``y·b + z·d = 0``, ``z >= 0``).
    """

    status: LPStatus
    x: np.ndarray | None = None
    t: float | None = None
    message: str = ""
    slack_duals: np.ndarray | None = None


class HotCellModel:
    """All max-slack LPs of one cell on one warm HiGHS model, switched by row bounds.

    Parameters
    ----------
    A_eq, b_eq : ndarray, shapes (q, n), (q,)
        The cell's equality rows.
    A_ub, b_ub : ndarray, shapes (m, n), (m,)
        The cell's inequality rows.
    lo, hi : ndarray of shape (n,)
        Variable bounds (∓inf when absent).
    surfaces : sequence of (ndarray (n,), float)
        Per contact, its C-surface row ``(N_i, D_i)``.
    extents : sequence of (ndarray (k_i, n), ndarray (k_i,))
        Per contact, its extent rows.
    slack : (ndarray (N, n + 1), ndarray (N,))
        Per contact, its slack row over ``(x, t)`` (separation row with ``‖a_l‖_∞`` in the
        ``t`` column) and right-hand side.
    """

    def __init__(self, A_eq: np.ndarray, b_eq: np.ndarray, A_ub: np.ndarray, b_ub: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray,
                 surfaces: Sequence[tuple[np.ndarray, float]],
                 extents: Sequence[tuple[np.ndarray, np.ndarray]],
                 slack: tuple[np.ndarray, np.ndarray]) -> None:
        if _highspy is None:
            raise RuntimeError("the hot LP path needs highspy: pip install highspy")
        n = A_ub.shape[1] if A_ub.size else A_eq.shape[1]
        N = len(surfaces)
        self.n, self.N = n, N
        z = np.zeros((0, n))
        ext_A = [np.asarray(a, float).reshape(-1, n) for a, _ in extents]
        ext_b = [np.asarray(b, float).reshape(-1) for _, b in extents]
        S = np.array([s for s, _ in surfaces], dtype=float).reshape(N, n)
        Sb = np.array([d for _, d in surfaces], dtype=float).reshape(N)
        E = np.concatenate(ext_A) if ext_A else z
        Eb = np.concatenate(ext_b) if ext_b else np.zeros(0)
        B, d = np.asarray(slack[0], float).reshape(N, n + 1), np.asarray(slack[1], float)
        A_x = np.concatenate([np.asarray(A_eq, float).reshape(-1, n),
                              np.asarray(A_ub, float).reshape(-1, n), S, E], axis=0)
        A = np.concatenate([np.concatenate([A_x, np.zeros((A_x.shape[0], 1))], axis=1), B])
        q, m = A_eq.shape[0], A_ub.shape[0]
        self.q, self.m = q, m
        self.rows_A = A
        # row index ranges
        self.i_surf = q + m
        self.i_ext = q + m + N
        starts = np.cumsum([0] + [a.shape[0] for a in ext_A])
        self.ext_rows = [np.arange(self.i_ext + starts[i], self.i_ext + starts[i + 1],
                                   dtype=np.int32) for i in range(N)]
        self.i_slack = self.i_ext + int(starts[-1])
        self.total_rows = A.shape[0]
        self.ext_owner = np.concatenate(
            [np.full(a.shape[0], i, dtype=np.int64) for i, a in enumerate(ext_A)]
            + [np.zeros(0, dtype=np.int64)])
        self._ext_owner_list: list[int] = self.ext_owner.tolist()
        self.S, self.Sb, self.E, self.Eb = S, Sb, E, Eb
        self.sep_A, self.sep_s, self.sep_b = B[:, :n], B[:, n], d
        # everything `touching` multiplies, stacked, with the tolerance scales
        self._M = np.concatenate([S, E, B[:, :n]], axis=0)
        self._rhs = np.concatenate([Sb, Eb, d])
        self._rhs_abs = np.abs(self._rhs) + 1.0
        self._row_max = np.abs(self._M).max(axis=1, initial=0.0)
        # on/off bounds of every switchable row
        self.on_lo = np.concatenate([Sb, np.full(E.shape[0], -_INF), np.full(N, -_INF)])
        self.on_hi = np.concatenate([Sb, Eb, d])
        # initial state: C = ∅ (surfaces and extents off, slack rows on)
        row_lo = np.concatenate([np.asarray(b_eq, float), np.full(m, -_INF),
                                 np.full(N + E.shape[0], -_INF), np.full(N, -_INF)])
        row_hi = np.concatenate([np.asarray(b_eq, float), np.asarray(b_ub, float),
                                 np.full(N + E.shape[0], _INF), d])
        self.lo = np.concatenate([np.asarray(lo, float), [-_INF]])
        self.hi = np.concatenate([np.asarray(hi, float), [1.0]])
        cost = np.zeros(n + 1)
        cost[n] = -1.0
        h = _acquire()
        rows, cols = A.shape
        start = np.arange(0, rows * cols, cols, dtype=np.int32)
        index = np.tile(np.arange(cols, dtype=np.int32), rows)
        value = np.ascontiguousarray(A, dtype=float).reshape(-1)
        h.passModel(cols, rows, len(value), 2, 1, 0.0, cost, self.lo, self.hi, row_lo, row_hi,
                    start, index, value, np.zeros(cols, dtype=np.int32))
        self.h: Any = h
        # the solver object goes back to the pool when this model is freed
        weakref.finalize(self, _release, h)
        #: the current row bounds (mirrored: :meth:`vertex_rows` reads the active side)
        self.row_lo, self.row_hi = row_lo.copy(), row_hi.copy()
        self._switch: dict[tuple[int, bool], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.current: frozenset[int] = frozenset()
        self.solves = 0
        self.retries = 0

    # -- switching ----------------------------------------------------------------------------
    def _rows_of(self, i: int, in_c: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row indices of contact ``i`` and their bounds when ``i ∈ C`` (``in_c``) or not."""
        got = self._switch.get((i, in_c))
        if got is None:
            got = self._switch[i, in_c] = self._rows_of_build(i, in_c)
        return got

    def _rows_of_build(self, i: int, in_c: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        surf = self.i_surf + i
        ext = self.ext_rows[i]
        sl = self.i_slack + i
        idx = np.concatenate([[surf], ext, [sl]]).astype(np.int32)
        rel = idx - self.i_surf
        if in_c:
            lo = self.on_lo[rel].copy()
            hi = self.on_hi[rel].copy()
            lo[-1], hi[-1] = -_INF, _INF          # slack row off
        else:
            lo = np.full(len(idx), -_INF)
            hi = np.full(len(idx), _INF)
            hi[-1] = self.on_hi[rel[-1]]          # slack row on
        return idx, lo, hi

    def switch(self, C: frozenset[int]) -> None:
        """Set the row bounds for contact set ``C`` (only the contacts that change)."""
        diff = C ^ self.current
        if not diff:
            return
        if len(diff) == 1:
            (i,) = diff
            idx, lo, hi = self._rows_of(i, i in C)
        else:                                     # one call for every changed contact
            parts = [self._rows_of(i, i in C) for i in diff]
            idx = np.concatenate([p[0] for p in parts])
            lo = np.concatenate([p[1] for p in parts])
            hi = np.concatenate([p[2] for p in parts])
        self.h.changeRowsBounds(len(idx), idx, lo, hi)
        self.row_lo[idx] = lo
        self.row_hi[idx] = hi
        self.current = C

    # -- solving ------------------------------------------------------------------------------
    def solve(self, C: frozenset[int]) -> HotResult:
        """``max t`` for contact set ``C`` (indices into the contact order), hot-started."""
        self.switch(C)
        h = self.h
        self.solves += 1
        h.run()
        ms = h.getModelStatus()
        MS = _highspy.HighsModelStatus
        if ms != MS.kOptimal and ms != MS.kInfeasible:
            # rare (near-degenerate data, e.g. "Unknown"): retry cold with presolve on
            self.retries += 1
            h.clearSolver()
            h.setOptionValue("presolve", "on")
            try:
                h.run()
            finally:
                h.setOptionValue("presolve", "off")
            ms = h.getModelStatus()
        if ms == MS.kOptimal:
            sol = h.getSolution()
            x = np.array(sol.col_value, dtype=float)
            duals = np.array(sol.row_dual[self.i_slack:], dtype=float)
            return HotResult(LPStatus.OPTIMAL, x[:self.n], float(x[self.n]), "Optimal", duals)
        if ms == MS.kInfeasible or ms == MS.kUnboundedOrInfeasible:
            # t <= 1 bounds the objective, so "unbounded or infeasible" is infeasible
            return HotResult(LPStatus.INFEASIBLE, message=h.modelStatusToString(ms))
        return HotResult(LPStatus.ERROR, message=h.modelStatusToString(ms))

    def touching(self, x: np.ndarray, tol: float = 1e-9) -> tuple[frozenset[int], np.ndarray]:
        """The contacts made at ``x`` and every contact's normalized separation slack.

        Returns
        -------
        (frozenset of int, ndarray of shape (N,))
            ``T(x) = {l : N_l x = D_l, E_l x <= e_l}`` up to a relative ``tol``, and
            ``(b_l − a_l x) / ‖a_l‖_∞`` for the separation rows (the ``t`` each allows).
        """
        mask, slack = self.touching_mask(x, tol)
        return frozenset(i for i in range(self.N) if mask >> i & 1), slack

    def touching_mask(self, x: np.ndarray, tol: float = 1e-9) -> tuple[int, np.ndarray]:
        """:meth:`touching` with ``T(x)`` as a bitmask (bit ``l`` set when ``l`` is made)."""
        N, k = self.N, self.E.shape[0]
        r = self._M @ x - self._rhs
        scale = 1.0 + float(np.abs(x).max(initial=0.0))
        bad = (np.abs(r[:N + k]) > tol * self._rhs_abs[:N + k] + (tol * scale)
               * self._row_max[:N + k]).tolist()
        mask = 0
        for i in range(N):
            if not bad[i]:
                mask |= 1 << i
        if k:
            rk = r[N:N + k].tolist()
            for e, owner in enumerate(self._ext_owner_list):
                if bad[N + e] and rk[e] > 0.0:
                    mask &= ~(1 << owner)
        slack = -r[N + k:] / self.sep_s
        return mask, slack

    def duals(self) -> tuple[np.ndarray, np.ndarray]:
        """Row and column duals of the last (optimal) solve, in HiGHS' sign convention
        (``c = Aᵀ y + z`` for ``minimize −t``), one entry per model row / column."""
        sol = self.h.getSolution()
        return (np.array(sol.row_dual, dtype=float), np.array(sol.col_dual, dtype=float))

    def vertex_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The rows and bounds that define the vertex of the last optimal basis.

        Returns
        -------
        (rows, values, cols, upper) or None
            ``rows`` (int array): the nonbasic model rows (row order of the module docstring),
            each at the bound ``values`` (float) HiGHS holds it at; ``cols``: the nonbasic
            columns (``n`` is ``t``), at their upper bound where ``upper`` is True, else at
            their lower bound (the nearer one).  ``len(rows) + len(cols) == n + 1`` (a
            basis).  None when a nonbasic row or column has no finite bound (a free variable
            at zero: the vertex is then not the solution of these equations).  The vertex is
            a candidate only: whoever uses it proves it.
        """
        _, basic = self.h.getBasicVariables()     # column j as j, row i as −1 − i
        basic = np.asarray(basic, dtype=np.int64)
        is_basic_col = np.zeros(self.n + 1, dtype=bool)
        is_basic_row = np.zeros(self.total_rows, dtype=bool)
        is_basic_col[basic[basic >= 0]] = True
        is_basic_row[-1 - basic[basic < 0]] = True
        rows = np.flatnonzero(~is_basic_row)
        cols = np.flatnonzero(~is_basic_col)
        if rows.size + cols.size != self.n + 1:
            return None
        # a nonbasic row sits at its finite bound (no row of the model is ranged: every row
        # is an equality or has one finite side); a column at the nearer of its bounds
        lo_r, hi_r = self.row_lo[rows], self.row_hi[rows]
        values = np.where(np.isfinite(hi_r), hi_r, lo_r)
        if cols.size:
            xv = np.asarray(self.h.getSolution().col_value, dtype=float)[cols]
            lo_c, hi_c = self.lo[cols], self.hi[cols]
            upper = np.abs(hi_c - xv) <= np.abs(xv - lo_c)
            upper = np.where(np.isfinite(lo_c), upper, True)
            upper = np.where(np.isfinite(hi_c), upper, False)
            cb = np.where(upper, hi_c, lo_c)
        else:
            upper = np.zeros(0, dtype=bool)
            cb = np.zeros(0)
        if not (np.all(np.isfinite(values)) and np.all(np.isfinite(cb))):
            return None
        return rows, values, cols, upper

    def ray_contacts(self, rtol: float = 1e-9) -> frozenset[int] | None:
        """Contacts whose C-surface or extent rows carry weight in the last solve's dual ray
        (relative to its largest entry), or None when HiGHS has no ray.

        When the ray of an infeasible ``C`` uses the rows of ``K ⊂ C`` only (besides the cell's
        rows), it is a Farkas ray of ``K`` as well: ``K`` is infeasible too.
        """
        ray = self.dual_ray()
        if ray is None or not np.all(np.isfinite(ray)):
            return None
        w = np.abs(ray)
        top = float(w.max(initial=0.0))
        if not top > 0.0:
            return None
        on = w > rtol * top
        out = {i for i in range(self.N)
               if on[self.i_surf + i] or bool(on[self.ext_rows[i]].any())}
        return frozenset(out)

    def dual_ray(self) -> np.ndarray | None:
        """HiGHS' dual ray of the last (infeasible) solve, one entry per row, or None."""
        _, has, ray = self.h.getDualRay()
        return np.asarray(ray, dtype=float) if has else None
