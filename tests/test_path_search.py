"""The path search of ``fmkernel plan`` for a goal-form ``[[pnt]]`` (fmkernel.path_search).

Expectations are derived by hand in each test: the candidate paths from the lattice's contact
states, the target poses from the robust-target rule worked out on the contacts' rows, and the
verdicts from a time-to-contact analysis of the descent (a witness trajectory inside the
velocity cone for a contact that must be possible).
"""

from __future__ import annotations

import itertools
import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from fmkernel.cli import main
from fmkernel.errors import InputError
from fmkernel.lattice import Cell, Contact, ContactState, Lattice, LPStats, contact_lattice
from fmkernel.legal import legal_at
from fmkernel.numbers import Mode
from fmkernel.path_search import approach_pose, candidate_paths, robust_target
from fmkernel.pipeline import run_pipeline
from fmkernel.plan import dumps_plan, load_assembly, load_plan, loads_plan
from fmkernel.polytope import HPolytope
from fmkernel.space import Space

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "planar_peg_rim_goal.toml"
F = Fraction


def _variant(tmp_path: Path, name: str, *, angle: int | None = None,
             pnt: str | None = None) -> Path:
    text = GOAL.read_text()
    if angle is not None:
        text = text.replace("velocity_error_deg = 5", f"velocity_error_deg = {angle}")
    if pnt is not None:
        text = text[:text.index("\n[[pnt]]\n") + 1] + pnt
    p = tmp_path / name
    p.write_text(text)
    return p


def _run(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.output


# ---------------------------------------------------------------------------------------------
# candidate paths and the target rule on hand-built lattices
# ---------------------------------------------------------------------------------------------
def _space() -> Space:
    return Space.pose(planar=True)          # dx dz dtheta


def _contact(cid: str, eq: dict[str, int | F], rhs: F, sep: dict[str, int | F], sep_b: F,
             ub: list[tuple[dict[str, int | F], F]] = ()) -> Contact:
    s = _space()
    H = HPolytope.from_rows(s, eq=[(eq, rhs)], ub=list(ub), mode=Mode.EXACT)
    S = HPolytope.from_rows(s, ub=[(sep, sep_b)], mode=Mode.EXACT)
    return Contact.build(cid, H, S)


def _box_cell(seps: list[tuple[str, dict[str, int | F], F]]) -> Cell:
    rows = [({"dx": 1}, F(2)), ({"dx": -1}, F(2)), ({"dz": 1}, F(2)), ({"dz": -1}, F(2)),
            ({"dtheta": 1}, F(1)), ({"dtheta": -1}, F(1))]
    rows += [(r, b) for _, r, b in seps]
    P = HPolytope.from_rows(_space(), ub=rows, mode=Mode.EXACT)
    return Cell.build("L1", P, {cid: 6 + k for k, (cid, _, _) in enumerate(seps)})


def _one_contact_lattice(mode: Mode):
    # P: the plane dz = 0 (separated above), its extent -1/2 <= dx <= 1;
    # Q: the plane dtheta = 1/2 (separated below), unbounded extent.
    P = _contact("P", {"dz": 1}, F(0), {"dz": -1}, F(0),
                 [({"dx": 1}, F(1)), ({"dx": -1}, F(1, 2))])
    Q = _contact("Q", {"dtheta": 1}, F(1, 2), {"dtheta": 1}, F(1, 2))
    cell = _box_cell([("P", {"dz": -1}, F(0)), ("Q", {"dtheta": 1}, F(1, 2))])
    return contact_lattice([P, Q], [cell], mode=mode, dimensions=False)


def test_candidate_paths_in_contact_order() -> None:
    # three independent planes dx = 0, dz = 0, dtheta = 0: every subset is a contact state
    A = _contact("A", {"dx": 1}, F(0), {"dx": -1}, F(0))
    B = _contact("B", {"dz": 1}, F(0), {"dz": -1}, F(0))
    C = _contact("C", {"dtheta": 1}, F(0), {"dtheta": -1}, F(0))
    cell = _box_cell([("A", {"dx": -1}, F(0)), ("B", {"dz": -1}, F(0)),
                      ("C", {"dtheta": -1}, F(0))])
    lat = contact_lattice([A, B, C], [cell], mode=Mode.EXACT, dimensions=False)
    paths, count = candidate_paths(lat, (), ("A", "B", "C"), limit=10)
    # by hand: all 3! orders, lexicographic in the contact order A < B < C
    orders = ["ABC", "ACB", "BAC", "BCA", "CAB", "CBA"]
    assert count == 6
    assert [tuple(st[-1] for st in p[1:]) for p in paths] == [tuple(o) for o in orders]
    assert paths[0] == ((), ("A",), ("A", "B"), ("A", "B", "C"))
    # from {B}: the orders of A and C after B
    paths, count = candidate_paths(lat, ("B",), ("A", "B", "C"), limit=1)
    assert paths == [(("B",), ("B", "A"), ("B", "A", "C"))] and count == 2


def test_candidate_paths_need_exact_intermediate_states() -> None:
    # P and R are the same plane dz = 0: {P} and {R} are valid but never exact (wherever one
    # is made the other is too), so no path leads from {} to the contact state {P, R}
    P = _contact("P", {"dz": 1}, F(0), {"dz": -1}, F(0))
    R = _contact("R", {"dz": 1}, F(0), {"dz": -1}, F(0))
    cell = _box_cell([("P", {"dz": -1}, F(0)), ("R", {"dz": -1}, F(0))])
    lat = contact_lattice([P, R], [cell], mode=Mode.EXACT, dimensions=False)
    exact = {s.key for s in lat.states if s.exact}
    assert frozenset({"P"}) not in exact and frozenset({"P", "R"}) in exact
    paths, count = candidate_paths(lat, (), ("P", "R"), limit=5)
    assert paths == [] and count == 0


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_robust_target_by_hand(mode: Mode) -> None:
    lat = _one_contact_lattice(mode)
    h = np.array([0.1, 0.1, 0.1]) if mode is Mode.FLOAT else np.array([F(1, 10)] * 3,
                                                                         dtype=object)
    x = robust_target(lat, ("P",), h, mode=mode)
    # By hand: on dz = 0 the box of half-widths s/10 fits iff
    #   dx + s/10 <= 1,  -dx + s/10 <= 1/2   (P's extent)      -> s <= 15/2 (at dx = 1/4)
    #   dtheta + s/10 <= 1/2                 (Q separated)     -> s <= 15 (dtheta = -1)
    # so s* = 15/2; at s*/2 = 15/4: dx in [-1/8, 5/8] -> 1/4, dtheta in [-1, 1/8] -> -7/16.
    want = [F(1, 4), F(0), F(-7, 16)]
    if mode is Mode.EXACT:
        assert list(x) == want
    else:
        assert np.allclose(x, [float(q) for q in want], atol=1e-9)
    # the approach pose: back along P's normal (+dz) to the gap 2 w, w = |-1| * 1/10
    x0 = approach_pose(lat, "P", x, h, mode=mode)
    want0 = [F(1, 4), F(1, 5), F(-7, 16)]
    if mode is Mode.EXACT:
        assert list(x0) == want0
    else:
        assert np.allclose(x0, [float(q) for q in want0], atol=1e-9)


def test_robust_target_rejects_a_state_without_room() -> None:
    # P's extent is the single line dx = 0 (dx <= 0, -dx <= 0): no box of positive size fits
    P = _contact("P", {"dz": 1}, F(0), {"dz": -1}, F(0), [({"dx": 1}, F(0)), ({"dx": -1}, F(0))])
    cell = _box_cell([("P", {"dz": -1}, F(0))])
    lat = contact_lattice([P], [cell], mode=Mode.EXACT, dimensions=False)
    with pytest.raises(InputError, match="no pose at nominal tolerances strictly inside"):
        robust_target(lat, ("P",), np.array([F(1, 10)] * 3, dtype=object), mode=Mode.EXACT)


# ---------------------------------------------------------------------------------------------
# the example: planar peg at the rim of a slot, goal {P1, P2}
# ---------------------------------------------------------------------------------------------
# Contacts at the rim (fmkernel contacts --exact), gaps g = row · X - rhs (positive: separated):
#   P1  peg.V2 on slot.E6: g1 = dz + dtheta,    extent  dx/2 <= 3/4,  -dx/2 - tau/2 <= 49/200
#   P2  slot.V5 on peg.E1: g2 = dz + dtheta/2,  extent  dx/2 + tau/2 <= 151/200,
#                                                       -dx/2 - tau/2 <= 49/200
# R_0 half-widths (0.005, 0.01, 0.01) and |tau| <= 0.005.  Both contacts can be made alone
# and together, so the lattice has the four contact states {}, {P1}, {P2}, {P1, P2}.

def _hand_targets(R: F, Theta: F) -> dict[str, list[list[F]]]:
    """The robust targets of the two candidate paths, by hand, for LEGAL's box |dx|, |dz| <= R,
    |dtheta| <= Theta (the rule: module docstring of fmkernel.path_search)."""
    # {P1}: on dz = -dtheta; P2 separated: g2 = -dtheta/2 >= s (0.01 + 0.005) with
    # -dtheta <= m = min(R, Theta) -> s* = m/0.03; at s*/2: -dtheta >= m/2, so dz in [m/2, m],
    # dz = 3m/4, dtheta = -3m/4; dx in [-R, R] (the extents are wider) -> 0.
    m = min(R, Theta)
    p1 = [F(0), 3 * m / 4, -3 * m / 4]
    # {P2}: on dz = -dtheta/2; P1 separated: g1 = dtheta/2 >= s (0.01 + 0.01), dtheta <= m2 =
    # min(Theta, 2R) -> at s*/2: dtheta in [m2/2, m2], dz = -dtheta/2 in [-m2/2, -m2/4] ->
    # dz = -3 m2 / 8, dtheta = 3 m2 / 4.
    m2 = min(Theta, 2 * R)
    p2 = [F(0), -3 * m2 / 8, 3 * m2 / 4]
    # {P1, P2}: dz = dtheta = 0; dx >= -0.49 + 0.01 s (the two "before p1" rows, box reach
    # 0.005 each side of tau), dx <= min(R, 1.5 - 0.005 s, 1.51 - 0.01 s): s* = 100 (R + 0.49);
    # at s*/2, dx in [(R - 0.49)/2, R] -> (3R - 0.49)/4.
    p12 = [(3 * R - F(49, 100)) / 4, F(0), F(0)]
    # approaches: back along +dz to the gap 2w: w1 = 0.01 + 0.01 (P1), w2 = 0.01 + 0.005 (P2)
    a1 = [p1[0], p1[1] + F(4, 100), p1[2]]
    a2 = [p2[0], p2[1] + F(3, 100), p2[2]]
    return {"P1 first": [a1, p1, p12], "P2 first": [a2, p2, p12]}


def _legal_box() -> tuple[F, F]:
    legal = legal_at(load_assembly(load_plan(GOAL)), "rim", Mode.EXACT)
    R = F(str(legal.radius))
    return R, R / F(str(legal.arm))


def _targets(search_js: dict, k: int) -> list[list[F]]:
    return [[F(t[n]) for n in ("dx", "dz", "dtheta")]
            for t in search_js["candidates"][k]["targets"]]


@pytest.mark.parametrize("flag", [None, "--exact", "--certify"])
def test_goal_example_finds_the_first_path_in_every_mode(flag: str | None) -> None:
    """5°: candidate 0 ({} -> {P1} -> {P1, P2}) verifies.

    Step 0 descends along -dz from dX_0 (gaps g1 = 0.04, g2 = 3m/8 + 0.04 = 0.115).  With a
    velocity (0, -1, δ) (δ the lateral dtheta rate, |δ| <= tan ε) P2 is made first iff
    g2 (1 - δ) < g1 (1 - δ/2) for some start in R_0 (g1 = 0.04 + a + b, g2 = 0.115 + a + b/2,
    |a|, |b| <= 0.01): the best start a = b = 0.01 needs δ > 0.7, far beyond tan 5° = 0.087.
    Step 1 ({P1} -> {P1, P2}) has no undesired contact left.  The two candidates have the same
    length (states only grow), so the first in contact order that verifies is the answer.
    """
    code, out = _run("plan", str(GOAL), "--json", *([flag] if flag else []))
    assert code == 0, out
    js = json.loads(out)
    assert js["ok"] and js["reasons"] == []
    (s,) = js["searches"]
    assert s["goal"] == ["P1", "P2"] and s["start"] == [] and s["paths"] == 2
    assert s["chosen"] == 0 and len(s["candidates"]) == 1
    assert s["candidates"][0]["states"] == [[], ["P1"], ["P1", "P2"]]
    R, Theta = _legal_box()
    want = _hand_targets(R, Theta)["P1 first"]
    got = _targets(s, 0)
    if flag is None:
        assert np.allclose(np.array(got, dtype=float), np.array(want, dtype=float), atol=1e-9)
    else:
        assert got == want           # exact rationals (on the 1e-6 grid)
    cp = js["critical_points"][0]
    assert cp["search"]["chosen"] == 0
    assert [st["contacts"] for st in cp["path"]["states"]] == [[], ["P1"], ["P1", "P2"]]
    assert [st["waits_for"] for st in cp["strategy"]["steps"]] == ["P1", "P2"]
    v0 = cp["strategy"]["steps"][0]["velocity"]
    assert abs(float(F(v0["dz"])) + 0.04) < 1e-9 and abs(float(F(v0["dtheta"]))) < 1e-9


def test_goal_example_at_40_degrees_rejects_the_first_path(tmp_path: Path) -> None:
    """40°: candidate 0 must fail with P2 possible in step 0 — a witness by hand: start at
    dX_0 + (0, 0.01, 0.01) (in R_0: g1 = 0.06, g2 = 0.13), velocity (0, -1, 0.8) (lateral
    0.8 <= tan 40° = 0.839): g2 = 0.13 - 0.6 t is 0 at t = 0.2167 while g1 = 0.06 - 0.2 t =
    0.0167 > 0, at dx = 0 inside P2's extent.  Candidate 1 ({} -> {P2} -> {P2, P1}): from
    dX_0 (g1 = 0.105, g2 = 0.03) P1 first would need g1 (1 - δ/2) < g2 (1 - δ), impossible for
    every δ < 1 since g1 - g2 >= 0.07 and g2 - g1/2 >= -0.0275 (and δ >= 1 moves away from
    P1); step 1 has no undesired contact.  So the search must choose candidate 1."""
    plan = _variant(tmp_path, "wide.toml", angle=40)
    g1, g2 = F(6, 100), F(13, 100)
    t = g2 / (1 - F(8, 10) / 2)
    assert g1 - (1 - F(8, 10)) * t > 0 and F(8, 10) < F("0.8390")
    for flag in (None, "--certify"):
        code, out = _run("plan", str(plan), "--json", *([flag] if flag else []))
        assert code == 0, out
        s = json.loads(out)["searches"][0]
        assert s["chosen"] == 1
        c0, c1 = s["candidates"]
        assert not c0["ok"] and c0["reason"] == "step 0: undesired contact P2 is possible"
        assert c1["ok"] and c1["states"] == [[], ["P2"], ["P2", "P1"]]
        R, Theta = _legal_box()
        want = _hand_targets(R, Theta)["P2 first"]
        assert np.allclose(np.array(_targets(s, 1), dtype=float),
                           np.array(want, dtype=float), atol=1e-9)
    code, out = _run("plan", str(plan))
    assert code == 0
    assert "0: {} -> {P1} -> {P1, P2}: rejected: step 0: undesired contact P2 is possible" in out
    assert "1: {} -> {P2} -> {P2, P1}: verifies" in out
    # with max_paths = 1 only candidate 0 is tried: not verified, and the message says why
    plan1 = _variant(tmp_path, "one.toml", angle=40,
                     pnt='[[pnt]]\ncritical_point = "rim"\ngoal = ["P1", "P2"]\n'
                         'max_paths = 1\n')
    code, out = _run("plan", str(plan1))
    assert code == 1
    assert "only the first 1 of more were tried: raise max_paths" in out


def test_goal_for_which_no_path_verifies_exits_1_with_the_reasons(tmp_path: Path) -> None:
    """Goal {P1} at 40°: its one path {} -> {P1} is candidate 0's first step above, where the
    hand witness makes P2 possible."""
    plan = _variant(tmp_path, "p1.toml", angle=40,
                    pnt='[[pnt]]\ncritical_point = "rim"\ngoal = ["peg.V2 ~ slot.E6"]\n')
    code, out = _run("plan", str(plan))
    assert code == 1, out
    assert "none verifies" in out
    assert "pnt[0] at rim: none of the 1 candidate paths from {} to {P1} verifies" in out
    assert "pnt[0] at rim: candidate {} -> {P1}: step 0: undesired contact P2 is possible" in out
    code, out = _run("plan", str(plan), "--json")
    js = json.loads(out)
    assert code == 1 and not js["ok"] and js["critical_points"] == []
    assert js["searches"][0]["chosen"] is None
    code, out = _run("certify", str(plan), "-o", str(tmp_path / "c.json"))
    assert code == 1 and not (tmp_path / "c.json").exists()


def test_certificate_covers_the_chosen_path(tmp_path: Path) -> None:
    cert = tmp_path / "goal.cert.json"
    code, out = _run("certify", str(GOAL), "-o", str(cert))
    assert code == 0, out
    ids = [it["id"] for it in json.loads(cert.read_text())["items"]]
    # the chosen path's states and steps: P2 excluded in step 0 (the only undesired contact)
    assert "pnt0/rim/step0/P2" in ids
    assert any(i.startswith("lattice/rim/{P1}") for i in ids)
    code, out = _run("check-certificate", str(cert))
    assert code == 0, out


def test_a_goal_pnt_continues_from_the_previous_state(tmp_path: Path) -> None:
    # pnt[0]: goal {P2}; pnt[1]: goal {P1, P2} with its own R_0 starts in {P2} (§8) -> the one
    # path {P2} -> {P2, P1}
    plan = _variant(tmp_path, "chain.toml", pnt=(
        '[[pnt]]\ncritical_point = "rim"\ngoal = ["P2"]\n\n'
        '[[pnt]]\ncritical_point = "rim"\ngoal = ["P1", "P2"]\n'
        'pose_error = {dx = 0.005, dz = 0.01, dtheta = 0.01}\n'))
    rep = run_pipeline(load_plan(plan))
    assert rep.ok
    s0, s1 = rep.searches
    assert s0.chosen is not None and s0.chosen.states == ((), ("P2",))
    assert s1.start == ("P2",) and s1.chosen is not None
    assert s1.chosen.states == (("P2",), ("P2", "P1"))
    # its own R_0: the robust target of {P2} (by hand above: dz = -3 m2/8, dtheta = 3 m2/4)
    R, Theta = _legal_box()
    want = _hand_targets(R, Theta)["P2 first"]
    assert np.allclose(np.array(s1.chosen.targets, dtype=float),
                       np.array(want[1:], dtype=float), atol=1e-9)
    # without its own pose_error the second PNT starts from the region the first ended in,
    # at the first one's last target pose (the same critical point: no shift)
    plan = _variant(tmp_path, "carried.toml", pnt=(
        '[[pnt]]\ncritical_point = "rim"\ngoal = ["P2"]\n\n'
        '[[pnt]]\ncritical_point = "rim"\ngoal = ["P1", "P2"]\n'))
    rep = run_pipeline(load_plan(plan))
    assert rep.ok
    s0, s1 = rep.searches
    assert s0.chosen is not None and s1.start == ("P2",) and s1.chosen is not None
    assert rep.critical_points[1].verify.carried_from == 0
    assert np.allclose(np.array(s1.chosen.targets[0], dtype=float),
                       np.array(s0.chosen.targets[-1], dtype=float), atol=1e-12)


# ---------------------------------------------------------------------------------------------
# validation: file, line, field, fix; exit 2
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("pnt, field, words", [
    ('goal = ["peg.V9 ~ slot.E6"]', "pnt[0].goal[0]", "no contact between peg.V9 and slot.E6"),
    ('goal = ["P7"]', "pnt[0].goal[0]", "no contact 'P7'"),
    ('goal = ["P1"]\nstart_state = ["P2"]', "pnt[0].start_state", "only grow"),
    ('goal = ["P1"]\nstart_state = ["P1"]', "pnt[0].goal", "is the start state"),
    ('goal = ["P1"]\nstates = [[], ["P1"]]', "pnt[0].states", "not both"),
    ('goal = ["P1"]\nstart = {dz = 1}\nvelocities = [{dz = -1}]', "pnt[0].start", "not both"),
    ('goal = []', "pnt[0].goal", "non-empty"),
    ('goal = ["P1", "P1"]', "pnt[0].goal[1]", "named twice"),
    ('goal = ["P1"]\nmax_paths = 0', "pnt[0].max_paths", "positive integer"),
    ('states = [[], ["P1"]]\nvirtual = [[], []]\nmax_paths = 3', "pnt[0].max_paths",
     "goal form"),
])
def test_goal_form_errors(tmp_path: Path, pnt: str, field: str, words: str) -> None:
    plan = _variant(tmp_path, "bad.toml", pnt=f'[[pnt]]\ncritical_point = "rim"\n{pnt}\n')
    code, out = _run("plan", str(plan))
    assert code == 2, out
    assert f"field {field}:" in out and words in out and "fix:" in out
    assert "bad.toml:" in out and "Traceback" not in out


def test_goal_that_is_not_a_state_of_the_lattice(tmp_path: Path) -> None:
    # inside the slot (critical point "inside") the peg's two bottom corners lie on the two
    # walls (P1, P2) and the mouth corners on its sides (P3, P4); P1 and P2 cannot both be made
    # (the peg cannot touch both walls with its bottom corners at once and stay clear of the
    # mouth corners): {P1, P2} is not a node (fmkernel states lists s5..s8 only)
    plan = _variant(tmp_path, "inside.toml",
                    pnt='[[pnt]]\ncritical_point = "inside"\ngoal = ["P1", "P2"]\n')
    code, out = _run("plan", str(plan))
    assert code == 2, out
    assert "field pnt[0].goal:" in out and "is not a state of the lattice" in out
    assert "inside.toml:" in out


def test_verify_refuses_the_goal_form() -> None:
    code, out = _run("verify", str(GOAL))
    assert code == 2
    assert "names only its goal state" in out and "fmkernel plan" in out


def test_goal_form_round_trips_through_dumps_plan() -> None:
    plan = load_plan(GOAL)
    text = dumps_plan(plan).replace(
        'goal = ["peg.V2 ~ slot.E6", "peg.E1 ~ slot.V5"]',
        'goal = ["peg.V2 ~ slot.E6", "peg.E1 ~ slot.V5"]\nstart_state = []\nmax_paths = 3')
    again = loads_plan(text, source="x.toml", base_dir=GOAL.parent)
    (spec,) = again.pnt
    assert spec.goal == ("peg.V2 ~ slot.E6", "peg.E1 ~ slot.V5")
    assert spec.start_state == () and spec.max_paths == 3
    assert loads_plan(dumps_plan(again), source="y.toml", base_dir=GOAL.parent).pnt == again.pnt


# ---------------------------------------------------------------------------------------------
# 3-D: the box peg at the rim, goal {P2, P3}
# ---------------------------------------------------------------------------------------------
BOX_GOAL = ROOT / "examples" / "box_peg_rim_goal.toml"
# C-surfaces at the rim (fmkernel contacts --exact), gaps g = row · X (rhs 0):
BOX_ROWS = {                      # dx dy dz rx ry rz
    "P1": [0, 0, 1, 5, 5, 0],     # peg.V2 on the rim face block.F5
    "P2": [0, 0, 1, -5, -5, 0],   # peg.V4
    "P3": [0, 0, 1, 5, -5, 0],    # peg.V6
    "P4": [0, 0, 1, 2, 5, 0],     # peg.E1 across the rim edge block.E13
    "P5": [0, 0, 1, -5, -2, 0],   # peg.E4 across block.E18
}


def test_box_goal_example_float_and_certified() -> None:
    """Two candidates ({P2} first, then {P3} first); the first verifies in both modes.  By hand
    from the rows above: dX_1 lies on P2 only (g2 = 0, the others > 0), dX_2 on P2 and P3;
    dX_0 is dX_1 raised in dz by 2w = 2 (0.01 + 5 · 0.002 + 5 · 0.002) = 0.06, the R_0 box's
    reach along P2's row (pose errors dz 0.01, rx = ry 0.002)."""
    got = {}
    for flag in (None, "--certify"):
        code, out = _run("plan", str(BOX_GOAL), "--json", *([flag] if flag else []))
        assert code == 0, out
        s = json.loads(out)["searches"][0]
        assert s["paths"] == 2 and s["chosen"] == 0
        assert s["candidates"][0]["states"] == [[], ["P2"], ["P2", "P3"]]
        names = ("dx", "dy", "dz", "rx", "ry", "rz")
        X = [np.array([float(F(t[n])) for n in names]) for t in s["candidates"][0]["targets"]]
        g = {c: [float(np.dot(r, x)) for x in X] for c, r in BOX_ROWS.items()}
        assert abs(g["P2"][1]) < 1e-12 and abs(g["P2"][2]) < 1e-12 and abs(g["P3"][2]) < 1e-12
        assert all(g[c][1] > 1e-3 for c in ("P1", "P3", "P4", "P5"))
        assert all(g[c][0] > 1e-3 for c in BOX_ROWS)          # dX_0 in free space
        assert np.allclose(X[0] - X[1], [0, 0, 0.06, 0, 0, 0], atol=1e-12)
        got[flag] = X
    assert all(np.allclose(a, b, atol=1e-9) for a, b in zip(got[None], got["--certify"],
                                                            strict=True))


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=1, max_value=5), st.data())
def test_candidate_paths_match_brute_force(n: int, data: st.DataObject) -> None:
    """Against every permutation of goal ∖ start, kept when each prefix set is exact, in
    lexicographic contact order (a lattice whose exact flags are drawn at random)."""
    ids = [f"C{k}" for k in range(n)]
    subsets = [frozenset(c for k, c in enumerate(ids) if m >> k & 1) for m in range(2 ** n)]
    exact = {s for s in subsets if not s or data.draw(st.booleans())}
    s = _space()
    lat = Lattice(s, tuple(_contact(c, {"dz": 1}, F(0), {"dz": -1}, F(0)) for c in ids), (),
                  tuple(ContactState(tuple(c for c in ids if c in sub), True, sub in exact)
                        for sub in subsets), (), Mode.EXACT, False, LPStats())
    goal = data.draw(st.sampled_from(subsets))
    start = data.draw(st.sampled_from([sub for sub in subsets if sub <= goal]))
    limit = data.draw(st.integers(min_value=1, max_value=130))
    want = []
    if start in exact:
        for perm in itertools.permutations(sorted(goal - start, key=ids.index)):
            sets = [start | set(perm[:k]) for k in range(len(perm) + 1)]
            if all(x in exact for x in sets):
                base = tuple(c for c in ids if c in start)
                want.append(tuple((*base, *perm[:k]) for k in range(len(perm) + 1)))
    paths, count = candidate_paths(lat, tuple(c for c in ids if c in start),
                                   tuple(c for c in ids if c in goal), limit=limit)
    assert paths == want[:limit]
    assert count == min(len(want), limit + 1)
