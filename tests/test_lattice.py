"""Tests of fmkernel.lattice: contact states and the contact-state lattice (paper §5).

Every expected answer is derived by hand in the test from the geometry, and the lattices are
also compared with a brute-force enumeration of ALL subsets (test only, small n) that decides
validity and exactness by cdd vertex enumeration in rationals, a method independent of the LPs.
"""

from __future__ import annotations

import itertools
import json
import shutil
from collections.abc import Mapping, Sequence
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import cdd
import cdd.gmp
import numpy as np
import pytest
from fmkernel_plugins.lp_highs import with_extra_rows

from fmkernel.errors import InputError
from fmkernel.lattice import (
    Cell,
    Contact,
    ContactState,
    Lattice,
    check_cells,
    contact_from_primitive,
    contact_lattice,
    decide,
    lattice_certificate,
    lattice_to_dot,
    lattice_to_json,
    match_state,
    match_states,
    render,
)
from fmkernel.lp import LPProblem, LPResult, LPStatus
from fmkernel.numbers import Mode
from fmkernel.polytope import HPolytope
from fmkernel.registry import get_registry
from fmkernel.space import Space, Variable

Row = tuple[Mapping[str, Any], Any]


def neg(coeffs: Mapping[str, Any]) -> dict[str, Any]:
    return {k: -v for k, v in coeffs.items()}


def gap_contact(space: Space, cid: str, gap: Mapping[str, Any], g0: Any,
                extents: Sequence[Row], mode: Mode, features: Sequence[str] = ()) -> Contact:
    """A contact from its linearized gap g(x) = gap·x + g0 (positive = separated).

    H_i = {g = 0} ∩ extents; the separated side is g >= 0, i.e. -gap·x <= g0.
    """
    H = HPolytope.from_rows(space, eq=[(gap, -g0)], ub=list(extents), mode=mode,
                            labels_eq=[f"{cid}.C"],
                            labels_ub=[f"{cid}.extent{k}" for k in range(len(extents))])
    sep = HPolytope.from_rows(space, ub=[(neg(gap), g0)], mode=mode)
    return Contact.build(cid, H, sep, features)


# ---------------------------------------------------------------------------------------------
# Example 1: the planar peg inside a slot (one LEGAL cell), with a tolerance on the slot width
# ---------------------------------------------------------------------------------------------
#
# Peg of half-width w, its reference point p at the middle of its bottom edge, inserted to depth
# h below the rim (p = (0, -h)).  Slot walls at x = ±(w + c + τ): clearance c on each side and one
# tolerance variable τ (|τ| <= ε) that moves both walls (DESIGN §3: one variable, two faces).
# Planar twist (dx, dz, dθ): a peg point at offset r = (rx, rz) from p moves by
# (dx - dθ rz, dz + dθ rx) (docs/conventions.md).
#
# Primitive contacts (vertex–edge and edge–vertex, eq. (2) planar):
#   c1: peg vertex V1 = p + (-w, 0) against the left wall:  x_V1 = -w + dx, wall at -(w + c + τ)
#       g1 = dx + c + τ
#   c2: peg vertex V2 = p + (w, 0) against the right wall:  g2 = (w + c + τ) - (w + dx) = c + τ - dx
#   c3: rim vertex R_L = (-(w + c + τ), 0) against the peg's left side; the side point at the rim
#       height has r = (-w, h): x = -w + dx - h dθ, so g3 = dx - h dθ + c + τ
#   c4: rim vertex R_R against the right side: g4 = (w + c + τ) - (w + dx - h dθ)
#       = c + τ - dx + h dθ
# Extents: the vertices stay below the rim (z_V1 = -h + dz - w dθ <= 0, z_V2 = -h + dz + w dθ
# <= 0) and the rim vertices above the peg bottom (same rows to first order); inactive in the box
# |pose| <= 1/10 since h = 1/2.  LEGAL near the critical point is {g1..g4 >= 0}: one convex cell,
# where the separation row of each contact is its own g_i >= 0.

C_, H_, W_ = F(1, 100), F(1, 2), F(1, 4)


def slot_example(eps: F, mode: Mode = Mode.FLOAT) -> tuple[list[Contact], list[Cell], Space]:
    space = Space.pose(planar=True, bound=F(1, 10)).extend(
        [Variable("tau", -eps, eps, kind="tolerance")])
    gaps: dict[str, tuple[dict[str, Any], F, list[Row]]] = {
        "c1": ({"dx": 1, "tau": 1}, C_, [({"dz": 1, "dtheta": -W_}, H_)]),
        "c2": ({"dx": -1, "tau": 1}, C_, [({"dz": 1, "dtheta": W_}, H_)]),
        "c3": ({"dx": 1, "dtheta": -H_, "tau": 1}, C_, [({"dz": 1, "dtheta": -W_}, H_)]),
        "c4": ({"dx": -1, "dtheta": H_, "tau": 1}, C_, [({"dz": 1, "dtheta": W_}, H_)]),
    }
    contacts = [gap_contact(space, k, g, g0, ext, mode, ("vertex_edge", k + ".m", k + ".s"))
                for k, (g, g0, ext) in gaps.items()]
    L = HPolytope.from_rows(space, ub=[(neg(g), g0) for g, g0, _ in gaps.values()], mode=mode,
                            labels_ub=[f"{k} separated" for k in gaps])
    cell = Cell.build("L", L, {k: f"{k} separated" for k in gaps})
    return contacts, [cell], space


def slot_gaps(x: Sequence[Any]) -> list[Any]:
    """The four gap functions of the slot example at a point (dx, dz, dθ, τ), by hand."""
    dx, _dz, th, tau = x
    return [dx + C_ + tau, C_ + tau - dx, dx - H_ * th + C_ + tau, C_ + tau - dx + H_ * th]


# ---------------------------------------------------------------------------------------------
# Example 2: a peg corner at a rim corner (translation only), LEGAL = union of cells
# ---------------------------------------------------------------------------------------------
#
# The stationary block occupies {x <= 0, z <= 0} near its rim vertex R = (0, 0): top face F
# (z = 0, x <= 0) and wall G (x = 0, z <= 0).  The peg's bottom-left corner V sits at R at the
# critical pose; the peg occupies {x >= dx, z >= dz} locally (bottom edge B, left side S).
#   e1 = V–F:  gap dz,  extent dx <= 0          e3 = R–B:  gap dz,  extent dx <= 0 (R within B)
#   e2 = V–G:  gap dx,  extent dz <= 0          e4 = R–S:  gap dx,  extent dz <= 0
# (e1/e3 and e2/e4 are the two vertex contacts of a parallel edge pair: identical polytopes in
# translation.)  The parts overlap iff dx < 0 and dz < 0, so LEGAL = {dz >= 0} ∪ {dx >= 0}.
# Cells, each with the row that proves every contact unmade:
#   A  = {dz >= 0, dx <= 0}: e1, e3 by dz > 0 (separated side); e2, e4 by dx < 0 (V is left of
#        the wall's line, which is the C-surface strictly violated: off the hyperplane)
#   B1 = {dx >= 0, dz >= 0}: all four by dx > 0 (e1, e3 beyond their extent; e2, e4 separated)
#   B2 = the same polytope: all four by dz > 0
#   D  = {dx >= 0, dz <= 0}: e2, e4 by dx > 0; e1, e3 by dz < 0
# Hand answer: every subset is valid (the origin is legal and lies on all four); exactly C holds
# for ∅, {e1, e3} (dz = 0, dx < 0 in A), {e2, e4} (dx = 0, dz < 0 in D) and {e1, e2, e3, e4};
# a single e1 never occurs without e3, and e1 with e2 only at the origin, where all four touch.


def corner_example(mode: Mode = Mode.FLOAT) -> tuple[list[Contact], list[Cell], Space]:
    space = Space.pose(planar=True, bound=1).with_bounds({"dtheta": (0, 0)})
    space = Space(tuple(v for v in space.variables if v.name != "dtheta"))
    cts = [gap_contact(space, "e1", {"dz": 1}, 0, [({"dx": 1}, 0)], mode, ("vf", "V", "F")),
           gap_contact(space, "e2", {"dx": 1}, 0, [({"dz": 1}, 0)], mode, ("vf", "V", "G")),
           gap_contact(space, "e3", {"dz": 1}, 0, [({"dx": 1}, 0)], mode, ("fv", "B", "R")),
           gap_contact(space, "e4", {"dx": 1}, 0, [({"dz": 1}, 0)], mode, ("fv", "S", "R"))]
    up = ({"dz": -1}, 0)      # dz >= 0
    down = ({"dz": 1}, 0)     # dz <= 0
    right = ({"dx": -1}, 0)   # dx >= 0
    left = ({"dx": 1}, 0)     # dx <= 0
    lab = ["dz>=0", "dz<=0", "dx>=0", "dx<=0"]

    def poly(rows: list[Row], labels: list[str]) -> HPolytope:
        return HPolytope.from_rows(space, ub=rows, mode=mode, labels_ub=labels)

    A = Cell.build("A", poly([up, left], [lab[0], lab[3]]),
                   {"e1": "dz>=0", "e3": "dz>=0", "e2": "dx<=0", "e4": "dx<=0"})
    B1 = Cell.build("B1", poly([right, up], [lab[2], lab[0]]),
                    dict.fromkeys(("e1", "e2", "e3", "e4"), "dx>=0"))
    B2 = Cell.build("B2", poly([right, up], [lab[2], lab[0]]),
                    dict.fromkeys(("e1", "e2", "e3", "e4"), "dz>=0"))
    D = Cell.build("D", poly([right, down], [lab[2], lab[1]]),
                   {"e2": "dx>=0", "e4": "dx>=0", "e1": "dz<=0", "e3": "dz<=0"})
    return cts, [A, B1, B2, D], space


# ---------------------------------------------------------------------------------------------
# Example 3: a comb of n = 12 parallel contacts (pruning / LP count)
# ---------------------------------------------------------------------------------------------
#
# A point (x, y) in the strip 0 <= y <= 1 touching one of 12 parallel lines x = i (i = 0..11),
# each of extent 0 <= y <= 1.  LEGAL = [-1/2, 23/2] × [0, 1] cut into 11 cells
# K_j = {j <= x <= j + 1} (j = 0..10); in K_j line i is avoided by x > i (i <= j) or x < i
# (i >= j + 1).  Hand answer: ∅ and the 12 singletons are the valid sets, all exact; no two lines
# meet.  LPs, by hand: ∅ in 11 cells, 12 singletons in 11 cells each (132), and only the 11
# pairs {i, i+1} share a cell where both singletons are valid (cell i): 11 LPs.  Total 154, while
# all 2^12 = 4096 subsets in 11 cells would be 45,056 LPs.


def comb_example(n: int = 12, mode: Mode = Mode.FLOAT) -> tuple[list[Contact], list[Cell]]:
    space = Space((Variable("x", F(-1, 2), F(2 * n - 1, 2)), Variable("y", 0, 1)))
    cts = [gap_contact(space, f"l{i}", {"x": 1}, -i, [], mode) for i in range(n)]
    cells = []
    for j in range(n - 1):
        rows = [({"x": -1}, -j), ({"x": 1}, j + 1)]
        labels = [f"x>={j}", f"x<={j + 1}"]
        sep: dict[str, int | str] = {}
        for i in range(n):
            if i <= j:
                rows.append(({"x": -1}, -i))   # x >= i, strict: x > i
            else:
                rows.append(({"x": 1}, i))     # x <= i, strict: x < i
            labels.append(f"sep l{i}")
            sep[f"l{i}"] = f"sep l{i}"
        cells.append(Cell.build(f"K{j}", HPolytope.from_rows(space, ub=rows, mode=mode,
                                                             labels_ub=labels), sep))
    return cts, cells


# ---------------------------------------------------------------------------------------------
# brute force over all subsets (independent: cdd vertex enumeration in rationals)
# ---------------------------------------------------------------------------------------------

def _vertices(P: HPolytope) -> list[list[F]]:
    P = P.to_mode(Mode.EXACT)
    lo, hi = P.space.bounds(Mode.EXACT)
    rows: list[list[Any]] = [[b, *(-a for a in r)] for r, b in zip(P.A_ub, P.b_ub, strict=True)]
    n = P.space.dim
    for j in range(n):
        e = [F(0)] * n
        if lo[j] is not None:
            rows.append([-lo[j], *[F(1) if k == j else F(0) for k in range(n)]])
        if hi[j] is not None:
            rows.append([hi[j], *[F(-1) if k == j else F(0) for k in range(n)]])
        del e
    lin = set()
    for r, b in zip(P.A_eq, P.b_eq, strict=True):
        lin.add(len(rows))
        rows.append([b, *(-a for a in r)])
    mat = cdd.gmp.matrix_from_array(rows, lin_set=lin, rep_type=cdd.RepType.INEQUALITY)
    gen = cdd.gmp.copy_generators(cdd.gmp.polyhedron_from_matrix(mat))
    assert all(g[0] == 1 for g in gen.array) and not gen.lin_set, "bounded test examples"
    return [list(g[1:]) for g in gen.array]


def brute_force(contacts: Sequence[Contact], cells: Sequence[Cell]
                ) -> dict[frozenset[str], bool]:
    """{C: exact?} for every valid subset C, by vertex enumeration of (∩ H_i) ∩ L_j.

    Exact in a cell iff every other contact's separation row a·x <= b (valid on the cell) is
    strict at some vertex: then the average of those vertices is strict for all at once.
    """
    out: dict[frozenset[str], bool] = {}
    ids = [c.id for c in contacts]
    for k in range(len(ids) + 1):
        for C in itertools.combinations(range(len(ids)), k):
            valid = exact = False
            for cell in cells:
                P = cell.polytope.to_mode(Mode.EXACT)
                for i in C:
                    P = P.intersect(contacts[i].polytope.to_mode(Mode.EXACT))
                V = _vertices(P)
                if not V:
                    continue
                valid = True
                ok = True
                for i in range(len(ids)):
                    if i in C:
                        continue
                    r = cell.separation[ids[i]]
                    a = cell.polytope.to_mode(Mode.EXACT).A_ub[r]
                    b = cell.polytope.to_mode(Mode.EXACT).b_ub[r]
                    if not any(sum(ai * vi for ai, vi in zip(a, v, strict=True)) < b for v in V):
                        ok = False
                        break
                exact = exact or ok
            if valid:
                out[frozenset(ids[i] for i in C)] = exact
    return out


def lattice_map(lat: Lattice) -> dict[frozenset[str], bool]:
    return {s.key: s.exact for s in lat.states if s.valid}


# ---------------------------------------------------------------------------------------------
# tests
# ---------------------------------------------------------------------------------------------

SLOT_VALID = [(), ("c1",), ("c2",), ("c3",), ("c4",),
              ("c1", "c3"), ("c1", "c4"), ("c2", "c3"), ("c2", "c4")]


def test_slot_lattice_by_hand() -> None:
    """ε < c: the slot never closes.  By hand (see the example's comment):
    {c1, c2}: dx = -c - τ = c + τ needs τ = -c, out of tolerance; {c3, c4} likewise; every triple
    contains one of them.  The four pairs are the classic one-line and two-point contacts, all
    exact: e.g. {c1, c4}: dx = -c - τ, dθ = -2(c + τ)/h leaves g2 = g3 = 2(c + τ) > 0."""
    cts, cells, _ = slot_example(F(1, 200))
    lat = contact_lattice(cts, cells)
    assert {s.key for s in lat.states if s.valid} == {frozenset(v) for v in SLOT_VALID}
    assert all(s.exact for s in lat.states if s.valid)
    top = lat.states[-1]
    assert top.key == frozenset({"c1", "c2", "c3", "c4"}) and not top.valid
    # dimensions: space R^4 (t = 1, planar: t + 3 = 4); every pair of normals independent
    dims = {s.key: (s.rank_dimension, s.dimension) for s in lat.states if s.valid}
    for key, (rank_d, true_d) in dims.items():
        assert rank_d == true_d == 4 - len(key)
    # verdicts by hand: ∅, 4 singletons, 6 pairs; {c1,c3,c4} and {c2,c3,c4} pruned ({c3,c4}
    # invalid).  LPs by hand (pairs first): the 6 pairs; {c1,c2} is invalid and no point shows
    # c1 or c2 valid yet, so {c1} and {c2} are solved at once (2 LPs); when {c3,c4} is found
    # invalid, the witnesses of {c1,c3}, {c1,c4} already make c3 and c4.  No LP for {c3}: the
    # exact witnesses of {c1,c3} and {c2,c3} separate {c2,c4} and {c1,c4} strictly, so their
    # midpoint separates c1, c2, c4 (union lemma); {c4} likewise, ∅ from any two singletons'
    # or pairs' witnesses.  8 LPs, 3 inferred verdicts.
    assert lat.stats.lattice_lps == 8
    assert lat.stats.inferred == 3
    assert lat.stats.pruned == 2
    assert lat.stats.batched == "hot"


def test_slot_witnesses_against_the_gap_functions() -> None:
    """Each exact state's witness touches exactly its contacts, per the hand gap formulas."""
    for mode, certify in ((Mode.FLOAT, False), (Mode.EXACT, False), (Mode.FLOAT, True)):
        # exact input data (1/100 is not a binary float) for the exact sign checks
        cts, cells, _ = slot_example(F(1, 200), Mode.EXACT if mode is Mode.EXACT or certify
                                     else Mode.FLOAT)
        lat = contact_lattice(cts, cells, mode=mode, certify=certify, dimensions=False)
        for s in lat.contact_states:
            assert s.witness is not None
            g = slot_gaps(list(s.witness))
            for k, cid in enumerate(("c1", "c2", "c3", "c4")):
                if mode is Mode.FLOAT and not certify:
                    assert (abs(g[k]) < 1e-9) if cid in s.contacts else (g[k] > 1e-9)
                else:  # exact and certified witnesses are rationals: exact signs
                    assert (g[k] == 0) if cid in s.contacts else (g[k] > 0)


def test_slot_closing_tolerance_dimension_differs() -> None:
    """ε = c: at τ = -c the slot is exactly as wide as the peg.

    By hand: {c1, c2} forces τ = -c (a tolerance bound), dx = 0, and then g3 = -h dθ >= 0,
    g4 = h dθ >= 0 force dθ = 0, so c3 and c4 are made as well: valid, not exact, and its region
    is the line {dx = dθ = 0, τ = -c} (dz free): true dimension 1, rank-based 4 - 2 = 2.
    Every one of the 16 subsets is valid; the exact ones are ∅, the singletons, the four pairs
    of the previous test and the top; {c1, c2}, {c3, c4} and all triples are not.
    """
    cts, cells, _ = slot_example(C_)
    lat = contact_lattice(cts, cells)
    assert len([s for s in lat.states if s.valid]) == 16
    not_exact = {frozenset(("c1", "c2")), frozenset(("c3", "c4"))} | {
        frozenset(t) for t in itertools.combinations(("c1", "c2", "c3", "c4"), 3)}
    for s in lat.states:
        assert s.exact == (s.key not in not_exact), s.contacts
    s12 = lat.state(("c1", "c2"))
    assert s12 is not None
    assert (s12.rank_dimension, s12.dimension, s12.dimension_differs) == (2, 1, True)
    assert "lower[tau]" in s12.implicit
    top = lat.state(("c1", "c2", "c3", "c4"))
    assert top is not None and top.valid and top.exact
    assert (top.rank_dimension, top.dimension) == (1, 1)  # normals of rank 3; dz free
    differs = {s.key for s in lat.states if s.dimension_differs}
    assert differs == {frozenset(("c1", "c2")), frozenset(("c3", "c4"))}
    # certified mode: decimal rows (c = 1/100) are scaled, the dimensions come from float
    # rounds proved exactly (dimension.certified_affine_hulls) — the same hand answers
    ects, ecells, _ = slot_example(C_, Mode.EXACT)
    lc = contact_lattice(ects, ecells, certify=True)
    assert lc.row_scales is not None
    c12 = lc.state(("c1", "c2"))
    assert c12 is not None and (c12.rank_dimension, c12.dimension) == (2, 1)
    assert "lower[tau]" in c12.implicit
    assert {s.key for s in lc.states if s.dimension_differs} == differs


@pytest.mark.parametrize("eps", [F(1, 200), C_])
def test_slot_float_exact_certified_agree_and_match_brute_force(eps: F) -> None:
    # exact input: with ε = c the float model of 1/100 (a binary float slightly above 1/100)
    # against the exact bound τ >= -1/100 would close the slot only in float arithmetic
    cts, cells, _ = slot_example(eps, Mode.EXACT)
    truth = brute_force(cts, cells)
    lats = [contact_lattice(cts, cells),
            contact_lattice(cts, cells, mode=Mode.EXACT),
            contact_lattice(cts, cells, certify=True)]
    for lat in lats:
        assert lattice_map(lat) == truth
    dims = [{s.key: (s.rank_dimension, s.dimension) for s in lat.states} for lat in lats]
    assert dims[0] == dims[1] == dims[2]
    if eps < C_:  # away from the boundary, float input data give the same answers
        cts_f, cells_f, _ = slot_example(eps, Mode.FLOAT)
        assert lattice_map(contact_lattice(cts_f, cells_f, mode=Mode.EXACT)) == truth
        assert lattice_map(contact_lattice(cts_f, cells_f)) == truth


def test_corner_cells_by_hand_and_brute_force() -> None:
    cts, cells, _ = corner_example()
    lat = contact_lattice(cts, cells)
    assert len([s for s in lat.states if s.valid]) == 16  # all subsets: the origin is legal
    exact = {s.key for s in lat.contact_states}
    assert exact == {frozenset(), frozenset({"e1", "e3"}), frozenset({"e2", "e4"}),
                     frozenset({"e1", "e2", "e3", "e4"})}
    s13 = lat.state(("e1", "e3"))
    assert s13 is not None and s13.exact_cells == ("A",)
    assert s13.witness is not None and s13.witness[0] < -1e-6 and abs(s13.witness[1]) < 1e-9
    s24 = lat.state(("e2", "e4"))
    assert s24 is not None and s24.exact_cells == ("D",)
    # dimensions (space R^2): {e1, e3} is the half-line {dz = 0, dx <= 0}: 1; the top is a point
    assert (s13.rank_dimension, s13.dimension) == (1, 1)
    top = lat.state(("e1", "e2", "e3", "e4"))
    assert top is not None and (top.rank_dimension, top.dimension) == (0, 0)
    assert lattice_map(lat) == brute_force(cts, cells)
    for mode, certify in ((Mode.EXACT, False), (Mode.FLOAT, True)):
        assert lattice_map(contact_lattice(cts, cells, mode=mode, certify=certify)) \
            == lattice_map(lat)


def _on_segment(p: tuple[F, F], a: tuple[F, F], b: tuple[F, F]) -> bool:
    """Exact: point p on the closed segment ab."""
    cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    return cross == 0 and min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) \
        and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def test_corner_against_the_actual_parts_on_a_grid() -> None:
    """Ground truth from the parts themselves: the unit-square peg [dx, dx+1] × [dz, dz+1]
    and the block [-1, 0] × [-1, 0], translated on the exact grid dx, dz in {k/4}.  At each
    pose: overlap iff the open squares intersect; touching features by exact point-on-segment
    tests.  Every touching set seen at a legal pose is a contact state of the lattice, every
    contact state is seen, and no overlapping pose lies in a LEGAL cell."""
    cts, cells, _ = corner_example(Mode.EXACT)
    lat = contact_lattice(cts, cells, mode=Mode.EXACT)
    states = {s.key for s in lat.contact_states}
    seen: set[frozenset[str]] = set()
    grid = [F(k, 4) for k in range(-3, 4)]
    for dx in grid:
        for dz in grid:
            overlap = max(dx, F(-1)) < min(dx + 1, F(0)) and max(dz, F(-1)) < min(dz + 1, F(0))
            in_cell = any(c.polytope.contains([dx, dz]) for c in cells)
            assert in_cell == (not overlap), (dx, dz)
            if overlap:
                continue
            V, R = (dx, dz), (F(0), F(0))
            touching = {
                "e1": _on_segment(V, (F(-1), F(0)), (F(0), F(0))),     # V on the top face F
                "e2": _on_segment(V, (F(0), F(-1)), (F(0), F(0))),     # V on the wall G
                "e3": _on_segment(R, (dx, dz), (dx + 1, dz)),          # R on the peg bottom B
                "e4": _on_segment(R, (dx, dz), (dx, dz + 1)),          # R on the peg side S
            }
            seen.add(frozenset(k for k, t in touching.items() if t))
    assert seen == states


def test_corner_naive_cells_miss_a_state() -> None:
    """Why the cell contract asks for refined cells: LEGAL as just {dz >= 0} ∪ {dx >= 0}, with
    one separation row per cell for every contact, cannot see that e2 is unmade at (dx < 0,
    dz = 0): in {dz >= 0} its row dz >= 0 is tight there.  So {e1, e3} (the peg's bottom on
    the top face) is lost, while the refined cells of corner_example find it."""
    cts, _, space = corner_example()
    up = Cell.build("up", HPolytope.from_rows(space, ub=[({"dz": -1}, 0)], labels_ub=["dz>=0"]),
                    dict.fromkeys(("e1", "e2", "e3", "e4"), "dz>=0"))
    right = Cell.build("right", HPolytope.from_rows(space, ub=[({"dx": -1}, 0)],
                                                    labels_ub=["dx>=0"]),
                       dict.fromkeys(("e1", "e2", "e3", "e4"), "dx>=0"))
    naive = contact_lattice(cts, [up, right])
    s13 = naive.state(("e1", "e3"))
    assert s13 is not None and s13.valid and not s13.exact
    assert check_cells(cts, [up, right]) == []  # each row is sound; coverage is what fails
    # dropping the cell A of the refined decomposition loses the same state
    cts, cells, _ = corner_example()
    without_a = contact_lattice(cts, [c for c in cells if c.id != "A"])
    exact = {s.key for s in without_a.contact_states}
    assert frozenset({"e1", "e3"}) not in exact and frozenset({"e2", "e4"}) in exact


def test_comb_lp_count_and_pruning() -> None:
    cts, cells = comb_example(12)
    lat = contact_lattice(cts, cells, dimensions=False)
    valid = {s.key for s in lat.states if s.valid}
    assert valid == {frozenset()} | {frozenset({f"l{i}"}) for i in range(12)}
    assert all(s.exact for s in lat.states if s.valid)
    # verdicts by hand: 11 for ∅, 12·11 for the singletons, 11 for the only pairs sharing a
    # cell ({l_j, l_j+1} in K_j); the hot path may decide a pair ahead of its level that is no
    # candidate after all (discarded), and infers some verdicts; it never needs more LPs than
    # the one-LP-per-verdict count
    verdicts = (sum(len(s.verdicts) for s in lat.states if s.valid)
                + sum(len(s.verdicts) for s in lat.invalid))
    assert verdicts == 11 + 12 * 11 + 11 == 154
    assert lat.stats.lattice_lps + lat.stats.inferred == verdicts + lat.stats.discarded
    assert lat.stats.lattice_lps <= 154
    assert lat.stats.lattice_lps < (2 ** 12) * 11 / 100
    # pairs: 66 candidates formed, 55 of them pruned without an LP (no common cell)
    assert lat.stats.pruned == 55
    top = lat.states[-1]
    assert not top.valid and len(top.contacts) == 12
    small = contact_lattice(*comb_example(6), dimensions=False)
    assert lattice_map(small) == brute_force(*comb_example(6))


def random_example(seed: int) -> tuple[list[Contact], list[Cell]]:
    """Random integer instance in the box [-1, 1]^3: 5 C-surfaces a·x = b (b in {-1/2, 0, 1/2}),
    each with one random extent row through the critical point, and one cell, the intersection
    of the separated sides a·x >= b (those are the separation rows)."""
    rng = np.random.default_rng(seed)
    space = Space(tuple(Variable(nm, -1, 1) for nm in ("u", "v", "w")))
    cts = []
    seps: list[Row] = []
    for i in range(5):
        a = [0, 0, 0]
        while not any(a):
            a = [int(v) for v in rng.integers(-2, 3, 3)]
        g = dict(zip("uvw", a, strict=True))
        e = dict(zip("uvw", (int(v) for v in rng.integers(-2, 3, 3)), strict=True))
        g0 = -F(int(rng.integers(-1, 2)), 2)
        cts.append(gap_contact(space, f"r{i}", g, g0, [(e, 0)] if any(e.values()) else [],
                               Mode.EXACT))
        seps.append((neg(g), g0))
    cell = Cell.build("L", HPolytope.from_rows(space, ub=seps, mode=Mode.EXACT,
                                               labels_ub=[f"r{i}" for i in range(5)]),
                      {f"r{i}": f"r{i}" for i in range(5)})
    return cts, [cell]


def test_random_instances_all_modes_against_brute_force() -> None:
    kinds = set()
    for seed in range(12):
        cts, cells = random_example(seed)
        truth = brute_force(cts, cells)
        for mode, certify in ((Mode.FLOAT, False), (Mode.EXACT, False), (Mode.FLOAT, True)):
            lat = contact_lattice(cts, cells, mode=mode, certify=certify, dimensions=False)
            assert lattice_map(lat) == truth, (seed, mode, certify)
        kinds.add((len(truth) < 32, any(not e for e in truth.values())))
    # the sample has lattices with invalid sets and with valid-but-not-exact sets
    assert (True, True) in kinds


def test_lattice_is_closed_under_subsets_and_edges_differ_by_one() -> None:
    for cts, cells in (slot_example(C_)[:2], corner_example()[:2], comb_example(6)):
        lat = contact_lattice(cts, cells, dimensions=False)
        valid = {s.key for s in lat.states if s.valid}
        for key in valid:
            for k in range(len(key)):
                for sub in itertools.combinations(sorted(key), k):
                    assert frozenset(sub) in valid
        edges = {(lat.states[i].key, lat.states[j].key) for i, j in lat.edges}
        for a, b in edges:
            assert a < b and len(b - a) == 1 and a in valid and b in valid
        want = {(a, b) for a in valid for b in valid if a < b and len(b - a) == 1}
        assert edges == want
        s0 = lat.state(())
        assert s0 is not None
        assert {s.key for s in lat.adjacent(s0)} == {k for k in valid if len(k) == 1}
        # every node: its neighbours are the valid sets one contact away, and state() finds it
        for st in lat.states:
            assert lat.state(st.contacts) is st
            if st.valid:
                near = {k for k in valid if len(k ^ st.key) == 1}
                assert {t.key for t in lat.adjacent(st)} == near
                assert {t.key for t in lat.adjacent(st, exact_only=True)} == {
                    k for k in near if lat.state(k).exact}  # type: ignore[union-attr]
        assert lat.state(("no such contact",)) is None
        with pytest.raises(ValueError, match="not a node"):
            lat.adjacent(ContactState(("no such contact",), True, False))


def _exact_rows(p: LPProblem) -> tuple[list[list[F]], list[F], list[list[F]], list[F]]:
    """All rows of an exact problem as (eq rows, eq rhs, ub rows incl. bounds, ub rhs)."""
    e = p.exact_view
    ub = [list(r) for r in e.A_ub]
    bub = list(e.b_ub)
    for j in range(e.n):
        if e.lower[j] is not None:
            ub.append([F(-1) if k == j else F(0) for k in range(e.n)])
            bub.append(-e.lower[j])
        if e.upper[j] is not None:
            ub.append([F(1) if k == j else F(0) for k in range(e.n)])
            bub.append(e.upper[j])
    return [list(r) for r in e.A_eq], list(e.b_eq), ub, bub


def _check_certificate(cert: Any) -> None:
    """Re-check a certificate with Fractions only (independent of fmkernel.exactcheck)."""
    Aeq, beq, Aub, bub = _exact_rows(cert.problem)
    p = cert.problem.exact_view
    if cert.kind == "witness":
        x = [F(v) for v in cert.result.witness]
        assert all(sum(a * v for a, v in zip(r, x, strict=True)) == b
                   for r, b in zip(Aeq, beq, strict=True))
        assert all(sum(a * v for a, v in zip(r, x, strict=True)) <= b
                   for r, b in zip(Aub, bub, strict=True))
        if cert.claim == "exact" and "_lambda" in p.variables:  # homogenized: λ > 0, t >= 1
            assert x[-2] > 0 and x[-1] >= 1
        elif cert.claim == "exact":  # the region with the separation rows tightened by δ > 0
            tight = [lab for lab in p.labels_ub if lab.startswith("sep[")]
            assert tight and all(F(lab.rsplit(" - ", 1)[1]) > 0 for lab in tight)
    elif cert.kind == "farkas":
        f = cert.result.farkas
        y_eq = [F(v) for v in f.eq]
        y_ub = [F(v) for v in f.ub]
        ylo = [F(v) for v in f.lower]
        yhi = [F(v) for v in f.upper]
        assert all(v >= 0 for v in y_ub + ylo + yhi)
        for j in range(p.n):
            col = (sum(y * r[j] for y, r in zip(y_eq, p.A_eq, strict=True))
                   + sum(y * r[j] for y, r in zip(y_ub, p.A_ub, strict=True)) - ylo[j] + yhi[j])
            assert col == 0
        val = (sum(y * b for y, b in zip(y_eq, p.b_eq, strict=True))
               + sum(y * b for y, b in zip(y_ub, p.b_ub, strict=True))
               - sum(y * (lo or 0) for y, lo in zip(ylo, p.lower, strict=True))
               + sum(y * (hi or 0) for y, hi in zip(yhi, p.upper, strict=True)))
        assert val < 0
    else:
        raise AssertionError(f"unexpected certificate kind {cert.kind}")


def test_certified_verdicts_carry_checkable_certificates() -> None:
    cts, cells, _ = slot_example(C_, Mode.EXACT)
    lat = contact_lattice(cts, cells, certify=True, dimensions=False)
    claims = set()
    for s in lat.states:
        for v in s.verdicts:
            assert v.certificates, (s.contacts, v.cell)
            for c in v.certificates:
                _check_certificate(c)
                claims.add(c.claim)
            cl = {c.claim for c in v.certificates}
            if not v.valid:
                assert cl == {"invalid"}
            elif v.exact:
                assert "exact" in cl or (len(s.contacts) == 4 and cl == {"valid"})
            else:
                assert "not-exact" in cl and "valid" in cl
    assert claims == {"valid", "exact", "not-exact"}
    # the slot with ε < c has invalid verdicts too
    cts2, cells2, _ = slot_example(F(1, 200), Mode.EXACT)
    lat2 = contact_lattice(cts2, cells2, certify=True, dimensions=False)
    assert {s.key for s in lat2.invalid} == {frozenset({"c1", "c2"}), frozenset({"c3", "c4"})}
    invalid = [c for s in lat2.invalid for v in s.verdicts for c in v.certificates]
    assert len(invalid) == 2 and {c.claim for c in invalid} == {"invalid"}
    # both came straight from the batched solve's dual ray (no second solve), rows in the
    # batch order: the cell's 4 rows, then per contact its C-surface twice and 1 extent row
    assert lat2.stats.batch_certified == 2
    assert all(c.problem.m_ub == 4 + 2 * 3 and c.problem.m_eq == 0 for c in invalid)
    for c in invalid:
        _check_certificate(c)
    doc = lattice_to_json(lat2)
    assert [s["contacts"] for s in doc["invalid_sets"]] == [["c1", "c2"], ["c3", "c4"]]
    assert doc["invalid_sets"][0]["verdicts"][0]["certificates"][0]["kind"] == "farkas"


def test_lattice_certificate_checks_and_tampering_fails() -> None:
    """The certificate file of a certified lattice passes check-certificate's exact checker;
    changing one witness value or one Farkas multiplier makes it fail."""
    from fmkernel.certificate import check_certificate, dumps_certificate, load_certificate

    cts, cells, _ = slot_example(F(1, 200), Mode.EXACT)
    lat = contact_lattice(cts, cells, certify=True, dimensions=False)
    cert = lattice_certificate(lat)
    ids = [it["id"] for it in cert["items"]]
    assert "{c1,c4} in L: exact" in ids and "{c1,c2} in L: invalid" in ids
    # the 9 valid sets (∅ included) each have one exact claim (it implies valid); 2 invalid
    assert len(ids) == 9 + 2
    rep = check_certificate(load_certificate(dumps_certificate(cert)))
    assert rep.valid
    # the strict problem of {c1,c4}: rows tightened by a positive δ, the witness inside
    it = next(i for i in cert["items"] if i["id"] == "{c1,c4} in L: exact")
    assert "exactly C" in it["note"]
    bad = json.loads(dumps_certificate(cert))
    k = next(i for i, x in enumerate(bad["items"]) if x["id"] == "{c1,c4} in L: exact")
    bad["items"][k]["witness"][0] = "1/7"
    assert not check_certificate(bad).valid
    bad = json.loads(dumps_certificate(cert))
    k = next(i for i, x in enumerate(bad["items"]) if x["id"] == "{c1,c2} in L: invalid")
    f = bad["items"][k]["farkas"]
    part = "ub" if any(v != "0" for v in f["ub"]) else "eq"
    j = next(i for i, v in enumerate(f[part]) if v != "0")
    f[part][j] = "0"
    assert not check_certificate(bad).valid
    # a not-exact claim: the closing slot (ε = c), {c1, c2} valid but never alone
    cts2, cells2, _ = slot_example(C_, Mode.EXACT)
    cert2 = lattice_certificate(contact_lattice(cts2, cells2, certify=True, dimensions=False))
    ids2 = [it["id"] for it in cert2["items"]]
    assert "{c1,c2} in L: not-exact" in ids2 and "{c1,c2} in L: valid" in ids2
    assert check_certificate(cert2).valid
    with pytest.raises(InputError, match="certified"):
        lattice_certificate(contact_lattice(cts, cells, dimensions=False))


def test_unbounded_space_in_every_mode() -> None:
    """x free (no bounds), y in [0, 1]: one contact on the line x = 0, one cell {x >= 0} with the
    separated side as its separation row.  By hand: ∅ is exact (x > 0), {k} is exact (the only
    contact), true dimensions 2 and 1.  In certified mode the homogenized system may answer with
    λ = 0 (the ray x -> +inf), which proves nothing; the exact max-slack LP then decides."""
    space = Space((Variable("x"), Variable("y", 0, 1)))
    k = gap_contact(space, "k", {"x": 1}, 0, [], Mode.EXACT)
    cell = Cell.build("half", HPolytope.from_rows(space, ub=[({"x": -1}, 0)],
                                                  labels_ub=["x>=0"], mode=Mode.EXACT),
                      {"k": "x>=0"})
    for mode, certify in ((Mode.FLOAT, False), (Mode.EXACT, False), (Mode.FLOAT, True)):
        lat = contact_lattice([k], [cell], mode=mode, certify=certify)
        assert [(s.contacts, s.valid, s.exact, s.dimension, s.rank_dimension)
                for s in lat.states] == [((), True, True, 2, 2), (("k",), True, True, 1, 1)]
        if certify:
            s0 = lat.states[0]
            assert s0.witness is not None and s0.witness[0] > 0
            for c in s0.verdicts[0].certificates:
                if c.kind != "exact-lp":
                    _check_certificate(c)


def test_decide_single_verdict() -> None:
    cts, cells, space = slot_example(F(1, 200))
    by = {c.id: c for c in cts}
    v = decide([by["c1"], by["c4"]], [by["c2"], by["c3"]], cells[0], space)
    assert v.valid and v.exact and float(v.slack) > 0
    v = decide([by["c1"], by["c2"]], [by["c3"], by["c4"]], cells[0], space, mode=Mode.EXACT)
    assert not v.valid and not v.exact


class _PlainBackend:
    """A backend without any batch method (delegates to HiGHS one problem at a time)."""

    name = "plain-test"
    exact = False

    def __init__(self) -> None:
        self.inner = get_registry().lp_backend("highs")
        self.calls = 0

    def available(self) -> tuple[bool, str]:
        return True, ""

    def solve(self, problem: LPProblem) -> Any:
        self.calls += 1
        return self.inner.solve(problem)


def test_per_problem_fallback_gives_the_same_lattice() -> None:
    reg = get_registry()
    be = _PlainBackend()
    reg.lp_backends[be.name] = be
    try:
        cts, cells, _ = corner_example()
        lat = contact_lattice(cts, cells, backend=be.name, dimensions=False)
    finally:
        del reg.lp_backends[be.name]
    assert lat.stats.batched == "per-problem"
    assert be.calls == lat.stats.lattice_lps
    assert lattice_map(lat) == lattice_map(contact_lattice(cts, cells, dimensions=False))


class _FlakyBatchBackend(_PlainBackend):
    """A warm extra-rows backend that, like HiGHS after an "infeasible or unbounded" status,
    loses its base model: every later block of the same call comes back garbage (ERROR)."""

    name = "flaky-test"

    def __init__(self, bad_block: int) -> None:
        super().__init__()
        self.bad_block = bad_block
        self.seen = 0
        self.batches = 0

    def solve_with_extra_rows(self, base: LPProblem, blocks: Any) -> list[Any]:
        self.batches += 1
        out: list[Any] = []
        broken = False
        for A, b in blocks:
            if broken:
                out.append(LPResult(LPStatus.ERROR, message="base model lost"))
                continue
            r = self.inner.solve(with_extra_rows(base, A, b))
            if self.seen == self.bad_block:
                r = LPResult(r.status, witness=r.witness, farkas=r.farkas, objective=r.objective,
                             native_status="Primal infeasible or unbounded")
                broken = True
            self.seen += 1
            out.append(r)
        return out


def test_batch_restarts_after_infeasible_or_unbounded() -> None:
    reg = get_registry()
    be = _FlakyBatchBackend(bad_block=2)
    reg.lp_backends[be.name] = be
    try:
        cts, cells, _ = slot_example(F(1, 200))
        lat = contact_lattice(cts, cells, backend=be.name, dimensions=False)
    finally:
        del reg.lp_backends[be.name]
    assert lat.stats.batched == "extra-rows"
    # levels: ∅ (1 block), singletons (4 blocks; block 2 overall is the 2nd singleton, so the
    # rest of that batch is re-sent), pairs (6 blocks): 4 calls
    assert be.batches == 4
    assert lattice_map(lat) == lattice_map(contact_lattice(cts, cells, dimensions=False))


class _ErrorBackend(_PlainBackend):
    """A float backend that fails every solve (status ERROR)."""

    name = "error-test"

    def solve(self, problem: LPProblem) -> Any:
        self.calls += 1
        return LPResult(LPStatus.ERROR, backend=self.name, message="always fails")


def test_certified_mode_survives_a_failing_float_backend() -> None:
    """Float mode reports the failure; certified mode still decides every verdict exactly
    (the certifier falls back to cdd-gmp), with the same lattice as brute force."""
    from fmkernel.errors import FmkernelError

    reg = get_registry()
    be = _ErrorBackend()
    reg.lp_backends[be.name] = be
    try:
        cts, cells, _ = slot_example(C_, Mode.EXACT)
        with pytest.raises(FmkernelError, match="LP ended in error"):
            contact_lattice(cts, cells, backend=be.name)
        lat = contact_lattice(cts, cells, backend=be.name, certify=True, dimensions=False)
    finally:
        del reg.lp_backends[be.name]
    assert lattice_map(lat) == brute_force(cts, cells)
    for s in lat.states:
        for v in s.verdicts:
            for c in v.certificates:
                _check_certificate(c)


def test_exact_mode_refuses_a_float_backend() -> None:
    cts, cells, _ = slot_example(C_)
    with pytest.raises(InputError, match="not exact"):
        contact_lattice(cts, cells, mode=Mode.EXACT, backend="highs")


def test_json_output() -> None:
    cts, cells, _ = slot_example(C_, Mode.EXACT)
    lat = contact_lattice(cts, cells, mode=Mode.EXACT)
    doc = lattice_to_json(lat)
    text = json.dumps(doc)
    assert json.loads(text)["mode"] == "exact"
    assert doc["space"] == ["dx", "dz", "dtheta", "tau"]
    by_id = {s["id"]: s for s in doc["states"]}
    s12 = next(s for s in doc["states"] if s["contacts"] == ["c1", "c2"])
    assert s12["dimension_differs"] and s12["dimension"] == 1 and s12["rank_dimension"] == 2
    assert s12["witness"]["tau"] == "-1/100" and s12["witness"]["dx"] == "0"
    assert not s12["exact"] and s12["valid"]
    for s in doc["states"]:  # adjacency is symmetric and by one contact
        for t in s["adjacent"]:
            assert s["id"] in by_id[t]["adjacent"]
            assert len(set(s["contacts"]) ^ set(by_id[t]["contacts"])) == 1
    assert len(doc["edges"]) == len(lat.edges)
    assert doc["lp_stats"]["lattice_lps"] == lat.stats.lattice_lps
    assert doc["cells"][0]["separation"]["c3"] == "c3 separated"


def test_dot_output_and_render(tmp_path: Path) -> None:
    cts, cells, _ = slot_example(C_)
    lat = contact_lattice(cts, cells)
    dot = lattice_to_dot(lat)
    assert dot.startswith("digraph lattice {") and dot.rstrip().endswith("}")
    assert dot.count("[label=") == len(lat.states)
    assert dot.count("-> ") == len(lat.edges)
    assert 'label="{c1, c2}\\ndim 1 (rank 2)", style=dashed' in dot
    assert 'label="∅\\ndim 4", style=solid' in dot
    render(dot, tmp_path / "l.dot")
    assert (tmp_path / "l.dot").read_text() == dot
    if shutil.which("dot"):
        render(dot, tmp_path / "l.svg")
        assert "<svg" in (tmp_path / "l.svg").read_text()
    else:
        with pytest.raises(InputError, match="install graphviz"):
            render(dot, tmp_path / "l.svg")
        assert not (tmp_path / "l.svg").exists()
    with pytest.raises(InputError, match="cannot draw"):
        render(dot, tmp_path / "l.txt")
    # an invalid top element is drawn dotted, joined to the maximal valid sets
    lat2 = contact_lattice(*slot_example(F(1, 200))[:2])
    dot2 = lattice_to_dot(lat2)
    assert "(not valid)" in dot2 and dot2.count("style=dotted, color=grey60];") == 4


def test_match_states_by_feature_pairs() -> None:
    """Global transit (§8): the next critical point has the same feature pairs under other ids."""
    cts, cells, _ = slot_example(F(1, 200))
    lat_a = contact_lattice(cts, cells, dimensions=False)
    renamed = [Contact.build("n" + c.id, c.polytope, c.separated, c.features) for c in cts]
    cell_b = Cell.build("Lb", cells[0].polytope,
                        {"n" + k: v for k, v in cells[0].separation.items()})
    lat_b = contact_lattice(renamed, [cell_b], dimensions=False)
    pairs = match_states(lat_a, lat_b)
    assert len(pairs) == len(lat_a.contact_states) == 9
    for sa, sb in pairs:
        assert {"n" + c for c in sa.contacts} == set(sb.contacts)
    # a lattice with a different feature for c3 shares only states without c3
    other = [Contact.build(c.id, c.polytope, c.separated,
                           ("edge_vertex", "other", "x") if c.id == "c3" else c.features)
             for c in cts]
    lat_c = contact_lattice(other, cells, dimensions=False)
    shared = {sa.key for sa, _ in match_states(lat_a, lat_c)}
    assert shared == {s.key for s in lat_a.contact_states if "c3" not in s.contacts}
    s13 = lat_a.state(("c1", "c3"))
    assert s13 is not None and match_state(s13, lat_a, lat_c) is None


def test_check_cells_finds_an_unsound_separation_row() -> None:
    cts, cells, _ = slot_example(F(1, 200))
    assert check_cells(cts, cells) == []
    assert check_cells(*corner_example()[:2]) == []
    # c1 "separated" by c3's row: on H1 (dx + τ = -c) the row -dx + h dθ - τ <= c reads
    # h dθ <= 0, which has slack at dθ < 0: not a proof that c1 is unmade.
    bad = Cell.build("bad", cells[0].polytope, {**cells[0].separation, "c1": "c3 separated"})
    msgs = check_cells(cts, [bad])
    assert len(msgs) == 1 and "contact c1" in msgs[0]


def test_contact_from_primitive_contact() -> None:
    """Issue 3's PrimitiveContact (gap row·X − rhs, positive = separated) plugs in directly."""
    from fmkernel.contacts import PrimitiveContact

    space = Space.pose(planar=True, bound=F(1, 10))
    pc = PrimitiveContact(
        id="p1", type="vertex_edge", moving="peg.V0", stationary="slot.E2", features={},
        space=space, row=np.array([F(1), F(0), F(-1, 4)], dtype=object), rhs=F(-1, 100),
        extent_A=np.array([[F(0), F(1), F(0)]], dtype=object),
        extent_b=np.array([F(1, 2)], dtype=object), extent_labels=("below rim",),
        mode=Mode.EXACT, reference_point=(0, 0, 0))
    c = contact_from_primitive(pc)
    assert c.key == ("vertex_edge", "peg.V0", "slot.E2", "")
    assert c.polytope.A_eq.tolist() == [[1, 0, F(-1, 4)]]
    assert c.polytope.b_eq.tolist() == [F(-1, 100)]
    # separated side: row·X >= rhs, i.e. -dx + dθ/4 <= 1/100
    assert c.separated.A_ub.tolist() == [[-1, 0, F(1, 4)]]
    assert c.separated.b_ub.tolist() == [F(1, 100)]


def test_input_errors() -> None:
    cts, cells, space = slot_example(F(1, 200))
    with pytest.raises(InputError, match="no separation row for c4"):
        contact_lattice(cts, [Cell("L", cells[0].polytope,
                                   {k: v for k, v in cells[0].separation.items() if k != "c4"})])
    with pytest.raises(InputError, match="contact ids repeat"):
        contact_lattice([cts[0], cts[0]], cells)
    with pytest.raises(InputError, match="no cells"):
        contact_lattice(cts, [])
    with pytest.raises(InputError, match="matches 0 rows"):
        Cell.build("x", cells[0].polytope, {"c1": "nope"})
    with pytest.raises(InputError, match="out of range"):
        Cell.build("x", cells[0].polytope, {"c1": 9})
    two_eq = HPolytope.from_rows(space, eq=[({"dx": 1}, 0), ({"dz": 1}, 0)])
    sep = HPolytope.from_rows(space, ub=[({"dx": -1}, 0)])
    with pytest.raises(InputError, match="equality rows"):
        Contact.build("k", two_eq, sep)
    one_eq = HPolytope.from_rows(space, eq=[({"dx": 1}, 0)])
    with pytest.raises(InputError, match="not the C-surface"):
        Contact.build("k", one_eq, HPolytope.from_rows(space, ub=[({"dz": -1}, 0)]))
    assert Contact.build("k", one_eq, sep).key == ("k",)
    assert isinstance(np.asarray(cts[0].polytope.A_eq), np.ndarray)


def test_hot_path_inferred_verdicts_against_brute_force() -> None:
    """The hot path decides some verdicts with no LP (a subset's witness makes the contacts,
    an implicitly tight separation row, an earlier exact witness); every lattice must still
    equal the brute-force vertex enumeration, and the LP count plus the inferred verdicts must
    be the number of verdicts."""
    inferred = 0
    for seed in range(30):
        cts, cells = random_example(seed)
        lat = contact_lattice(cts, cells, dimensions=False)
        assert lat.stats.batched == "hot"
        assert lattice_map(lat) == brute_force(cts, cells), seed
        verdicts = (sum(len(s.verdicts) for s in lat.states if s.valid)
                    + sum(len(s.verdicts) for s in lat.invalid))
        assert lat.stats.lattice_lps + lat.stats.inferred == verdicts + lat.stats.discarded
        inferred += lat.stats.inferred
        # the per-problem path (no inference, one cold solve each) gives the same lattice
        exact = contact_lattice(cts, cells, mode=Mode.EXACT, dimensions=False)
        assert {s.key: (s.valid, s.exact, s.cells, s.exact_cells) for s in lat.states} == {
            s.key: (s.valid, s.exact, s.cells, s.exact_cells) for s in exact.states}
    assert inferred > 0


# ---------------------------------------------------------------------------------------------
# the inference lemmas of the hot path, against brute force and independent exact LPs
# ---------------------------------------------------------------------------------------------

def _exact_verdict(cts: Sequence[Contact], cell: Cell, C: Sequence[int]) -> tuple[bool, bool]:
    """(valid, exact) of (C, cell) by ONE exact max-slack LP (cdd-gmp), independent of the
    hot path and of its lemmas."""
    from fmkernel.lattice import decide

    space = cell.polytope.space
    for c in cts:
        space = space.join(c.polytope.space)
    v = decide([cts[i] for i in C], [c for k, c in enumerate(cts) if k not in C], cell, space,
               mode=Mode.EXACT)
    return v.valid, v.exact


def test_exact_sets_of_a_cell_are_closed_under_intersection() -> None:
    """Lemma 2 with two witnesses (the midpoint of exact witnesses of C and D is one of
    C ∩ D), checked on the brute-force lattices of random one-cell instances."""
    pairs = 0
    for seed in range(12):
        cts, cells = random_example(seed)
        truth = brute_force(cts, cells)
        exact = [C for C, e in truth.items() if e]
        for C, D in itertools.combinations(exact, 2):
            assert truth.get(C & D) is True, (seed, sorted(C), sorted(D))
            pairs += C & D not in (C, D)
    assert pairs > 0


def _random_hot_model(seed: int) -> tuple[list[Contact], list[Cell], Space, Cell, Any]:
    """``random_example(seed)``: its contacts and cells, the space, cell 0 in float mode and
    that cell's hot model (``HotCellModel`` over the float contacts)."""
    from fmkernel.lattice import _check_inputs, _FloatRows

    cts, cells = random_example(seed)
    fl = [c.to_mode(Mode.FLOAT) for c in cts]
    cell = cells[0].to_mode(Mode.FLOAT)
    space = _check_inputs(fl, [cell])
    return cts, cells, space, cell, _FloatRows(fl, [cell], space).hot_model(fl, cell, 0, space)


def test_cell_facts_lemmas_against_exact_lps() -> None:
    """Every verdict :func:`_infer` draws from recorded points and dual supports equals the
    independent exact LP of that set (validity, union lemma, support lemma)."""
    from fmkernel.lattice import _CellFacts, _infer, _mask

    decided = {"exact": 0, "not-exact": 0}
    for seed in range(12):
        cts, cells, _, cell, model = _random_hot_model(seed)
        facts = _CellFacts(len(cts))
        sets = [C for k in range(len(cts) + 1) for C in itertools.combinations(range(5), k)]
        rng = np.random.default_rng(seed)
        # record the optima of a random half of the sets, as the hot path does
        for C in [s for s in sets if rng.random() < 0.5]:
            r = model.solve(frozenset(C))
            if r.status is not LPStatus.OPTIMAL:
                continue
            tm, slack = model.touching_mask(r.x)
            facts.add_point(r.x, tm | _mask(C), slack)
            if r.t <= 1e-12 and r.slack_duals is not None:
                dz = np.abs(r.slack_duals)
                z = _mask(k for k in range(5) if dz[k] > 1e-9 * dz.max()) & ~_mask(C)
                if z:
                    facts.add_support(_mask(C), z)
        for C in sets:
            v = _infer(_mask(C), cell, facts)
            if v is None:
                continue
            assert (v.valid, v.exact) == _exact_verdict(cts, cells[0], C), (seed, C)
            decided["exact" if v.exact else "not-exact"] += 1
    assert decided["exact"] > 0 and decided["not-exact"] > 0


def test_hot_models_reuse_freed_highs_objects_and_solve_the_same() -> None:
    """A freed hot model's ``Highs`` object goes back to the pool and the next model takes it
    (no model, basis or solution of the old one left): its verdicts on another instance equal
    the independent exact LPs, and a pool never holds more than its size."""
    import gc

    from fmkernel import lpbatch
    from fmkernel.lattice import FLOAT_SLACK_TOL

    def model_of(seed: int) -> tuple[Any, list[Contact], Cell]:
        cts, cells, _, _, model = _random_hot_model(seed)
        return model, cts, cells[0]

    gc.collect()                            # earlier tests' models return their objects
    lpbatch._POOL.clear()
    first, _, _ = model_of(0)
    for k in range(5):                      # leave a basis and a solution behind
        first.solve(frozenset({k}))
    h = first.h
    del first
    gc.collect()
    assert lpbatch._POOL == [h]
    checked = 0
    for seed in (1, 2):
        model, cts, cell = model_of(seed)
        assert model.h is h and not lpbatch._POOL
        for k in range(len(cts) + 1):
            for C in itertools.combinations(range(len(cts)), k):
                r = model.solve(frozenset(C))
                valid, exact = _exact_verdict(cts, cell, C)
                assert (r.status is LPStatus.OPTIMAL) == valid, (seed, C)
                if valid:
                    assert r.t is not None and (r.t > FLOAT_SLACK_TOL) == exact, (seed, C)
                checked += 1
        del model
        gc.collect()
    assert checked > 0
    many = [model_of(0)[0] for _ in range(lpbatch._POOL_SIZE + 3)]
    del many
    gc.collect()
    assert len(lpbatch._POOL) == lpbatch._POOL_SIZE


def test_hot_basis_hints_name_rows_tight_at_the_hot_vertex() -> None:
    """The hot basis mapped onto the exact re-solves' problems (``_region_hint`` over
    :func:`batch_region_problem`, ``_hom_hint`` over the homogenized rows): every hinted row
    or bound is tight at the hot optimum ``x`` (the region), resp. at ``(x, λ = 1, t = 0)``
    when ``t* = 0`` (the homogenized system; its ``t >= 1`` bound is hinted too), and every
    active model row that has a counterpart is hinted."""
    from fmkernel.lattice import _BinaryPool, _hom_hint, _region_hint, batch_region_problem

    hinted = {"region": 0, "hom": 0}
    for seed in range(8):
        cts, cells, space, _, model = _random_hot_model(seed)
        pool = _BinaryPool(cts, cells, space)
        rows = _cell0_hom_rows(cts, cells, space, pool)
        for k in range(1, len(cts)):
            for C in itertools.combinations(range(len(cts)), k):
                r = model.solve(frozenset(C))
                vr = model.vertex_rows() if r.status is LPStatus.OPTIMAL else None
                if vr is None:
                    continue
                x = np.asarray(r.x, dtype=float)
                p = batch_region_problem([cts[i] for i in C], cells[0], space).float_view
                keys = _region_hint(model, vr, frozenset(C))
                # the active model rows by value (a C-surface with both signs)
                n = space.dim
                active = set()
                for v, val in zip(vr[0].tolist(), vr[1].tolist(), strict=True):
                    a = model.rows_A[v, :n]
                    active.add((tuple(a.tolist()), val))
                    active.add((tuple((-a).tolist()), -val))
                for part, i, _sign in keys:
                    if part == "eq":
                        assert abs(float(p.A_eq[i] @ x - p.b_eq[i])) < 1e-9, (seed, C, i)
                    elif part == "ub":
                        assert abs(float(p.A_ub[i] @ x - p.b_ub[i])) < 1e-9, (seed, C, i)
                        assert (tuple(np.asarray(p.A_ub[i], float).tolist()),
                                float(p.b_ub[i])) in active, (seed, C, i)
                    else:
                        bound = (p.lower if part == "lower" else p.upper)[i]
                        assert bound is not None and abs(x[i] - float(bound)) < 1e-9
                # one key per active cell inequality, extent row of C and bound of x, two per
                # active cell equality and C-surface of C; none for the other contacts' rows
                want = 0
                for v in vr[0].tolist():
                    if v < model.q:
                        want += 2
                    elif v < model.q + model.m:
                        want += 1
                    elif v < model.i_ext:
                        want += 2 * (v - model.i_surf in C)
                    elif v < model.i_slack:
                        want += int(model.ext_owner[v - model.i_ext]) in C
                want += sum(1 for v in vr[2].tolist() if v < space.dim)
                assert len(keys) == want, (seed, C)
                hinted["region"] += len(keys) > 0
                if r.t is None or r.t > 1e-12:
                    continue
                h = rows.problem(frozenset(C)).float_view
                y = np.concatenate([x, [1.0, 0.0]])
                hk = _hom_hint(model, vr, frozenset(C), pool)
                assert ("lower", space.dim + 1, 1) in hk
                for part, i, _sign in hk:
                    if part == "eq":
                        assert abs(float(h.A_eq[i] @ y)) < 1e-9, (seed, C, i)
                    elif part == "ub":
                        assert abs(float(h.A_ub[i] @ y)) < 1e-9, (seed, C, i)
                hinted["hom"] += any(part == "ub" for part, _, _ in hk)
    assert hinted["region"] > 0 and hinted["hom"] > 0


def test_reused_certificates_check_and_match_brute_force() -> None:
    """Certified mode reuses proofs by the lemmas of ``_certify_reused`` (validity from a
    superset's point, the midpoint of exact witnesses, a subset's Motzkin vector re-embedded):
    every such certificate re-checks with Fractions and with ``check-certificate``, and the
    certified lattice equals the brute force."""
    from fmkernel.certificate import check_certificate, dumps_certificate, load_certificate
    from fmkernel.lattice import _DeferredCertificate

    kinds: dict[str, int] = {}
    deferred = 0
    for seed in range(12):
        cts, cells = random_example(seed)
        lat = contact_lattice(cts, cells, certify=True, dimensions=False)
        assert lattice_map(lat) == brute_force(cts, cells), seed
        for s in (*lat.states, *lat.invalid):
            for v in s.verdicts:
                assert v.certificates, (seed, s.contacts)
                for c in v.certificates:
                    if isinstance(c, _DeferredCertificate):
                        # assembled on the first read, then kept
                        deferred += 1
                        assert c._built is None
                        first = c.problem
                        assert c.problem is first and c._build is None
                    _check_certificate(c)
                    if c.result.backend == "certified(lemma)":
                        kinds[c.claim] = kinds.get(c.claim, 0) + 1
        cert = lattice_certificate(lat)
        assert check_certificate(load_certificate(dumps_certificate(cert))).valid, seed
    assert kinds.get("valid", 0) > 0 and kinds.get("not-exact", 0) > 0
    assert deferred > 0


def test_cyclic_collector_held_while_a_lattice_is_built_and_restored() -> None:
    """contact_lattice holds the cyclic garbage collector while it runs and leaves it as it
    found it: enabled after a normal return and after an input error, still disabled when it
    was disabled before."""
    import gc

    import fmkernel.lattice as lattice_mod

    seen: list[bool] = []
    real = lattice_mod._check_inputs

    def spy(contacts: Any, cells: Any) -> Space:
        seen.append(gc.isenabled())
        return real(contacts, cells)

    cts, cells, _ = slot_example(F(1, 10))
    assert gc.isenabled()
    lattice_mod._check_inputs = spy
    try:
        contact_lattice(cts, cells, dimensions=False)
        assert seen and not any(seen)          # held inside
        assert gc.isenabled()                  # restored
        with pytest.raises(InputError):
            contact_lattice(cts, [], dimensions=False)
        assert gc.isenabled()
        gc.disable()
        try:
            contact_lattice(cts, cells, dimensions=False)
            assert not gc.isenabled()          # a caller's choice is kept
        finally:
            gc.enable()
    finally:
        lattice_mod._check_inputs = real


def _cell0_hom_rows(cts: Sequence[Contact], cells: Sequence[Cell], space: Space,
                    pool: Any) -> Any:
    """The homogenized rows (``_HomRows``) of cell 0 from the exact cells and contact blocks."""
    from fmkernel.lattice import _exact_block, _exact_cell, _HomRows

    return _HomRows(0, pool, [_exact_cell(c, space) for c in cells],
                    [_exact_block(c, space) for c in cts])


def test_motzkin_vector_re_embedded_in_supersets() -> None:
    """Lemma 4: a proved Motzkin vector of "C not exact" re-embedded in the rows of every
    D ⊇ C is a checkable certificate exactly when its support is not inside D (then D is
    not exact by brute force); when the support is inside D no vector is produced."""
    from fmkernel.lattice import Certificate, _BinaryPool, _check_inputs

    checked = refused = 0
    for seed in range(12):
        cts, cells = random_example(seed)
        lat = contact_lattice(cts, cells, certify=True, dimensions=False)
        truth = brute_force(cts, cells)
        ids = [c.id for c in cts]
        space = _check_inputs(cts, cells)
        rows = _cell0_hom_rows(cts, cells, space, _BinaryPool(cts, cells, space))
        sep_row = [cells[0].separation[i] for i in ids]
        for s in lat.states:
            for v in s.verdicts:
                for c in v.certificates:
                    if c.claim != "not-exact" or c.result.backend != "certified(highs-hot)":
                        continue
                    C = frozenset(ids.index(i) for i in s.contacts)
                    f = c.result.farkas
                    out = [k for k in range(5) if k not in C]
                    supp = {k for k, z in zip(out, f.ub[len(f.ub) - len(out):], strict=True)
                            if z}
                    for D in truth:
                        Dk = frozenset(ids.index(i) for i in D)
                        if not C <= Dk:
                            continue
                        g = rows.embed(C, f, Dk, sep_row)
                        if supp <= Dk:
                            assert g is None
                            refused += 1
                            continue
                        assert g is not None and truth[D] is False, (seed, sorted(Dk))
                        item = Certificate("not-exact", "farkas", rows.problem(Dk),
                                           LPResult(LPStatus.INFEASIBLE, farkas=g, exact=True))
                        _check_certificate(item)
                        checked += 1
    assert checked > 0 and refused >= 0


def _past_extent_cells(cts: Sequence[Contact], cell: Cell) -> list[Cell]:
    """``cell`` plus, per contact with an extent row ``e·x <= f``, the cell with that
    contact's separation row replaced by ``−e·x <= −f`` (the contact is past its extent):
    many cells sharing most rows, as the benchmark's split box."""
    space = cell.polytope.space
    P = cell.polytope.to_mode(Mode.EXACT)
    out = [cell]
    for k, c in enumerate(cts):
        H = c.polytope.lift(space).to_mode(Mode.EXACT)
        if not H.A_ub.shape[0]:
            continue
        A = np.array(P.A_ub, dtype=object)
        b = np.array(P.b_ub, dtype=object)
        r = cell.separation[c.id]
        A[r], b[r] = -H.A_ub[0], -H.b_ub[0]
        poly = HPolytope.build(space, A_ub=A, b_ub=b, mode=Mode.EXACT,
                               labels_ub=list(P.labels_ub))
        out.append(Cell(f"L{k}", poly, dict(cell.separation)))
    return out


def test_shared_points_and_supports_across_cells_against_brute_force() -> None:
    """Points and dual supports offered between cells that share rows (lemmas 1–3 in the
    other cells): the float and certified lattices still equal the brute force, cell by
    cell, and some verdicts are decided with no LP."""
    inferred = 0
    for seed in range(8):
        cts, cells = random_example(seed)
        many = _past_extent_cells(cts, cells[0])
        truth = brute_force(cts, many)
        fl = contact_lattice(cts, many, dimensions=False)
        assert lattice_map(fl) == truth, seed
        ex = contact_lattice(cts, many, mode=Mode.EXACT, dimensions=False)
        assert {s.key: (s.cells, s.exact_cells) for s in fl.states if s.valid} == {
            s.key: (s.cells, s.exact_cells) for s in ex.states if s.valid}, seed
        ce = contact_lattice(cts, many, certify=True, dimensions=False)
        assert lattice_map(ce) == truth, seed
        for s in (*ce.states, *ce.invalid):
            for v in s.verdicts:
                for c in v.certificates:
                    if c.kind != "exact-lp":
                        _check_certificate(c)
        inferred += fl.stats.inferred
    assert inferred > 0


def test_invalid_singletons_read_off_a_pairs_dual_ray_certified() -> None:
    """The comb: in cell K_j only l_j and l_j+1 are valid, so most pairs decided ahead are
    infeasible and their dual rays (using one contact's rows, or none) decide singletons with
    no LP.  The certified lattice equals the brute force and every invalid verdict carries a
    Farkas vector that re-checks with Fractions."""
    cts, cells = comb_example(6, Mode.EXACT)
    truth = brute_force(cts, cells)
    fl = contact_lattice(cts, cells, dimensions=False)
    ce = contact_lattice(cts, cells, certify=True, dimensions=False)
    assert lattice_map(fl) == lattice_map(ce) == truth
    # verdicts by hand: 5 for ∅, 6·5 singletons, 5 pairs {l_j, l_j+1}
    verdicts = (sum(len(s.verdicts) for s in fl.states if s.valid)
                + sum(len(s.verdicts) for s in fl.invalid))
    assert verdicts == 5 + 6 * 5 + 5
    assert fl.stats.lattice_lps + fl.stats.inferred == verdicts + fl.stats.discarded
    assert fl.stats.lattice_lps < verdicts
    invalid = 0
    for s in (*ce.states, *ce.invalid):
        for v in s.verdicts:
            assert v.certificates
            for c in v.certificates:
                _check_certificate(c)
            if not v.valid:
                invalid += 1
                assert {c.claim for c in v.certificates} == {"invalid"}
    assert invalid == 5 * 4 + 5       # per cell 4 invalid singletons and its one pair


def _wall_floor_example() -> tuple[list[Contact], list[Cell], Space]:
    """Binary data (powers of two): walls at dx = ∓1/64, a floor at dz = −1/32, |pose| <= 1/8.

    g1 = dx + 1/64, g2 = 1/64 − dx, g3 = dz + 1/32 (gap functions, separated when positive);
    LEGAL = one cell {g1, g2, g3 >= 0}, each contact separated by its own g_i >= 0.
    """
    space = Space.pose(planar=True, bound=F(1, 8))
    gaps = {"c1": ({"dx": 1}, F(1, 64)), "c2": ({"dx": -1}, F(1, 64)),
            "c3": ({"dz": 1}, F(1, 32))}
    cts = [gap_contact(space, k, g, g0, [], Mode.FLOAT) for k, (g, g0) in gaps.items()]
    L = HPolytope.from_rows(space, ub=[(neg(g), g0) for g, g0 in gaps.values()],
                            mode=Mode.FLOAT, labels_ub=[f"{k} separated" for k in gaps])
    return cts, [Cell.build("L", L, {k: f"{k} separated" for k in gaps})], space


def test_basis_vertex_exact_witness_and_its_rejections() -> None:
    """The exact vertex of the hot basis (certified re-solve avoided): for C = {c1} the
    max-slack optimum is t* = 1/32 at dx = −1/64 (by hand: c2's slack row dx + t <= 1/64 is
    the binding one), so the vertex is an "exactly C" witness whose certificate re-checks in
    Fractions; a vertex moved by 2^-70 off the C-surface, one with t = 0, and one where c2 is
    touched (dx = 1/64 is off c1's surface too) are all refused, as validity witnesses too."""
    from fmkernel.lattice import (
        Verdict,
        _basis_vertex,
        _BinaryPool,
        _check_inputs,
        _exact_from_vertex,
        _FloatRows,
        _valid_from_vertex,
    )

    cts, cells, _ = _wall_floor_example()
    space = _check_inputs(cts, cells)
    assert space.names[:2] == ("dx", "dz")
    pool = _BinaryPool(cts, cells, space)
    assert pool.ok
    rows = _cell0_hom_rows(cts, cells, space, pool)
    model = _FloatRows(cts, cells, space).hot_model(cts, cells[0], 0, space)
    C = frozenset({0})
    r = model.solve(C)
    assert r.status is LPStatus.OPTIMAL and r.t == pytest.approx(1 / 32)
    pt = _basis_vertex(model, model.vertex_rows(), pool)
    assert pt is not None
    num, den = pt
    x = [F(v, den) for v in num]
    assert x[0] == F(-1, 64) and x[-1] == F(1, 32)          # dx on c1's surface, t* by hand
    assert all(-F(1, 8) <= v <= F(1, 8) for v in x[:-1])
    fv = Verdict("L", True, False, 0.0, np.array([float(v) for v in x[:-1]]))
    v = _exact_from_vertex(C, fv, pt, rows)
    assert v is not None and v.exact and v.valid and list(v.witness) == x[:-1]
    (cert,) = v.certificates
    assert cert.claim == "exact" and cert.result.exact
    _check_certificate(cert)
    valid = _valid_from_vertex(C, 0, fv, pt, pool)
    assert valid is not None and list(valid.witness) == x[:-1]
    _check_certificate(valid.certificates[0])
    # rejections: off the C-surface by 2^-70, t = 0, c2 touched (and c1 not made)
    D = den << 70
    moved = ([num[0] * 2**70 + 1, *(v * 2**70 for v in num[1:])], D)
    no_t = ([*num[:-1], 0], den)
    far = ([-num[0], *num[1:]], den)                                       # dx = +1/64
    assert F(far[0][0], den) == F(1, 64)
    for bad in (moved, no_t, far):
        assert _exact_from_vertex(C, fv, bad, rows) is None
    for bad in (moved, far):
        assert _valid_from_vertex(C, 0, fv, bad, pool) is None


def test_degenerate_vertex_repair_swaps_in_the_violated_row() -> None:
    """The repair of a degenerate basis vertex (exact pivot tried by proof), on equations
    over (x, t) written out by hand: the basis {x = 0, t = 1} gives (0, 1); the check wants
    x = 1/2 and names that row, so swapping it in for x = 0 gives (1/2, 1) — and swapping it
    for t = 1 is singular (two rows on x).  With no rounds left, or a check that never
    accepts, nothing is returned: only the check's own proof is ever accepted."""
    import flint

    from fmkernel.lattice import Verdict, _from_basis

    eqs = [([1, 0], flint.fmpq(0)), ([0, 1], flint.fmpq(1))]
    want = ([2, 0], flint.fmpq(1))                           # 2x = 1
    seen: list[tuple[F, F]] = []

    def check(pt: tuple[list[int], int]) -> tuple[Verdict | None, Any]:
        x, t = (F(v, pt[1]) for v in pt[0])
        seen.append((x, t))
        return (Verdict("L", True, False), None) if x == F(1, 2) else (None, want)

    got = _from_basis(eqs, check, 1)
    assert got is not None
    num, den = got[1]
    assert [F(v, den) for v in num] == [F(1, 2), 1]
    assert seen == [(0, 1), (F(1, 2), 1)]
    seen.clear()
    assert _from_basis(eqs, check, 0) is None and seen == [(0, 1)]
    assert _from_basis(eqs, lambda pt: (None, want), 2) is None


def test_optional_proof_routes_are_dropped_only_when_they_do_not_pay() -> None:
    """``_BinaryPool.worth``: a route is tried during its warm-up, then kept at a success
    rate >= 30% and dropped below it (counted by hand: 6/20 = 30% pays, 5/20 does not)."""
    from fmkernel.lattice import _BinaryPool, _check_inputs

    cts, cells, _ = _wall_floor_example()
    pool = _BinaryPool(cts, cells, _check_inputs(cts, cells))
    for k in range(20):
        assert pool.worth("a") and pool.worth("b")
        pool.note("a", k < 6)
        pool.note("b", k < 5)
    assert pool.worth("a") and not pool.worth("b")
    assert pool.tally == {"a": [20, 6], "b": [20, 5]}


def test_null_vector_near_handles_integers_beyond_float_range() -> None:
    """Exact-geometry rows (canonical rational normals, ~2^126 denominators) give integer null
    vectors far beyond float range; the nearest vector must keep the sign of the float
    multipliers and stay in the exact span.  By hand, with u = (2, -1, 0), w = (0, 1, 1) (the
    directions of b1, b2) and y = (-2, 1, -1): the normal equations [5 -1; -1 2](a, b) = (-5, 0)
    give a = -10/9, b = -5/9, both negative."""
    from fmkernel.lattice import _null_vector_near

    b = [2**1100 + 1, -(2**1099), 0]
    got = _null_vector_near([b], np.array([-1.0, 0.5, 0.0]))
    assert got == [-v for v in b]                          # sign follows y, exact integers kept
    assert _null_vector_near([b], np.array([1.0, -0.5, 0.0])) == b
    b1, b2 = [2**1100, -(2**1099), 0], [0, 3 * 2**1090, 3 * 2**1090]
    y = np.array([-2.0, 1.0, -1.0]) * 1e-3
    v = _null_vector_near([b1, b2], y)
    assert v is not None
    # v = c1·b1 + c2·b2 exactly, with c1, c2 < 0 (the hand least-squares signs)
    c1 = F(v[0], b1[0])
    c2 = F(v[2], b2[2])
    assert c1 < 0 and c2 < 0
    assert [c1 * x + c2 * z for x, z in zip(b1, b2, strict=True)] == v
