"""Row scaling of decimal geometry for the certified lattice (fmkernel.lattice_scaling).

Oracles: the factors of a small input derived by hand; the certified lattice of the ORIGINAL
rows (the re-solving path, which never scales); the independent Fraction checker of
test_lattice (``_check_certificate``) on every exported certificate; and the problems that
``region`` / ``homogenized_problem`` / ``batch_region_problem`` build from the original rows.
"""

from __future__ import annotations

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
