"""LEGAL from the primitive contacts (fmkernel.legal) and the lattices it gives (paper §4–5).

Hand derivations:

* Box peg on the rim (examples/box_peg_rim.toml, "rim").  The peg's base is the plane
  ``z = f(p) = dz + rx·p_y − ry·p_x`` (p relative to the reference point (3, 3, 0)); each of the
  five contacts is ``f >= 0`` at one point of the base: the rim vertices A = (−5, 5) [P1],
  B = (5, −5) [P2], C = (5, 5) [P3] and the rim-edge crossings D = (−5, 2) [P4],
  E = (2, −5) [P5].  LEGAL is their intersection (one convex cell: nothing here can be
  cleared "beside" a plane).  C is exactly the contact set iff the points of C lie on a line
  with every other point strictly on one side: the faces of the convex hull of A…E, a
  pentagon A–D–E–B–C.  So the contact states are ∅, the 5 singletons, the 5 hull edges
  {P1,P4} {P4,P5} {P5,P2} {P2,P3} {P3,P1} and all five (f ≡ 0): 12.  Every subset is valid
  (X = 0 makes all five).  Dimensions in the 8-D space: 8, 7, 6, and 8 − 3 = 5 for the top.
* Peg at the slot mouth (trajectory parameter 2, fig. 3b): each bottom corner can be above
  its rim or beside its wall; with the slot 0.02 wider than the peg a corner may go down into
  the slot, which a single intersection of halfspaces would forbid.
"""

from __future__ import annotations

import json
from fractions import Fraction
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fmkernel.cli import main
from fmkernel.errors import InputError
from fmkernel.lattice import Cell, Lattice, check_cells, contact_lattice
from fmkernel.legal import (
    _check_separation,
    build_legal,
    contact_states,
    legal_at,
    neighbourhood,
    reach,
    unbuilt_unions,
)
from fmkernel.numbers import Mode
from fmkernel.plan import contacts_at, dumps_plan, load_assembly, load_plan, loads_plan
from fmkernel.polytope import HPolytope

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def box_plan():
    return load_plan(EXAMPLES / "box_peg_rim.toml")


def slot_plan():
    return load_plan(EXAMPLES / "planar_peg_slot.toml")


def mouth_plan():
    text = (EXAMPLES / "planar_peg_slot.toml").read_text().replace(
        'id = "inside"\nat = 2.5', 'id = "mouth"\nat = 2')
    return loads_plan(text, source="mouth", base_dir=EXAMPLES)


def keys(lat: Lattice, exact: bool | None = None) -> set[frozenset[str]]:
    return {s.key for s in lat.states if s.valid and (exact is None or s.exact == exact)}


def test_box_rim_legal_is_one_cell_of_the_five_halfspaces() -> None:
    plan = box_plan()
    prim = contacts_at(plan, "rim")
    legal = build_legal(prim, plan.space())
    assert len(legal.contacts) == 5 and len(legal.cells) == 1
    assert [len(g.axes) for g in legal.groups] == [1] * 5
    cell = legal.cells[0]
    labels = cell.polytope.labels_ub
    for c in legal.contacts:
        assert labels[cell.separation[c.id]].startswith(f"{c.id} separated")
    # neighbourhood: the tightest extent row is P4's "before its end p1" (and P1's artificial
    # cut): slack 0.295 − 0.1·0.02 over the tolerance box, weight 0.1 + 0.5/ℓ with
    # ℓ = 5√2 (P1's moment arm) -> 1.716; half of it, rounded down to 1/2/5·10^k: 0.5
    r, arm, tight = neighbourhood(legal.contacts, plan.space())
    assert arm == pytest.approx(5 * np.sqrt(2)) and r == 0.5 and tight == []
    assert legal.radius == 0.5
    assert check_cells(list(legal.contacts), list(legal.cells)) == []


def test_box_rim_states_are_the_faces_of_the_pentagon() -> None:
    lat = contact_states(box_plan(), "rim")
    ids = [f"P{k}" for k in range(1, 6)]
    every = {frozenset(c) for n in range(6) for c in combinations(ids, n)}
    assert keys(lat) == every
    hull_edges = [("P1", "P4"), ("P4", "P5"), ("P5", "P2"), ("P2", "P3"), ("P3", "P1")]
    expected = {frozenset(), frozenset(ids), *(frozenset([i]) for i in ids),
                *(frozenset(e) for e in hull_edges)}
    assert keys(lat, exact=True) == expected
    dims = {s.key: (s.dimension, s.rank_dimension) for s in lat.contact_states}
    assert dims[frozenset()] == (8, 8)
    assert dims[frozenset(["P2"])] == (7, 7)
    assert dims[frozenset(["P4", "P5"])] == (6, 6)
    assert dims[frozenset(ids)] == (5, 5)
    # exact witnesses really make exactly their contacts: P4 and P5 at 0, the rest > 0
    s = lat.state(("P4", "P5"))
    assert s is not None and s.witness is not None
    g = {c.id: float(np.asarray(c.polytope.A_eq[0], float) @ np.asarray(s.witness, float)
                     - float(c.polytope.b_eq[0])) for c in lat.contacts}
    assert abs(g["P4"]) < 1e-9 and abs(g["P5"]) < 1e-9
    assert min(g["P1"], g["P2"], g["P3"]) > 1e-6


def _lattice_shape(lat: Lattice) -> tuple[set[tuple[frozenset[str], bool, int | None]],
                                          set[tuple[frozenset[str], frozenset[str]]]]:
    states = {(s.key, s.exact, s.dimension) for s in lat.states if s.valid}
    edges = {(lat.states[a].key, lat.states[b].key) for a, b in lat.edges}
    return states, edges


@pytest.mark.parametrize(("plan", "cp"), [(box_plan, "rim"), (slot_plan, "rim"),
                                          (slot_plan, "inside")])
def test_lattice_closed_under_subsets_edges_one_contact_float_equals_certified(plan, cp) -> None:
    p = plan()
    lat = contact_states(p, cp)
    valid = keys(lat)
    for C in valid:
        for k in C:
            assert C - {k} in valid
    for a, b in lat.edges:
        A, B = lat.states[a].key, lat.states[b].key
        assert A < B and len(B - A) == 1
    cert = contact_states(p, cp, Mode.FLOAT, certify=True)
    assert _lattice_shape(cert) == _lattice_shape(lat)
    exact = contact_states(p, cp, Mode.EXACT)
    assert _lattice_shape(exact) == _lattice_shape(lat)


def test_certified_box_rim_every_verdict_has_an_exact_proof() -> None:
    lat = contact_states(box_plan(), "rim", Mode.FLOAT, certify=True)
    n_valid = n_not_exact = 0
    for s in (*lat.states, *lat.invalid):
        for v in s.verdicts:
            claims = {(c.claim, c.kind) for c in v.certificates}
            if v.valid:
                n_valid += 1
                # an exact witness is a point of the region too: it proves validity
                assert ("valid", "witness") in claims or ("exact", "witness") in claims
                if len(s.contacts) < len(lat.contacts):
                    assert (("exact", "witness") in claims) == v.exact
                    assert v.exact or ("not-exact", "farkas") in claims
                    n_not_exact += not v.exact
            else:
                assert ("invalid", "farkas") in claims
            for c in v.certificates:
                assert c.result.exact
    assert n_valid == 32 and n_not_exact == 32 - 12


def test_slot_inside_walls_cannot_both_touch_within_the_tolerance() -> None:
    """Both corner–wall contacts need the slot to shrink by the clearance: τ_w = 0.01, beyond
    its bound 0.005 — so {P1, P2} is invalid (hand: gaps dx − τ + 0.01 and −dx − τ + 0.01)."""
    lat = contact_states(slot_plan(), "inside")
    assert frozenset(["P1", "P2"]) not in keys(lat)
    assert frozenset(["P1", "P3"]) in keys(lat, exact=True)
    assert len(keys(lat)) == 9


def test_mouth_legal_is_a_union() -> None:
    """Hand points (dx, dz, dtheta, tau_w) with the slot walls at ±(1.01 − τ):
    moved left and down by (0.005, 0.002) both corners are inside the slot — legal although
    both are below their rims; moved right by 0.02 and down, the right corner is in the block."""
    plan = mouth_plan()
    legal = build_legal(contacts_at(plan, "mouth"), plan.space())

    def inside(x: list[float]) -> bool:
        return any(c.polytope.contains(x, tol=1e-12) for c in legal.cells)

    assert inside([-0.005, -0.002, 0.0, 0.0])
    assert inside([0.0, 0.001, 0.0, 0.0])
    assert not inside([0.02, -0.001, 0.0, 0.0])
    # τ = 0.005 narrows to walls at ±1.005: straight down still fits (clearance 0.005)
    assert inside([0.0, -0.001, 0.0, 0.005])
    # the intersection of the "above the rim" halfspaces alone would reject the first point
    assert len(legal.cells) > 1
    assert check_cells(list(legal.contacts), list(legal.cells)) == []


def test_exact_and_float_legal_agree() -> None:
    plan = slot_plan()
    f = build_legal(contacts_at(plan, "inside"), plan.space())
    q = build_legal(contacts_at(plan, "inside", Mode.EXACT), plan.space(), mode=Mode.EXACT,
                    exact_prune=True)
    assert (len(f.cells), f.radius) == (len(q.cells), q.radius)
    for a, b in zip(f.cells, q.cells, strict=True):
        assert a.polytope.labels_ub == b.polytope.labels_ub
        assert np.allclose(np.asarray(a.polytope.A_ub, float),
                           np.asarray(b.polytope.to_mode(Mode.FLOAT).A_ub, float))
    lat_f = contact_lattice(list(f.contacts), list(f.cells), dimensions=False)
    lat_q = contact_lattice(list(q.contacts), list(q.cells), mode=Mode.EXACT, dimensions=False)
    assert keys(lat_f, exact=True) == keys(lat_q, exact=True)


def test_mouth_states_by_hand() -> None:
    """Slot mouth (fig. 3b): P1 = left corner V0 on the left rim, P2 = V0 on the left wall,
    P5 / P6 = the rim corner V3 on the peg's left side / bottom (P3, P4, P7, P8 the same on the
    right).  V0 on the rim line over the rim puts V3, which lies between V0 and V2, on the
    bottom edge: P1 never occurs without P6 (and P2 never without P5: V0 on the wall below the
    corner puts V3 on the peg's side).  Both corners on their rims needs the peg (width 2) as
    wide as the slot (2.02 − 2τ): τ = 0.01 > 0.005, invalid.  The corner on the corner is
    {P1, P2, P5, P6}, of dimension 2 (x and z of the corner fixed; θ and τ free)."""
    lat = contact_states(mouth_plan(), "mouth")
    valid, exact = keys(lat), keys(lat, exact=True)
    assert frozenset(["P1"]) in valid - exact and frozenset(["P2"]) in valid - exact
    assert {frozenset(["P1", "P6"]), frozenset(["P2", "P5"]), frozenset(["P3", "P8"]),
            frozenset(["P4", "P7"])} <= exact
    assert frozenset(["P1", "P4"]) not in valid
    corner = lat.state(("P1", "P2", "P5", "P6"))
    assert corner is not None and corner.exact and corner.dimension == 2
    assert len(exact) == 7   # ∅, the four pairs above, the two corners on corners


# ---------------------------------------------------------------------------------------------
# the neighbourhood radius: reaching contacts in a clearance gap; the plan key legal_radius
# ---------------------------------------------------------------------------------------------

WALLS = EXAMPLES / "box_peg_rim_walls.toml"


def walls_text(**replace: str) -> str:
    text = WALLS.read_text()
    for old, new in replace.items():
        assert text.count(old) >= 1, old
        text = text.replace(old, new)
    return text


def test_walls_neighbourhood_reaches_every_wall_contact_by_hand() -> None:
    """examples/box_peg_rim_walls.toml at "inrim": the 10 mm peg half-way into the 10 mm hole,
    walls at ±(5.05 − τ).  Every contact's gap is ±(translation) ± 5·(rotations) − τ + 0.05:
    vertex–wall rows have translation part 1 and one rotation coefficient 5, edge–rim-edge rows
    two (the crossing 5 above the base): ℓ = ‖(5, 5)‖ = 5√2.  Over |τ| <= 0.02 the right-hand
    side −0.05 + τ is at most 0.07 from 0; in the box norm ``‖N_dx‖₁ + ‖N_δ‖₁/ℓ`` a vertex row
    weighs 1 + 1/√2 and an edge row 1 + √2: reaches 0.07/(1 + 1/√2) = 0.0410 and
    0.07/(1 + √2) = 0.0290.  Twice the largest, rounded up to 1/2/5·10^k: r = 0.1 (below the
    cap 0.2·5√2 = 1.41 → 1); the old slack rule gave 0.005, which reaches none of them."""
    plan = load_plan(WALLS)
    legal = legal_at(plan, "inrim")
    assert len(legal.contacts) == 16
    assert legal.arm == pytest.approx(5 * np.sqrt(2))
    far = dict(zip([c.id for c in legal.contacts], reach(legal.contacts, plan.space()),
                   strict=True))
    vertex = 0.07 / (1 + 1 / np.sqrt(2))
    edge = 0.07 / (1 + np.sqrt(2))
    for pc in contacts_at(plan, "inrim"):
        want = vertex if pc.type == "vertex_face" else edge
        assert far[pc.id] == pytest.approx(want, rel=1e-12), pc.id
    assert legal.radius == 0.1 and legal.unreached == ()
    assert legal_at(plan, "inrim", Mode.EXACT).radius == 0.1
    small = legal_at(plan, "inrim", radius=0.005)
    assert set(small.unreached) == set(far)


def test_walls_neighbourhood_is_capped_at_0_2_rad() -> None:
    """With the walls receding by dc = 2 the vertex contacts are 2.02/(1 + 1/√2) = 1.18 away
    and the edge contacts 2.02/(1 + √2) = 0.84: twice 1.18 would be 2.37 → 5, but rotations
    stay within 0.2 rad: r <= 0.2 · 5√2 = 1.41 → 1.  The eight vertex–wall contacts are
    unreached (reported), the edge–rim-edge ones reached."""
    plan = loads_plan(walls_text(**{"dc = 0.05": "dc = 2"}), source="far.toml")
    legal = legal_at(plan, "inrim")
    assert legal.radius == 1.0
    kinds = {pc.id: pc.type for pc in contacts_at(plan, "inrim")}
    assert sorted(legal.unreached) == sorted(i for i, t in kinds.items() if t == "vertex_face")
    assert len(legal.unreached) == 8


def test_walls_states_by_hand() -> None:
    """The wall contacts are states now.  P11 (E3 on the x− rim edge) alone: dx = −0.05 + τ_x
    with the rotations keeping the rest off — exact.  The whole x− side on the wall, {P1, P3,
    P9, P11}: dx = −0.05 + τ_x, rz = ry = 0 — exact (the other walls 0.05 − τ away).  Opposite
    walls, {P1, P6}: the gaps dx + 5 rz − τ_x + 0.05 and −dx − 5 rz − τ_x + 0.05 sum to
    0.1 − 2τ_x > 0 for |τ_x| <= 0.02: invalid.  With the old radius 0.005 no contact is valid."""
    plan = load_plan(WALLS)
    ids = {(pc.moving, pc.stationary): pc.id for pc in contacts_at(plan, "inrim")}
    assert ids[("peg.E3", "block.E6")] == "P11" and ids[("peg.V4", "block.F8")] == "P6"
    lat = contact_states(plan, "inrim", dimensions=False)
    valid, exact = keys(lat), keys(lat, exact=True)
    assert frozenset(["P11"]) in exact
    assert frozenset(["P1", "P3", "P9", "P11"]) in exact
    assert frozenset(["P1", "P6"]) not in valid
    legal = legal_at(plan, "inrim", radius=0.005)
    small = contact_lattice(list(legal.contacts), list(legal.cells), dimensions=False)
    assert keys(small) == {frozenset()}


def test_walls_example_verdict_by_hand() -> None:
    """The PNT of examples/box_peg_rim_walls.toml (header): E3 meets the rim edge first iff
    rz > 0 and ry < 0 over the start box — verified; rz = 0.00005 (within its 0.0001 error)
    lets E0 meet it first (P9), ry = +0.0002 (error 0.0003) lets the base vertex V2 touch the
    wall first (P3, gap difference 5 ry).  With legal_radius = 0.005 (the old automatic radius)
    {P11} is not a valid state and the path is rejected."""
    from fmkernel.pipeline import run_pipeline

    for mode, certify in ((Mode.FLOAT, False), (Mode.EXACT, False), (Mode.FLOAT, True)):
        rep = run_pipeline(load_plan(WALLS), mode=mode, certify=certify)
        assert rep.ok, (mode, certify, rep.reasons)
    cases = [({"{row = {rz = 1}, d = 0.001}": "{row = {rz = 1}, d = 0.00005}"},
              "pnt[0] at inrim step 0: undesired contact P9 is possible"),
             ({"{row = {ry = 1}, d = -0.003}": "{row = {ry = 1}, d = 0.0002}"},
              "pnt[0] at inrim step 0: undesired contact P3 is possible"),
             ({"at = 1\n": "at = 1\nlegal_radius = 0.005\n"},
              "pnt[0] at inrim: state C_1 = {P11} is not a valid contact state of the lattice")]
    for rep_, reason in cases:
        rep = run_pipeline(loads_plan(walls_text(**rep_), source="walls.toml"), mode=Mode.FLOAT)
        assert not rep.ok and list(rep.reasons) == [reason]


def test_legal_radius_key_is_read_and_round_trips() -> None:
    plan = loads_plan(walls_text(**{"at = 1\n": "at = 1\nlegal_radius = 0.02\n"}),
                      source="walls.toml", base_dir=EXAMPLES)
    assert plan.critical_points[0].legal_radius == Fraction(1, 50)
    assert legal_at(plan, "inrim").radius == 0.02
    assert legal_at(plan, "inrim", radius=0.1).radius == 0.1     # an explicit radius wins
    again = loads_plan(dumps_plan(plan), source="again.toml")
    assert again.critical_points[0].legal_radius == Fraction(1, 50)
    assert load_plan(WALLS).critical_points[0].legal_radius is None


def test_states_radius_overrides_the_plan_key(tmp_path: Path) -> None:
    f = tmp_path / "walls.toml"
    f.write_text(walls_text(**{"at = 1\n": "at = 1\nlegal_radius = 0.005\n"}))
    r = CliRunner().invoke(main, ["states", str(f), "--json"])
    assert r.exit_code == 0, r.output
    leg = json.loads(r.stdout[r.stdout.index("{"):])["critical_points"][0]["legal"]
    assert leg["neighbourhood"]["translation"] == 0.005 and len(leg["unreached"]) == 16
    r = CliRunner().invoke(main, ["states", str(f), "--json", "--radius", "0.1"])
    leg = json.loads(r.stdout[r.stdout.index("{"):])["critical_points"][0]["legal"]
    assert leg["neighbourhood"]["translation"] == 0.1 and leg["unreached"] == []


@pytest.mark.parametrize("value", ["0", "-0.1", '"abc"', "true", "nan", '"1/0"', "[0.1]"])
def test_bad_legal_radius_exits_2_naming_the_field(tmp_path: Path, value: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(walls_text(**{"at = 1\n": f"at = 1\nlegal_radius = {value}\n"}))
    for cmd in ("states", "plan"):
        r = CliRunner().invoke(main, [cmd, str(f)])
        assert r.exit_code == 2, (value, r.output)
        assert "critical_points[0].legal_radius" in r.stderr, r.stderr
        assert "Traceback" not in r.output and len(r.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------------------------------------
# configurations LEGAL refuses (a union it would intersect); the separation-row check
# ---------------------------------------------------------------------------------------------

def box_mouth_plan():
    """examples/box_peg_rim.toml at trajectory parameter 2: the 10 mm peg on the hole axis with
    its base in the rim plane, every base corner on a corner of the hole's mouth."""
    text = (EXAMPLES / "box_peg_rim.toml").read_text().replace('id = "rim"\nat = 1',
                                                               'id = "mouth"\nat = 2')
    return loads_plan(text, source="mouth.toml", base_dir=EXAMPLES)


def test_corner_on_the_mouth_corner_is_refused_by_hand(tmp_path: Path) -> None:
    """At the mouth each base corner touches the rim face (convex to the walls) and two walls
    (concave to each other): it is clear above the rim OR beside both walls, and each base
    edge lies on a rim edge (parallel convex edges).  Intersecting their halfspaces would keep
    the peg above the rim, although moving straight down by 0.01 is free (walls at
    ±(5.05 − τ), |τ| <= 0.02, peg ±5): legal_at refuses instead, and the CLI exits 2."""
    plan = box_mouth_plan()
    asm = load_assembly(plan)
    parts = (asm.moving_at(asm.critical_point("mouth").pose), asm.stationary)
    prim = contacts_at(asm, "mouth")
    why = unbuilt_unions(prim, parts)
    assert sum("both convex and concave" in w for w in why) == 4          # the four corners
    assert sum("parallel edges" in w for w in why) == 4                    # the four edges
    assert unbuilt_unions(prim) == [w for w in why if "parallel" not in w]  # no parts: corners
    with pytest.raises(InputError, match="not built"):
        legal_at(plan, "mouth")
    with pytest.raises(InputError, match="not built"):
        build_legal(prim, plan.space(), parts=parts)
    # what the intersection would give: straight down is left out, straight up is in
    small = build_legal(prim, plan.space(), parts=parts, unions=False)

    def inside(x: list[float]) -> bool:
        return any(c.polytope.contains(x, tol=1e-12) for c in small.cells)

    assert inside([0, 0, 0.01, 0, 0, 0, 0, 0]) and not inside([0, 0, -0.01, 0, 0, 0, 0, 0])
    f = tmp_path / "mouth.toml"
    f.write_text(dumps_plan(plan))
    r = CliRunner().invoke(main, ["states", str(f)])
    assert r.exit_code == 2 and "not built" in r.stderr and "critical_points.mouth" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_no_example_configuration_is_refused() -> None:
    """Vertices in concave corners only (blind-hole bottom: bottom and two walls, each pair
    concave), or at convex edges only (slot mouth): nothing refused."""
    for plan, cp in ((load_plan(EXAMPLES / "box_peg_blind_hole.toml"), "bottom"),
                     (mouth_plan(), "mouth"), (load_plan(WALLS), "inrim")):
        asm = load_assembly(plan)
        parts = (asm.moving_at(asm.critical_point(cp).pose), asm.stationary)
        assert unbuilt_unions(contacts_at(asm, cp), parts) == []


def test_separation_check_proves_rows_syntactically_and_catches_a_wrong_row() -> None:
    """Every separation row LEGAL builds is, up to a positive factor, the contact's C-surface
    row or a negated extent row: sound by the definition of H_l.  A row moved off the
    C-surface (N·x <= D + 0.1: H_l, on N·x = D, is not in {N·x >= D + 0.1}) is not, and the LP
    fallback reports it; the same row scaled by 2 is accepted."""
    plan = slot_plan()
    legal = build_legal(contacts_at(plan, "rim"), plan.space())
    cell = legal.cells[0]
    space = plan.space()
    assert _check_separation(legal.contacts, legal.cells, space) == []
    P = cell.polytope
    k = cell.separation["P1"]
    for scale, shift, ok in ((2.0, 0.0, True), (1.0, 0.1, False)):
        A = np.vstack([np.asarray(P.A_ub, float), scale * np.asarray(P.A_ub[k], float)])
        b = np.append(np.asarray(P.b_ub, float), scale * float(P.b_ub[k]) + shift)
        Q = HPolytope.build(P.space, A_ub=A, b_ub=b, labels_ub=[*P.labels_ub, "moved"])
        moved = Cell("L1", Q, {**cell.separation, "P1": A.shape[0] - 1})
        bad = _check_separation(legal.contacts, [moved], space)
        assert (bad == []) == ok, bad
