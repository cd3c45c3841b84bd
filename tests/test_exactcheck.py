"""The trusted checker against hand derivations and a naive Fraction oracle written here."""

from __future__ import annotations

import random
from fractions import Fraction as Fr

import numpy as np
import pytest

from fmkernel.exactcheck import (
    check_farkas,
    check_witness,
    dyadic_integers,
    exact_system,
    fraction_vector_to_integers,
)
from fmkernel.lp import Farkas, LPProblem
from fmkernel.numbers import Mode


def _exact(**kw):
    return LPProblem.build(kw.pop("variables"), mode=Mode.EXACT, **kw)


def _farkas(eq=(), ub=(), lower=(), upper=()):
    arr = lambda v: np.array([Fr(x) for x in v], dtype=object)  # noqa: E731
    return Farkas(arr(eq), arr(ub), arr(lower), arr(upper), exact=True)


# ---- naive oracle: the definitions of lp.py written out with Fractions ---------------------
def oracle_feasible(p: LPProblem, x) -> bool:
    e = p.exact_view
    for i in range(e.m_eq):
        if sum(Fr(a) * xi for a, xi in zip(e.A_eq[i], x, strict=True)) != e.b_eq[i]:
            return False
    for i in range(e.m_ub):
        if sum(Fr(a) * xi for a, xi in zip(e.A_ub[i], x, strict=True)) > e.b_ub[i]:
            return False
    for j, xj in enumerate(x):
        if e.lower[j] is not None and xj < e.lower[j]:
            return False
        if e.upper[j] is not None and xj > e.upper[j]:
            return False
    return True


def oracle_farkas(p: LPProblem, f: Farkas) -> bool:
    e = p.exact_view
    if any(v < 0 for v in [*f.ub, *f.lower, *f.upper]):
        return False
    for j in range(e.n):
        if (e.lower[j] is None and f.lower[j] != 0) or (e.upper[j] is None and f.upper[j] != 0):
            return False
        col = (sum(f.eq[i] * e.A_eq[i][j] for i in range(e.m_eq))
               + sum(f.ub[i] * e.A_ub[i][j] for i in range(e.m_ub)) - f.lower[j] + f.upper[j])
        if col != 0:
            return False
    val = (sum(f.eq[i] * e.b_eq[i] for i in range(e.m_eq))
           + sum(f.ub[i] * e.b_ub[i] for i in range(e.m_ub))
           - sum(f.lower[j] * e.lower[j] for j in range(e.n) if e.lower[j] is not None)
           + sum(f.upper[j] * e.upper[j] for j in range(e.n) if e.upper[j] is not None))
    return val < 0


# ---- hand-derived cases ------------------------------------------------------------------
TRIANGLE = dict(variables=["x", "y"], A_ub=[[1, 1]], b_ub=["1/2"], bounds=[[0, None], [0, None]])


def test_witness_inside_and_on_the_boundary():
    p = _exact(**TRIANGLE)
    assert check_witness(p, [Fr(1, 4), Fr(1, 4)]).ok          # 1/4 + 1/4 = 1/2 (on the row)
    assert check_witness(p, [Fr(0), Fr(0)]).ok                 # a vertex
    assert check_witness(p, ["1/8", "0.25"]).ok                # strings read exactly


def test_witness_violating_a_row_names_it_with_the_exact_residual():
    p = _exact(**TRIANGLE)
    c = check_witness(p, [Fr(1, 4), Fr(1, 3)])
    # 1/4 + 1/3 − 1/2 = 3/12 + 4/12 − 6/12 = 1/12
    assert (c.ok, c.failed) == (False, "ub[0]")
    assert "1/12" in c.reason


def test_witness_violating_a_bound_names_it():
    p = _exact(**TRIANGLE)
    c = check_witness(p, [Fr(-1, 4), Fr(0)])
    assert (c.ok, c.failed) == (False, "lower[0]")
    c = check_witness(_exact(variables=["x"], bounds=[[None, "1/3"]]), [Fr(1, 3) + Fr(1, 10**30)])
    assert (c.ok, c.failed) == (False, "upper[0]")


def test_equality_is_exact_binary_point_one_is_not_one_tenth():
    p = _exact(variables=["x", "y"], A_eq=[[1, -1]], b_eq=["0.1"])
    assert check_witness(p, [Fr(1, 10), Fr(0)]).ok
    c = check_witness(p, [Fr(0.1), Fr(0)])
    assert (c.ok, c.failed) == (False, "eq[0]")
    # the binary double nearest 0.1 exceeds 1/10 by this much:
    assert str(Fr(0.1) - Fr(1, 10)) in c.reason
    assert Fr(0.1) - Fr(1, 10) == Fr(1, 180143985094819840)


def test_wrong_length_witness():
    c = check_witness(_exact(**TRIANGLE), [Fr(0)])
    assert (c.ok, c.failed) == (False, "witness")


INFEASIBLE = dict(variables=["x", "y"], A_ub=[[1, 1]], b_ub=["-1/3"],
                  bounds=[[0, None], ["0.1", 2]])


def test_farkas_hand_derived():
    # 1·(x + y <= −1/3) + 1·(−x <= 0) + 1·(−y <= −1/10):  0 <= −1/3 − 1/10 = −13/30 < 0
    p = _exact(**INFEASIBLE)
    assert check_farkas(p, _farkas(ub=[1], lower=[1, 1], upper=[0, 0])).ok
    # any positive multiple works too
    assert check_farkas(p, _farkas(ub=["7/3"], lower=["7/3", "7/3"], upper=[0, 0])).ok


@pytest.mark.parametrize(("f", "failed"), [
    (dict(ub=[1], lower=[1, 0], upper=[0, 0]), "column y"),           # identity broken
    (dict(ub=[1], lower=[0, 1], upper=[0, 0]), "column x"),
    (dict(ub=[1], lower=[1, 1], upper=[0, 1]), "column y"),
    (dict(ub=[-1], lower=[-1, -1], upper=[0, 0]), "farkas.ub[0]"),    # negative multiplier
    (dict(ub=[0], lower=[0, 0], upper=[0, 0]), "y·b"),                # 0 < 0 is false
    (dict(ub=[1], lower=[1], upper=[0, 0]), "farkas.lower"),          # wrong length
])
def test_farkas_rejections(f, failed):
    c = check_farkas(_exact(**INFEASIBLE), _farkas(**f))
    assert (c.ok, c.failed) == (False, failed)


def test_farkas_multiplier_on_absent_bound_is_rejected():
    # x + y <= −1/3, x >= 0, y free above: a multiplier on y's (absent) upper bound is illegal
    p = _exact(variables=["x", "y"], A_ub=[[1, 1]], b_ub=["-1/3"], bounds=[[0, None], [0, None]])
    c = check_farkas(p, _farkas(ub=[1], lower=[1, 2], upper=[0, 1]))
    assert (c.ok, c.failed) == (False, "farkas.upper[1]")


def test_farkas_value_not_negative_on_feasible_problem():
    # x + y <= 1 with x, y >= 0 is feasible; the identity holds but 1·1 − 0 − 0 = 1 >= 0
    p = _exact(variables=["x", "y"], A_ub=[[1, 1]], b_ub=[1], bounds=[[0, None], [0, None]])
    c = check_farkas(p, _farkas(ub=[1], lower=[1, 1], upper=[0, 0]))
    assert (c.ok, c.failed) == (False, "y·b")
    assert "1 (need < 0)" in c.reason


def test_farkas_with_equalities_any_sign():
    # x = 1 and x = 2:  (+1)(x = 1) + (−1)(x = 2): 0 = 1 − 2 = −1 < 0
    p = _exact(variables=["x"], A_eq=[[1], [1]], b_eq=[1, 2])
    assert check_farkas(p, _farkas(eq=[1, -1], lower=[0], upper=[0])).ok
    assert not check_farkas(p, _farkas(eq=[-1, 1], lower=[0], upper=[0])).ok


# ---- conversions --------------------------------------------------------------------------
def test_dyadic_integers_match_fraction_of_float():
    rng = np.random.default_rng(7)
    arrays = [rng.normal(size=200) * 10.0 ** rng.integers(-300, 300, 200),
              np.round(rng.uniform(-1, 1, 100), 3), np.array([5e-324, -1e308, 0.0, 1.0]),
              np.zeros(3)]
    for F in arrays:
        N, D = dyadic_integers(F)
        assert D > 0 and (D & (D - 1)) == 0                    # a power of two
        assert [Fr(int(a), D) for a in N] == [Fr(float(v)) for v in F]


def test_fraction_vector_to_integers():
    num, den = fraction_vector_to_integers([Fr(1, 6), Fr(-3, 4), 2])
    assert den == 12 and num == [2, -9, 24]


def test_exact_problem_system_by_hand():
    """An exact problem's system: D = lcm of every denominator (rows, right-hand sides with
    their sign flipped, bounds) = lcm(2, 3, 5, 7, 4) = 420, each entry D·value."""
    p = LPProblem.build(["x", "y"], A_eq=[["1/2", 3]], b_eq=["-1/3"],
                        A_ub=[["2/5", "-1/7"], [0, 1]], b_ub=[1, "5/4"],
                        bounds=[["-1/4", None], [None, 2]], mode=Mode.EXACT)
    s = exact_system(p)
    assert s.D == 420 and (s.m_eq, s.m_ub) == (1, 2)
    assert s.entries == [210, 1260, 140,          # 1/2, 3, −(−1/3)
                         168, -60, -420,          # 2/5, −1/7, −1
                         0, 420, -525]            # 0, 1, −5/4
    assert s.L == (-105, None) and s.H == (None, 840)
    assert s.G.tolist() == [[210, 1260, 140], [168, -60, -420], [0, 420, -525]]


def test_float_problem_is_checked_at_its_binary_values():
    p = LPProblem.build(["x", "y"], A_ub=[[0.1, 1.0]], b_ub=[0.3], bounds=[[0.1, None], None])
    s = exact_system(p)
    G = s.G.tolist()
    assert [Fr(int(v), s.D) for v in G[0]] == [Fr(0.1), Fr(1), -Fr(0.3)]
    assert s.bound("lower", 0) == Fr(0.1) and s.bound("upper", 0) is None
    # 0.1·1 + 0.2 <= 0.3 holds for the decimals but not for the binary values
    assert Fr(0.1) * 1 + Fr(0.2) > Fr(0.3)
    assert not check_witness(p, [Fr(1), Fr(0.2)]).ok
    assert check_witness(p, [Fr(1), Fr(0.2) - Fr(1, 2**60)]).ok == (
        Fr(0.1) + Fr(0.2) - Fr(1, 2**60) <= Fr(0.3))


# ---- random: integer checker vs the naive oracle ------------------------------------------
def _random_problem(rnd: random.Random, n: int, m_eq: int, m_ub: int):
    q = lambda: Fr(rnd.randint(-30, 30), rnd.choice([1, 2, 3, 7, 10]))  # noqa: E731
    bounds = []
    for _ in range(n):
        lo, hi = sorted([q(), q()])
        bounds.append(rnd.choice([[lo, hi], [lo, None], [None, hi], None]))
    rows = lambda m: [[q() for _ in range(n)] for _ in range(m)]  # noqa: E731
    return _exact(variables=[f"x{j}" for j in range(n)],
                  A_eq=rows(m_eq), b_eq=[q() for _ in range(m_eq)],
                  A_ub=rows(m_ub), b_ub=[q() for _ in range(m_ub)],
                  bounds=bounds), q


def test_random_witnesses_agree_with_oracle():
    rnd = random.Random(11)
    agree_true = 0
    for _ in range(300):
        n = rnd.randint(1, 6)
        p, q = _random_problem(rnd, n, rnd.randint(0, 2), rnd.randint(0, 6))
        e = p.exact_view
        x = [q() for _ in range(n)]
        if rnd.random() < 0.5:
            # build a problem that x satisfies by construction: b from x, slack >= 0
            dot = lambda r, x=x: sum(a * xi for a, xi in zip(r, x, strict=True))  # noqa: E731
            p = _exact(variables=list(p.variables), A_eq=e.A_eq.tolist(),
                       b_eq=[dot(r) for r in e.A_eq],
                       A_ub=e.A_ub.tolist(),
                       b_ub=[dot(r) + abs(q()) for r in e.A_ub],
                       bounds=[[xj - abs(q()), xj + abs(q())] for xj in x])
        c = check_witness(p, x)
        assert c.ok == oracle_feasible(p, x), (c, x)
        agree_true += c.ok
    assert 100 < agree_true < 300                               # both outcomes exercised


def test_random_farkas_agree_with_oracle():
    rnd = random.Random(12)
    valid = 0
    for _ in range(300):
        n = rnd.randint(1, 5)
        # infeasible by construction: a·x <= β and −a·x <= −β − δ, plus random rows
        p0, q = _random_problem(rnd, n, rnd.randint(0, 2), rnd.randint(0, 4))
        e = p0.exact_view
        a = [q() for _ in range(n)]
        beta, delta = q(), abs(q()) + Fr(1, 10**rnd.randint(1, 15))
        A_ub = [*e.A_ub.tolist(), a, [-v for v in a]]
        b_ub = [*e.b_ub.tolist(), beta, -beta - delta]
        p = _exact(variables=list(e.variables), A_eq=e.A_eq.tolist(), b_eq=e.b_eq.tolist(),
                   A_ub=A_ub, b_ub=b_ub, bounds=[None] * n)
        ub = [Fr(0)] * e.m_ub + [Fr(1), Fr(1)]
        f = _farkas(eq=[0] * e.m_eq, ub=ub, lower=[0] * n, upper=[0] * n)
        if rnd.random() < 0.6:                                   # tamper one entry
            part = rnd.choice(["eq", "ub", "lower", "upper"])
            arr = getattr(f, part)
            if len(arr):
                arr = arr.copy()
                arr[rnd.randrange(len(arr))] += rnd.choice([Fr(1), Fr(-1, 3), Fr(1, 10**9)])
                f = Farkas(**{**{k: getattr(f, k) for k in ("eq", "ub", "lower", "upper")},
                              part: arr}, exact=True)
        c = check_farkas(p, f)
        assert c.ok == oracle_farkas(p, f), (c, f)
        valid += c.ok
    assert 60 < valid < 300


def test_float_problem_with_exact_bounds_is_read_exactly():
    """A float-mode problem may carry exact bounds (the certified lattice's regions do).
    ``−3x <= −2`` with ``x <= 2/3`` is feasible (x = 2/3 only), so no Farkas vector exists.
    The candidate y_ub = 1, y_upper = 3 has column sum −3 + 3 = 0 and value
    −2 + 3·(2/3) = 0 (not < 0) exactly; with the bound rounded to fl(2/3) < 2/3 the value
    would be about −1e-16 and the false certificate accepted.  x = 2/3 is a witness; the
    float x = fl(2/3) is below the row's bound 2/3 (−3·fl(2/3) > −2) and must fail."""
    A = np.array([[-3.0]])
    b = np.array([-2.0])
    for arr in (A, b):
        arr.flags.writeable = False
    e0 = np.zeros((0, 1))
    e0.flags.writeable = False
    z = np.zeros(0)
    z.flags.writeable = False
    p = LPProblem(("x",), e0, z, A, b, (None,), (Fr(2, 3),), Mode.FLOAT, None, (), ("",))
    obj = np.array([Fr(0)], dtype=object)
    f = Farkas(np.array([], dtype=object), np.array([Fr(1)], dtype=object), obj,
               np.array([Fr(3)], dtype=object), exact=True)
    assert not check_farkas(p, f).ok
    assert check_witness(p, [Fr(2, 3)]).ok
    assert not check_witness(p, [Fr(2.0 / 3.0)]).ok
