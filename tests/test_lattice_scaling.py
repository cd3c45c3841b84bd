"""Row scaling of decimal geometry for the certified lattice (fmkernel.lattice_scaling).

Oracles: the factors of a small input derived by hand; the certified lattice of the ORIGINAL
rows (the re-solving path, which never scales); the independent Fraction checker of
test_lattice (``_check_certificate``) on every exported certificate; and the problems that
``region`` / ``homogenized_problem`` / ``batch_region_problem`` build from the original rows.
"""

from __future__ import annotations

import math
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_lattice import _check_certificate

from fmkernel.certificate import check_certificate, dumps_certificate, load_certificate
from fmkernel.lattice import (
    Cell,
    Contact,
    Lattice,
    _check_inputs,
    batch_region_problem,
    contact_lattice,
    homogenized_problem,
    lattice_certificate,
)
from fmkernel.lattice_scaling import integer_scaled, needs_scaling, original_certificate
from fmkernel.numbers import Mode
from fmkernel.polytope import HPolytope
from fmkernel.space import Space, Variable

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _space() -> Space:
    return Space((Variable("x", F(-1), F(1)), Variable("y", F(-1), F(1))))


def _hand_inputs() -> tuple[list[Contact], list[Cell]]:
    """P1: C-surface x = 1/20, extent y <= 3/10, separated side −10x <= −1/2 (x >= 1/20);
    P2: C-surface y = 1/4 (binary), extent x <= 1/2, separated −y <= −1/4.  One cell: the
    separated sides."""
    sp = _space()
    p1 = Contact.build("P1", HPolytope.build(sp, A_eq=[[1, 0]], b_eq=[F(1, 20)], A_ub=[[0, 1]],
                                             b_ub=[F(3, 10)], mode=Mode.EXACT),
                       HPolytope.build(sp, A_ub=[[-10, 0]], b_ub=[F(-1, 2)], mode=Mode.EXACT))
    p2 = Contact.build("P2", HPolytope.build(sp, A_eq=[[0, 1]], b_eq=[F(1, 4)], A_ub=[[1, 0]],
                                             b_ub=[F(1, 2)], mode=Mode.EXACT),
                       HPolytope.build(sp, A_ub=[[0, -1]], b_ub=[F(-1, 4)], mode=Mode.EXACT))
    cell = Cell.build("L0", HPolytope.build(sp, A_ub=[[-10, 0], [0, -1]],
                                            b_ub=[F(-1, 2), F(-1, 4)], mode=Mode.EXACT,
                                            labels_ub=["P1 separated", "P2 separated"]),
                      {"P1": 0, "P2": 1})
    return [p1, p2], [cell]


def test_factors_by_hand() -> None:
    """x = 1/20 scales by 20 to 20x = 1; y <= 3/10 by 10; −10x <= −1/2 by lcm 2 to
    −20x <= −1, which is the negation of the scaled C-surface with another factor, so it is
    doubled to −40x <= −2 (factor 4).  The P2 rows are binary: factor 1 (y = 1/4 → 4y = 1 by
    its lcm 4, as every row is scaled by its own lcm)."""
    cts, cells = _hand_inputs()
    assert needs_scaling(cts, cells)
    space = _check_inputs(cts, cells)
    got = integer_scaled(cts, cells, space)
    assert got is not None
    sc, sl, scales = got
    assert [list(sc[0].polytope.A_eq[0]), sc[0].polytope.b_eq[0]] == [[20, 0], 1]
    assert [list(sc[0].polytope.A_ub[0]), sc[0].polytope.b_ub[0]] == [[0, 10], 3]
    assert [list(sc[0].separated.A_ub[0]), sc[0].separated.b_ub[0]] == [[-40, 0], -2]
    assert [list(sl[0].polytope.A_ub[0]), sl[0].polytope.b_ub[0]] == [[-40, 0], -2]
    assert scales.of((20, 0, 1)) == 20 and scales.of((-20, 0, -1)) == 20
    assert scales.of((0, 10, 3)) == 10
    assert scales.of((-40, 0, -2)) == 4 and scales.of((40, 0, 2)) == 4
    assert scales.of((0, 4, 1)) == 4 and scales.of((1, 0, 1)) == 1      # bound x <= 1
    # every scaled row is the original row times its factor (here checked for the cell)
    for i in range(2):
        f = scales.of((*sl[0].polytope.A_ub[i], sl[0].polytope.b_ub[i]))
        assert f is not None
        assert [v / f for v in sl[0].polytope.A_ub[i]] == list(cells[0].polytope.A_ub[i])


def test_binary_or_float_inputs_need_no_scaling() -> None:
    cts, cells = _hand_inputs()
    assert not needs_scaling([c.to_mode(Mode.FLOAT) for c in cts],
                             [c.to_mode(Mode.FLOAT) for c in cells])


def _table(lat: Lattice) -> dict[frozenset[str], tuple[tuple[str, ...], tuple[str, ...]]]:
    return {s.key: (s.cells, s.exact_cells) for s in lat.states if s.valid}


def _exported(lat: Lattice, scales: Any) -> list[tuple[Any, Any, Any]]:
    return [(s, v, original_certificate(c, scales)) for s in (*lat.states, *lat.invalid)
            for v in s.verdicts for c in v.certificates]


@pytest.mark.parametrize("name, cp, stride", [("box_peg_rim.toml", "rim", 1),
                                              ("box_peg_rim_walls.toml", "inrim", 9)])
def test_scaled_lattice_equals_the_original_rows_lattice(name: str, cp: str,
                                                         stride: int) -> None:
    """The lattice built on the scaled rows equals the certified lattice of the original rows
    (the re-solving path); every exported certificate checks with Fractions against problems
    that equal, number by number, the ones built from the original rows."""
    from fmkernel.legal import legal_at
    from fmkernel.plan import load_plan

    leg = legal_at(load_plan(EXAMPLES / name), cp, certify=True)
    cts, cells = list(leg.contacts), list(leg.cells)
    assert needs_scaling(cts, cells)
    space = _check_inputs(cts, cells)
    got = integer_scaled(cts, cells, space)
    assert got is not None
    sc, sl, scales = got
    scaled = contact_lattice(sc, sl, dimensions=False, certify=True)
    assert scaled.stats.certify_lps == 0               # every verdict proved from float data
    direct = contact_lattice(cts, cells, dimensions=False, certify=True, scale_rows=False)
    assert _table(scaled) == _table(direct)
    ex = {c.id: c.to_mode(Mode.EXACT) for c in cts}
    ecells = {c.id: c.to_mode(Mode.EXACT) for c in cells}
    kinds = set()
    for k, (s, v, c) in enumerate(_exported(scaled, scales)):
        if k % stride and c.kind != "farkas":
            continue
        kinds.add((c.claim, c.kind))
        if c.kind != "exact-lp":
            _check_certificate(c)
        in_c = [ex[i] for i in s.contacts]
        others = [x for i, x in ex.items() if i not in s.contacts]
        P = c.problem
        ref = (homogenized_problem(in_c, others, ecells[v.cell], space)
               if "_lambda" in P.variables else batch_region_problem(in_c, ecells[v.cell], space))
        if P.m_ub == ref.m_ub and P.m_eq == ref.m_eq and c.claim != "exact":
            for A, B in ((P.A_eq, ref.A_eq), (P.A_ub, ref.A_ub), (P.b_ub, ref.b_ub)):
                assert np.array_equal(np.asarray(A, dtype=object), np.asarray(B, dtype=object))
    assert ("valid", "witness") in kinds and ("not-exact", "farkas") in kinds


def test_original_rows_lattice_reuses_vertices_that_make_more_contacts_exactly() -> None:
    """On rows that are no binary floats (the re-solving path, ``scale_rows=False``) a proved
    point serves every set whose contacts it makes exactly (lemma 1 with the exact touch
    set): most validity claims then need no re-solve, the lattice equals the scaled one, and
    every certificate, the reused ones included, re-checks with Fractions."""
    from fmkernel.legal import legal_at
    from fmkernel.plan import load_plan

    leg = legal_at(load_plan(EXAMPLES / "box_peg_rim_walls.toml"), "inrim", certify=True)
    cts, cells = list(leg.contacts), list(leg.cells)
    direct = contact_lattice(cts, cells, dimensions=False, certify=True, scale_rows=False)
    scaled = contact_lattice(cts, cells, dimensions=False, certify=True)
    assert scaled.row_scales is not None and direct.row_scales is None
    assert _table(direct) == _table(scaled)
    valid = [v for s in direct.states if s.valid for v in s.verdicts if v.valid]
    reused = 0
    for s in (*direct.states, *direct.invalid):
        for v in s.verdicts:
            assert v.certificates
            for c in v.certificates:
                if c.kind != "exact-lp":
                    _check_certificate(c)
                reused += c.claim == "valid" and c.result.backend == "certified(lemma)"
    assert reused > len(valid) // 2
    assert direct.stats.certify_lps < len(valid) // 2


def test_contact_lattice_scales_exact_decimal_inputs_and_exports_original_rows() -> None:
    """``contact_lattice(certify=True)`` on the plan's exact (decimal) LEGAL takes the scaled
    path by itself; the lattice keeps the original contacts and cells, its certificate file
    checks, and each ``valid`` item's problem is the region of the ORIGINAL rows (the rows
    the plan certificate's derivation rebuilds), number by number."""
    from fmkernel.certificate import problem_from_json
    from fmkernel.legal import legal_at
    from fmkernel.plan import load_plan

    leg = legal_at(load_plan(EXAMPLES / "box_peg_rim.toml"), "rim", certify=True)
    lat = contact_lattice(leg.contacts, leg.cells, dimensions=False, certify=True)
    assert lat.row_scales is not None and lat.stats.certify_lps == 0
    assert lat.contacts == tuple(leg.contacts) and lat.cells == tuple(leg.cells)
    cert = lattice_certificate(lat)
    assert check_certificate(load_certificate(dumps_certificate(cert))).valid
    space = lat.space
    ex = {c.id: c.to_mode(Mode.EXACT) for c in leg.contacts}
    cell = leg.cells[0].to_mode(Mode.EXACT)
    n = 0
    proved = set()
    for it in cert["items"]:
        ident = it["id"]
        ids = [i for i in ident.split("}")[0].lstrip("{").split(",") if i]
        if ident.endswith((": valid", ": exact")):
            proved.add(frozenset(ids))
        if not ident.endswith(": valid"):
            continue
        ref = batch_region_problem([ex[i] for i in ids], cell, space)
        got = problem_from_json(it["problem"])
        for A, B in ((got.A_eq, ref.A_eq), (got.A_ub, ref.A_ub), (got.b_ub, ref.b_ub)):
            assert np.array_equal(np.asarray(A, dtype=object), np.asarray(B, dtype=object))
        n += 1
    assert n > 0                              # (an exact item proves validity as well)
    assert proved == {s.key for s in lat.states if s.valid}
    # the plan certificate asks only for its paths' states
    two = {frozenset(), frozenset(("P1", "P2"))}
    some = lattice_certificate(lat, two)
    assert {frozenset(i for i in it["id"].split("}")[0].lstrip("{").split(",") if i)
            for it in some["items"]} == two
    assert some["items"] == [it for it in cert["items"]
                             if it["id"].startswith(("{} in ", "{P1,P2} in "))]


# ---------------------------------------------------------------------------------------------
# integer_scaled / needs_scaling against a straightforward reference (Fraction arithmetic)
# ---------------------------------------------------------------------------------------------

def _bench_box_inputs(split: bool) -> tuple[list[Contact], list[Cell]]:
    """``benchmarks/lattice.py:box_inputs(split, exact=True)`` (the module loaded by path)."""
    import importlib.util

    path = EXAMPLES.parent / "benchmarks" / "lattice.py"
    spec = importlib.util.spec_from_file_location("_bench_lattice_scaling", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    cts, cells = mod.box_inputs(split=split, exact=True)
    return list(cts), list(cells)


def _ref_scale(P: HPolytope, names: tuple[str, ...], table: dict[tuple[F, ...], F]
               ) -> list[tuple[list[list[F]], list[F]]] | None:
    """The docstring's rule written out: row (a, b) as Fractions times f = lcm of the
    denominators; its key the scaled (a over ``names``, 0 where P lacks a variable; b) and
    the key's negation; f doubled while the key or its negation has another factor; None
    when a scaled number reaches 2^53."""
    out = []
    for A, b in ((P.A_eq, P.b_eq), (P.A_ub, P.b_ub)):
        rows_a, rows_b = [], []
        for i in range(A.shape[0]):
            row = [F(v) for v in A[i]] + [F(b[i])]
            f = 1
            for v in row:
                f = f * v.denominator // math.gcd(f, v.denominator)
            while True:
                s = [v * f for v in row]
                if any(abs(v) >= 2**53 for v in s):
                    return None
                by_name = dict(zip(P.space.names, s[:-1], strict=True))
                key = (*[by_name.get(nm, F(0)) for nm in names], s[-1])
                neg = tuple(-v for v in key)
                if all(table.get(k, f) == f for k in (key, neg)):
                    break
                f = 2 * f
            table[key] = F(f)
            table[neg] = F(f)
            rows_a.append(s[:-1])
            rows_b.append(s[-1])
        out.append((rows_a, rows_b))
    return out


def _ref_integer_scaled(cts: list[Contact], cells: list[Cell], space: Space) -> Any:
    names = tuple(space.names)
    table: dict[tuple[F, ...], F] = {}
    for j, var in enumerate(space.variables):
        for sign, v in ((-1, var.lower), (1, var.upper)):
            if v is not None:
                e = [F(0)] * len(names)
                e[j] = F(sign)
                table[(*e, sign * F(v))] = F(1)
    polys = []
    for P in [x for c in cts for x in (c.polytope, c.separated)] + [c.polytope for c in cells]:
        got = _ref_scale(P, names, table)
        if got is None:
            return None
        polys.append(got)
    return polys, table


def _assert_scaled_like_reference(cts: list[Contact], cells: list[Cell]) -> int:
    """Every scaled entry (value, Fraction type, read-only object array), the kept ids,
    labels, features and separations, and every factor-table item (in order) equal the
    reference's.  Returns the number of rows that were scaled by a factor other than 1."""
    space = _check_inputs(cts, cells)
    ref = _ref_integer_scaled(cts, cells, space)
    got = integer_scaled(cts, cells, space)
    assert (ref is None) == (got is None)
    if ref is None or got is None:
        return 0
    ref_polys, ref_table = ref
    sc, sl, scales = got
    assert [c.id for c in sc] == [c.id for c in cts] and [c.id for c in sl] == [c.id for c in cells]
    assert [c.features for c in sc] == [c.features for c in cts]
    assert [c.separation for c in sl] == [c.separation for c in cells]
    orig = [x for c in cts for x in (c.polytope, c.separated)] + [c.polytope for c in cells]
    new = [x for c in sc for x in (c.polytope, c.separated)] + [c.polytope for c in sl]
    assert len(new) == len(ref_polys) == len(orig)
    for P0, P1, blocks in zip(orig, new, ref_polys, strict=True):
        assert P1.space is P0.space and P1.mode is Mode.EXACT
        assert (P1.labels_eq, P1.labels_ub) == (P0.labels_eq, P0.labels_ub)
        for (A, b), (ra, rb) in zip(((P1.A_eq, P1.b_eq), (P1.A_ub, P1.b_ub)), blocks,
                                    strict=True):
            assert A.dtype == object and b.dtype == object
            assert not A.flags.writeable and not b.flags.writeable
            assert A.shape == (len(ra), P0.space.dim) and b.shape == (len(rb),)
            for i in range(len(ra)):
                for v, w in zip([*A[i], b[i]], [*ra[i], rb[i]], strict=True):
                    assert type(v) is F and v == w
    items = list(scales.factor.items())
    assert len(items) == len(ref_table)
    for (k, f), (rk, rf) in zip(items, ref_table.items(), strict=True):
        assert k == rk and type(f) is F and f == rf
        # integral numbers are ints in the keys (_key), others stay Fractions
        assert all(type(x) is int or (type(x) is F and x.denominator != 1) for x in k)
    assert scales.names == tuple(space.names)
    return sum(1 for k, f in ref_table.items() if f != 1)


def test_integer_scaled_equals_the_reference_on_the_box_at_the_rim() -> None:
    """The box peg at the rim: the LEGAL of ``legal_at(..., certify=True)`` and the split
    cells of ``benchmarks/lattice.py`` (whose cells repeat the contacts' separated rows)."""
    from fmkernel.legal import legal_at
    from fmkernel.plan import load_plan

    leg = legal_at(load_plan(EXAMPLES / "box_peg_rim.toml"), "rim", certify=True)
    assert _assert_scaled_like_reference(list(leg.contacts), list(leg.cells)) > 0
    assert _assert_scaled_like_reference(*_bench_box_inputs(split=True)) > 0


def test_integer_scaled_equals_the_reference_on_edge_rows() -> None:
    """Hand inputs with a key clash (the doubling), a polytope over a subspace (its keys
    name 0 for the missing variable), non-Fraction numbers, and scaled numbers at 2^53."""
    cts, cells = _hand_inputs()
    assert _assert_scaled_like_reference(cts, cells) > 0
    sp = _space()
    sub = Space((Variable("x", F(-1), F(1)),))
    # x <= 3/10 over the subspace {x}: the key names y with 0
    c1 = Contact.build("P1", HPolytope.build(sp, A_eq=[[1, F(1, 3)]], b_eq=[F(1, 7)],
                                             mode=Mode.EXACT),
                       HPolytope.build(sp, A_ub=[[-1, -F(1, 3)]], b_ub=[-F(1, 7)],
                                       mode=Mode.EXACT))
    cell = Cell.build("L0", c1.separated, {"P1": 0})
    lifted = Cell.build("L1", HPolytope(sub, np.array([[F(10)]], dtype=object),
                                        np.array([F(3)], dtype=object),
                                        np.array([[3]], dtype=object),
                                        np.array([F(9, 10)], dtype=object), Mode.EXACT),
                        {"P1": 0})
    # −x/2 <= −1/2 scales by 2 to −x <= −1, the negation of the bound x <= 1 (factor 1):
    # doubled to −2x <= −2
    rim = Cell.build("L3", HPolytope.build(sp, A_ub=[[-1, -F(1, 3)], [-F(1, 2), 0]],
                                           b_ub=[-F(1, 7), -F(1, 2)], mode=Mode.EXACT),
                     {"P1": 0})
    assert _assert_scaled_like_reference([c1], [cell, lifted, rim]) > 0
    got = integer_scaled([c1], [cell, lifted, rim], _check_inputs([c1], [cell, lifted, rim]))
    assert got is not None and list(got[1][2].polytope.A_ub[1]) == [-2, 0]
    assert got[2].of((-2, 0, -2)) == 4 and got[2].of((1, 0, 1)) == 1
    # 2^53 reached: 2^50 x <= 1/8 scales to 2^53 x <= 1
    big = Cell.build("L2", HPolytope.build(sp, A_ub=[[-1, -F(1, 3)], [2**50, 0]],
                                           b_ub=[-F(1, 7), F(1, 8)], mode=Mode.EXACT),
                     {"P1": 0})
    assert integer_scaled([c1], [cell, big], _check_inputs([c1], [cell, big])) is None
    assert _assert_scaled_like_reference([c1], [cell, big]) == 0       # both None


def _ref_binary(v: Any) -> bool:
    """``v`` is exactly a binary64 number (finite)."""
    q = F(v)
    try:
        x = float(q)
    except OverflowError:
        return False
    return math.isfinite(x) and F(x) == q


@pytest.mark.parametrize("value, binary", [
    (F(1, 4), True), (F(3, 10), False), (F(2**60), True), (F(2**53 + 1), False),
    (F(-(2**53) + 1, 2**30), True), (F(1, 2**1074), True), (F(3, 2**1074), True),
    (F(1, 2**1075), False), (F(2**1023), True), (F(1, 3), False)])
def test_needs_scaling_decides_binary_numbers_like_the_reference(value: F,
                                                                 binary: bool) -> None:
    """One number in otherwise binary rows: scaling is needed exactly when it is not a
    binary64 number (checked against ``_ref_binary`` as well as the hand verdict)."""
    assert _ref_binary(value) is binary
    sp = _space()
    c1 = Contact.build("P1", HPolytope.build(sp, A_eq=[[1, 0]], b_eq=[F(1, 4)],
                                             A_ub=[[0, value]], b_ub=[F(1)], mode=Mode.EXACT),
                       HPolytope.build(sp, A_ub=[[-1, 0]], b_ub=[F(-1, 4)], mode=Mode.EXACT))
    cell = Cell.build("L0", c1.separated, {"P1": 0})
    assert needs_scaling([c1], [cell]) is (not binary)
    assert not needs_scaling([c1.to_mode(Mode.FLOAT)], [cell.to_mode(Mode.FLOAT)])


def test_needs_scaling_on_the_box_is_the_reference_verdict() -> None:
    cts, cells = _bench_box_inputs(split=True)
    polys = [x for c in cts for x in (c.polytope, c.separated)] + [c.polytope for c in cells]
    nums = [v for P in polys for a in (P.A_eq, P.b_eq, P.A_ub, P.b_ub) for v in a.ravel()]
    assert needs_scaling(cts, cells) is (not all(_ref_binary(v) for v in nums)) is True


# ---------------------------------------------------------------------------------------------
# original_certificate against a straightforward reference (Fraction arithmetic)
# ---------------------------------------------------------------------------------------------

def _ref_factors(P: Any, scales: Any) -> list[F | None]:
    """The factor of every stacked row (RowScales docstring): the row's coefficients over the
    lattice variables, then ``b`` (or ``−λ`` coefficient of a homogenized row), as
    Fractions, looked up in the factor table."""
    names = list(P.variables)
    cols = [names.index(v) for v in scales.names]
    lam = names.index("_lambda") if "_lambda" in names else None
    rows = ([(list(P.A_eq[i]), P.b_eq[i]) for i in range(P.m_eq)]
            + [(list(P.A_ub[i]), P.b_ub[i]) for i in range(P.m_ub)])
    out = []
    for a, b in rows:
        beta = -F(a[lam]) if lam is not None else F(b)
        out.append(scales.factor.get((*[F(a[k]) for k in cols], beta)))
    return out


def _exact(values: Any) -> list[F]:
    got = [F(v) for v in values]
    assert all(type(v) is F for v in got)
    return got


def _assert_fractions_equal(got: Any, want: list[F]) -> None:
    """Same shape, same numbers, every entry a Fraction."""
    vals = list(np.asarray(got, dtype=object).ravel())
    assert all(type(v) is F for v in vals)
    assert vals == want


def _assert_original_like_reference(c: Any, o: Any, scales: Any) -> None:
    """``o = original_certificate(c, scales)`` is ``c`` with every row divided by its factor
    (``_t`` kept in homogenized rows), a homogenized witness ``(F x̃, F λ, t)`` (``F`` the
    largest factor of the rows with a ``_t`` coefficient), Farkas multipliers ``f_i y_i``
    with ``y_lower[_t]`` absorbing ``Σ (f_i − 1) y_i A[i, t]`` — computed here with plain
    Fraction arithmetic from the scaled certificate."""
    P = c.problem
    names = list(P.variables)
    homog = "_t" in names and "_lambda" in names
    t = names.index("_t") if homog else -1
    f = _ref_factors(P, scales)
    strict = [P.m_eq + i for i in range(P.m_ub) if homog and F(P.A_ub[i, t]) != 0]
    assert all(f[i] is not None for i in strict)
    if c.kind == "farkas":
        assert all(v is not None for v in f)
    fs = [F(1) if v is None else v for v in f]
    assert (o.claim, o.kind) == (c.claim, c.kind)
    Q = o.problem
    assert Q.mode is Mode.EXACT and Q.variables == P.variables
    assert (Q.labels_eq, Q.labels_ub) == (P.labels_eq, P.labels_ub)
    assert Q.A_eq.shape == (P.m_eq, len(names)) and Q.A_ub.shape == (P.m_ub, len(names))
    for A, b, src_A, src_b, off, m in ((Q.A_eq, Q.b_eq, P.A_eq, P.b_eq, 0, P.m_eq),
                                       (Q.A_ub, Q.b_ub, P.A_ub, P.b_ub, P.m_eq, P.m_ub)):
        want_A = [F(src_A[i, k]) if k == t else F(src_A[i, k]) / fs[off + i]
                  for i in range(m) for k in range(len(names))]
        _assert_fractions_equal(A, want_A)
        _assert_fractions_equal(b, [F(src_b[i]) / fs[off + i] for i in range(m)])
        assert not A.flags.writeable and not b.flags.writeable
    assert Q.lower == tuple(None if v is None else F(v) for v in P.lower)
    assert Q.upper == tuple(None if v is None else F(v) for v in P.upper)
    assert all(type(v) is F for v in (*Q.lower, *Q.upper) if v is not None)
    r, ro = c.result, o.result
    if c.kind == "witness":
        x = _exact(r.witness)
        if homog:
            big = max(fs[i] for i in strict)
            x = [v if k == t else big * v for k, v in enumerate(x)]
        _assert_fractions_equal(ro.witness, x)
        assert ro.farkas is r.farkas
    elif c.kind == "farkas":
        fk = r.farkas
        y = _exact([*fk.eq, *fk.ub])
        yo = [fs[i] * v for i, v in enumerate(y)]
        lower = _exact(fk.lower)
        if homog:
            lower[t] += sum((F(P.A_ub[i, t]) * (fs[P.m_eq + i] - 1) * y[P.m_eq + i]
                             for i in range(P.m_ub)), F(0))
        _assert_fractions_equal(ro.farkas.eq, yo[:P.m_eq])
        _assert_fractions_equal(ro.farkas.ub, yo[P.m_eq:])
        _assert_fractions_equal(ro.farkas.lower, lower)
        _assert_fractions_equal(ro.farkas.upper, _exact(fk.upper))
        assert ro.farkas.exact and ro.witness is r.witness
    else:
        assert ro == r
    assert (ro.status, ro.backend, ro.objective, ro.message) == (r.status, r.backend,
                                                                 r.objective, r.message)


@pytest.mark.parametrize("split", [False, True])
def test_original_certificate_equals_the_reference_on_the_box_at_the_rim(split: bool) -> None:
    """Every certificate of the certified box lattice (decimal geometry, scaled rows; LEGAL
    from legal_at, or the split cells) maps back like the reference — twice, so that the
    second pass runs on the caches the first one filled — and ``problem=False`` maps the
    same vectors onto the scaled problem; the whole certificate file still checks.  The
    split cells' certificates scale Farkas multipliers and homogenized witnesses (factors
    other than 1 there)."""
    from fmkernel.legal import legal_at
    from fmkernel.plan import load_plan

    if split:
        cts, cells = _bench_box_inputs(split=True)
    else:
        leg = legal_at(load_plan(EXAMPLES / "box_peg_rim.toml"), "rim", certify=True)
        cts, cells = list(leg.contacts), list(leg.cells)
    lat = contact_lattice(cts, cells, dimensions=False, certify=True)
    scales = lat.row_scales
    assert scales is not None
    certs = [c for s in (*lat.states, *lat.invalid) for v in s.verdicts for c in v.certificates]
    kinds: set[tuple[Any, ...]] = set()
    for _ in range(2):
        for c in certs:
            o = original_certificate(c, scales)
            _assert_original_like_reference(c, o, scales)
            kinds.add((c.claim, c.kind, "_lambda" in c.problem.variables))
            if o.result.farkas is not None and c.result.farkas is not None and any(
                    u != w for u, w in zip(o.result.farkas.ub, c.result.farkas.ub, strict=True)):
                kinds.add(("farkas scaled",))
            if (c.kind == "witness" and "_lambda" in c.problem.variables
                    and o.result.witness is not None and c.result.witness is not None
                    and any(u != w for u, w in zip(o.result.witness, c.result.witness,
                                                   strict=True))):
                kinds.add(("witness scaled",))
            v = original_certificate(c, scales, problem=False)
            assert (v.claim, v.kind) == (o.claim, o.kind) and v.problem is c.problem
            for a, b in ((v.result.witness, o.result.witness),
                         (None if v.result.farkas is None else v.result.farkas.ub,
                          None if o.result.farkas is None else o.result.farkas.ub)):
                assert (a is None) == (b is None)
                if a is not None and b is not None:
                    _assert_fractions_equal(a, list(b))
    assert {("valid", "witness", False), ("not-exact", "farkas", True)} <= kinds
    assert not split or {("farkas scaled",), ("witness scaled",)} <= kinds
    assert check_certificate(load_certificate(dumps_certificate(lattice_certificate(lat)))).valid


def test_row_keys_are_the_keys_of_the_rows() -> None:
    """``_row_keys`` gives ``(a_1, …, a_n, b)`` with integral Fractions as ints (hand keys),
    for Fraction rows and mixed object rows (ints, floats, non-integral Fractions), for every
    row or a subset; a float problem's rows are keyed so that equal rows have equal keys and
    ``_row_values`` gives their floats back."""
    from fmkernel.lattice_scaling import _row_keys, _row_values
    from fmkernel.lp import LPProblem

    obj = LPProblem.build(["x", "y"], A_eq=[[F(3), F(1, 2)]], b_eq=[F(-4)],
                          A_ub=[[F(0), F(7, 3)], [F(2), F(5)]], b_ub=[F(1), F(9, 2)],
                          mode=Mode.EXACT)
    keys = _row_keys(obj)
    assert keys == {0: (3, F(1, 2), -4), 1: (0, F(7, 3), 1), 2: (2, 5, F(9, 2))}
    assert [type(v) for v in keys[0]] == [int, F, int]
    assert _row_keys(obj, [2]) == {2: (2, 5, F(9, 2))}
    mixed = np.array([[F(6), 2.5]], dtype=object)
    mixed.flags.writeable = False
    rhs = np.array([7], dtype=object)
    mp = LPProblem(("x", "y"), np.empty((0, 2), dtype=object), np.empty(0, dtype=object),
                   mixed, rhs, (None, None), (None, None), Mode.EXACT)
    got = _row_keys(mp)
    assert got == {0: (6, 2.5, 7)} and [type(v) for v in got[0]] == [int, float, int]
    assert _row_values(got[0]) == got[0]
    flt = LPProblem.build(["x", "y"], A_eq=[[0.5, -1.0]], b_eq=[3.0],
                          A_ub=[[2.0, 0.25], [0.5, -1.0], [0.5, 1.0]], b_ub=[1.0, 3.0, 3.0],
                          mode=Mode.FLOAT)
    got = _row_keys(flt)
    assert sorted(got) == [0, 1, 2, 3]
    assert got[0] == got[2] and len({got[0], got[1], got[3]}) == 3
    vals = [_row_values(got[i]) for i in range(4)]
    assert vals == [[0.5, -1.0, 3.0], [2.0, 0.25, 1.0], [0.5, -1.0, 3.0], [0.5, 1.0, 3.0]]
    assert all(type(v) is float for row in vals for v in row)
    assert _row_keys(flt, [3]) == {3: got[3]}
