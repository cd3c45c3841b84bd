"""Tests of the LP backend plugins ``highs``, ``cdd`` and ``cdd-gmp``.

Answers come from the construction of each problem (``lp_cases``): a construction point checked
with Fractions, or construction Farkas multipliers checked with Fractions.  Backend results are
verified with the exact checkers of ``lp_cases`` (no backend or certifier code).
"""

from __future__ import annotations

import re
import subprocess
import sys
import types
from fractions import Fraction

import highspy
import numpy as np
import pytest
from fmkernel_plugins import lp_cdd, lp_highs
from lp_cases import (
    REPO,
    Case,
    exact_farkas,
    farkas_defect,
    hand_cases,
    lp_suite,
    suite_cases,
    witness_violation,
)

from fmkernel.errors import BackendUnavailableError
from fmkernel.lp import Farkas, LPProblem, LPStatus, solve
from fmkernel.numbers import Mode

BACKENDS = ["highs", "cdd", "cdd-gmp"]
#: Float backends may violate rows by their feasibility tolerance (HiGHS: 1e-7 absolute).
FLOAT_TOL = Fraction(1, 10**6)


def make_backend(name: str) -> object:
    if name == "highs":
        return lp_highs.HighsBackend()
    return lp_cdd.CddBackend(exact=(name == "cdd-gmp"))


@pytest.fixture(scope="module")
def backends() -> dict[str, object]:
    return {name: make_backend(name) for name in BACKENDS}


@pytest.fixture(scope="module")
def cases() -> list[Case]:
    return suite_cases(60) + hand_cases()


def assert_valid_witness(case: Case, r: object, exact: bool) -> None:
    assert r.witness is not None, case.name
    viol = witness_violation(case.problem, r.witness)
    if exact:
        assert viol == 0, (case.name, viol)
        assert all(isinstance(v, Fraction) for v in r.witness)
    else:
        assert viol <= FLOAT_TOL, (case.name, float(viol))


def assert_valid_farkas(case: Case, r: object, exact: bool) -> None:
    assert r.farkas is not None, (case.name, r.message)
    sign, identity, value = farkas_defect(case.problem, r.farkas)
    if exact:
        assert r.farkas.exact
        assert (sign, identity) == (0, 0) and value < 0, case.name
    else:
        # exact evaluation of the float multipliers: residuals at rounding level, value < 0
        scale = 1 + max(abs(float(v)) for v in np.concatenate(
            [r.farkas.eq, r.farkas.ub, r.farkas.lower, r.farkas.upper]))
        assert sign == 0, case.name
        assert identity <= Fraction(1, 10**9) * Fraction(scale), (case.name, float(identity))
        assert value < 0, (case.name, float(value))


# ------------------------------------------------------------------------------------------
# the cases themselves (checked without any solver)
# ------------------------------------------------------------------------------------------
def test_cases_are_right_by_construction(cases: list[Case]) -> None:
    cats = set()
    for case in cases:
        cats.add(case.name.split(":")[-1])
        if case.feasible:
            assert witness_violation(case.problem, case.witness) == 0, case.name
        else:
            sign, identity, value = farkas_defect(case.problem, case.farkas)
            assert (sign, identity) == (0, 0) and value < 0, case.name
    assert set(lp_suite().CATEGORIES) <= cats


def test_suite_data_is_exactly_dyadic_and_sized() -> None:
    S = lp_suite()
    for sp in S.make_suite(60):
        p = sp.problem
        assert 12 <= p.n <= 18 and 1 <= p.m_eq <= 4
        assert 26 <= p.m_ub + 2 * p.n <= 60
        assert all(v is not None for v in (*p.lower, *p.upper))
        # float → Fraction is the binary value; a dyadic with a small denominator means the
        # construction's rational data survived the float representation unchanged
        for v in (*p.A_ub.ravel(), *p.b_ub, *p.A_eq.ravel(), *p.b_eq):
            assert Fraction(float(v)).denominator <= 2**46
        if sp.category == "infeasible_hair":
            assert 1e-14 < sp.gap <= 1.1e-7
            sign, identity, value = farkas_defect(p, sp.farkas)
            assert (sign, identity) == (0, 0)
            assert value == -Fraction(sp.gap)       # infeasible by exactly the gap


def test_single_point_category_has_a_vertex() -> None:
    """The tight rows at x0 of a single-point problem have full rank (x0 is a vertex)."""
    import flint

    for sp in lp_suite().make_suite(24):
        if sp.category != "single_point":
            continue
        e = sp.problem.exact_view
        x = [Fraction(v) for v in sp.witness]
        tight = [list(e.A_ub[i]) for i in range(e.m_ub)
                 if sum((a * v for a, v in zip(e.A_ub[i], x, strict=True)), Fraction(0))
                 == e.b_ub[i]]
        rows = [list(r) for r in e.A_eq] + tight
        M = flint.fmpq_mat(len(rows), e.n, [flint.fmpq(q.numerator, q.denominator)
                                             for r in rows for q in r])
        assert M.rank() == e.n


# ------------------------------------------------------------------------------------------
# verdicts, witnesses and Farkas vectors against the construction
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", BACKENDS)
def test_backend_verdicts_witnesses_and_farkas(name: str, backends: dict, cases: list[Case]
                                               ) -> None:
    be = backends[name]
    exact = name == "cdd-gmp"
    checked = 0
    for case in cases:
        if not exact and case.feasible is False and case.gap <= 1e-6:
            continue  # infeasible by less than float tolerances: only cdd-gmp must be right
        r = be.solve(case.problem)
        assert r.backend == name and r.exact is exact
        if case.feasible:
            assert r.status is LPStatus.FEASIBLE, (case.name, r.status, r.message)
            assert_valid_witness(case, r, exact)
        else:
            assert r.status is LPStatus.INFEASIBLE, (case.name, r.status, r.message)
            assert_valid_farkas(case, r, exact)
        checked += 1
    assert checked >= 50


def test_tiny_gaps_only_exact_backend_must_be_right(backends: dict) -> None:
    hair = [c for c in suite_cases(60) + hand_cases() if not c.feasible and c.gap < 1e-7]
    assert len(hair) >= 10
    for case in hair:
        r = backends["cdd-gmp"].solve(case.problem)
        assert r.status is LPStatus.INFEASIBLE and r.exact
        assert_valid_farkas(case, r, exact=True)
    # the float backends do return a verdict (no error) on every one of them
    for name in ("highs", "cdd"):
        for case in hair:
            assert backends[name].solve(case.problem).status in (LPStatus.FEASIBLE,
                                                                 LPStatus.INFEASIBLE)


def test_backends_agree_on_shared_cases(backends: dict, cases: list[Case]) -> None:
    for case in cases:
        if case.gap <= 1e-6 and not case.feasible:
            continue
        verdicts = {name: backends[name].solve(case.problem).status for name in BACKENDS}
        assert len(set(verdicts.values())) == 1, (case.name, verdicts)


def test_exact_problems_are_solved_in_exact_arithmetic(backends: dict) -> None:
    touch = next(c for c in hand_cases() if c.name == "thirds_touch")
    r = backends["cdd-gmp"].solve(touch.problem)
    assert r.status is LPStatus.FEASIBLE and list(r.witness) == [Fraction(1, 3)]
    # a float problem goes to cdd-gmp through its exact view: the binary value of 0.1
    p = LPProblem.build(["x"], A_eq=[[1]], b_eq=[0.1])
    r = backends["cdd-gmp"].solve(p)
    assert r.witness[0] == Fraction(0.1) != Fraction(1, 10)


# ------------------------------------------------------------------------------------------
# optimization, unbounded, trivial shapes
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", BACKENDS)
def test_optimum_by_hand(name: str, backends: dict) -> None:
    # min -x - 2y on x, y >= 0, x + y <= 1: vertices (0,0), (1,0), (0,1): best (0,1), value -2
    p = LPProblem.build(["x", "y"], A_ub=[[1, 1]], b_ub=[1], bounds=[[0, None], [0, None]],
                        c=[-1, -2])
    r = backends[name].solve(p)
    assert r.status is LPStatus.OPTIMAL
    assert r.objective == pytest.approx(-2.0, abs=1e-9)
    assert [float(v) for v in r.witness] == pytest.approx([0.0, 1.0], abs=1e-9)


@pytest.mark.parametrize("name", BACKENDS)
def test_unbounded(name: str, backends: dict) -> None:
    # min -x - y on x - y <= 1, x, y >= 0: the ray (1, 1) is feasible and decreases forever
    p = LPProblem.build(["x", "y"], A_ub=[[1, -1]], b_ub=[1], bounds=[[0, None], [0, None]],
                        c=[-1, -1])
    r = backends[name].solve(p)
    assert r.status is LPStatus.UNBOUNDED, (r.status, r.message)
    if r.witness is not None:
        assert witness_violation(p, r.witness) <= FLOAT_TOL


@pytest.mark.parametrize("name", BACKENDS)
def test_no_variables_and_no_rows(name: str, backends: dict) -> None:
    be = backends[name]
    ok = LPProblem.build([], A_ub=np.zeros((1, 0)), b_ub=[0], A_eq=np.zeros((1, 0)), b_eq=[0])
    assert be.solve(ok).status is LPStatus.FEASIBLE
    bad = LPProblem.build([], A_ub=np.zeros((1, 0)), b_ub=[1], A_eq=np.zeros((1, 0)),
                          b_eq=[-2])
    r = be.solve(bad)
    assert r.status is LPStatus.INFEASIBLE
    sign, identity, value = farkas_defect(bad, r.farkas)
    assert sign == 0 and identity == 0 and value < 0
    free = LPProblem.build(["x", "y"])
    r = be.solve(free)
    assert r.status is LPStatus.FEASIBLE and len(r.witness) == 2
    assert be.solve(free.with_objective([1, 0])).status is LPStatus.UNBOUNDED
    assert be.solve(free.with_objective([0, 0])).status is LPStatus.OPTIMAL


# ------------------------------------------------------------------------------------------
# status mapping and errors, per backend
# ------------------------------------------------------------------------------------------
def test_highs_status_map_is_explicit_and_unknown_is_error(monkeypatch) -> None:
    assert set(lp_highs.HIGHS_STATUS_MAP) >= {highspy.HighsModelStatus.kOptimal,
                                              highspy.HighsModelStatus.kInfeasible,
                                              highspy.HighsModelStatus.kUnbounded}
    be = lp_highs.HighsBackend()
    p = next(c for c in hand_cases() if c.name == "triangle").problem
    monkeypatch.delitem(lp_highs.HIGHS_STATUS_MAP, highspy.HighsModelStatus.kOptimal)
    r = be.solve(p)
    assert r.status is LPStatus.ERROR and r.native_status == "Optimal"


def test_highs_native_error_statuses(monkeypatch) -> None:
    be = lp_highs.HighsBackend()
    p = next(c for c in hand_cases() if c.name == "triangle").problem
    h = be._get_highs()
    monkeypatch.setattr(h, "getModelStatus", lambda: highspy.HighsModelStatus.kIterationLimit)
    r = be.solve(p)
    assert r.status is LPStatus.ERROR and r.native_status == "Iteration limit reached"
    assert "Iteration limit" in r.message


def test_highs_exception_is_an_error_result(monkeypatch) -> None:
    be = lp_highs.HighsBackend()
    p = next(c for c in hand_cases() if c.name == "triangle").problem
    h = be._get_highs()

    def boom() -> None:
        raise RuntimeError("simulated HiGHS failure")

    monkeypatch.setattr(h, "run", boom)
    r = be.solve(p)
    assert r.status is LPStatus.ERROR and "simulated HiGHS failure" in r.message
    assert be.solve_many([p, p])[1].status is LPStatus.ERROR


def test_highs_unbounded_or_infeasible_is_resolved(monkeypatch) -> None:
    be = lp_highs.HighsBackend()
    h = be._get_highs()
    real = h.getModelStatus
    calls = {"n": 0}

    def first_ambiguous():
        calls["n"] += 1
        return highspy.HighsModelStatus.kUnboundedOrInfeasible if calls["n"] == 1 else real()

    monkeypatch.setattr(h, "getModelStatus", first_ambiguous)
    infeasible = next(c for c in hand_cases() if c.name == "empty_by_sum")
    r = be.solve(infeasible.problem.with_objective([1, 1]))
    assert r.status is LPStatus.INFEASIBLE
    calls["n"] = 0
    unb = LPProblem.build(["x"], bounds=[[0, None]], c=[-1])
    assert be.solve(unb).status is LPStatus.UNBOUNDED


@pytest.mark.parametrize("exact", [False, True])
def test_cdd_status_map_and_errors(exact: bool, monkeypatch) -> None:
    be = lp_cdd.CddBackend(exact)
    mod = lp_cdd._cdd_gmp if exact else lp_cdd._cdd
    p = next(c for c in hand_cases() if c.name == "triangle").problem
    # unknown native status → ERROR with the native text
    import cdd

    monkeypatch.delitem(lp_cdd.CDD_STATUS_MAP, cdd.LPStatusType.OPTIMAL)
    r = be.solve(p)
    assert r.status is LPStatus.ERROR and r.native_status == "OPTIMAL"
    monkeypatch.undo()
    # a solver that never runs leaves cddlib's status UNDECIDED → ERROR
    monkeypatch.setattr(mod, "linprog_solve", lambda lp, *a: None)
    r = be.solve(p)
    assert r.status is LPStatus.ERROR and r.native_status == "UNDECIDED"
    monkeypatch.undo()

    def boom(*a: object) -> None:
        raise ValueError("simulated cddlib failure")

    monkeypatch.setattr(mod, "linprog_solve", boom)
    r = be.solve(p)
    assert r.status is LPStatus.ERROR and "simulated cddlib failure" in r.message
    assert r.exact is exact


def test_availability_messages(monkeypatch) -> None:
    assert lp_highs.HighsBackend().available() == (True, "")
    assert lp_cdd.CddBackend(True).available() == (True, "")
    monkeypatch.setattr(lp_cdd, "_cdd", None)
    ok, why = lp_cdd.CddBackend(True).available()
    assert not ok and why == ("pycddlib not installed: pip install pycddlib "
                              "(needs apt-get install libcdd-dev libgmp-dev)")
    r = lp_cdd.CddBackend(False).solve(LPProblem.build(["x"], A_ub=[[1]], b_ub=[1]))
    assert r.status is LPStatus.ERROR and "pycddlib not installed" in r.message
    monkeypatch.setattr(lp_highs, "_highspy", None)
    ok, why = lp_highs.HighsBackend().available()
    assert not ok and "pip install highspy" in why


# ------------------------------------------------------------------------------------------
# HiGHS specifics: dual-ray sign convention, basis, warm paths, banner
# ------------------------------------------------------------------------------------------
def test_dual_ray_sign_convention_on_mixed_bounds() -> None:
    """Random infeasible problems with one-sided, two-sided and absent bounds and both row
    kinds: the Farkas vector built from the ray satisfies the identity of fmkernel.lp."""
    rng = np.random.default_rng(7)
    be = lp_highs.HighsBackend()
    checked = 0
    for _ in range(40):
        n = int(rng.integers(2, 7))
        x0 = rng.integers(-4, 5, size=n) / 4
        A_eq = rng.integers(-3, 4, size=(1, n)).astype(float)
        A_ub = rng.integers(-3, 4, size=(4, n)).astype(float)
        bounds = []
        for _j in range(n):
            kind = rng.integers(0, 4)
            lo = None if kind in (1, 3) else float(x0[_j] - 1)
            hi = None if kind in (2, 3) else float(x0[_j] + 1)
            bounds.append([lo, hi])
        # feasible at x0, then a cut c·x >= c·x0 + 1 where c·x <= c·x0 is implied by the
        # box around x0 only on the bounded coordinates: use c = e_j with both bounds
        j = next((k for k, b in enumerate(bounds) if b[1] is not None), None)
        if j is None:
            continue
        cut = np.zeros(n)
        cut[j] = -1.0
        p = LPProblem.build(
            [f"x{k}" for k in range(n)], A_eq=A_eq, b_eq=A_eq @ x0,
            A_ub=np.vstack([A_ub, cut]), b_ub=np.concatenate([A_ub @ x0 + 1, [-(x0[j] + 2)]]),
            bounds=bounds)
        r = be.solve(p)
        assert r.status is LPStatus.INFEASIBLE
        sign, identity, value = farkas_defect(p, r.farkas)
        assert sign == 0 and identity <= Fraction(1, 10**12) and value < 0
        checked += 1
    assert checked >= 20


def test_wrong_sign_ray_is_rejected() -> None:
    p = next(c for c in hand_cases() if c.name == "empty_by_sum").problem
    # HiGHS' ray for this problem is -1 on the row; +1 points the wrong way
    assert lp_highs.farkas_from_dual_ray(p, np.array([-1.0])) is not None
    assert lp_highs.farkas_from_dual_ray(p, np.array([1.0])) is None
    # a ray needing a bound that is absent (x free) does not certify
    q = LPProblem.build(["x"], A_ub=[[1]], b_ub=[-1])
    assert lp_highs.farkas_from_dual_ray(q, np.array([-1.0])) is None


def test_highs_basis_strings_match_get_basis(cases: list[Case]) -> None:
    be = lp_highs.HighsBackend()
    allowed = {"lower", "upper", "basic", "zero", "nonbasic"}
    seen = 0
    for case in cases:
        r = be.solve(case.problem)
        if r.status is not LPStatus.FEASIBLE:
            continue
        p = case.problem
        assert set(r.basis) == {"col_status", "row_status"}
        col, row = r.basis["col_status"], r.basis["row_status"]
        assert len(col) == p.n and len(row) == p.m_eq + p.m_ub
        assert set(col) | set(row) <= allowed
        # a simplex basis: as many basic variables as rows
        assert col.count("basic") + row.count("basic") == p.m_eq + p.m_ub
        ref = be._basis_from_get_basis()
        assert col == ref["col_status"]
        # HiGHS reports a nonbasic equality row "lower" or "upper" (both mean = b_eq)
        assert [("lower" if i < p.m_eq and s == "upper" else s)
                for i, s in enumerate(ref["row_status"])] == row
        # nonbasic columns sit exactly at the named bound
        for j, s in enumerate(col):
            if s == "lower":
                assert r.witness[j] == p.lower[j]
            elif s == "upper":
                assert r.witness[j] == p.upper[j]
        seen += 1
    assert seen >= 20


def test_highs_solve_with_extra_rows_matches_construction() -> None:
    case = next(c for c in suite_cases(6) if c.name.endswith("interior"))
    p = case.problem
    x0 = np.array([float(v) for v in case.witness])
    n = p.n
    e0 = np.zeros((1, n))
    e0[0, 0] = -1.0
    two = np.zeros((2, n))
    two[0, 1], two[1, 1] = 1.0, -1.0
    extras = [
        (e0, [-(p.upper[0] + 0.5)]),                 # x0 >= hi + 1/2: infeasible
        (-e0, [x0[0] + 0.25]),                       # x0 <= x0[0] + 1/4: feasible at x0
        (two, [x0[1], -x0[1]]),                      # x1 = x0[1] by two rows: feasible
        (np.zeros((0, n)), []),                      # nothing added: feasible
    ]
    be = lp_highs.HighsBackend()
    results = be.solve_with_extra_rows(p, extras)
    expected = [False, True, True, True]
    for (A, b), r, feas in zip(extras, results, expected, strict=True):
        q = lp_highs.with_extra_rows(p, A, b)
        assert q.m_ub == p.m_ub + len(b)
        if feas:
            assert r.status is LPStatus.FEASIBLE
            assert witness_violation(q, r.witness) <= FLOAT_TOL
            assert len(r.basis["row_status"]) == q.m_eq + q.m_ub
        else:
            assert r.status is LPStatus.INFEASIBLE
            sign, identity, value = farkas_defect(q, r.farkas)
            assert sign == 0 and identity <= Fraction(1, 10**9) and value < 0
    # the base model is back in place afterwards
    assert be._highs.getNumRow() == p.m_eq + p.m_ub
    assert be.solve(p).status is LPStatus.FEASIBLE


def test_highs_solve_many_reuses_one_highs_object(cases: list[Case]) -> None:
    be = lp_highs.HighsBackend()
    probs = [c.problem for c in cases[:12]]
    results = be.solve_many(probs)
    h = be._highs
    assert h is not None
    again = be.solve_many(probs)
    assert be._highs is h
    assert [r.status for r in results] == [r.status for r in again]
    for c, r in zip(cases[:12], results, strict=True):
        if c.feasible or c.gap > 1e-6:
            assert r.feasible is c.feasible, c.name


def test_highs_banner_never_reaches_stdout() -> None:
    code = ("from fmkernel.lp import LPProblem\n"
            "from fmkernel_plugins.lp_highs import HighsBackend\n"
            "r = HighsBackend().solve(LPProblem.build(['x'], A_ub=[[1]], b_ub=[1]))\n"
            "print('STATUS', r.status.value)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout == "STATUS feasible\n"


def test_exact_backend_converts_float_problems_exactly(backends: dict) -> None:
    # x <= 0.1 and x >= 0.1 (binary floats): the single point is the binary value of 0.1
    p = LPProblem.build(["x"], A_ub=[[1], [-1]], b_ub=[0.1, -0.1])
    r = backends["cdd-gmp"].solve(p)
    assert r.status is LPStatus.FEASIBLE and r.witness[0] == Fraction(0.1)
    # the same data in exact mode means 1/10
    q = LPProblem.build(["x"], A_ub=[[1], [-1]], b_ub=["0.1", "-0.1"], mode=Mode.EXACT)
    assert backends["cdd-gmp"].solve(q).witness[0] == Fraction(1, 10)


def test_exact_farkas_check_rejects_tampering() -> None:
    case = next(c for c in hand_cases() if c.name == "thirds_gap")
    good = case.farkas
    assert lp_cdd.check_farkas_exact(case.problem.exact_view, good)
    bad = Farkas(good.eq, np.array([Fraction(3), Fraction(2)], dtype=object), good.lower,
                 good.upper, exact=True)
    assert not lp_cdd.check_farkas_exact(case.problem.exact_view, bad)
    assert exact_farkas(good).exact


# ------------------------------------------------------------------------------------------
# registration through the hook, and the benchmark smoke run
# ------------------------------------------------------------------------------------------
def test_plugins_register_their_backends(fresh_registry) -> None:
    reg = fresh_registry.reset_registry(plugins=[lp_highs, lp_cdd], load_entry_points=False)
    assert {"highs", "cdd", "cdd-gmp"} <= set(reg.lp_backends)
    assert reg.lp_backends["cdd-gmp"].exact and not reg.lp_backends["highs"].exact
    case = next(c for c in hand_cases() if c.name == "thirds_gap")
    r = solve(case.problem)                       # exact problem → cdd-gmp by default
    assert r.backend == "cdd-gmp" and r.status is LPStatus.INFEASIBLE


@pytest.mark.slow
def test_benchmark_quick_mode_prints_the_table(repo_root) -> None:
    out = subprocess.run([sys.executable, str(repo_root / "benchmarks" / "lp_throughput.py"),
                          "--quick"], capture_output=True, text=True, check=True, timeout=600)
    lines = out.stdout.splitlines()
    assert "answers by construction confirmed: 200/200" in out.stdout
    assert any(line.split()[:2] == ["solver", "category"] for line in lines)
    cats = lp_suite().CATEGORIES
    for solver in ("cdd-gmp", "scipy-linprog", "highs", "cdd"):
        rows = {line.split()[1]: line.split() for line in lines
                if line.split()[:1] == [solver]}
        assert set(rows) == {*cats, "all"}, solver
        assert int(rows["all"][2]) == 200
        # agreement with the exact answer wherever the gap exceeds 1e-6
        assert int(rows["all"][-1]) == 0, solver
    assert "certified" in out.stdout


# ------------------------------------------------------------------------------------------
# the worked example plugin of docs/lp.md
# ------------------------------------------------------------------------------------------
def example_plugin() -> types.ModuleType:
    text = (REPO / "docs" / "lp.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- example-plugin -->\s*```python\n(.*?)```", text, re.S)
    assert m, "docs/lp.md lost its example plugin block"
    mod = types.ModuleType("scipy_backend_example")
    exec(compile(m.group(1), "docs/lp.md:example-plugin", "exec"), mod.__dict__)
    return mod


def test_docs_example_plugin_registers_and_solves(fresh_registry) -> None:
    reg = fresh_registry.reset_registry(plugins=[example_plugin()], load_entry_points=False)
    assert set(reg.lp_backends) == {"scipy-linprog"}
    be = reg.lp_backend("scipy-linprog")
    assert be.available() == (True, "") and be.exact is False
    for case in hand_cases():
        if not case.feasible and case.gap <= 1e-6:
            continue  # only an exact solver must see a 1e-12 gap
        r = solve(case.problem, backend="scipy-linprog")
        assert r.backend == "scipy-linprog"
        if case.feasible:
            assert r.status is LPStatus.FEASIBLE, case.name
            assert witness_violation(case.problem, r.witness) <= Fraction(1, 10**6)
        else:
            assert r.status is LPStatus.INFEASIBLE, case.name
            assert r.farkas is None          # the example attaches no certificate
    # optimization and unbounded: min -x - 2y on the triangle is -2 at (0, 1)
    tri = next(c for c in hand_cases() if c.name == "triangle").problem
    r = solve(tri.with_objective([-1, -2]), backend="scipy-linprog")
    assert r.status is LPStatus.OPTIMAL and r.objective == pytest.approx(-2.0)
    unb = LPProblem.build(["x"], bounds=[[0, None]], c=[-1])
    assert solve(unb, backend="scipy-linprog").status is LPStatus.UNBOUNDED
    # the built-in backends are not there: only what was registered by hand
    with pytest.raises(BackendUnavailableError):
        solve(tri, backend="highs")
    # the construction of the hand cases is itself right (no solver involved)
    clash = next(c for c in hand_cases() if c.name == "equality_clash")
    sign, identity, value = farkas_defect(clash.problem, clash.farkas)
    assert (sign, identity, value) == (0, 0, -1)


@pytest.mark.parametrize("exact", [False, True])
def test_cdd_both_farkas_routes_certify(exact: bool) -> None:
    """The max-slack duals and the Farkas LP each give a valid certificate on their own; the
    max-slack route declines when the equalities alone are inconsistent."""
    be = lp_cdd.CddBackend(exact)
    infeasible = [c for c in suite_cases(24) if not c.feasible and c.gap > 1e-6]
    clash = next(c for c in hand_cases() if c.name == "equality_clash")
    for case in [*infeasible, clash]:
        p = case.problem.exact_view if exact else case.problem.float_view
        rows, _, lo_idx, hi_idx = lp_cdd.h_rows(p)
        routes = {"max_slack": be._multipliers_max_slack(p, rows),
                  "farkas_lp": be._multipliers_farkas_lp(p, rows)}
        if case is clash:
            assert routes["max_slack"] is None
        for route, u in routes.items():
            if u is None:
                assert case is clash and route == "max_slack"
                continue
            f = be._package(p, u, lo_idx, hi_idx)
            assert f is not None, (case.name, route)
            sign, identity, value = farkas_defect(case.problem, f)
            if exact:
                assert (sign, identity) == (0, 0) and value < 0
            else:
                assert sign == 0 and identity <= Fraction(1, 10**9) and value < 0


def test_highs_falls_back_when_another_highs_owns_the_scheduler() -> None:
    """threads=1 is refused once HiGHS' global scheduler runs with 2 threads (another Highs
    object in the process); the backend retries with the scheduler's count and still solves."""
    code = ("import highspy\n"
            "h = highspy.Highs()\n"
            "h.setOptionValue('output_flag', False)\n"
            "h.setOptionValue('threads', 2)\n"
            "h.addVar(0, 1)\n"
            "h.run()\n"
            "from fmkernel.lp import LPProblem\n"
            "from fmkernel_plugins.lp_highs import HighsBackend\n"
            "be = HighsBackend()\n"
            "r = be.solve(LPProblem.build(['x'], A_ub=[[1]], b_ub=[-1], bounds=[[0, None]]))\n"
            "print('RESULT', r.status.value, be._highs.getOptionValue('threads')[1])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.splitlines()[-1] == "RESULT infeasible 0"


def test_highs_retries_with_its_own_scaling_when_it_gives_up(monkeypatch) -> None:
    """HiGHS ends in "Unknown" now and then under the tiny-LP options (no scaling, Dantzig
    pricing; 164 of the 2,751 affine-hull LPs of the 16-contact box lattice on its
    integer-scaled rows): the backend solves the problem once more with HiGHS' own scaling
    and pricing and sets its options back.  Simulated here: the first status read after the
    first run says "Unknown"."""
    p = next(c for c in hand_cases() if c.name == "triangle")

    def solve(retry: bool) -> tuple[object, list[dict[str, object]], object]:
        be = lp_highs.HighsBackend()
        h = be._get_highs()
        real_status = h.getModelStatus
        reads = []

        def status() -> object:
            reads.append(1)
            return highspy.HighsModelStatus.kUnknown if len(reads) == 1 else real_status()

        monkeypatch.setattr(h, "getModelStatus", status)
        seen: list[dict[str, object]] = []
        real_run = be._run

        def run() -> object:
            seen.append({k: h.getOptionValue(k)[1] for k in lp_highs._RETRY_OPTIONS})
            return real_run()

        monkeypatch.setattr(be, "_run", run)
        if not retry:
            monkeypatch.setattr(be, "_retry_scaled", lambda: highspy.HighsModelStatus.kUnknown)
        r = be.solve(p.problem)
        for k in lp_highs._RETRY_OPTIONS:
            assert h.getOptionValue(k)[1] == lp_highs.DEFAULT_OPTIONS[k]
        return r, seen, be

    r0, seen0, _ = solve(retry=False)
    assert r0.status is LPStatus.ERROR and "Unknown" in r0.message and len(seen0) == 1
    r, seen, _ = solve(retry=True)
    assert p.feasible and r.status is LPStatus.FEASIBLE
    assert_valid_witness(p, r, exact=False)
    # the first run with the tiny-LP options, the second with HiGHS' own
    assert seen == [{k: lp_highs.DEFAULT_OPTIONS[k] for k in lp_highs._RETRY_OPTIONS},
                    dict(lp_highs._RETRY_OPTIONS)]
