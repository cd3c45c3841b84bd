"""Rebuilding certificate LP rows from geometry blocks (fmkernel.certgeom), against problems
written out by hand."""

from __future__ import annotations

import copy
from fractions import Fraction as F
from typing import Any

import pytest

from fmkernel.certgeom import assemble, check_derivation, compare, unused_blocks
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
