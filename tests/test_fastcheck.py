"""The filtered exact point check and the support-row Farkas check against a naive Fraction
oracle written here (independent of fmkernel.fastcheck and fmkernel.exactcheck)."""

from __future__ import annotations

import random
from fractions import Fraction as Fr

import numpy as np
import pytest
from lp_cases import witness_violation

from fmkernel import fastcheck
from fmkernel.exactcheck import check_integer_farkas, exact_system
from fmkernel.fastcheck import (
    bound_integers,
    exact_rows,
    farkas_from_rows,
    prove_point,
    scaled_integers,
)
from fmkernel.lp import LPProblem
from fmkernel.numbers import Mode


def _dot(r, x):
    return sum((Fr(a) * Fr(v) for a, v in zip(r, x, strict=True)), Fr(0))


def oracle_feasible(p: LPProblem, x) -> bool:
    """Every row and bound with Fractions (the definition; ``lp_cases.witness_violation``)."""
    return witness_violation(p, x) == 0


def _random_problem(rnd: random.Random, mode: Mode, n: int) -> tuple[LPProblem, list[Fr]]:
    """Rows through or near a point ``x0``: some tight, some violated or satisfied by tiny
    relative amounts (1e-14 … 1e-17), some with clear slack; float data binary, exact data
    with thirds and sevenths (not binary)."""
    den = 1024 if mode is Mode.FLOAT else 21
    q = lambda: Fr(rnd.randint(-999, 999), den)  # noqa: E731
    x0 = [q() for _ in range(n)]
    A_eq = [[q() for _ in range(n)] for _ in range(rnd.randint(0, 2))]
    b_eq = [_dot(r, x0) for r in A_eq]
    A_ub, b_ub = [], []
    for _ in range(rnd.randint(3, 12)):
        r = [q() for _ in range(n)]
        kind = rnd.random()
        if kind < 0.3:
            off = Fr(0)
        elif kind < 0.6:
            off = Fr(rnd.choice([-1, 1])) * Fr(1, 10 ** rnd.randint(14, 17))
        else:
            off = Fr(rnd.randint(1, 100), 64)
        A_ub.append(r)
        b_ub.append(_dot(r, x0) + off)
    if mode is Mode.FLOAT:          # rhs rounded to binary: the float problem is the problem
        b_ub = [Fr(float(v)) for v in b_ub]
        b_eq = [Fr(float(v)) for v in b_eq]
    bounds = [[x0[j] - rnd.choice([0, Fr(1, 8)]), x0[j] + rnd.choice([0, 1])]
              if rnd.random() < 0.8 else None for j in range(n)]
    conv = (lambda v: float(v)) if mode is Mode.FLOAT else str
    p = LPProblem.build(
        [f"x{j}" for j in range(n)],
        A_eq=[[conv(v) for v in r] for r in A_eq] or None,
        b_eq=[conv(v) for v in b_eq] or None,
        A_ub=[[conv(v) for v in r] for r in A_ub], b_ub=[conv(v) for v in b_ub],
        bounds=[None if b is None else [conv(b[0]), conv(b[1])] for b in bounds], mode=mode)
    return p, x0


def _ints(x: list[Fr]) -> tuple[list[int], int]:
    import math

    d = math.lcm(*(v.denominator for v in x))
    return [v.numerator * (d // v.denominator) for v in x], d


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_prove_point_agrees_with_the_fraction_oracle_on_random_problems(mode: Mode) -> None:
    rnd = random.Random(31 if mode is Mode.FLOAT else 32)
    seen = {True: 0, False: 0}
    for _ in range(1500):
        p, x0 = _random_problem(rnd, mode, rnd.randint(2, 9))
        # the construction point, and a point moved by a tiny rational step (not binary)
        step = Fr(rnd.choice([-1, 1]), 3 * 10 ** rnd.randint(12, 16))
        j = rnd.randrange(p.n)
        for x in (x0, [v + step if k == j else v for k, v in enumerate(x0)]):
            want = oracle_feasible(p, x)
            got = prove_point(p, *_ints(x))
            assert got.ok == want, (got, x)
            seen[want] += 1
    assert seen[True] > 200 and seen[False] > 200          # both verdicts are exercised


def test_a_row_violated_by_1e_minus_14_is_caught() -> None:
    # x = (1/3, 1/3): x + y <= 2/3 − 1e-14 is violated by 1e-14 (relative to |b| ~ 1)
    for off, ok in ((Fr(-1, 10**14), False), (Fr(0), True), (Fr(1, 10**14), True)):
        p = LPProblem.build(["x", "y"], A_ub=[[1, 1], [1, -1]], b_ub=[str(Fr(2, 3) + off), 5],
                            bounds=[[0, 1], [0, 1]], mode=Mode.EXACT)
        chk = prove_point(p, [1, 1], 3)
        assert chk.ok is ok
        if not ok:
            assert chk.failed == "ub[0]" and "a·x − b = 1/100000000000000" in chk.reason


def test_float_point_at_its_binary_value_violating_by_one_ulp_is_caught() -> None:
    # float data: the row 0.1·x <= fl(0.1)·3 − one ulp at x = 3 is violated by about 4e-17
    b = float(np.nextafter(0.1 * 3, 0.0))
    assert Fr(0.1) * 3 > Fr(b)
    p = LPProblem.build(["x"], A_ub=[[0.1], [1.0]], b_ub=[b, 10.0])
    x = np.array([3.0])
    chk = prove_point(p, [3], 1, x)
    assert not chk.ok and chk.failed == "ub[0]"
    assert prove_point(p, [29], 10).ok                    # 2.9 is well inside


def test_filter_leaves_only_near_active_rows_to_exact_arithmetic() -> None:
    # 40 rows with slack >= 1/64 and 3 tight rows: only the 3 tight rows are checked exactly
    rnd = random.Random(33)
    n = 6
    x0 = [Fr(rnd.randint(-50, 50), 64) for _ in range(n)]
    A = [[Fr(rnd.randint(-64, 64), 64) for _ in range(n)] for _ in range(43)]
    b = [_dot(r, x0) + (Fr(0) if i < 3 else Fr(rnd.randint(1, 64), 64))
         for i, r in enumerate(A)]
    p = LPProblem.build([f"x{j}" for j in range(n)], A_ub=[[float(v) for v in r] for r in A],
                        b_ub=[float(v) for v in b])
    fs = fastcheck.float_system(p)
    unproved = fastcheck._unproved_rows(fs, [float(v) for v in x0], True)
    assert unproved == [0, 1, 2]
    num, den = _ints(x0)
    assert prove_point(p, num, den).ok and oracle_feasible(p, x0)


def test_bounds_settled_by_monotone_rounding_and_exactly_at_ties() -> None:
    # lo = 1/3 (exact mode, not binary): x = 1/3 is on it, x = 1/3 − 1e-30 is below it
    p = LPProblem.build(["x"], bounds=[["1/3", None]], mode=Mode.EXACT)
    assert prove_point(p, [1], 3).ok
    below = Fr(1, 3) - Fr(1, 10**30)
    chk = prove_point(p, [below.numerator], below.denominator)
    assert not chk.ok and chk.failed == "lower[0]"
    assert float(below) == float(Fr(1, 3))               # the floats cannot tell them apart


def test_points_beyond_the_float_range_are_checked_exactly() -> None:
    p = LPProblem.build(["x"], A_ub=[[1]], b_ub=[1], mode=Mode.EXACT)
    assert prove_point(p, [-(10**400)], 1).ok            # x = −1e400 satisfies x <= 1
    chk = prove_point(p, [10**400], 1)
    assert not chk.ok and chk.failed == "ub[0]"


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_exact_rows_and_bounds_are_the_exact_data(mode: Mode) -> None:
    rnd = random.Random(34)
    for _ in range(50):
        p, _ = _random_problem(rnd, mode, rnd.randint(1, 6))
        e = p.exact_view
        G, D = exact_rows(p, range(p.m_eq + p.m_ub))
        for i, r in enumerate(G):
            A, b = (e.A_eq[i], e.b_eq[i]) if i < p.m_eq else (e.A_ub[i - p.m_eq],
                                                                e.b_ub[i - p.m_eq])
            assert [Fr(v, D) for v in r] == [*map(Fr, A), -Fr(b)]
        L, H, Db = bound_integers(p)
        assert [None if v is None else Fr(v, Db) for v in L] == list(e.lower)
        assert [None if v is None else Fr(v, Db) for v in H] == list(e.upper)


def test_scaled_integers_exact_or_refused() -> None:
    F = np.array([[0.5, -3.0, 2.0**-40], [7.25, 0.0, -1e-3]])
    S, D = scaled_integers(F[:1])
    assert S is not None and [Fr(int(v), D) for v in S.ravel()] == [Fr(v) for v in F[0]]
    S, _ = scaled_integers(F)              # 1e-3 needs more than 62 bits next to 7.25
    assert S is None


def oracle_completion(p: LPProblem, y: list[Fr]) -> bool:
    """Row multipliers ``y`` completed by ``y_lower = max(r, 0)``, ``y_upper = max(−r, 0)``
    (``r = y·A``) prove infeasibility: the definition, with Fractions."""
    e = p.exact_view
    rows = [*e.A_eq, *e.A_ub]
    rhs = [*e.b_eq, *e.b_ub]
    if any(v < 0 for v in y[p.m_eq:]):
        return False
    value = _dot(rhs, y)
    for j in range(p.n):
        r = sum((y[i] * rows[i][j] for i in range(len(rows))), Fr(0))
        if r > 0:
            if e.lower[j] is None:
                return False
            value -= r * e.lower[j]
        elif r < 0:
            if e.upper[j] is None:
                return False
            value -= r * e.upper[j]
    return value < 0


def test_farkas_from_rows_agrees_with_the_oracle_and_the_trusted_checker() -> None:
    # random problems plus a cut −(y·A + δ)·x <= −(y·b) + gap: the multipliers (y, 1) prove
    # infeasibility exactly when the oracle says so (δ on bounded columns needs absorbing)
    rnd = random.Random(35)
    seen = {True: 0, False: 0}
    for _ in range(400):
        p0, _ = _random_problem(rnd, Mode.EXACT, rnd.randint(2, 6))
        e = p0.exact_view
        y = [Fr(rnd.randint(-3, 3)) for _ in range(e.m_eq)] + [
            Fr(rnd.randint(0, 3), rnd.randint(1, 4)) for _ in range(e.m_ub)]
        rows = [*e.A_eq, *e.A_ub]
        comb = [sum((y[i] * rows[i][j] for i in range(len(rows))), Fr(0)) for j in range(e.n)]
        delta = [Fr(rnd.randint(-2, 2), 10**rnd.randint(1, 12)) if rnd.random() < 0.3 else Fr(0)
                 for _ in range(e.n)]
        cut = [-(c + d) for c, d in zip(comb, delta, strict=True)]
        gap = Fr(rnd.choice([-1, 1]) * rnd.randint(1, 9), 10**rnd.randint(1, 14))
        rhs = -_dot([*e.b_eq, *e.b_ub], y) + gap
        p = LPProblem.build(list(e.variables), A_eq=[list(r) for r in e.A_eq] or None,
                            b_eq=list(e.b_eq) or None, A_ub=[*map(list, e.A_ub), cut],
                            b_ub=[*e.b_ub, rhs],
                            bounds=[[lo, hi] for lo, hi in zip(e.lower, e.upper, strict=True)],
                            mode=Mode.EXACT)
        yy = [*y, Fr(1)]
        want = oracle_completion(p, yy)
        num_y, den = _ints(yy)
        num, t, chk = farkas_from_rows(p, num_y, den)
        assert (num is not None) == want, chk
        seen[want] += 1
        if num is not None:
            assert check_integer_farkas(exact_system(p), num, t).ok
            bad = list(num)
            bad[-1 - rnd.randrange(2 * p.n)] += 1             # tamper a bound multiplier
            assert not check_integer_farkas(exact_system(p), bad, t).ok
    assert seen[True] > 50 and seen[False] > 50
    # x <= 1/3 and −x <= −1: y = (1, 1) proves 0 <= −2/3
    p = LPProblem.build(["x"], A_ub=[[1], [-1]], b_ub=["1/3", -1], mode=Mode.EXACT)
    num, t, chk = farkas_from_rows(p, [1, 1], 1)
    assert chk.ok and num is not None and check_integer_farkas(exact_system(p), num, t).ok
    assert [Fr(v, t) for v in num] == [1, 1, 0, 0]
    num, t, chk = farkas_from_rows(p, [1, 0], 1)
    assert num is None and chk.failed == "column x"      # x has no bound to absorb 1·x
    num, _, chk = farkas_from_rows(p, [1, -1], 1)
    assert num is None and chk.failed == "farkas.ub[1]"


def test_per_problem_caches_free_their_problems() -> None:
    """The filter's caches are keyed weakly by problem and their values do not refer back to
    it: once a problem is dropped, its entries go (a certified lattice checks thousands)."""
    import gc
    import weakref

    caches = (fastcheck._SYSTEMS, fastcheck._ROWS, fastcheck._BOUNDS, exact_system.__globals__[
        "_CACHE"])
    gc.collect()                                     # earlier tests' problems
    before = [len(c) for c in caches]
    p = LPProblem.build(["x", "y"], A_ub=[[1.0, 1.0], [1.0, -1.0]], b_ub=[1.0, 0.0],
                        bounds=[[0, 1], [None, None]])
    assert prove_point(p, [0, 1], 2).ok              # fills the filter's caches
    fastcheck._integer_rows(p)
    fastcheck.bound_integers(p)
    exact_system(p)
    assert all(len(c) > b for c, b in zip(caches, before, strict=True))
    ref = weakref.ref(p)
    del p
    gc.collect()
    assert ref() is None
    assert [len(c) for c in caches] == before
