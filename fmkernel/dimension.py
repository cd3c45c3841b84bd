"""Affine dimension of a polytope by linear programming (paper §5; DESIGN §5).

The paper calls a contact state *n-dimensional* when the normals of its C-surfaces have rank
``t + 6 − n`` (:func:`rank_dimension`).  That count ignores the inequalities: a region
``{A_eq x = b_eq, A_ub x <= b_ub, lo <= x <= hi}`` can be flatter than its equations say when some
inequalities (or variable bounds) hold with equality at every point, the *implicit equalities*.
:func:`affine_hull` finds them and returns the true affine dimension

    dim = n − rank([A_eq; rows of the implicit equalities]).

Method (one LP per round, usually two rounds; :func:`affine_hulls` runs the rounds of many
polytopes in lockstep, one LP batch per round).  Every inequality row ``a_i x <= b_i`` (the
``A_ub`` rows, then the finite lower and upper bounds as rows ``−x_j <= −lo_j`` and
``x_j <= hi_j``) still *undecided* gets a slack variable ``0 <= s_i <= 1`` and the row becomes
``a_i x + s_i <= b_i``; the LP maximizes ``Σ s_i``.  Every row with ``s_i > 0`` at the optimum
is not an implicit equality and leaves the undecided set; when the optimum is 0 no point of the
polytope has slack on any undecided row, so all of them are implicit equalities.  Each round
decides at least one row, so there are at most ``m + 1`` rounds.

The average of the optimal points of all rounds has positive slack on every non-implicit row: it
is a relative-interior point (returned as :attr:`AffineHull.point`).

In exact mode the LPs are solved in rational arithmetic (``cdd-gmp`` by default) and every
comparison is exact; in float mode ``s_i > SLACK_TOL`` decides.  Certified mode
(:func:`certified_affine_hulls`) runs the rounds in float and proves their answer exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import FmkernelError
from .lp import LPProblem, LPResult, LPStatus, solve
from .numbers import Mode, as_exact_array, fmpq_to_fraction, to_fmpq, to_fmpq_mat
from .polytope import HPolytope

__all__ = [
    "SLACK_TOL",
    "AffineHull",
    "affine_hull",
    "affine_hulls",
    "certified_affine_hulls",
    "inequality_rows",
    "matrix_rank",
    "rank_dimension",
]

#: Float mode: a slack above this value marks a row as not an implicit equality.
SLACK_TOL = 1e-9

#: Float mode: relative singular-value threshold of :func:`matrix_rank`.
RANK_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class AffineHull:
    """The affine hull of a polytope ``P`` found by :func:`affine_hull`.

    Attributes
    ----------
    dimension : int
        Affine dimension of ``P`` (−1 when ``P`` is empty).
    implicit : tuple of str
        Labels of the inequality rows (see :func:`inequality_rows`) that hold with equality on
        all of ``P``.
    equalities : ndarray, shape (k, n)
        ``[A_eq; implicit rows]``: ``P`` spans ``{x : equalities x = rhs}``.
    rhs : ndarray, shape (k,)
    point : ndarray of shape (n,), or None
        A relative-interior point of ``P`` (Fractions in exact mode); None when ``P`` is empty.
    lp_count : int
        LPs solved.
    mode : Mode
    """

    dimension: int
    implicit: tuple[str, ...]
    equalities: np.ndarray
    rhs: np.ndarray
    point: np.ndarray | None
    lp_count: int
    mode: Mode

    @property
    def empty(self) -> bool:
        return self.dimension < 0


def matrix_rank(M: Any, mode: Mode) -> int:
    """Rank of a matrix (shape (k, n)): exact with python-flint, or by SVD in float mode.

    In float mode each row is scaled to unit max-norm first and singular values below
    ``RANK_RTOL`` times the largest count as zero.
    """
    A = np.asarray(M, dtype=object if mode is Mode.EXACT else float)
    if A.size == 0 or A.shape[0] == 0:
        return 0
    if mode is Mode.EXACT:
        return int(to_fmpq_mat(A).rank())
    scale = np.abs(A).max(axis=1)
    keep = scale > 0
    if not np.any(keep):
        return 0
    B = A[keep] / scale[keep, None]
    s = np.linalg.svd(B, compute_uv=False)
    return int(np.sum(s > RANK_RTOL * s[0]))


def rank_dimension(normals: Any, ambient_dim: int, mode: Mode = Mode.FLOAT) -> int:
    """The paper's dimension of a contact state (§5): ``ambient_dim − rank(normals)``.

    Parameters
    ----------
    normals : array_like, shape (k, n)
        The C-surface normals ``N_i`` of the state's primitive contacts (eq. (2)/(3) rows).
    ambient_dim : int
        ``n = t + 6`` (``t + 3`` in planar mode): the dimension of the generalized C-space.
    """
    return ambient_dim - matrix_rank(normals, mode)


def inequality_rows(poly: HPolytope) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """All inequality rows of ``poly`` including the finite variable bounds.

    Returns
    -------
    A : ndarray, shape (m, n)
        ``A_ub`` rows, then ``−e_j`` for each finite lower bound, then ``e_j`` for each finite
        upper bound.
    b : ndarray, shape (m,)
    labels : tuple of str
        The row's label in ``poly`` (``"ub[i]"`` when it has none), ``"lower[name]"``,
        ``"upper[name]"``.
    """
    exact = poly.mode is Mode.EXACT
    n = poly.space.dim
    lo, hi = poly.space.bounds(poly.mode)
    rows: list[list[Any]] = [list(r) for r in poly.A_ub]
    rhs: list[Any] = list(poly.b_ub)
    labels = [poly.labels_ub[i] if i < len(poly.labels_ub) and poly.labels_ub[i] else f"ub[{i}]"
              for i in range(poly.A_ub.shape[0])]
    zero: Any = Fraction(0) if exact else 0.0
    one: Any = Fraction(1) if exact else 1.0
    for j, v in enumerate(lo):
        if v is not None:
            r = [zero] * n
            r[j] = -one
            rows.append(r)
            rhs.append(-v)
            labels.append(f"lower[{poly.space.names[j]}]")
    for j, v in enumerate(hi):
        if v is not None:
            r = [zero] * n
            r[j] = one
            rows.append(r)
            rhs.append(v)
            labels.append(f"upper[{poly.space.names[j]}]")
    dt: Any = object if exact else float
    A = np.array(rows, dtype=dt).reshape(len(rows), n)
    b = np.array(rhs, dtype=dt).reshape(len(rows))
    return A, b, tuple(labels)


def _slack_lp(poly: HPolytope, A: np.ndarray, b: np.ndarray, undecided: Sequence[int]
              ) -> LPProblem:
    """max Σ s_i over ``{A_eq x = b_eq, A x + S s <= b, 0 <= s <= 1}`` (S picks ``undecided``)."""
    exact = poly.mode is Mode.EXACT
    n, m, k = poly.space.dim, A.shape[0], len(undecided)
    dt: Any = object if exact else float
    zero: Any = Fraction(0) if exact else 0.0
    one: Any = Fraction(1) if exact else 1.0
    S = np.full((m, k), zero, dtype=dt)
    for col, i in enumerate(undecided):
        S[i, col] = one
    A_ub = np.concatenate([A, S], axis=1) if m else np.zeros((0, n + k), dtype=dt)
    A_eq = np.concatenate([poly.A_eq, np.full((poly.A_eq.shape[0], k), zero, dtype=dt)], axis=1)
    names = list(poly.space.names)
    svars = [f"_s{i}" for i in range(k)]
    while set(svars) & set(names):
        svars = ["_" + s for s in svars]
    c = [zero] * n + [-one] * k
    bounds: list[Any] = [None] * n + [[zero, one]] * k
    return LPProblem.build(names + svars, A_eq=A_eq, b_eq=poly.b_eq, A_ub=A_ub, b_ub=b,
                           bounds=bounds, c=c, mode=poly.mode)


def affine_hull(
    poly: HPolytope,
    *,
    solve_fn: Callable[[LPProblem], LPResult] | None = None,
    backend: str | None = None,
) -> AffineHull:
    """Implicit equalities and true affine dimension of ``poly`` (see the module docstring).

    Parameters
    ----------
    poly : HPolytope
        Float or exact polytope; its space bounds are rows too.
    solve_fn : callable, optional
        ``LPProblem -> LPResult``; default :func:`fmkernel.lp.solve` with ``backend``.
    backend : str, optional
        LP backend name (default ``"highs"`` for float, ``"cdd-gmp"`` for exact polytopes).

    Returns
    -------
    AffineHull

    Raises
    ------
    FmkernelError
        When an LP ends in ERROR or UNBOUNDED (it cannot: the objective is bounded).
    """
    run = solve_fn if solve_fn is not None else (lambda p: solve(p, backend=backend))
    return affine_hulls([poly], solve_many_fn=lambda ps: [run(p) for p in ps])[0]


class _Hull:
    """Work state of one polytope in :func:`affine_hulls`."""

    def __init__(self, poly: HPolytope) -> None:
        self.poly = poly
        self.A, self.b, self.labels = inequality_rows(poly)
        self.undecided: list[int] | None = list(range(self.A.shape[0]))
        self.points: list[np.ndarray] = []
        self.lps = 0
        self.empty = False
        self.final: list[int] = []

    def lp(self) -> LPProblem:
        assert self.undecided is not None
        return _slack_lp(self.poly, self.A, self.b, self.undecided)

    def update(self, r: LPResult) -> None:
        """Take one round's answer; sets ``undecided = None`` when done (the rest implicit)."""
        assert self.undecided is not None
        exact = self.poly.mode is Mode.EXACT
        n = self.poly.space.dim
        self.lps += 1
        if r.status is LPStatus.INFEASIBLE:
            if not self.points:
                self.empty = True
                self.undecided = None
                return
            raise FmkernelError("affine_hull: a polytope found feasible became infeasible "
                                "(inconsistent LP backend answers)")
        if r.status is not LPStatus.OPTIMAL or r.witness is None:
            raise FmkernelError(f"affine_hull: LP ended in {r.status.value}: {r.message}")
        w = as_exact_array(list(r.witness)) if exact else np.asarray(r.witness, dtype=float)
        self.points.append(w[:n])
        s = w[n:]
        positive = {i for col, i in enumerate(self.undecided)
                    if (s[col] > 0 if exact else float(s[col]) > SLACK_TOL)}
        rest = [i for i in self.undecided if i not in positive]
        if not positive or not rest:
            self.final = rest
            self.undecided = None
        else:
            self.undecided = rest

    def result(self) -> AffineHull:
        poly, n = self.poly, self.poly.space.dim
        exact = poly.mode is Mode.EXACT
        if self.empty:
            dt: Any = object if exact else float
            return AffineHull(-1, (), np.zeros((0, n), dtype=dt), np.zeros(0, dtype=dt), None,
                              self.lps, poly.mode)
        implicit = list(self.final)
        E = np.concatenate([poly.A_eq, self.A[implicit]], axis=0) if implicit else poly.A_eq
        e = np.concatenate([poly.b_eq, self.b[implicit]]) if implicit else poly.b_eq
        if exact:
            point = np.array([sum((p[j] for p in self.points), Fraction(0)) / len(self.points)
                              for j in range(n)], dtype=object)
        else:
            point = np.mean(np.stack(self.points), axis=0)
        dim = n - matrix_rank(E, poly.mode)
        return AffineHull(dim, tuple(self.labels[i] for i in implicit), E, e, point, self.lps,
                          poly.mode)


def affine_hulls(
    polys: Sequence[HPolytope],
    *,
    solve_many_fn: Callable[[list[LPProblem]], Sequence[LPResult]] | None = None,
    backend: str | None = None,
) -> list[AffineHull]:
    """:func:`affine_hull` of several polytopes, the rounds run in lockstep as LP batches.

    Round k solves the k-th slack LP of every polytope not yet finished in one call of
    ``solve_many_fn`` (default: the backend's ``solve_many`` when it has one, else one
    :func:`fmkernel.lp.solve` per problem).  Usually two rounds in all.
    """
    hulls = [_Hull(p) for p in polys]
    if solve_many_fn is None:
        solve_many_fn = _default_batch(polys, backend)
    while True:
        todo = [h for h in hulls if h.undecided is not None]
        if not todo:
            break
        results = solve_many_fn([h.lp() for h in todo])
        for h, r in zip(todo, results, strict=True):
            h.update(r)
    return [h.result() for h in hulls]


def _default_batch(polys: Sequence[HPolytope], backend: str | None
                   ) -> Callable[[list[LPProblem]], Sequence[LPResult]]:
    from .registry import get_registry

    exact = any(p.mode is Mode.EXACT for p in polys)
    be = get_registry().lp_backend(backend or ("cdd-gmp" if exact else "highs"))
    many = getattr(be, "solve_many", None)
    if many is not None:
        return lambda ps: list(many(ps))
    return lambda ps: [be.solve(p) for p in ps]


# ---------------------------------------------------------------------------------------------
# certified mode: float rounds, the answer proved exactly
# ---------------------------------------------------------------------------------------------

def certified_affine_hulls(
    polys: Sequence[HPolytope],
    *,
    backend: str | None = None,
) -> list[AffineHull]:
    """:func:`affine_hulls` of exact polytopes, decided in float and proved exactly.

    The rounds run in float (``backend``, default HiGHS) and give the implicit rows ``I`` and a
    relative-interior point.  Both halves of the answer are then proved exactly:

    * **the other rows are not implicit**: the float point is moved exactly onto
      ``[A_eq; A_I] x = [b_eq; b_I]`` (``k`` pivot coordinates re-solved with ``fmpq_mat``, the
      others kept at their binary values) and every other row is checked strict,
      ``a_i x < b_i``, in rationals;
    * **the rows of I are implicit**: a certified witness (``fmkernel.lp.solve(...,
      certify=True)``) of ``y_I >= 1``, ``A_Iᵀ y + A_eqᵀ u = 0``, ``b_I·y + b_eq·u = 0``: for
      every ``x`` of the polytope ``Σ y_i (b_i − a_i x) = 0`` with every term ``>= 0``, so every
      ``a_i x = b_i``.

    Then ``dimension = n − rank([A_eq; A_I])`` exactly.  A polytope for which either proof
    fails (a float rank or slack decision within rounding of a boundary) is decided by
    :func:`affine_hulls` in exact arithmetic (``cdd-gmp``).

    Parameters
    ----------
    polys : sequence of HPolytope
        Exact polytopes (their rows are read at their exact values).
    backend : str, optional
        The float backend of the rounds.

    Returns
    -------
    list of AffineHull
        Exact mode: the same dimensions and implicit rows as :func:`affine_hulls` with an
        exact backend; ``lp_count`` counts the float rounds and the certified solve.
    """
    floats = [p.to_mode(Mode.FLOAT) for p in polys]
    hulls = [_Hull(p) for p in floats]
    batch = _default_batch(floats, backend)
    while True:
        todo = [h for h in hulls if h.undecided is not None]
        if not todo:
            break
        for h, r in zip(todo, batch([h.lp() for h in todo]), strict=True):
            try:
                h.update(r)
            except FmkernelError:
                h.undecided, h.empty = None, True      # decided exactly below
    out: list[AffineHull | None] = []
    for P, h in zip(polys, hulls, strict=True):
        out.append(None if h.empty or not h.points else _prove_hull(P, h))
    redo = [k for k, v in enumerate(out) if v is None]
    if redo:
        exact = affine_hulls([polys[k] for k in redo])
        for k, v in zip(redo, exact, strict=True):
            out[k] = v
    return [v for v in out if v is not None]


def _prove_hull(P: HPolytope, h: _Hull) -> AffineHull | None:
    """The float hull ``h`` of ``P`` proved exactly (see :func:`certified_affine_hulls`)."""
    from .lp import solve as lp_solve

    A, b, labels = inequality_rows(P.to_mode(Mode.EXACT))
    n = P.space.dim
    implicit = list(h.final)
    Aeq = np.asarray(P.A_eq, dtype=object).reshape(-1, n)
    beq = np.asarray(P.b_eq, dtype=object).reshape(-1)
    E = np.concatenate([Aeq, A[implicit]], axis=0) if implicit else Aeq
    e = np.concatenate([beq, b[implicit]]) if implicit else beq
    x = _snapped(np.mean(np.stack([np.asarray(p, dtype=float) for p in h.points]), axis=0),
                 E, e)
    if x is None:
        return None
    rest = sorted(set(range(A.shape[0])) - set(implicit))
    vals = _row_values(A[rest], b[rest], x)    # sign of a_i x − b_i, exactly
    if any(v >= 0 for v in vals):              # strict slack on every other row
        return None
    lps = h.lps
    if implicit:
        k, q = len(implicit), Aeq.shape[0]
        # variables (y_I, u): A_I^T y + A_eq^T u = 0, b_I·y + b_eq·u = 0, y >= 1
        rows = [[*(A[i][j] for i in implicit), *(Aeq[t][j] for t in range(q))]
                for j in range(n)]
        rows.append([*(b[i] for i in implicit), *(beq[t] for t in range(q))])
        p = LPProblem.build([f"y{i}" for i in range(k)] + [f"u{t}" for t in range(q)],
                            A_eq=rows, b_eq=[Fraction(0)] * (n + 1),
                            bounds=[(Fraction(1), None)] * k + [None] * q, mode=Mode.EXACT)
        r = lp_solve(p, certify=True)
        lps += 1
        if r.status is not LPStatus.FEASIBLE or not r.certified:
            return None
    dim = n - matrix_rank(E, Mode.EXACT)
    return AffineHull(dim, tuple(labels[i] for i in implicit), E, e,
                      np.array(x, dtype=object), lps, Mode.EXACT)


def _snapped(x: np.ndarray, E: np.ndarray, e: np.ndarray) -> list[Fraction] | None:
    """``x`` moved exactly onto ``E x = e`` (exact rows, shape (k, n)), or None.

    The coordinates of ``x`` are read at their binary values; a maximal independent set of
    rows and as many pivot columns are picked by float QR with column pivoting, those
    coordinates re-solved exactly (``flint.fmpq_mat``) with the others held, and every row of
    ``E`` (dependent ones too) is then checked to hold exactly."""
    import flint
    from scipy.linalg import qr

    n = x.shape[0]
    xs = [Fraction(float(v)) for v in x]
    if E.shape[0] == 0:
        return xs
    Ef = np.asarray(E, dtype=float)
    _, R, prow = qr(Ef.T, mode="economic", pivoting=True)     # independent rows
    d = np.abs(np.diagonal(R))
    k = int(np.count_nonzero(d > 1e-9 * (d[0] if d.size else 1.0)))
    if k == 0:
        return xs if all(v == 0 for v in e) else None
    rows = [int(i) for i in prow[:k]]
    _, _, pcol = qr(Ef[rows], mode="economic", pivoting=True)   # as many pivot columns
    J = [int(j) for j in pcol[:k]]
    hold = [j for j in range(n) if j not in J]
    M = flint.fmpq_mat(k, k, [to_fmpq(E[i][j]) for i in rows for j in J])
    rhs = flint.fmpq_mat(k, 1, [to_fmpq(Fraction(e[i]) - sum((Fraction(E[i][j]) * xs[j]
                                                         for j in hold), Fraction(0)))
                                for i in rows])
    try:
        z = M.solve(rhs)
    except ZeroDivisionError:
        return None
    for t, j in enumerate(J):
        xs[j] = fmpq_to_fraction(z[t, 0])
    if any(v != 0 for v in _row_values(E, e, xs)):
        return None
    return xs


def _row_values(A: np.ndarray, b: np.ndarray, x: Sequence[Fraction]) -> list[int]:
    """Integers with the signs of ``a_i·x − b_i`` (exact rows scaled to integers, ``x`` over
    one denominator, one ``fmpz_mat`` product)."""
    import math

    import flint

    if A.shape[0] == 0:
        return []
    Dx = math.lcm(*(v.denominator for v in x))
    X = [v.numerator * (Dx // v.denominator) for v in x]
    ints: list[int] = []
    for row, rhs in zip(A.tolist(), b.tolist(), strict=True):
        fr = [Fraction(v) for v in (*row, rhs)]
        L = math.lcm(*(v.denominator for v in fr))
        ints += [v.numerator * (L // v.denominator) for v in fr[:-1]]
        ints.append(-fr[-1].numerator * (L // fr[-1].denominator))
    G = flint.fmpz_mat(A.shape[0], len(x) + 1, ints)
    return [int(v) for v in (G * flint.fmpz_mat(len(x) + 1, 1, [*X, Dx])).entries()]
