"""The exact phase-1 simplex (fmkernel.exact_simplex) against answers known by construction.

Every case of ``tests/lp_cases.py`` carries its verdict by construction (a hand witness or a
hand Farkas vector; the benchmark suite's near-degenerate problems, whose gaps lie below the
float solvers' tolerance, are built around an exact point or ray).  The simplex must return
that verdict, and its witness / Farkas vector must pass the Fraction checks of lp_cases
(written independently of fmkernel.exactcheck) — cold, and warm-started from HiGHS's answer.
"""

from __future__ import annotations

import doctest
from fractions import Fraction

import pytest
from lp_cases import Case, farkas_defect, hand_cases, suite_cases, witness_violation

import fmkernel.exact_simplex as xs
from fmkernel.exact_simplex import decide_feasibility, hint_from_result
from fmkernel.lp import LPProblem, LPStatus, solve
from fmkernel.numbers import Mode

CASES = [c for c in (*hand_cases(), *suite_cases(120)) if c.problem.c is None]


def _assert_answer(case: Case, out: xs.SimplexOutcome | None) -> None:
    assert out is not None, f"{case.name}: pivot limit"
    assert (out.status is LPStatus.FEASIBLE) == case.feasible, case.name
    if case.feasible:
        assert out.witness is not None
        assert witness_violation(case.problem, out.witness) == 0, case.name
    else:
        assert out.farkas is not None
        sign, identity, value = farkas_defect(case.problem, out.farkas)
        assert sign == 0 and identity == 0 and value < 0, case.name


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_cold_start_matches_the_constructed_verdict(case: Case) -> None:
    _assert_answer(case, decide_feasibility(case.problem))


def test_warm_start_from_highs_matches_and_uses_the_hint() -> None:
    """HiGHS's basis / ray as the start: the same verdicts; on most problems the float answer's
    columns are a feasible start of the Farkas system, and it takes fewer pivots than cold."""
    warm = fewer = 0
    for case in CASES:
        r = solve(case.problem, backend="highs")
        out = decide_feasibility(case.problem, hint_from_result(case.problem, r))
        _assert_answer(case, out)
        cold = decide_feasibility(case.problem)
        assert out is not None and cold is not None
        warm += out.warm
        fewer += out.pivots <= cold.pivots
    assert warm >= len(CASES) // 2
    assert fewer >= 0.9 * len(CASES)


def test_by_hand_equalities_and_bounds() -> None:
    """x + y = 1, x − y = 0 (so x = y = 1/2) with x <= 1/4: infeasible.  Farkas by hand:
    (x + y − 1) + (x − y) = 2x − 1 = 0 and 2x <= 1/2: y_eq = (−1, −1), y_ub = 2 gives
    −(x + y) − (x − y) + 2x = 0 and −1 − 0 + 1/2 = −1/2 < 0 (any positive multiple)."""
    p = LPProblem.build(["x", "y"], A_eq=[[1, 1], [1, -1]], b_eq=[1, 0], A_ub=[[1, 0]],
                        b_ub=[Fraction(1, 4)], mode=Mode.EXACT)
    out = decide_feasibility(p)
    assert out is not None and out.status is LPStatus.INFEASIBLE and out.farkas is not None
    f = out.farkas
    scale = f.ub[0] / 2
    assert scale > 0
    assert [v / scale for v in f.eq] == [-1, -1] and f.ub[0] / scale == 2
    q = LPProblem.build(["x", "y"], A_eq=[[1, 1], [1, -1]], b_eq=[1, 0],
                        bounds=[(Fraction(1, 2), Fraction(1, 2)), (None, 3)], mode=Mode.EXACT)
    out = decide_feasibility(q)
    assert out is not None and out.witness == [Fraction(1, 2), Fraction(1, 2)]


def test_objective_is_refused() -> None:
    p = LPProblem.build(["x"], c=[1], A_ub=[[1]], b_ub=[1], mode=Mode.EXACT)
    with pytest.raises(ValueError, match="feasibility"):
        decide_feasibility(p)


def test_module_examples() -> None:
    res = doctest.testmod(xs)
    assert res.attempted > 0 and res.failed == 0


def test_lattice_resolves_agree_with_cdd_gmp() -> None:
    """The problems the certified split-box lattice re-solves exactly (boundary cases of its
    float verdicts), captured by benchmarks/exact_resolve.py: the simplex from HiGHS's answer
    and cold both give checked answers with cdd-gmp's verdicts."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import exact_resolve

    pairs = exact_resolve.box_split_resolves()
    assert len(pairs) >= 10
    rows = exact_resolve.run(pairs)
    for name, row in rows.items():
        assert row["unchecked"] == 0 and row["disagree"] == 0, name
