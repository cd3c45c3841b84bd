"""Certified mode on problems whose answer is known by construction.

Every certified answer is verified here with Fractions by hand (``_feasible`` /
``_farkas_ok``), independently of :mod:`fmkernel.exactcheck`.
"""

from __future__ import annotations

import dataclasses
import random
from fractions import Fraction as Fr

import numpy as np
import pytest
from fmkernel_plugins import certifier_flint
from fmkernel_plugins.certifier_flint import certify
from lp_cases import farkas_defect, witness_violation

from fmkernel.hookspecs import hookimpl
from fmkernel.lp import Farkas, LPProblem, LPResult, LPStatus, solve
from fmkernel.numbers import Mode
from fmkernel.registry import get_registry


def _dot(r, x):
    return sum((Fr(a) * Fr(v) for a, v in zip(r, x, strict=True)), Fr(0))


def _feasible(p: LPProblem, x) -> bool:
    return witness_violation(p, x) == 0


def _farkas_ok(p: LPProblem, f) -> bool:
    sign, identity, value = farkas_defect(p, f)
    return sign == 0 and identity == 0 and value < 0


def _assert_certified(p: LPProblem, r: LPResult, feasible: bool) -> None:
    assert r.certified and r.exact
    assert r.backend.startswith("certified(")
    if feasible:
        assert r.status is LPStatus.FEASIBLE
        assert all(isinstance(v, Fr) for v in r.witness)
        assert _feasible(p, r.witness)
    else:
        assert r.status is LPStatus.INFEASIBLE
        assert r.farkas is not None and r.farkas.exact
        assert all(isinstance(v, Fr) for part in (r.farkas.eq, r.farkas.ub, r.farkas.lower,
                                                  r.farkas.upper) for v in part)
        assert _farkas_ok(p, r.farkas)


def single_point(rng: np.random.Generator, n: int, gap: Fr = Fr(0), mode: Mode = Mode.EXACT):
    """``A x <= A x0`` and ``−1ᵀA x <= −1ᵀA x0 − gap``: exactly {x0} for gap 0 (A invertible),
    empty for gap > 0, a tiny simplex for gap < 0.  x0 has thirds (not binary)."""
    while True:
        A = rng.integers(-9, 10, (n, n))
        if abs(np.linalg.det(A)) > 0.5:
            break
    x0 = [Fr(int(v), 3) for v in rng.integers(-20, 21, n)]
    b = [_dot(r, x0) for r in A.tolist()]
    s = A.sum(axis=0)
    A_ub = [*A.tolist(), (-s).tolist()]
    b_ub = [*b, -sum(b) - gap]
    p = LPProblem.build([f"x{j}" for j in range(n)], A_ub=A_ub, b_ub=[str(v) for v in b_ub],
                        bounds=[[-10, 10]] * n, mode=mode)
    return p, x0


def test_single_point_feasible_set_gives_the_exact_point():
    rng = np.random.default_rng(5)
    for _ in range(5):
        p, x0 = single_point(rng, 12)
        float_r = get_registry().lp_backend("highs").solve(p)
        assert float_r.status is LPStatus.FEASIBLE
        # the float point cannot be x0 (thirds are not binary): the float answer is inexact
        assert [Fr(v) for v in float_r.witness] != x0
        r = certify(p)
        _assert_certified(p, r, feasible=True)
        assert list(r.witness) == x0
        assert r.message == certifier_flint.PATH_BASIS


def test_infeasible_by_a_hair_is_certified_infeasible_although_highs_says_feasible():
    rng = np.random.default_rng(6)
    wrong_float = 0
    for _ in range(4):
        p, _ = single_point(rng, 12, gap=Fr(1, 10**12))
        float_r = get_registry().lp_backend("highs").solve(p)
        wrong_float += float_r.status is not LPStatus.INFEASIBLE
        r = certify(p)
        _assert_certified(p, r, feasible=False)
    assert wrong_float > 0          # HiGHS' tolerance (1e-7) misjudges these: the test bites


def test_feasible_by_a_hair_is_certified_feasible():
    rng = np.random.default_rng(7)
    for _ in range(4):
        p, _ = single_point(rng, 12, gap=Fr(-1, 10**12))
        _assert_certified(p, certify(p), feasible=True)


def test_float_problem_is_certified_at_its_binary_values():
    # x + y = 0.3 and x >= 0.1, y >= 0.2: true for the decimals, but in binary
    # fl(0.1) + fl(0.2) > fl(0.3), so the float problem is infeasible.
    assert Fr(0.1) + Fr(0.2) > Fr(0.3)
    p = LPProblem.build(["x", "y"], A_eq=[[1, 1]], b_eq=[0.3], bounds=[[0.1, 1], [0.2, 1]])
    r = certify(p)
    _assert_certified(p, r, feasible=False)
    pe = LPProblem.build(["x", "y"], A_eq=[[1, 1]], b_eq=["0.3"],
                         bounds=[["0.1", 1], ["0.2", 1]], mode=Mode.EXACT)
    r = certify(pe)
    _assert_certified(pe, r, feasible=True)
    assert list(r.witness) == [Fr(1, 10), Fr(2, 10)]


def test_each_path_is_taken():
    # interior point, no equalities: the float point itself
    p = LPProblem.build(["x", "y"], A_ub=[[1, 1]], b_ub=[1], bounds=[[0, 1], [0, 1]],
                        mode=Mode.EXACT)
    r = certify(p)
    _assert_certified(p, r, True)
    assert r.message == certifier_flint.PATH_FLOAT
    # a vertex of a full-dimensional set with an equality: moved inside
    p = LPProblem.build(["x", "y", "z"], A_eq=[["1/3", 1, 1]], b_eq=["1/7"],
                        A_ub=[[1, -1, 0]], b_ub=["1/11"], bounds=[[-1, 1]] * 3,
                        mode=Mode.EXACT)
    r = certify(p)
    _assert_certified(p, r, True)
    assert r.message == certifier_flint.PATH_INSIDE
    # infeasible with a clear margin: the dual ray
    p = LPProblem.build(["x", "y"], A_ub=[[1, 1], [-1, -1]], b_ub=[1, -2],
                        bounds=[[0, None], [None, None]], mode=Mode.EXACT)
    r = certify(p)
    _assert_certified(p, r, False)
    assert r.message == certifier_flint.PATH_FARKAS


def test_messages_cover_the_named_paths():
    seen = set()
    rng = np.random.default_rng(8)
    for gap in (Fr(0), Fr(1, 10**12), Fr(-1, 10**3), Fr(1)):
        p, _ = single_point(rng, 8, gap=gap)
        seen.add(certify(p).message)
    assert certifier_flint.PATH_BASIS in seen
    assert certifier_flint.PATH_FARKAS in seen
    # infeasible by 1e-12: HiGHS accepts a point, the exact basis solution violates a row,
    # and that row written in the active rows gives the Farkas vector
    assert certifier_flint.PATH_FARKAS_BASIS in seen


class _Broken:
    """A float backend that always fails: certified mode must still decide, exactly."""

    name = "broken"
    exact = False

    def available(self):
        return True, ""

    def solve(self, problem):
        return LPResult(LPStatus.ERROR, backend=self.name, native_status="boom",
                        message="always fails")


class _BrokenPlugin:
    @hookimpl
    def fmkernel_register_lp_backends(self, register):
        register(_Broken())


def test_fallback_cdd_gmp_when_the_float_solve_fails(fresh_registry):
    fresh_registry.reset_registry(plugins=[_BrokenPlugin()], load_entry_points=True)
    rng = np.random.default_rng(10)
    for gap, feasible in ((Fr(0), True), (Fr(1, 10**12), False)):
        p, x0 = single_point(rng, 8, gap=gap)
        r = certify(p, backend="broken")
        _assert_certified(p, r, feasible)
        assert r.message.startswith(certifier_flint.PATH_CDD)
        assert r.backend == "certified(broken)"
        if feasible:
            assert list(r.witness) == x0


class _Misled:
    """HiGHS's answer with a wrong active set: one active row of the vertex swapped for a
    bound the point is far from, so every proof from the float basis fails and the exact
    simplex has to pivot from it."""

    name = "misled"
    exact = False

    def available(self):
        return True, ""

    def solve(self, problem):
        r = get_registry().lp_backend("highs").solve(problem)
        if r.basis is None:
            return r
        rows = list(r.basis["row_status"])
        cols = list(r.basis["col_status"])
        k = next(i for i, st in enumerate(rows) if st != "basic")
        rows[k] = "basic"
        j = next(j for j, st in enumerate(cols) if st == "basic")
        cols[j] = "lower"
        return dataclasses.replace(r, basis={"row_status": rows, "col_status": cols})


class _MisledPlugin:
    @hookimpl
    def fmkernel_register_lp_backends(self, register):
        register(_Misled())


def test_exact_simplex_pivots_from_a_wrong_float_basis(fresh_registry):
    """The single point {x0} (thirds, not binary) with a wrong float basis: the fast paths
    cannot prove it; the exact simplex started from that basis pivots to x0 itself (the only
    feasible point, known by construction)."""
    fresh_registry.reset_registry(plugins=[_MisledPlugin()], load_entry_points=True)
    rng = np.random.default_rng(11)
    for _ in range(3):
        p, x0 = single_point(rng, 8)
        r = certify(p, backend="misled")
        _assert_certified(p, r, True)
        assert r.message.startswith(certifier_flint.PATH_SIMPLEX), r.message
        assert list(r.witness) == x0
    p, _ = single_point(rng, 8, gap=Fr(1, 10**12))       # empty by 1e-12
    r = certify(p, backend="misled")
    _assert_certified(p, r, False)


def _random_box_problem(rnd: random.Random, kind: str) -> LPProblem:
    """Kernel-sized problems (12–18 variables, 1–4 equalities, a box, 26–60 rows)."""
    n = rnd.randint(12, 18)
    m_eq = rnd.randint(1, 4)
    m_ub = rnd.randint(26, 60) - 2 * n if rnd.random() < 0.5 else rnd.randint(10, 30)
    m_ub = max(m_ub, 4)
    q = lambda: Fr(rnd.randint(-999, 999), 1000)  # noqa: E731
    x0 = [q() / 2 for _ in range(n)]
    A_eq = [[q() for _ in range(n)] for _ in range(m_eq)]
    A_ub = [[q() for _ in range(n)] for _ in range(m_ub)]
    b_eq = [_dot(r, x0) for r in A_eq]
    b_ub = [_dot(r, x0) + abs(q()) for r in A_ub]
    if kind == "shifted-cut":                       # x0's cut pushed past the whole box
        A_ub.append([-v for v in A_ub[0]])
        b_ub.append(-b_ub[0] - Fr(1, 100))
    return LPProblem.build([f"x{j}" for j in range(n)], A_eq=A_eq, b_eq=b_eq, A_ub=A_ub,
                           b_ub=b_ub, bounds=[[-1, 1]] * n, mode=Mode.EXACT)


@pytest.mark.parametrize("kind", ["interior", "shifted-cut"])
def test_kernel_sized_random_problems_agree_with_construction(kind):
    rnd = random.Random(21)
    for _ in range(15):
        p = _random_box_problem(rnd, kind)
        r = certify(p)
        _assert_certified(p, r, feasible=(kind == "interior"))


def test_float_problems_agree_with_cdd_gmp():
    rnd = random.Random(22)
    cdd = get_registry().lp_backend("cdd-gmp")
    for k in range(12):
        pe = _random_box_problem(rnd, "interior" if k % 2 else "shifted-cut")
        p = pe.float_view                           # binary values
        r = certify(p)
        truth = cdd.solve(p)
        assert r.status.has_point == truth.status.has_point
        _assert_certified(p, r, feasible=truth.status.has_point)


def test_float_backend_choice_and_exact_backend():
    p = LPProblem.build(["x"], A_ub=[[3]], b_ub=[1], bounds=[[0, None]], mode=Mode.EXACT)
    r = certify(p, backend="cdd")
    _assert_certified(p, r, True)
    assert r.backend == "certified(cdd)"
    r = certify(p, backend="cdd-gmp")
    _assert_certified(p, r, True)
    r = solve(p, certify=True)                      # through fmkernel.lp.solve
    _assert_certified(p, r, True)
    q = LPProblem.build(["x"], A_ub=[[3], [-1]], b_ub=[1, -1], mode=Mode.EXACT)  # x<=1/3, x>=1
    for name in ("cdd", "cdd-gmp", "highs"):
        _assert_certified(q, certify(q, backend=name), False)


def test_objective_is_solved_exactly_by_the_fallback():
    # minimize −x − y over x + 2y <= 1, 3x + y <= 1, x, y >= 0: optimum at (1/5, 2/5)
    p = LPProblem.build(["x", "y"], A_ub=[[1, 2], [3, 1]], b_ub=[1, 1],
                        bounds=[[0, None], [0, None]], c=[-1, -1], mode=Mode.EXACT)
    r = certify(p)
    assert r.certified and r.status is LPStatus.OPTIMAL
    assert list(r.witness) == [Fr(1, 5), Fr(2, 5)] and r.objective == Fr(-3, 5)
    assert r.message.startswith(certifier_flint.PATH_CDD)


class _NoExactPlugin:
    """The broken float backend and the certifier, but no cdd-gmp: no fallback."""

    @hookimpl
    def fmkernel_register_lp_backends(self, register):
        register(_Broken())

    @hookimpl
    def fmkernel_register_certifiers(self, register):
        register(certifier_flint.FlintCertifier())


def test_missing_fallback_gives_an_error_not_a_float_verdict(fresh_registry):
    fresh_registry.reset_registry(plugins=[_NoExactPlugin()], load_entry_points=False)
    p, _ = single_point(np.random.default_rng(9), 8)
    r = certify(p, backend="broken")
    assert r.status is LPStatus.ERROR and not r.certified and not r.exact
    assert "cdd-gmp" in r.message and "not usable" in r.message


def test_unknown_float_backend_raises():
    from fmkernel.errors import BackendUnavailableError

    p = LPProblem.build(["x"], A_ub=[[1]], b_ub=[1])
    with pytest.raises(BackendUnavailableError, match="nope"):
        certify(p, backend="nope")


def test_noisy_dual_ray_on_free_columns_is_snapped():
    # x + y <= 1 and −x − y <= −2 with x, y free: y_ub = (1, 1) proves 0 <= −1.
    p = LPProblem.build(["x", "y"], A_ub=[[1, 1], [-1, -1]], b_ub=[1, -2], mode=Mode.EXACT)
    noisy = Farkas(np.zeros(0), np.array([1.0 + 1e-13, 1.0]), np.zeros(2), np.zeros(2))
    # at its binary values the noise leaves 1e-13 in the free columns: nothing absorbs it
    assert certifier_flint.farkas_from_float(p, noisy) is None
    num, t = certifier_flint.farkas_from_float(p, noisy, snap=10**6)
    y = [Fr(v, t) for v in num]
    assert y[0] == y[1] > 0 and y[2:] == [0, 0, 0, 0]        # ub rows, then lower, upper
    assert _farkas_ok(p, Farkas(np.zeros(0, dtype=object), np.array(y[:2], dtype=object),
                                np.array(y[2:4], dtype=object), np.array(y[4:], dtype=object)))


# --------------------------------------------------------------------------------------------
# regressions
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_free_variables_are_certified(mode):
    # reported: NaN, then OverflowError, on unbounded (free) columns in an earlier edit
    cases = [
        # x + y = 1, x − y <= 3, all free: feasible (a vertex needs free columns to move)
        (dict(A_eq=[[1, 1]], b_eq=[1], A_ub=[[1, -1]], b_ub=[3]), None, True),
        # x + y <= 1, −x − y <= −2, x free, y >= 0: infeasible, y_ub = (1, 1)
        (dict(A_ub=[[1, 1], [-1, -1]], b_ub=[1, -2]), [None, [0, None]], False),
        # x − 2y = 0, x + y <= 3/2 (not binary), x >= 1/3, y free: feasible
        (dict(A_eq=[[1, -2]], b_eq=[0], A_ub=[[1, 1]], b_ub=["3/2"]), [["1/3", None], None],
         True),
        # a single point with a free column: x + y = 1, x − y = 1/3, y <= 1/3, −y <= −1/3
        (dict(A_eq=[[1, 1], [1, -1]], b_eq=[1, "1/3"], A_ub=[[0, 1], [0, -1]],
              b_ub=["1/3", "-1/3"]), None, True),
    ]
    for kw, bounds, feasible in cases:
        if mode is Mode.FLOAT:
            kw = {k: (np.array([[float(Fr(v)) for v in r] for r in val]) if k.startswith("A")
                      else [float(Fr(v)) for v in val]) for k, val in kw.items()}
            bounds = None if bounds is None else [
                None if b is None else [None if v is None else float(Fr(v)) for v in b]
                for b in bounds]
        p = LPProblem.build(["x", "y"], bounds=bounds, mode=mode, **kw)
        truth = get_registry().lp_backend("cdd-gmp").solve(p)
        assert truth.status.has_point is feasible or mode is Mode.FLOAT
        r = certify(p)
        _assert_certified(p, r, truth.status.has_point)


def test_hair_infeasible_is_certified_from_the_float_basis():
    # HiGHS accepts a point violating the cut by less than its tolerance; the float basis
    # gives λ, and the rounded y = e_r − λ is completed and proved exactly
    rng = np.random.default_rng(11)
    paths = set()
    for _ in range(6):
        p, _ = single_point(rng, 10, gap=Fr(1, 10**10), mode=Mode.FLOAT)
        r = certify(p)
        _assert_certified(p, r, feasible=False)
        paths.add(r.message)
    assert certifier_flint.PATH_FARKAS_BASIS in paths


def test_unbounded_or_infeasible_inside_extra_rows_keeps_the_objective(monkeypatch):
    # reported: after "infeasible or unbounded" the backend reloaded the model without its
    # objective, which silently changed the shared model for the rest of the batch
    import highspy
    from fmkernel_plugins import lp_highs

    be = lp_highs.HighsBackend()
    h = be._get_highs()
    real = h.getModelStatus
    calls = {"n": 0}

    def first_ambiguous():
        calls["n"] += 1
        return highspy.HighsModelStatus.kUnboundedOrInfeasible if calls["n"] == 1 else real()

    monkeypatch.setattr(h, "getModelStatus", first_ambiguous)
    # minimize −x − z over 0 <= x <= 5, z >= 0 (a row) and each block's rows
    base = LPProblem.build(["x", "z"], A_ub=[[0, -1]], b_ub=[0], bounds=[[0, 5], None],
                           c=[-1, -1])
    res = be.solve_with_extra_rows(base, [([[1, 0]], [-1]),          # x <= −1: infeasible
                                          ([[0, 1]], [4]),           # by hand: (5, 4), −9
                                          ([[0, 1], [1, 1]], [4, 6])])  # by hand: −6
    assert res[0].status is LPStatus.INFEASIBLE
    assert res[1].status is LPStatus.OPTIMAL and res[1].objective == -9
    assert list(res[1].witness) == [5, 4]
    assert res[2].status is LPStatus.OPTIMAL and res[2].objective == -6
    assert be.solve(base.with_objective([-1, 0])).objective == -5   # the model is intact


def test_batch_path_gives_the_construction_answers_with_exact_proofs():
    """``solve_many(..., certify=True)`` (float solves first, proofs after) is right on every
    problem: the answer known by construction, each proof checked by hand in the test."""
    from fmkernel.lp import solve_many

    rnd = random.Random(23)
    kinds = ["interior", "shifted-cut"] * 8
    problems = [_random_box_problem(rnd, k) for k in kinds]
    problems.append(problems[0].with_objective([1] + [0] * (problems[0].n - 1)))
    results = solve_many(problems, certify=True)
    assert len(results) == len(problems)
    for p, k, r in zip(problems, kinds, results[:-1], strict=False):
        _assert_certified(p, r, feasible=(k == "interior"))
    assert results[-1].status is LPStatus.OPTIMAL and results[-1].certified
