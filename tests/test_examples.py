"""The example plans of ``examples/`` (issue 7, deliverable 3): verdicts against hand derivations.

Expectations, derived by hand (each in the plan file's header too):

* ``planar_peg_chamfer_descent.toml``: the slot's right chamfer runs from (1.5, 0) to (1, -0.5),
  on the line x - z = 1.5, with outward normal n = (-1, 1)/sqrt(2).  The peg, 0.25 right of the
  axis, has its bottom-right corner at x = 1.25, over the chamfer (1 < 1.25 < 1.5), so at the
  critical pose (0.25, -0.25) the only contact is that corner (offset r = (1, 0) from the
  reference point) on the chamfer face.  The corner moves by (dx - dθ·0, dz + dθ·1), so the
  C-surface is n · (dx, dz + dθ) = (-dx + dz + dθ)/sqrt(2) = 0.  One contact, no undesired
  contact: the descent onto it verifies.
* ``planar_peg_slot_descent.toml``: without the chamfer the same corner (x = 1.25 >= 1) rests on
  the rim top (normal (0, 1): dz + dθ = 0) and the mouth corner (1, 0) lies on the peg's bottom
  edge 0.75 right of the reference point (dz + 0.75 dθ = 0).  At constant dθ the corner's gap
  minus the edge's gap is 0.25 dθ, so the corner lands first iff dθ < 0 on the whole start box
  and the cone: with the tilt θ_0 and the pose error 0.01, dθ <= θ_0 + 0.01 + 0.15 tan 0.5°
  (the cone's drift over the 0.15 descent, <= 0.0014).  θ_0 = -0.1 and -0.02 verify; θ_0 = -0.008
  lets dθ > 0 and P2 (the edge on the mouth corner) is possible.
* ``box_peg_blind_hole.toml``: the base vertices' gaps on the hole bottom are
  dz - 5 rx + 5 ry (V0, P3), dz + 5 rx + 5 ry (V2), dz - 5 rx - 5 ry (V4, P8), dz + 5 rx - 5 ry
  (V6, P10); V4 is strictly lowest iff rx > 0 and ry > 0 everywhere.  With the rotation error
  0.0002 and the cone's drift 0.109 tan 0.1° < 0.0002, (rx, ry) = (0.001, 0.0008) verifies;
  ry = 0.0001 lets V0 land first (P3), rx = 0.0001 lets V6 land first (P10).
* ``box_peg_rim_edge_bottom.toml`` (the 9.9 mm peg in the 10 mm blind hole, two critical
  points): at "inrim" the gaps of the vertical edge E3 on the rim edge (P4) minus those of E0 on
  it (P3) and of the base vertices on the wall (P2, P1) are -9.9 rz, 5 ry, 5 ry - 9.9 rz, so E3
  meets the rim edge first iff rz > 0 and ry < 0 over the region; rz = 0.0001 (within its
  0.0001 error) lets E0 meet it (P3).  At "bottom" the base vertices' gaps are
  dz -+ 4.95 rx -+ 4.95 ry and V2 (+ +) lands first iff rx < 0 and ry < 0; rx = +0.0002 lets
  V0 (- +, P2) land first.
* ``box_peg_rim_verify.toml`` (the 3-D square peg, tolerance variables on the walls) is covered
  by ``tests/test_pipeline.py``; ``box_peg_rim_stl.toml`` is that plan with the parts read from
  the STL meshes they export, and its ``fmkernel plan --json`` report must equal the generated
  plan's, contact by contact.
"""

from __future__ import annotations

import json
import math
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from fmkernel.cli import main
from fmkernel.numbers import Mode
from fmkernel.pipeline import run_pipeline
from fmkernel.plan import load_plan, loads_plan

EX = Path(__file__).resolve().parent.parent / "examples"
CHAMFER = EX / "planar_peg_chamfer_descent.toml"
SLOT = EX / "planar_peg_slot_descent.toml"
BLIND = EX / "box_peg_blind_hole.toml"
TWO = EX / "box_peg_rim_edge_bottom.toml"
BOX = EX / "box_peg_rim_verify.toml"
STL = EX / "box_peg_rim_stl.toml"
NEW = [CHAMFER, SLOT, BLIND, TWO, STL]


def _run(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.output


def _contacts(plan: Path) -> list[dict[str, Any]]:
    code, out = _run("contacts", "--json", "--exact", str(plan))
    assert code == 0, out
    js = json.loads(out[out.index("{"):])
    return js["critical_points"][0]["contacts"]


def _row(c: dict[str, Any], names: tuple[str, ...]) -> tuple[F, ...]:
    return tuple(F(c["row"][n]) for n in names)


# ---------------------------------------------------------------------------------------------
def test_chamfer_first_contact_is_the_corner_on_the_chamfer_face() -> None:
    (c,) = _contacts(CHAMFER)
    assert c["moving"] == "peg.V2" and c["type"] == "vertex_edge"
    st = c["features"]["stationary"]
    ends = sorted((float(F(p[0])), float(F(p[2]))) for p in (st["p0"], st["p1"]))
    assert ends == [(1.0, -0.5), (1.5, 0.0)]          # the chamfer face x - z = 1.5
    corner = [float(F(v)) for v in c["features"]["moving"]["position"]]
    assert corner[0] - corner[2] == 1.5 and corner[0] == 1.25
    s = 1 / math.sqrt(2)
    row = _row(c, ("dx", "dz", "dtheta", "tau_w"))
    assert [float(v) for v in row] == pytest.approx([-s, s, s, 0.0], abs=1e-12)


def test_without_chamfer_the_corner_rests_on_the_rim_and_the_mouth_corner_on_the_edge() -> None:
    cs = {c["moving"]: c for c in _contacts(SLOT)}
    assert set(cs) == {"peg.V2", "peg.E1"}
    names = ("dx", "dz", "dtheta", "tau_w")
    assert _row(cs["peg.V2"], names) == (0, 1, 1, 0)            # dz + dθ = 0
    assert _row(cs["peg.E1"], names) == (0, 1, F(3, 4), 0)      # dz + 0.75 dθ = 0


@pytest.mark.parametrize("mode,certify", [(Mode.FLOAT, False), (Mode.EXACT, False),
                                          (Mode.EXACT, True)])
@pytest.mark.parametrize("plan", NEW, ids=lambda p: p.stem)
def test_example_verifies_in_every_mode(plan: Path, mode: Mode, certify: bool) -> None:
    rep = run_pipeline(load_plan(plan), mode=mode, certify=certify)
    assert rep.ok, rep.reasons


@pytest.mark.parametrize("tilt,undesired", [("-0.02", None), ("-0.008", "P2")])
def test_slot_descent_tilt_threshold(tilt: str, undesired: str | None) -> None:
    text = SLOT.read_text().replace("{row = {dtheta = 1}, d = -0.1}",
                                    f"{{row = {{dtheta = 1}}, d = {tilt}}}")
    assert text.count(f"d = {tilt}") == 2
    for mode in (Mode.FLOAT, Mode.EXACT):
        rep = run_pipeline(loads_plan(text, source="tilt.toml"), mode=mode)
        if undesired is None:
            assert rep.ok, rep.reasons
        else:
            assert not rep.ok
            assert list(rep.reasons) == [
                f"pnt[0] at rim step 0: undesired contact {undesired} is possible"]


@pytest.mark.parametrize("var,undesired", [("ry", "P3"), ("rx", "P10")])
def test_blind_hole_bottom_lowest_vertex_threshold(var: str, undesired: str) -> None:
    old = {"rx": "{row = {rx = 1}, d = 0.001}", "ry": "{row = {ry = 1}, d = 0.0008}"}[var]
    text = BLIND.read_text()
    assert text.count(old) == 2
    text = text.replace(old, f"{{row = {{{var} = 1}}, d = 0.0001}}")
    rep = run_pipeline(loads_plan(text, source="flat.toml"), mode=Mode.FLOAT)
    assert not rep.ok
    assert list(rep.reasons) == [f"pnt[0] at bottom step 0: undesired contact {undesired} "
                                 "is possible"]


@pytest.mark.parametrize("pnt,old,new,reason", [
    (0, "{row = {rz = 1}, d = 0.001}", "{row = {rz = 1}, d = 0.0001}",
     "pnt[0] at inrim step 0: undesired contact P3 is possible"),
    (1, "{row = {rx = 1}, d = -0.001}", "{row = {rx = 1}, d = 0.0002}",
     "pnt[1] at bottom step 0: undesired contact P2 is possible"),
])
def test_two_critical_points_thresholds(pnt: int, old: str, new: str, reason: str) -> None:
    head, *pnts = TWO.read_text().split("[[pnt]]")
    assert len(pnts) == 2 and pnts[pnt].count(old) == 2
    pnts[pnt] = pnts[pnt].replace(old, new)
    rep = run_pipeline(loads_plan("[[pnt]]".join([head, *pnts]), source="two.toml"),
                       mode=Mode.FLOAT)
    assert not rep.ok
    assert list(rep.reasons) == [reason]


def test_two_critical_points_path() -> None:
    rep = run_pipeline(load_plan(TWO), mode=Mode.EXACT)
    assert [c.critical_point for c in rep.critical_points] == ["inrim", "bottom"]
    paths = [[sorted(s) for s in c.verify.pnt.states] for c in rep.critical_points]
    assert paths == [[[], ["P4"]], [["P8"], ["P4", "P8"]]]
    assert rep.ok


def test_stl_plan_equals_the_generated_plan() -> None:
    reports = []
    for plan in (STL, BOX):
        code, out = _run("plan", "--json", str(plan))
        assert code == 0, out
        js = json.loads(out[out.index("{"):])
        reports.append(js)
    stl, gen = reports
    assert stl["ok"] is gen["ok"] is True
    assert len(stl["critical_points"]) == len(gen["critical_points"]) == 2
    for a, b in zip(stl["critical_points"], gen["critical_points"], strict=True):
        assert a["contacts"] == b["contacts"]           # contact by contact
        assert a == b
    assert {k: v for k, v in stl.items() if k != "plan"} == {
        k: v for k, v in gen.items() if k != "plan"}
