"""Rebuilding certificate LP rows from geometry blocks (fmkernel.certgeom), against problems
written out by hand."""

from __future__ import annotations

import copy
from fractions import Fraction as F
from typing import Any

import pytest

from fmkernel.certgeom import assemble, atan_lower, check_derivation, compare, unused_blocks
from fmkernel.certificate import build_certificate, check_certificate, problem_from_json

# space: x in [0, 1], y in [-1, 2]; cell: x <= 1/2; contact over (y, x): y + 2x = 1, -y <= 0
SPACE = {"variables": ["x", "y"], "bounds": [["0", "1"], ["-1", "2"]]}
CELL = {"variables": ["x"], "A_ub": [["1"]], "b_ub": ["1/2"], "bounds": [["0", "1"]]}
CONTACT = {"variables": ["y", "x"], "A_eq": [["1", "2"]], "b_eq": ["1"],
           "A_ub": [["-1", "0"]], "b_ub": ["0"], "bounds": [["-1", "2"], ["0", "1"]]}


def blocks(**extra: Any) -> dict[str, Any]:
    raw = {"space": SPACE, "cell": CELL, "contact": CONTACT, **extra}
    return {k: problem_from_json(v) for k, v in raw.items()}


def test_region_rows_are_the_blocks_lifted_by_name_in_order() -> None:
    a = assemble(blocks(), {"blocks": ["space", "cell", "contact"]})
    assert not isinstance(a, str)
    assert a.variables == ("x", "y")
    assert a.A_eq == ((F(2), F(1)),) and a.b_eq == (F(1),)          # 2x + y = 1
    assert a.A_ub == ((F(1), F(0)), (F(0), F(-1))) and a.b_ub == (F(1, 2), F(0))
    assert a.lower == (F(0), F(-1)) and a.upper == (F(1), F(2))
    assert a.origin_ub == ("cell ub[0]", "contact ub[0]")


def test_tightened_rows_are_appended_with_b_minus_delta() -> None:
    a = assemble(blocks(), {"blocks": ["space", "cell", "contact"],
                            "tighten": {"block": "cell", "rows": [0], "delta": F(1, 4)}})
    assert not isinstance(a, str)
    assert a.A_ub[-1] == (F(1), F(0)) and a.b_ub[-1] == F(1, 4)      # x <= 1/2 - 1/4


@pytest.mark.parametrize("der,needle", [
    ({"blocks": ["space", "nowhere"]}, "nowhere"),
    ({"blocks": []}, "non-empty"),
    ({"blocks": ["cell"], "tighten": {"block": "cell", "rows": [1], "delta": F(1)}},
     "row indices"),
    ({"blocks": ["cell"], "tighten": {"block": "cell", "rows": [0], "delta": F(0)}},
     "positive"),
    ({"blocks": ["cell"], "tighten": {"block": "space", "rows": [], "delta": F(1)}},
     "not one of"),
])
def test_malformed_derivations_are_refused(der: dict[str, Any], needle: str) -> None:
    out = assemble(blocks(), der)
    assert isinstance(out, str) and needle in out


def test_blocks_that_bound_a_variable_differently_are_refused() -> None:
    other = {**CELL, "bounds": [["0", "2"]]}
    out = assemble(blocks(other=other), {"blocks": ["space", "other"]})
    assert isinstance(out, str) and "block other" in out and "block space" in out


def test_compare_names_the_first_differing_number() -> None:
    hand = problem_from_json({"variables": ["x", "y"], "A_eq": [["2", "1"]], "b_eq": ["1"],
                              "A_ub": [["1", "0"], ["0", "-1"]], "b_ub": ["1/2", "0"],
                              "bounds": [["0", "1"], ["-1", "2"]]})
    der = {"blocks": ["space", "cell", "contact"]}
    assert check_derivation(hand, blocks(), der).ok
    bad = problem_from_json({"variables": ["x", "y"], "A_eq": [["2", "1"]], "b_eq": ["1"],
                             "A_ub": [["1", "0"], ["0", "-2"]], "b_ub": ["1/2", "0"],
                             "bounds": [["0", "1"], ["-1", "2"]]})
    chk = check_derivation(bad, blocks(), der)
    assert not chk.ok and chk.failed == "derivation: A_ub[1][1]" and "contact ub[0]" in chk.reason
    a = assemble(blocks(), der)
    assert not isinstance(a, str)
    wide = problem_from_json({"variables": ["x", "y"], "A_eq": [["2", "1"]], "b_eq": ["1"],
                              "A_ub": [["1", "0"], ["0", "-1"]], "b_ub": ["1/2", "0"],
                              "bounds": [["0", "1"], ["-1", None]]})
    chk = compare(wide, a)
    assert not chk.ok and chk.failed == "derivation: upper[1]"
    assert unused_blocks(blocks(), [der]) == []
    assert unused_blocks(blocks(), [{"blocks": ["cell"]}]) == ["contact", "space"]


# x <= -1 (block a), y <= 5 (block b), x >= 0: infeasible; 1·(x <= -1) + 1·(-x <= 0): 0 <= -1.
# The multiplier of y <= 5 is 0, so changing that row leaves a valid proof of another problem.
def _cert() -> dict[str, Any]:
    geo = {"kind": "geometry", "id": "geometry", "blocks": {
        "a": {"variables": ["x"], "A_ub": [["1"]], "b_ub": ["-1"], "bounds": [["0", None]]},
        "b": {"variables": ["x", "y"], "A_ub": [["0", "1"]], "b_ub": ["5"],
              "bounds": [["0", None], None]}}}
    item = {"kind": "lp-feasibility", "id": "empty",
            "problem": {"variables": ["x", "y"], "A_eq": [], "b_eq": [],
                        "A_ub": [["1", "0"], ["0", "1"]], "b_ub": ["-1", "5"],
                        "bounds": [["0", None], None]},
            "verdict": "infeasible",
            "farkas": {"eq": [], "ub": ["1", "0"], "lower": ["1", "0"], "upper": ["0", "0"]},
            "derivation": {"blocks": ["a", "b"]}}
    return build_certificate([geo, item])


def test_a_proof_of_a_different_problem_passes_only_without_its_derivation() -> None:
    assert check_certificate(_cert()).valid
    c = _cert()
    c["items"][1]["problem"]["b_ub"][1] = "6"
    plain = copy.deepcopy(c)
    del plain["items"][1]["derivation"]
    plain["items"] = plain["items"][1:]
    assert check_certificate(plain).valid          # the gap: the proof holds for y <= 6
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(1, "derivation: b_ub[1]")]
    assert "b ub[0]" in rep.failures[0].reason


def test_changed_geometry_and_unused_blocks_are_rejected() -> None:
    c = _cert()
    c["items"][0]["blocks"]["b"]["A_ub"][0][1] = "2"
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(1, "derivation: A_ub[1][1]")]
    c = _cert()
    c["items"][0]["blocks"]["b"]["bounds"][0] = ["1", None]
    rep = check_certificate(c)
    assert rep.failures[0].failed == "derivation" and "block a" in rep.failures[0].reason
    c = _cert()
    c["items"][0]["blocks"]["spare"] = {"variables": ["z"]}
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(0, "blocks.spare")]


# ---------------------------------------------------------------------------------------------
# contact blocks from features, against rows derived by hand
# ---------------------------------------------------------------------------------------------
POSE = ["dx", "dy", "dz", "rx", "ry", "rz"]


def _vertex_face() -> dict[str, Any]:
    """Vertex V = (2, 1, 0) on the face z = 0 (n = z), p = (0, 0, 1), so r = V − p =
    (2, 1, −1); the face is offset by τ − 1/10 along n.  Two sides of its piece: the real side
    x <= 3 and the artificial cut y >= 0 through the vertex Vc, which the faces F (n = z, τ −
    1/10) and G (n = −y, 2τ + 1/5) displace: min-norm dr_Vc = (0, −2τ − κ/5, τ − κ/10)."""
    return {"type": "vertex_face", "planar": False, "reference_point": ["0", "0", "1"],
            "pose": POSE, "tolerances": ["tau"],
            "moving": {"name": "V", "position": ["2", "1", "0"]},
            "stationary": {"name": "F", "normal": ["0", "0", "1"], "plane": "0", "sides": [
                {"kind": "real", "m": ["1", "0", "0"], "plane": "3", "moves_with": None},
                {"kind": "cut", "m": ["0", "-1", "0"], "plane": "0", "moves_with": "Vc"}]},
            "faces": {"F": {"normal": ["0", "0", "1"], "offset": ["1"], "clearance": "-1/10"},
                      "G": {"normal": ["0", "-1", "0"], "offset": ["2"], "clearance": "1/5"}},
            "displaced": {"Vc": ["F", "G"]}}


def _rows(block: Any) -> tuple[list[F], F, list[list[F]], list[F]]:
    assert not isinstance(block, str), block
    return list(block.row), block.rhs, [list(r) for r in block.extent_A], list(block.extent_b)


def test_vertex_face_block_by_hand() -> None:
    """Eq. (2): g = (r + dx + δx × r)·n − (plane − p·n) − w = dz + δx·(r × n) − τ + 1/10 with
    r × n = (1, −2, 0): row [0,0,1, 1,−2,0, −1], rhs −1/10.  Side x <= 3: h = 3 − (2 + dx +
    δx·(r × m)), r × m = (0, −1, −1): row [1,0,0, 0,−1,−1, 0] <= 1.  Cut y >= 0 (m = −y):
    h = dq·m − move(r)·m = (2τ + 1/5) + 1 + dy + δx·(−r × m), r × m = (−1, 0, −2): row
    [0,−1,0, −1,0,−2, −2] <= 6/5."""
    from fmkernel.certgeom import derive_contact_block

    row, rhs, A, b = _rows(derive_contact_block(_vertex_face()))
    assert row == [0, 0, 1, 1, -2, 0, -1] and rhs == F(-1, 10)
    assert A == [[1, 0, 0, 0, -1, -1, 0], [0, -1, 0, -1, 0, -2, -2]]
    assert b == [1, F(6, 5)]


def _edge_edge() -> dict[str, Any]:
    """Moving edge (0,−1,0)–(0,1,0) across the stationary edge (−1,0,0)–(1,0,0), p = (1, 2, 1).
    The stationary edge line is displaced by its faces A (n = z, offset τ) and B (n = −y,
    clearance 1/10): min-norm dr2 = (0, −κ/10, τ)."""
    return {"type": "edge_edge", "planar": False, "reference_point": ["1", "2", "1"],
            "pose": POSE, "tolerances": ["tau"],
            "moving": {"name": "E1", "p0": ["0", "-1", "0"], "p1": ["0", "1", "0"],
                       "face_normals": [["0", "0", "-1"], ["-1", "0", "0"]],
                       "vertices": [None, None]},
            "stationary": {"name": "E2", "p0": ["-1", "0", "0"], "p1": ["1", "0", "0"],
                           "face_normals": [["0", "0", "1"], ["0", "-1", "0"]],
                           "vertices": [None, None]},
            "faces": {"A": {"normal": ["0", "0", "1"], "offset": ["1"], "clearance": "0"},
                      "B": {"normal": ["0", "-1", "0"], "offset": ["0"], "clearance": "1/10"}},
            "displaced": {"E2": ["A", "B"]}}


def test_edge_edge_block_by_hand() -> None:
    """Eq. (3): v1 = y, v2 = x, v1 × v2 = −z points into the stationary part (its face normals
    sum to (0, −1, 1)), so v2 = −x and u = z; both closest points are the crossing (0, 0, 0),
    r1 = −p = (−1, −2, −1), r1 × u = (−2, 1, 0); dr2·u = τ: row [0,0,1, −2,1,0, −1], rhs 0.
    Extent: with w = a2 + dr2 − move(a1), C = R e1 × e2 = (0, 4 δx_x, −4) the closest
    parameters are s1 = w_y / 2 = (1 − κ/10 − dy + rz − rx)/2 and s2 = −(w_x + rz)/2 =
    (1 + dx − ry + 2 rz)/2; the rows of s1 >= 0, s1 <= 1, s2 >= 0, s2 <= 1 follow."""
    from fmkernel.certgeom import derive_contact_block

    row, rhs, A, b = _rows(derive_contact_block(_edge_edge()))
    h = F(1, 2)
    assert row == [0, 0, 1, -2, 1, 0, -1] and rhs == 0
    assert A == [[0, h, 0, h, 0, -h, 0], [0, -h, 0, -h, 0, h, 0],
                 [-h, 0, 0, 0, h, -1, 0], [h, 0, 0, 0, -h, 1, 0]]
    assert b == [F(9, 20), F(11, 20), h, h]


def test_planar_vertex_edge_block_by_hand() -> None:
    """Planar (x, z): vertex V = (1, 0) on the edge (−1, 0)–(2, 0) with n = z, p = (0, 1):
    r = (1, −1), g = (r + d + θ(−r_z, r_x))·n − (p0 − p)·n = dz + θ·1 + 1 − 1: row [0, 1, 1],
    rhs 0.  Extent t = (move(r) − (a − p))·e/|e|² with e = (3, 0): start a = p0: t = (2 + dx
    + θ)/3 >= 0 → [−1/3, 0, −1/3] <= 2/3; end a = p1: −(−1 + dx + θ)/3 >= 0 → [1/3, 0, 1/3]
    <= 1/3."""
    from fmkernel.certgeom import derive_contact_block

    rec = {"type": "vertex_edge", "planar": True, "reference_point": ["0", "1"],
           "pose": ["dx", "dz", "dtheta"], "tolerances": [],
           "moving": {"name": "V", "position": ["1", "0"]},
           "stationary": {"name": "E", "p0": ["-1", "0"], "p1": ["2", "0"], "normal": ["0", "1"],
                          "vertices": [None, None]},
           "faces": {}, "displaced": {}}
    row, rhs, A, b = _rows(derive_contact_block(rec))
    t = F(1, 3)
    assert row == [0, 1, 1] and rhs == 0
    assert A == [[-t, 0, -t], [t, 0, t]] and b == [2 * t, t]


def test_contact_records_are_checked_strictly() -> None:
    """A rescaled normal, a side normal off the face, an unused error-table entry, a null
    offset the block depends on, and parallel edges are refused with the reason."""
    from fmkernel.certgeom import derive_contact_block

    def why(change: Any, make: Any = _vertex_face) -> str:
        rec = make()
        change(rec)
        out = derive_contact_block(rec)
        assert isinstance(out, str)
        return out

    assert "not a unit vector" in why(lambda r: r["stationary"].update(normal=["0", "0", "2"]))
    assert "m·n" in why(lambda r: r["stationary"]["sides"][0].update(m=["1", "0", "1"]))
    assert "used by no term" in why(lambda r: r["displaced"].update(W=["F"]))
    assert "depends on it" in why(lambda r: r["faces"]["G"].update(offset=[None]))
    assert "outside this side" in why(lambda r: r["stationary"]["sides"][0].update(plane="1"))
    assert "parallel" in why(lambda r: r["stationary"].update(p0=["0", "-1", "0"],
                                                                p1=["0", "1", "0"],
                                                                face_normals=[["0", "0", "1"],
                                                                              ["1", "0", "0"]]),
                             _edge_edge)
    # G's clearance moves Vc along y, the cut's normal: without it the cut's bound is 1
    rec = _vertex_face()
    rec["faces"]["G"]["clearance"] = "0"
    assert _rows(derive_contact_block(rec))[3] == [1, 1]


def test_a_null_offset_is_accepted_only_when_irrelevant() -> None:
    """Null stands for a number the block does not depend on, and the checker proves it: B's
    offset moves E2 along y, which the gap (u = z) ignores but the crossing parameter s1 does
    not; A's clearance moves E2 along u; a face moving E1 along z moves the gap — each of
    these nulls is refused."""
    from fmkernel.certgeom import derive_contact_block

    rec = _edge_edge()
    rec["faces"]["B"]["offset"] = [None]
    assert "faces.B.offset[0] is null" in str(derive_contact_block(rec))
    rec = _edge_edge()
    rec["faces"]["A"]["clearance"] = None      # A's clearance is 0 and moves E2 along u = z
    assert "faces.A.clearance is null" in str(derive_contact_block(rec))
    rec = _edge_edge()
    rec["faces"]["Y"] = {"normal": ["0", "0", "1"], "offset": [None], "clearance": None}
    rec["displaced"]["E1"] = ["Y"]
    assert "is null, but the block depends on it" in str(derive_contact_block(rec))


# ---------------------------------------------------------------------------------------------
# cells, R_0 and F_i, against blocks written out by hand
# ---------------------------------------------------------------------------------------------
PL = ["dx", "dz", "dtheta", "tau"]
C_BLOCK = {"variables": PL, "A_eq": [["0", "1", "2", "0"]], "b_eq": ["1/2"],
           "A_ub": [["1", "0", "0", "0"]], "b_ub": ["3"],
           "bounds": [None, None, None, ["-1/10", "1/10"]]}


def _poly(obj: dict[str, Any]) -> Any:
    from fmkernel.certgeom import poly_of

    return poly_of(problem_from_json(obj))


def test_cell_rows_from_their_origins() -> None:
    """Box rows ±var <= r (translations) or r/ℓ (rotations); −C-surface row (separated side);
    −extent row (past the extent)."""
    from fmkernel.certgeom import derive_cell, poly_difference

    cell = {"variables": PL, "A_ub": [["1", "0", "0", "0"], ["0", "0", "-1", "0"],
                                      ["0", "-1", "-2", "0"], ["-1", "0", "0", "0"]],
            "b_ub": ["1/2", "1/4", "-1/2", "-3"], "bounds": [None, None, None, ["-1/10", "1/10"]]}
    rec = {"radius": "1/2", "arm": "2", "eq": [],
           "ub": [{"box": "dx", "sign": 1}, {"box": "dtheta", "sign": -1},
                  {"of": "c", "eq": 0, "sign": -1}, {"of": "c", "ub": 0, "sign": -1}]}
    blocks = {"c": _poly(C_BLOCK), "cell": _poly(cell)}
    got = derive_cell(rec, blocks["cell"], blocks)
    assert not isinstance(got, str) and poly_difference(blocks["cell"], got) is None
    bad = copy.deepcopy(rec)
    bad["arm"] = "3"          # the rotation bound becomes 1/6
    diff = poly_difference(blocks["cell"], derive_cell(bad, blocks["cell"], blocks))
    assert diff == "b_ub[1]: recorded 1/4, derived 1/6"
    bad = copy.deepcopy(rec)
    bad["ub"][2]["sign"] = 1  # the penetrating side instead
    assert poly_difference(blocks["cell"], derive_cell(bad, blocks["cell"], blocks)).startswith(
        "A_ub[2][1]")
    bad["ub"][2]["sign"] = 2
    assert "1 or -1" in derive_cell(bad, blocks["cell"], blocks)


def test_start_region_is_the_box_and_the_initial_contacts() -> None:
    """R_0 = {|pose − dX_0| <= h} with the tolerance bounds as rows, then C_0's rows."""
    from fmkernel.certgeom import derive_region, poly_difference

    region = {"variables": PL, "A_eq": [["0", "1", "2", "0"]], "b_eq": ["1/2"],
              "A_ub": [["1", "0", "0", "0"], ["-1", "0", "0", "0"], ["0", "1", "0", "0"],
                       ["0", "-1", "0", "0"], ["0", "0", "1", "0"], ["0", "0", "-1", "0"],
                       ["0", "0", "0", "1"], ["0", "0", "0", "-1"], ["1", "0", "0", "0"]],
              "b_ub": ["11/10", "-9/10", "1/5", "1/5", "1/2", "-1/2", "1/10", "1/10", "3"],
              "bounds": [None, None, None, ["-1/10", "1/10"]]}
    blocks = {"c": _poly(C_BLOCK), "R0": _poly(region)}
    rec = {"center": ["1", "0", "1/2"], "half_widths": ["1/10", "1/5", "0"], "contacts": ["c"]}
    got = derive_region(rec, blocks["R0"], blocks)
    assert not isinstance(got, str) and poly_difference(blocks["R0"], got) is None
    rec["half_widths"][2] = "1"
    assert poly_difference(blocks["R0"], derive_region(rec, blocks["R0"], blocks)) == \
        "b_ub[4]: recorded 1/2, derived 3/2"


def test_lifted_forward_projection_by_hand() -> None:
    """DESIGN §6 / sound_proj.sound_step, planar, R = {dx <= 1, |dx| <= 5 as bounds}, target
    the contact dz = −1 (gap dz + 1, separated above), cone generators (0, −1, 0), (1, −1, 0):
    "before the contact" is the separated side −dz <= 1.  Over (dx, dz, dθ, s0.dx, s0.dz,
    s0.dθ, lam0_0, lam0_1):
    s0.dx <= 1 (R's row on the start pose); y − s − Σ lam_j k_j = 0; −dz <= 1; ±s0.dx <= 5.
    The next step starts on the landing set F_0 ∩ {−dz = 1}."""
    from fmkernel.certgeom import derive_projection, poly_difference

    R = {"variables": ["dx", "dz", "dtheta"], "A_ub": [["1", "0", "0"]], "b_ub": ["1"],
         "bounds": [["-5", "5"], None, None]}
    T = {"variables": ["dx", "dz", "dtheta"], "A_eq": [["0", "1", "0"]], "b_eq": ["-1"],
         "bounds": [["-5", "5"], None, None]}
    z8 = ["0"] * 8

    def row(**kw: str) -> list[str]:
        names = ["dx", "dz", "dtheta", "s0.dx", "s0.dz", "s0.dtheta", "lam0_0", "lam0_1"]
        out = list(z8)
        for k, v in kw.items():
            out[names.index(k.replace("_", ".", 1) if k.startswith("s0") else k)] = v
        return out

    F0 = {"variables": ["dx", "dz", "dtheta", "s0.dx", "s0.dz", "s0.dtheta", "lam0_0",
                        "lam0_1"],
          "A_eq": [row(dx="1", s0_dx="-1", lam0_1="-1"),
                   row(dz="1", s0_dz="-1", lam0_0="1", lam0_1="1"),
                   row(dtheta="1", s0_dtheta="-1")],
          "b_eq": ["0", "0", "0"],
          "A_ub": [row(s0_dx="1"), row(dz="-1"), row(s0_dx="1"), row(s0_dx="-1")],
          "b_ub": ["1", "1", "5", "5"],
          "bounds": [["-5", "5"], None, None, None, None, None, ["0", None], ["0", None]]}
    T2 = {**T, "A_eq": [["1", "0", "0"]], "b_eq": ["2"]}
    blocks = {"R": _poly(R), "T": _poly(T), "T2": _poly(T2), "F0": _poly(F0)}
    rec = {"start": "R", "step": 0, "target": "T",
           "generators": [["0", "-1", "0"], ["1", "-1", "0"]]}
    got = derive_projection(rec, blocks, {"F0": rec})
    assert not isinstance(got, str) and poly_difference(blocks["F0"], got) is None
    # step 1 from the landing set: its first equality row is −dz = 1 on the start pose s1
    nxt = derive_projection({"start": "F0", "step": 1, "target": "T2",
                             "generators": [["1", "0", "0"]]}, blocks, {"F0": rec})
    assert not isinstance(nxt, str)
    land = nxt.variables.index("s1.dz")
    assert [(i, a[land]) for i, a in enumerate(nxt.A_eq) if a[land] != 0 and
            nxt.b_eq[i] == 1] == [(3, -1)]
    assert nxt.variables[-4:] == ("s1.dx", "s1.dz", "s1.dtheta", "lam1_0")
    # a generator changed: the motion row changes
    bad = copy.deepcopy(rec)
    bad["generators"][1][0] = "2"
    assert poly_difference(blocks["F0"], derive_projection(bad, blocks, {})) == \
        "A_eq[0][7] (lam0_1): recorded -1, derived -2"


@pytest.mark.parametrize("section", ["contacts", "cells", "regions", "projections"])
def test_a_record_for_a_missing_block_is_refused(section) -> None:
    from fmkernel.certgeom import check_geometry

    chk, _ = check_geometry({"blocks": {}, section: {"nothing": {}}}, {})
    assert not chk.ok and chk.failed == f"{section}.nothing"


def test_velocity_cone_is_proved_to_contain_the_admissible_velocities() -> None:
    """Planar, v = (0, −1, 0), no active contact: the lateral space is 2-dimensional (x and θ),
    ε = 1/10 < atan(1/9), so spokes q with |q|² >= 2 |v|² (1/9)² = 2/81 make a sound cone:
    (1/6)² = 1/36 >= 2/81.  The generators are v ± q_j."""
    from fmkernel.certgeom import _Bad, derive_cone

    rec = {"velocity": ["0", "-1", "0"], "half_angle": "1/10", "tan": "1/9",
           "spokes": [["1/6", "0", "0"], ["0", "0", "1/6"]]}
    s = F(1, 6)
    assert derive_cone(rec, [], 3) == [[s, -1, 0], [-s, -1, 0], [0, -1, s], [0, -1, -s]]

    def why(**change: Any) -> str:
        bad = {**copy.deepcopy(rec), **change}
        with pytest.raises(_Bad) as exc:
            derive_cone(bad, [], 3)
        return str(exc.value)

    assert "not above tan" in why(tan="1/10")                  # tan(1/10) > 1/10
    assert "too short" in why(spokes=[["1/7", "0", "0"], ["0", "0", "1/6"]])
    assert "dimension 2" in why(spokes=[["1/6", "0", "0"]])    # a lateral direction missing
    assert "orthogonal" in why(spokes=[["1/6", "0", "0"], ["1/6", "0", "1/6"]])
    # with dθ pinned by an active contact (N = θ) the lateral space is x alone
    one = {**rec, "spokes": [["1/6", "0", "0"]]}
    assert len(derive_cone(one, [[F(0), F(0), F(1)]], 3)) == 2
    with pytest.raises(_Bad):
        derive_cone(rec, [[F(0), F(0), F(1)]], 3)


def test_atan_lower_is_a_tight_lower_bound() -> None:
    import mpmath

    with mpmath.workdps(80):
        for t in (F(0), F(1, 100), F(1, 2), F(1), F(7, 2)):
            lo = atan_lower(t)
            exact = mpmath.atan(mpmath.mpf(t.numerator) / t.denominator)
            gap = exact - mpmath.mpf(lo.numerator) / lo.denominator
            assert 0 <= gap < mpmath.mpf(10) ** -40


def test_a_two_step_chain_of_the_kernel_re_derives() -> None:
    """The checker's construction agrees with :func:`fmkernel.sound_proj.sound_chain` over two
    steps (down onto a floor, then sliding along it to a wall): F_1 starts on F_0's landing
    set and its cone is tangent to the floor (the chain's active contacts)."""
    import numpy as np

    from fmkernel.certgeom import check_geometry
    from fmkernel.numbers import Mode
    from fmkernel.polytope import HPolytope
    from fmkernel.sound_proj import sound_chain
    from fmkernel.space import Space, Variable
    from fmkernel.uncertainty import VelocityError, initial_region

    space = Space.pose(planar=True).extend([Variable("tau", F(-1, 10), F(1, 10),
                                                     kind="tolerance")])
    R0 = initial_region(space, [F(1, 20), F(1, 20), F(1, 50)], [0, F(1, 2), 0], Mode.EXACT)
    floor = HPolytope.build(space, A_eq=[[0, 1, 0, 0]], b_eq=[0], mode=Mode.EXACT)
    wall = HPolytope.build(space, A_eq=[[-1, 0, 0, 1]], b_eq=[-1], mode=Mode.EXACT)
    steps = sound_chain(R0, [[0, -1, 0], [1, 0, 0]], [floor, wall],
                        VelocityError(half_angle="1/10"))

    def cone(st: Any) -> dict[str, Any]:
        G = np.asarray(st.cone.generators, dtype=object)[:, :3]
        v = list(np.asarray(st.cone.v, dtype=object)[:3])
        q = [[(a - b) / 2 for a, b in zip(G[2 * j], G[2 * j + 1], strict=True)]
             for j in range(len(G) // 2)]
        return {"velocity": [str(x) for x in v], "half_angle": "1/10",
                "tan": str(st.cone.tan_bound), "spokes": [[str(x) for x in r] for r in q]}

    blocks = {"R0": R0.to_lp(), "floor": floor.to_lp(), "wall": wall.to_lp(),
              "F0": steps[0].F.lifted.to_lp(), "F1": steps[1].F.lifted.to_lp()}
    item = {"blocks": {}, "regions": {"R0": {"center": ["0", "1/2", "0"],
                                             "half_widths": ["1/20", "1/20", "1/50"],
                                             "contacts": []}},
            "projections": {
                "F0": {"start": "R0", "step": 0, "target": "floor", "cone": cone(steps[0])},
                "F1": {"start": "F0", "step": 1, "target": "wall", "cone": cone(steps[1])}}}
    chk, recorded = check_geometry(item, blocks)
    assert chk.ok, chk.reason
    assert recorded == ("block floor (no record: its rows)", "block wall (no record: its rows)")
    # the second step's cone is 1-dimensional laterally (θ only, dz pinned by the floor)
    assert len(item["projections"]["F1"]["cone"]["spokes"]) == 1
    # started from R_0 instead of the landing set, F_1 differs
    item["projections"]["F1"]["start"] = "R0"
    assert not check_geometry(item, blocks)[0].ok
