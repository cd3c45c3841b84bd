"""Tests of fmkernel.dimension: implicit equalities and affine dimension by LP.

Ground truth is derived by hand in each test, or computed independently by vertex enumeration
with cddlib in rational arithmetic (dimension = rank of the vertex differences).
"""

from __future__ import annotations

from fractions import Fraction as F
from typing import Any

import cdd
import cdd.gmp
import numpy as np
import pytest

from fmkernel.dimension import (
    affine_hull,
    affine_hulls,
    inequality_rows,
    matrix_rank,
    rank_dimension,
)
from fmkernel.numbers import Mode
from fmkernel.polytope import HPolytope
from fmkernel.space import Space, Variable

MODES = [Mode.FLOAT, Mode.EXACT]


def _line_segment(mode: Mode) -> HPolytope:
    """x + y <= 1 and x + y >= 1 (so x + y = 1), z <= 0 and z >= 0, x <= 2, |y| <= 5.

    By hand: the segment {x + y = 1, z = 0, x <= 2, y in [-5, 5]} = {(1 - y, y, 0) : -1 <= y <= 5}:
    affine dimension 1; the implicit equalities are the two x + y rows and the two z rows.
    """
    s = Space((Variable("x"), Variable("y", -5, 5), Variable("z")))
    return HPolytope.from_rows(
        s, ub=[({"x": 1, "y": 1}, 1), ({"x": -1, "y": -1}, -1), ({"z": 1}, 0), ({"z": -1}, 0),
               ({"x": 1}, 2)],
        labels_ub=["xy+", "xy-", "z+", "z-", "xmax"], mode=mode)


@pytest.mark.parametrize("mode", MODES)
def test_crafted_degenerate_polytope(mode: Mode) -> None:
    h = affine_hull(_line_segment(mode))
    assert h.dimension == 1 and h.point is not None
    assert set(h.implicit) == {"xy+", "xy-", "z+", "z-"}
    x, y, z = (float(v) for v in h.point)
    # relative interior: on the line, strictly inside the non-implicit rows
    assert abs(x + y - 1) < 1e-9 and abs(z) < 1e-9
    assert x < 2 - 1e-6 and -5 + 1e-6 < y < 5 - 1e-6
    if mode is Mode.EXACT:
        px, py, pz = h.point
        assert px + py == 1 and pz == 0 and px < 2 and -5 < py < 5


@pytest.mark.parametrize("mode", MODES)
def test_implicit_from_a_combination_of_rows(mode: Mode) -> None:
    """x >= 0, y >= 0, x + y <= 0: no single row is an equality, together they force x = y = 0.

    With z in [0, 1] the polytope is the segment {(0, 0, z)}: dimension 1, the three rows implicit,
    the z bounds not.
    """
    s = Space((Variable("x"), Variable("y"), Variable("z", 0, 1)))
    P = HPolytope.from_rows(s, ub=[({"x": -1}, 0), ({"y": -1}, 0), ({"x": 1, "y": 1}, 0)],
                            labels_ub=["x>=0", "y>=0", "x+y<=0"], mode=mode)
    h = affine_hull(P)
    assert h.dimension == 1
    assert set(h.implicit) == {"x>=0", "y>=0", "x+y<=0"}
    assert h.point is not None and 0 < float(h.point[2]) < 1


@pytest.mark.parametrize("mode", MODES)
def test_bound_rows_can_be_implicit(mode: Mode) -> None:
    """A tolerance variable pinned at its lower bound by a row: tau >= -1/100 and tau <= -1/100."""
    s = Space((Variable("dx", -1, 1, kind="pose"),
               Variable("tau", F(-1, 100), F(1, 100), kind="tolerance")))
    P = HPolytope.from_rows(s, ub=[({"tau": 1}, F(-1, 100))], labels_ub=["pin"], mode=mode)
    h = affine_hull(P)
    assert h.dimension == 1
    assert set(h.implicit) == {"pin", "lower[tau]"}


@pytest.mark.parametrize("mode", MODES)
def test_full_dimensional_empty_and_equalities(mode: Mode) -> None:
    s = Space((Variable("x", 0, 1), Variable("y", 0, 1), Variable("z", 0, 1)))
    box = HPolytope.whole(s, mode)
    h = affine_hull(box)
    assert h.dimension == 3 and h.implicit == ()
    empty = HPolytope.from_rows(s, ub=[({"x": 1, "y": 1}, F(-1, 2))], mode=mode)
    assert affine_hull(empty).dimension == -1
    assert affine_hull(empty).empty
    plane = HPolytope.from_rows(s, eq=[({"x": 1, "y": -1}, 0)], mode=mode)
    hp = affine_hull(plane)
    assert hp.dimension == 2 and hp.implicit == ()


def test_inequality_rows_lists_bounds() -> None:
    s = Space((Variable("a", -1, None), Variable("b", None, 2)))
    P = HPolytope.from_rows(s, ub=[({"a": 1, "b": 1}, 3)], labels_ub=["r"], mode=Mode.EXACT)
    A, b, labels = inequality_rows(P)
    assert labels == ("r", "lower[a]", "upper[b]")
    assert A.tolist() == [[1, 1], [-1, 0], [0, 1]]
    assert b.tolist() == [3, 1, 2]


def test_rank_dimension_matches_eq2_normals() -> None:
    """Two vertex-face contacts (eq. (2)) of one vertex against two perpendicular faces.

    Normals [n; r x n; 1; n] in R^(6+t) with t = 0 here (no tolerance): n1 = (0,0,1) and
    n2 = (1,0,0) at r = (1,0,0): rows (0,0,1, 0,-1,0) and (1,0,0, 0,0,0) are independent, so
    the rank-based dimension is 6 - 2 = 4.  Adding the same face twice does not change it.
    """
    r = np.array([1.0, 0, 0])
    rows = []
    for n in (np.array([0.0, 0, 1]), np.array([1.0, 0, 0]), np.array([0.0, 0, 1])):
        rows.append(np.concatenate([n, np.cross(r, n)]))
    assert rank_dimension(rows[:2], 6) == 4
    assert rank_dimension(rows, 6) == 4
    assert rank_dimension([[F(1), F(2)], [F(2), F(4)]], 2, Mode.EXACT) == 1
    assert matrix_rank(np.zeros((0, 3)), Mode.FLOAT) == 0


def _cdd_dimension(P: HPolytope) -> int:
    """Independent ground truth: vertex enumeration (cdd, rationals), rank of v_i - v_0."""
    A, b, _ = inequality_rows(P.to_mode(Mode.EXACT))
    rows = [[bi, *(-a for a in ai)] for ai, bi in zip(A, b, strict=True)]
    lin = set()
    for ai, bi in zip(P.to_mode(Mode.EXACT).A_eq, P.to_mode(Mode.EXACT).b_eq, strict=True):
        lin.add(len(rows))
        rows.append([bi, *(-a for a in ai)])
    mat = cdd.gmp.matrix_from_array(rows, lin_set=lin, rep_type=cdd.RepType.INEQUALITY)
    gen = cdd.gmp.copy_generators(cdd.gmp.polyhedron_from_matrix(mat)).array
    verts = [g[1:] for g in gen if g[0] == 1]
    assert len(verts) == len(gen), "test polytopes are bounded"
    if not verts:
        return -1
    diffs = [[vi - v0 for vi, v0 in zip(v, verts[0], strict=True)] for v in verts[1:]]
    return matrix_rank(np.array(diffs, dtype=object).reshape(len(diffs), P.space.dim),
                       Mode.EXACT) if diffs else 0


def _random_polytopes() -> list[tuple[list[Any], HPolytope]]:
    """Random boxed polytopes in R^3 (seed 7), many made degenerate on purpose: a row and its
    negation (an implicit equality), or a row that leaves only the box corner (2, 2, 2)."""
    rng = np.random.default_rng(7)
    s = Space(tuple(Variable(n, -2, 2) for n in ("x", "y", "z")))
    out = []
    for _ in range(40):
        k = int(rng.integers(1, 5))
        rows = [(dict(zip("xyz", (int(v) for v in rng.integers(-3, 4, 3)), strict=True)),
                 int(rng.integers(-2, 3))) for _ in range(k)]
        rows = [(c, b) for c, b in rows if any(c.values())]
        if not rows:
            continue
        if rng.random() < 0.5:  # make the first row an implicit equality
            c, b = rows[0]
            rows.append(({kk: -v for kk, v in c.items()}, -b))
        if rng.random() < 0.3:  # the corner x = y = z = 2 only: x + y + z >= 6
            rows.append(({"x": -1, "y": -1, "z": -1}, -6))
        out.append((rows, HPolytope.from_rows(s, ub=rows, mode=Mode.EXACT)))
    return out


def test_random_polytopes_agree_with_vertex_enumeration() -> None:
    """Random boxed polytopes in R^3, many made degenerate on purpose (a row and its negation,
    or a row pushed to touch the box corner), against cdd's vertex enumeration."""
    degenerate = 0
    for rows, P in _random_polytopes():
        want = _cdd_dimension(P)
        got = affine_hull(P)
        assert got.dimension == want, rows
        assert affine_hull(P.to_mode(Mode.FLOAT)).dimension == want, rows
        degenerate += want not in (-1, 3)
    assert degenerate >= 5  # the sample really exercised implicit equalities


@pytest.mark.parametrize("mode", MODES)
def test_lockstep_batches(mode: Mode) -> None:
    """affine_hulls: the same answers as one at a time, one batch call per round."""
    from fmkernel.lp import solve

    s = Space((Variable("x", 0, 1), Variable("y", 0, 1), Variable("z", 0, 1)))
    polys = [_line_segment(mode), HPolytope.whole(s, mode),
             HPolytope.from_rows(s, ub=[({"x": 1, "y": 1}, F(-1, 2))], mode=mode)]
    calls: list[int] = []

    def many(ps: list) -> list:
        calls.append(len(ps))
        return [solve(p) for p in ps]

    got = affine_hulls(polys, solve_many_fn=many)
    assert [h.dimension for h in got] == [1, 3, -1]
    assert [h.dimension for h in got] == [affine_hull(p).dimension for p in polys]
    # round 1: all three; the empty one is done (infeasible).  The segment needs a second round
    # to see its four implicit rows stay at 0.  The box too: per variable the two bound slacks
    # satisfy s_lo + s_hi <= 1, and at an optimal vertex one of them is 0, so a second round
    # is needed to see that row's slack.
    assert calls == [3, 2]
    assert [h.lp_count for h in got] == [2, 2, 1]


def test_certified_hulls_by_hand_and_against_vertex_enumeration() -> None:
    """certified_affine_hulls (float rounds, both halves proved exactly): the hand cases above
    (segment: dim 1 with the x+y and z rows implicit; the combination x, y >= 0, x + y <= 0:
    dim 1; the pinned tolerance: dim 1 with 'pin' and its lower bound; the empty polytope:
    -1), with exact relative-interior points, and the random degenerate polytopes against
    cdd's vertex enumeration."""
    from fmkernel.dimension import certified_affine_hulls

    s3 = Space((Variable("x"), Variable("y"), Variable("z", 0, 1)))
    comb = HPolytope.from_rows(s3, ub=[({"x": -1}, 0), ({"y": -1}, 0), ({"x": 1, "y": 1}, 0)],
                               labels_ub=["x>=0", "y>=0", "x+y<=0"], mode=Mode.EXACT)
    st = Space((Variable("dx", -1, 1, kind="pose"),
                Variable("tau", F(-1, 100), F(1, 100), kind="tolerance")))
    pin = HPolytope.from_rows(st, ub=[({"tau": 1}, F(-1, 100))], labels_ub=["pin"],
                              mode=Mode.EXACT)
    sb = Space((Variable("x", 0, 1), Variable("y", 0, 1), Variable("z", 0, 1)))
    empty = HPolytope.from_rows(sb, ub=[({"x": 1, "y": 1}, F(-1, 2))], mode=Mode.EXACT)
    seg = _line_segment(Mode.EXACT)
    got = certified_affine_hulls([seg, comb, pin, empty])
    assert [h.dimension for h in got] == [1, 1, 1, -1]
    assert set(got[0].implicit) == {"xy+", "xy-", "z+", "z-"}
    assert set(got[1].implicit) == {"x>=0", "y>=0", "x+y<=0"}
    assert set(got[2].implicit) == {"pin", "lower[tau]"}
    px, py, pz = got[0].point
    assert px + py == 1 and pz == 0 and px < 2 and -5 < py < 5     # exact, relative interior
    assert all(isinstance(v, F) for v in got[0].point)
    polys = [P for _, P in _random_polytopes()]
    want = [_cdd_dimension(P) for P in polys]
    got = certified_affine_hulls(polys)
    assert [h.dimension for h in got] == want
    assert [h.implicit for h in got] == [affine_hull(P).implicit for P in polys]
