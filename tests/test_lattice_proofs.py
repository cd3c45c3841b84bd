"""Helpers of the certified lattice's exact proofs, against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from fmkernel.lattice import _orthonormal_columns, _pivoted_qr


def test_pivoted_qr_by_hand() -> None:
    # columns of norm 0, 2, 1 (orthogonal): pivoting takes column 1, then 2, then 0
    A = np.array([[0.0, 0.0, 1.0], [0.0, 2.0, 0.0]])
    diag, piv = _pivoted_qr(A)
    assert piv.tolist() == [1, 2, 0]
    assert diag.tolist() == [2.0, 1.0]
    # two equal columns: the second one has a zero residual
    diag, piv = _pivoted_qr(np.array([[3.0, 3.0], [4.0, 4.0]]))
    assert diag[0] == pytest.approx(5.0) and diag[1] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError):
        _pivoted_qr(np.array([[np.nan, 1.0]]))


def test_pivoted_qr_matches_scipy_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    for t in range(300):
        k, n = (int(v) for v in rng.integers(1, 8, 2))
        A = rng.standard_normal((k, n))
        if t % 3 == 0:
            A[:, 0] = A[:, -1]                  # dependent columns
        _, R, piv = scipy.linalg.qr(A, mode="economic", pivoting=True)
        diag, p = _pivoted_qr(A)
        assert np.array_equal(p, piv)
        assert np.array_equal(diag, np.abs(np.diagonal(R)))


def test_orthonormal_columns_matches_numpy_and_spans() -> None:
    rng = np.random.default_rng(8)
    for _ in range(200):
        n, k = (int(v) for v in rng.integers(1, 8, 2))
        B = rng.standard_normal((n, k))
        Q = _orthonormal_columns(B)
        assert np.array_equal(Q, np.linalg.qr(B)[0])
        r = min(n, k)
        assert Q.shape == (n, r)
        assert np.allclose(Q.T @ Q, np.eye(r), atol=1e-12)
        if k <= n:                              # B's columns lie in span(Q)
            assert np.allclose(Q @ (Q.T @ B), B, atol=1e-10)


def test_on_surfaces_against_the_hand_gaps() -> None:
    """The slot example (test_lattice): C-surfaces g1 = dx + c + τ, g2 = c + τ − dx,
    g3 = dx − h dθ + c + τ, g4 = c + τ − dx + h dθ (float mode: c is the binary float 0.01)."""
    from fractions import Fraction as F
    from math import lcm

    from test_lattice import slot_example

    from fmkernel.lattice import _BinaryPool
    from fmkernel.numbers import Mode

    cts, cells, space = slot_example(F(1, 200), Mode.FLOAT)
    pool = _BinaryPool([c.to_mode(Mode.EXACT) for c in cts],
                       [c.to_mode(Mode.EXACT) for c in cells], space)
    assert pool.ok     # float-mode data are binary floats (the premise of binary=True)
    ex_cts, ex_cells, _ = slot_example(F(1, 200), Mode.EXACT)
    assert not _BinaryPool(ex_cts, ex_cells, space).ok        # c = 1/100 is no binary float
    c, h = F(0.01), F(1, 2)

    def gaps(x: list[F]) -> list[F]:
        dx, _dz, th, tau = x
        return [dx + c + tau, c + tau - dx, dx - h * th + c + tau, c + tau - dx + h * th]

    points = [
        [-c, F(0), F(0), F(0)],                    # on g1 and g3
        [c, F(1, 3), F(0), F(0)],                  # on g2 and g4
        [-c, F(0), F(1, 64), F(0)],                # on g1 only
        [F(1, 7) - c, F(0), F(2, 7), F(0)],        # on g3 only (dx − dθ/2 = −c)
        [F(1, 1000), F(0), F(0), F(-1, 1000)],     # on g2 only
        [F(1, 3), F(1, 5), F(1, 7), F(1, 11)],     # on none
    ]
    for x in points:
        den = lcm(*(v.denominator for v in x))
        num = [int(v * den) for v in x]
        want = sum(1 << i for i, g in enumerate(gaps(x)) if g == 0)
        assert pool.on_surfaces((num, den)) == want, x


def test_blocks_hold_against_fractions() -> None:
    """``_BinaryPool.blocks_hold`` (every row of the chosen contacts' blocks at an exact point,
    in scaled integers) equals a plain Fraction evaluation of those rows, on points on, off
    and just beside the rows (the slot example's blocks: C-surface pairs and extent rows)."""
    from fractions import Fraction as F
    from math import lcm

    from test_lattice import slot_example

    from fmkernel.lattice import _BinaryPool
    from fmkernel.numbers import Mode

    cts, cells, space = slot_example(F(1, 200), Mode.FLOAT)
    pool = _BinaryPool([c.to_mode(Mode.EXACT) for c in cts],
                       [c.to_mode(Mode.EXACT) for c in cells], space)
    rng = np.random.default_rng(11)
    N = len(cts)
    outcomes = set()
    for _ in range(400):
        x = [F(int(rng.integers(-64, 65)), 2048) for _ in range(space.dim)]
        if rng.random() < 0.5:          # onto contact k's C-surface, maybe an ulp beside it
            k = int(rng.integers(N))
            A, b, _ = pool.blocks[k]
            a = [F(float(v)) for v in A[0]]
            j = max(range(space.dim), key=lambda i: abs(a[i]))
            rest = sum(a[i] * x[i] for i in range(space.dim) if i != j)
            x[j] = (F(float(b[0])) - rest) / a[j] + F(int(rng.integers(-1, 2)), 2**60)
        den = lcm(*(v.denominator for v in x))
        num = [int(v * den) for v in x]
        which = int(rng.integers(1, 1 << N))
        want = all(sum(F(float(a)) * v for a, v in zip(A[r], x, strict=True)) <= F(float(b[r]))
                   for k in range(N) if which >> k & 1
                   for A, b, _ in [pool.blocks[k]] for r in range(A.shape[0]))
        assert pool.blocks_hold((num, den), which) is want, (x, which)
        outcomes.add(want)
    assert outcomes == {True, False}


def test_exact_touch_against_the_contact_polytopes() -> None:
    """``_BinaryPool.exact_touch`` (the contacts whose exact polytope holds an exact point, in
    scaled integers) equals a Fraction check of each contact's own polytope ``H_l``
    (``A_eq x = b_eq``, ``A_ub x <= b_ub``), on the slot example's exact rows (c = 1/100, no
    binary float), at points on, off and beside the C-surfaces."""
    from fractions import Fraction as F

    from test_lattice import slot_example

    from fmkernel.lattice import _BinaryPool
    from fmkernel.numbers import Mode

    cts, cells, space = slot_example(F(1, 200), Mode.EXACT)
    pool = _BinaryPool(cts, cells, space)
    assert not pool.ok
    polys = [c.polytope.lift(space).to_mode(Mode.EXACT) for c in cts]
    rng = np.random.default_rng(12)
    seen = set()
    for _ in range(300):
        top = 40 if rng.random() < 0.5 else 4000       # wide points leave the extents
        x = [F(int(rng.integers(-top, top + 1)), 1000) for _ in range(space.dim)]
        for k in rng.permutation(len(cts))[:int(rng.integers(0, 3))].tolist():
            a, b = polys[k].A_eq[0], polys[k].b_eq[0]        # onto contact k's C-surface
            j = max(range(space.dim), key=lambda i: abs(a[i]))
            rest = sum(a[i] * x[i] for i in range(space.dim) if i != j)
            x[j] = (b - rest) / a[j] + (F(1, 10**9) if rng.random() < 0.2 else 0)
        want = 0
        for k, P in enumerate(polys):
            on = all(sum(r * v for r, v in zip(row, x, strict=True)) == rhs
                     for row, rhs in zip(P.A_eq, P.b_eq, strict=True))
            inside = all(sum(r * v for r, v in zip(row, x, strict=True)) <= rhs
                         for row, rhs in zip(P.A_ub, P.b_ub, strict=True))
            want |= (on and inside) << k
        assert pool.exact_touch(x) == want, x
        seen.add(bin(want).count("1"))
        off_extent = any(all(sum(r * v for r, v in zip(row, x, strict=True)) == rhs
                             for row, rhs in zip(P.A_eq, P.b_eq, strict=True))
                         and not want >> k & 1 for k, P in enumerate(polys))
        seen.add("on a C-surface beyond its extent" if off_extent else "")
    assert {0, 1, 2, "on a C-surface beyond its extent"} <= seen


def _cramer(rows: list[list[int]], rhs: list[object]) -> list[object] | None:
    """Solve a 3×3 system by Cramer's rule in Fractions (None when singular)."""
    from fractions import Fraction as F

    def det(m: list[list[F]]) -> F:
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))

    M = [[F(v) for v in r] for r in rows]
    d = det(M)
    if d == 0:
        return None
    out: list[object] = []
    for c in range(3):
        Mc = [[F(rhs[i]) if j == c else M[i][j] for j in range(3)]  # type: ignore[arg-type]
              for i in range(3)]
        out.append(det(Mc) / d)
    return out


def test_swapped_vertices_match_cramer() -> None:
    from fractions import Fraction as F

    import flint

    from fmkernel.lattice import _swapped_vertices

    eqs_f = [([2, 1, 0], F(3)), ([0, 1, -1], F(1, 2)), ([1, 0, 4], F(-5, 3))]
    rows_f = [([1, 1, 1], F(7, 4)), ([2, 2, -2], F(1)), ([4, 2, 0], F(6))]
    eqs = [(r, flint.fmpq(b.numerator, b.denominator)) for r, b in eqs_f]
    for r, b in rows_f:
        got = list(_swapped_vertices(eqs, (r, flint.fmpq(b.numerator, b.denominator))))
        assert len(got) == 3
        for i in range(3):
            sys_rows = [e[0] for e in eqs_f]
            sys_rhs: list[object] = [e[1] for e in eqs_f]
            sys_rows[i], sys_rhs[i] = r, b
            want = _cramer(sys_rows, sys_rhs)
            if want is None:
                assert got[i] is None, (r, i)
            else:
                pt = got[i]
                assert pt is not None and pt[1] > 0
                assert [F(v, pt[1]) for v in pt[0]] == want, (r, i)
    # [4, 2, 0] is twice the first equation: swapping it for the second or third is singular
    assert any(_cramer([r if t == i else e[0] for t, e in enumerate(eqs_f)], [0, 0, 0]) is None
               for r, _ in rows_f for i in range(3))


def test_float_polytope_to_exact_keeps_binary_values() -> None:
    from fractions import Fraction as F

    from fmkernel.numbers import Mode
    from fmkernel.polytope import HPolytope
    from fmkernel.space import Space

    s = Space.from_names(["x", "y"])
    P = HPolytope.from_rows(s, eq=[({"x": 0.1, "y": 1}, 0.5)], ub=[({"x": -2.5}, 3)],
                            mode=Mode.FLOAT, labels_eq=["e"], labels_ub=["u"])
    Q = P.to_mode(Mode.EXACT)
    assert Q.mode is Mode.EXACT and Q.labels_eq == ("e",) and Q.labels_ub == ("u",)
    # 0.1 is the binary float 3602879701896397 / 2^55
    assert Q.A_eq.tolist() == [[F(3602879701896397, 2**55), F(1)]]
    assert Q.b_eq.tolist() == [F(1, 2)] and Q.A_ub.tolist() == [[F(-5, 2), F(0)]]
    assert Q.b_ub.tolist() == [F(3)]
    assert all(type(v) is F for v in [*Q.A_eq.ravel(), *Q.b_eq, *Q.A_ub.ravel(), *Q.b_ub])
    assert not Q.A_ub.flags.writeable
    assert Q.to_mode(Mode.EXACT) is Q


def test_pool_float_rows_from_float_inputs_equal_the_rounded_exact_rows() -> None:
    """The pool's float rows read from the float-mode contacts/cells equal the exact rows
    rounded to nearest (float(Fraction)), entry by entry and bit by bit (no −0.0: the C-surface
    ``>=`` rows negate zeros)."""
    from fractions import Fraction as F

    from test_lattice import slot_example

    from fmkernel.lattice import _BinaryPool
    from fmkernel.numbers import Mode

    for mode in (Mode.FLOAT, Mode.EXACT):
        cts, cells, space = slot_example(F(1, 200), mode)
        ce = [c.to_mode(Mode.EXACT) for c in cts]
        le = [c.to_mode(Mode.EXACT) for c in cells]
        pool = _BinaryPool(ce, le, space, False, ([c.to_mode(Mode.FLOAT) for c in cts],
                                                  [c.to_mode(Mode.FLOAT) for c in cells]))
        for (A, b, _), c in zip(pool.blocks, ce, strict=True):
            H = c.polytope.lift(space)
            want_A = [[float(v) for v in r] for r in [*H.A_eq, *(-H.A_eq), *H.A_ub]]
            want_b = [float(v) for v in [*H.b_eq, *(-H.b_eq), *H.b_ub]]
            assert _reprs(A.tolist()) == _reprs(want_A) and _reprs(b.tolist()) == _reprs(want_b)
        Lc = le[0].polytope.lift(space)
        assert _reprs(pool.cells[0][2].tolist()) == _reprs([[float(v) for v in r] for r in Lc.A_ub])
        assert _reprs(pool.cells[0][3].tolist()) == _reprs([float(v) for v in Lc.b_ub])
        B, d = pool.sep[0]
        idx = [le[0].separation[c.id] for c in ce]
        assert _reprs(B.tolist()) == _reprs([[float(v) for v in Lc.A_ub[i]] for i in idx])
        assert _reprs(d.tolist()) == _reprs([float(Lc.b_ub[i]) for i in idx])


def _reprs(x: object) -> str:
    """Bit-level comparison key of nested float lists (repr tells −0.0 from 0.0)."""
    return repr(x)


def test_stacked_homogenized_rows_are_homogenized_problem() -> None:
    """_HomRows.problem(C) (used for the certified homogenized re-solve) is the system of
    homogenized_problem: the same variables and bounds, and the same half-spaces (an equality
    counted as its two inequalities; rows compared up to a positive factor)."""
    from fractions import Fraction as F
    from itertools import combinations

    from test_lattice import slot_example

    from fmkernel.lattice import _BinaryPool, _HomRows, homogenized_problem
    from fmkernel.numbers import Mode

    cts, cells, space = slot_example(F(1, 200), Mode.EXACT)
    pool = _BinaryPool(cts, cells, space)
    rows = _HomRows(0, pool, pool.exact_cells, pool.exact_blocks)

    def halfspaces(p: object) -> set[tuple[F, ...]]:
        out = set()
        A_eq, b_eq, A_ub, b_ub = (getattr(p, k) for k in ("A_eq", "b_eq", "A_ub", "b_ub"))
        signed = [(list(r), b) for r, b in zip(A_ub, b_ub, strict=True)]
        for r, b in zip(A_eq, b_eq, strict=True):
            signed += [(list(r), b), ([-v for v in r], -b)]
        for r, b in signed:
            full = [F(v) for v in [*r, b]]
            top = max(abs(v) for v in full)
            if top:
                out.add(tuple(v / top for v in full))
        return out

    for k in range(len(cts) + 1):
        for Cs in combinations(range(len(cts)), k):
            C = frozenset(Cs)
            mine = rows.problem(C)
            ref = homogenized_problem([cts[i] for i in Cs],
                                      [c for i, c in enumerate(cts) if i not in C],
                                      cells[0], space)
            assert mine.variables == ref.variables
            assert list(mine.lower) == list(ref.lower) and list(mine.upper) == list(ref.upper)
            assert halfspaces(mine) == halfspaces(ref), C


def test_farkas_on_float_rows_reads_exact_bounds_exactly() -> None:
    """A float-mode problem with an exact (non-binary) bound, as the lattice builds them:
    x <= 2/3 and −3x <= −2 is feasible (x = 2/3).  The row multiplier 1 with upper multiplier
    3 cancels the column, and y·b + 3·hi = −2 + 3·(2/3) = 0 is no proof of infeasibility; with
    hi rounded to the float 0.666…63 it would read −2 + 3·fl(2/3) < 0."""
    from fractions import Fraction as F

    from fmkernel.fastcheck import bound_integers, farkas_from_rows
    from fmkernel.lp import LPProblem
    from fmkernel.numbers import Mode

    A_eq = np.zeros((0, 1))
    A_ub = np.array([[-3.0]])
    for arr in (A_eq, A_ub):
        arr.flags.writeable = False
    p = LPProblem(("x",), A_eq, np.zeros(0), A_ub, np.array([-2.0]), (None,), (F(2, 3),),
                  Mode.FLOAT, None, (), ("r",))
    L, H, D = bound_integers(p)
    assert L == [None] and H[0] is not None and F(H[0], D) == F(2, 3)
    assert 3 * F(float(F(2, 3))) - 2 < 0                   # the rounded reading would prove
    got, _, chk = farkas_from_rows(p, [1], 1)
    assert got is None and not chk.ok and chk.failed == "y·b"
    # a truly infeasible neighbour (−3x <= −2.5) is still proved
    q = LPProblem(("x",), A_eq, np.zeros(0), A_ub, np.array([-2.5]), (None,), (F(2, 3),),
                  Mode.FLOAT, None, (), ("r",))
    got, t, chk = farkas_from_rows(q, [1], 1)
    assert chk.ok and got is not None and [F(v, t) for v in got] == [1, 0, 3]


def test_mask_list_put_keeps_its_numpy_copy() -> None:
    """``_MaskList.put`` changes an entry in the list and in the numpy copy that
    ``_masks_where`` reads, also when the new mask needs more than 63 bits."""
    from fmkernel.lattice import _MaskList, _masks_where

    ms = _MaskList([0b0011, 0b0101, 0b0110] * 20)     # past the numpy threshold
    assert sorted(_masks_where(ms, 0b0001, True)) == sorted([*range(0, 60, 3),
                                                             *range(1, 60, 3)])
    ms.put(2, 0b0111)
    assert ms[2] == 0b0111 and ms.array()[2] == 0b0111
    assert 2 in _masks_where(ms, 0b0001, True)
    wide = (1 << 70) | 1
    ms.put(5, wide)
    assert ms.array().dtype == object and ms.array()[5] == wide
    assert 5 in _masks_where(ms, 1 << 70, True) and 4 not in _masks_where(ms, 1 << 70, True)
