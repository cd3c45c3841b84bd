"""The whole pipeline (fmkernel.pipeline): verdicts, path validation, strategy, certificate.

Expected verdicts come from the hand derivations of ``tests/test_verify.py``:

* planar rim (examples/planar_peg_rim_verify.toml): the landing stays on the rim iff
  tan² ε <= 36/605 (ε* ≈ 13.71°), so ε = 0.9 ε* verifies and 1.1 ε* fails on the rim extent;
* 3-D box rim (examples/box_peg_rim_verify.toml): with |τ| <= 0.02 the base edge's crossing of
  the rim edge lies beyond its end, so only P2 is made; with |τ| <= 0.05 P5 is possible.

The planar lattice is derived by hand: P1 (``dz + dθ = 0``) and P2 (``dz + dθ/2 = 0``) both pass
through the critical pose, so {}, {P1}, {P2}, {P1, P2} are all valid and the edges are the four
one-contact additions.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import pytest

from fmkernel.certificate import CertificateFormatError, build_certificate, check_certificate
from fmkernel.numbers import Mode
from fmkernel.pipeline import (
    KIND_WRENCH,
    certificate_items,
    check_path,
    derive_wrench_halfspaces,
    run_pipeline,
)
from fmkernel.plan import load_plan, loads_plan

EX = Path(__file__).resolve().parent.parent / "examples"
RIM = EX / "planar_peg_rim_verify.toml"
BOX = EX / "box_peg_rim_verify.toml"
EPS_STAR = math.atan(math.sqrt(36 / 605))


def with_eps(plan: Any, rad: float) -> Any:
    u = dataclasses.replace(plan.uncertainty, velocity_half_angle=F(rad))
    return dataclasses.replace(plan, uncertainty=u)


def box(bound: str) -> Any:
    return loads_plan(BOX.read_text().replace("bound = 0.02", f"bound = {bound}"),
                      source="box.toml")


@pytest.fixture(scope="module")
def rim_exact():
    return run_pipeline(load_plan(RIM), mode=Mode.EXACT)


@pytest.fixture(scope="module")
def box_certified():
    return run_pipeline(load_plan(BOX), certify=True)


# ---------------------------------------------------------------------------------------------
def test_planar_lattice_and_path(rim_exact) -> None:
    (c,) = rim_exact.critical_points
    lat = c.lattice
    assert {s.key for s in lat.states if s.valid} == {
        frozenset(), frozenset({"P1"}), frozenset({"P2"}), frozenset({"P1", "P2"})}
    pairs = {frozenset((lat.states[i].key, lat.states[j].key)) for i, j in lat.edges}
    assert pairs == {frozenset((frozenset(), frozenset({"P1"}))),
                     frozenset((frozenset(), frozenset({"P2"}))),
                     frozenset((frozenset({"P1"}), frozenset({"P1", "P2"}))),
                     frozenset((frozenset({"P2"}), frozenset({"P1", "P2"})))}
    assert c.path.ok and [n.key for n in c.path.nodes if n is not None] == [
        frozenset({"P2"}), frozenset({"P1", "P2"})]
    # a skipped state and a non-node are both rejected
    skip = check_path(lat, [(), ("P1", "P2")])
    assert not skip.ok and "not adjacent" in skip.reasons[0]
    ghost = check_path(lat, [("P2",), ("P2", "P9")])
    assert not ghost.ok and "not a valid contact state" in ghost.reasons[0]


def test_planar_strategy_by_hand(rim_exact) -> None:
    """dX_0 from the virtual constraints: dx = −0.45, dθ = 0.1, on P2 dz = −dθ/2; the motion
    v = (0, 0.05, −0.1) waits for P1 and ends at dθ = dz = 0 (test_verify's derivation)."""
    st = rim_exact.critical_points[0].strategy
    assert list(st.initial_target) == [F(-45, 100), F(-5, 100), F(1, 10), 0]
    (step,) = st.steps
    assert step.state == ("P2",) and step.waits_for == "P1"
    # v is along the P2 surface (dz + dθ/2 = 0) and reaches dθ = 0 from dθ = 0.1
    v = list(step.velocity)
    assert v[1] + v[2] / 2 == 0 and v[0] == 0 and v[2] < 0
    assert list(step.target) == [F(-45, 100), 0, 0, 0]
    assert rim_exact.ok and rim_exact.reasons == ()


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_planar_threshold_verdicts(mode) -> None:
    plan = load_plan(RIM)
    assert run_pipeline(with_eps(plan, EPS_STAR * 0.9), mode=mode).ok
    bad = run_pipeline(with_eps(plan, EPS_STAR * 1.1), mode=mode)
    assert not bad.ok
    assert bad.reasons == ("pnt[0] at rim step 0: the landing on P1 can leave its extent "
                           "(peg.V2 on slot.E6 before its end p1)",)


def test_box_verdicts_at_both_tolerances(box_certified) -> None:
    assert box_certified.ok
    assert [c.path.ok for c in box_certified.critical_points] == [True, True]
    assert [s.waits_for for c in box_certified.critical_points
            for s in c.strategy.steps] == ["P2", "P3"]
    wide = run_pipeline(box("0.05"))
    assert not wide.ok
    # the descent (hand-derived) fails on P5 alone; the slide of pnt[1] starts from the same
    # widened rim edge and may meet it too, but no other contact is named
    assert wide.reasons[0] == "pnt[0] at rim step 0: undesired contact P5 is possible"
    assert all(r.endswith("undesired contact P5 is possible") for r in wide.reasons)


# ---------------------------------------------------------------------------------------------
def test_wrench_halfspaces_by_hand() -> None:
    """Planar, one contact at r = (1, 0), normal (0, 1), velocity (1, 0), μ = 1/5:
    A = −n + μv = (1/5, −1), B = x A_z − z A_x = −1, u = (1/5, −1, −1), s = (1, 0, 0);
    η = s − (s·u / u·u) u = s − (5/51) u = (50/51, 5/51, 5/51); m = u − (u·s) s = (0, −1, −1)."""
    eta, m, U, s = derive_wrench_halfspaces([[F(1), F(0)]], [[F(0), F(1)]], [[F(1), F(0)]],
                                            F(1, 5))
    assert U == [[F(1, 5), -1, -1]] and s == [1, 0, 0]
    assert eta == [F(50, 51), F(5, 51), F(5, 51)]
    assert m == [[0, -1, -1]]


def _wrench_cert(normal: list[str], row: tuple[str, ...] = ("0", "1", "1")) -> dict[str, Any]:
    # the C-surface row of the contact: [N; x N_z − z N_x] = (0, 1, 1) at r = (1, 0)
    item = {"kind": KIND_WRENCH, "id": "w", "state": ["P"], "planar": True, "mu": "1/5",
            "contacts": [{"row": list(row), "r": ["1", "0"], "normal": ["0", "1"],
                          "velocity": ["1", "0"]}],
            "jamming": {"normal": normal, "offset": "0", "sense": ">="},
            "maintenance": [{"normal": ["0", "-1", "-1"], "offset": "0", "sense": ">"}]}
    return build_certificate([item])


def test_wrench_item_checker_accepts_hand_values_and_rejects_others() -> None:
    assert check_certificate(_wrench_cert(["50/51", "5/51", "5/51"])).valid
    rep = check_certificate(_wrench_cert(["50/51", "5/51", "6/51"]))
    assert not rep.valid and rep.items[0].failed == "jamming.normal[2]"
    with pytest.raises(CertificateFormatError):
        check_certificate(_wrench_cert(["50/51", "5/51"]))
    # a contact point off the C-surface row's line of action (moment 1/2, not 1)
    rep = check_certificate(_wrench_cert(["50/51", "5/51", "5/51"], ("0", "1", "1/2")))
    assert not rep.valid and rep.items[0].failed == "contacts[0].r"
    # a normal not along the row's N
    rep = check_certificate(_wrench_cert(["50/51", "5/51", "5/51"], ("1", "1", "1")))
    assert not rep.valid and rep.items[0].failed == "contacts[0].normal"


def test_box_certificate_is_valid_and_complete(box_certified) -> None:
    items = certificate_items(box_certified)
    rep = check_certificate(build_certificate(items))
    assert rep.valid
    ids = [it["id"] for it in items]
    # every traversed state ({}, {P2}, {P2, P3}) has a lattice witness
    for st in ("{}", "{P2}", "{P2,P3}"):
        assert any(i.startswith(f"lattice/rim/{st} in ") for i in ids), st
    # every undesired contact of every step has an emptiness proof (Farkas vector)
    for k, und in ((0, ("P1", "P3", "P4", "P5")), (1, ("P1", "P4", "P5"))):
        for lab in und:
            (it,) = [it for it in items if it["id"] == f"pnt{k}/rim/step0/{lab}"]
            assert it["verdict"] == "infeasible" and "farkas" in it
    # the wrench halfspaces of both sliding states of the second PNT
    assert [it["state"] for it in items if it["kind"] == KIND_WRENCH] == [["P2"], ["P2", "P3"]]


# the tampering tests of the certificate are in tests/test_certificate_tamper.py


@pytest.mark.parametrize("mode,certify", [(Mode.FLOAT, False), (Mode.EXACT, False),
                                          (Mode.EXACT, True)])
def test_every_example_same_verdict_in_every_mode(mode, certify) -> None:
    """The three example plans verify (ε = 5° < ε* planar; |τ| <= 0.02 in 3-D) and the
    widened 3-D plan fails on P5, in float, exact and certified mode alike."""
    for name in ("planar_peg_rim_verify.toml", "planar_peg_rim_chain.toml",
                 "box_peg_rim_verify.toml"):
        rep = run_pipeline(load_plan(EX / name), mode=mode, certify=certify)
        assert rep.ok, (name, rep.reasons)
    wide = run_pipeline(box("0.05"), mode=mode, certify=certify)
    assert not wide.ok
    assert wide.reasons[0] == "pnt[0] at rim step 0: undesired contact P5 is possible"
