"""The certificate as a whole (GAP 1): the plan record and the top-level claim.

A certificate of ``fmkernel certify`` proves each recorded item; the geometry item's ``plan``
record (per PNT: all contact blocks of its critical point, the contact states as blocks, the
F_i block of each step) lets the checker derive the undesired contacts of every step and
require one exclusion item for each, the step claims, the path states' lattice items and the
chain — so a certificate with a proof deleted, a state changed or a contact hidden is
rejected, naming the PNT, the step and the contact.

The expected undesired sets are written out by hand from the plans and ``fmkernel contacts``.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from fmkernel.certificate import (
    KIND_LP,
    KIND_STEP,
    CertificateFormatError,
    build_certificate,
    check_certificate,
    undesired_contacts,
)
from fmkernel.cli import main
from fmkernel.numbers import Mode
from fmkernel.pipeline import certificate_items, run_pipeline
from fmkernel.plan import load_plan

EX = Path(__file__).resolve().parent.parent / "examples"


def _cert(name: str) -> dict[str, Any]:
    rep = run_pipeline(load_plan(EX / f"{name}.toml"), certify=True)
    return build_certificate(certificate_items(rep))


@pytest.fixture(scope="module")
def box() -> dict[str, Any]:
    return _cert("box_peg_rim_verify")


@pytest.fixture(scope="module")
def chain() -> dict[str, Any]:
    return _cert("planar_peg_rim_chain")


def _certs(box: dict[str, Any], chain: dict[str, Any]) -> list[dict[str, Any]]:
    return [box, chain]


def _without(cert: dict[str, Any], ident: str) -> dict[str, Any]:
    c = copy.deepcopy(cert)
    c["items"] = [it for it in c["items"] if it["id"] != ident]
    assert len(c["items"]) == len(cert["items"]) - 1
    return c


def _geometry_failure(cert: dict[str, Any]) -> str:
    """The failed field of the geometry item (the certificate must be invalid because of it)."""
    rep = check_certificate(cert)
    assert not rep.valid
    fails = [f for f in rep.failures if f.kind == "geometry"]
    assert fails, [(f.id, f.failed, f.reason) for f in rep.failures]
    return f"{fails[0].failed}: {fails[0].reason}"


# ---------------------------------------------------------------------------------------------
# by hand: the contacts (``fmkernel contacts``) and the plans' states
# ---------------------------------------------------------------------------------------------
# planar_peg_rim_chain: critical point rim has P1 (peg.V2 ~ slot.E6) and P2 (peg.E1 ~ slot.V5).
# PNT 0: {} -> {P2} (the plan's "peg.E1 ~ slot.V5"): step 0 ends in {P2}, so P1 is undesired.
# PNT 1: {P2} -> {P2, P1}: step 0 ends in both contacts, nothing is undesired.
CHAIN_UNDESIRED = {(0, 0): {"rim/contact/P1"}, (1, 0): set()}
CHAIN_STATES = [[[], ["rim/contact/P2"]], [["rim/contact/P2"], ["rim/contact/P2",
                                                                 "rim/contact/P1"]]]
# box_peg_rim_verify: rim has P1 … P5; PNT 0: {} -> {P2} ("peg.V4 ~ block.F5"), PNT 1:
# {P2} -> {P2, P3}.
BOX_UNDESIRED = {(0, 0): {f"rim/contact/P{j}" for j in (1, 3, 4, 5)},
                 (1, 0): {f"rim/contact/P{j}" for j in (1, 4, 5)}}
# the state (PNT, index) where each lattice validity item's state first appears on the path
CHAIN_PATH = {"lattice/rim/{} in L1: exact": "plan.pnt0.states[0]",
              "lattice/rim/{P2} in L1: exact": "plan.pnt0.states[1]",
              "lattice/rim/{P1,P2} in L1: valid": "plan.pnt1.states[1]"}
BOX_PATH = {"lattice/rim/{} in L1: exact": "plan.pnt0.states[0]",
            "lattice/rim/{P2} in L1: exact": "plan.pnt0.states[1]",
            "lattice/rim/{P2,P3} in L1: exact": "plan.pnt1.states[1]"}


def test_the_undesired_sets_the_checker_derives_are_the_hand_lists(box, chain) -> None:
    for cert, want in ((chain, CHAIN_UNDESIRED), (box, BOX_UNDESIRED)):
        got = undesired_contacts(cert["items"][0]["plan"])
        assert {k: set(v) for k, v in got.items()} == want
        # and the certificate holds exactly one exclusion item per undesired contact
        excl = {(int(it["id"][3]), int(it["id"].split("/")[2][4:]),
                 it["derivation"]["blocks"][1]) for it in cert["items"]
                if it["kind"] == KIND_LP and it["id"].startswith("pnt")}
        assert excl == {(k, i, h) for (k, i), hs in want.items() for h in hs}
    assert [e["states"] for e in chain["items"][0]["plan"]["pnts"]] == CHAIN_STATES
    assert chain["items"][0]["plan"]["pnts"][0]["contacts"] == ["rim/contact/P1",
                                                                 "rim/contact/P2"]


def test_unmodified_certificates_pass_with_the_claim(box, chain, tmp_path) -> None:
    for cert, name in ((box, "box_peg_rim_verify"), (chain, "planar_peg_rim_chain")):
        rep = check_certificate(cert)
        assert rep.valid
        assert rep.claim is not None and rep.claim["verified"] is True
        assert rep.claim["plan"].endswith(f"examples/{name}.toml")
        assert rep.claim["pnts"] == [{"index": 0, "critical_point": "rim", "steps": 1},
                                     {"index": 1, "critical_point": "rim", "steps": 1}]
        assert rep.claim["covers"] == ["exclusions", "step-claims", "path-states"]
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(cert))
        r = CliRunner().invoke(main, ["check-certificate", str(p)])
        assert r.exit_code == 0, r.output
        assert (f"certificate proves: plan {rep.claim['plan']} verified over 2 PNTs (covers: "
                "exclusions, step-claims, path-states)") in r.output


def test_deleting_any_exclusion_item_is_rejected_naming_it(box, chain) -> None:
    n = 0
    for cert in _certs(box, chain):
        for it in cert["items"]:
            if it["kind"] == KIND_LP and it["id"].startswith("pnt"):
                k, cp, step, lab = it["id"].split("/")
                failed = _geometry_failure(_without(cert, it["id"]))
                assert failed.startswith(f"plan.{k}/{cp}/{step}/{cp}/contact/{lab}: "), failed
                assert "0 exclusion items" in failed
                n += 1
    assert n == 4 + 3 + 1


def test_deleting_any_step_claim_is_rejected_naming_its_step(box, chain) -> None:
    n = 0
    for cert in _certs(box, chain):
        for it in cert["items"]:
            if it["kind"] == KIND_STEP:
                failed = _geometry_failure(_without(cert, it["id"]))
                assert failed.startswith(f"claims.{it['projection']}: "), failed
                n += 1
    assert n == 12 + 8   # box: 2 steps, 12 claims (docs); chain: 2 steps x (2 + 2 extent rows)


def test_deleting_any_path_state_validity_item_is_rejected(box, chain) -> None:
    for cert, path in ((box, BOX_PATH), (chain, CHAIN_PATH)):
        lattice = [it["id"] for it in cert["items"] if it["id"].startswith("lattice/")]
        assert sorted(lattice) == sorted(path)
        for ident, where in path.items():
            failed = _geometry_failure(_without(cert, ident))
            assert failed.startswith(f"{where}: "), failed
            assert "no lattice validity item" in failed


def _edited(cert: dict[str, Any], edit: Any) -> dict[str, Any]:
    c = copy.deepcopy(cert)
    edit(c["items"][0]["plan"], c["items"][0])
    return c


@pytest.mark.parametrize("edit, where", [
    # a contact added to the end state of PNT 1's step: it is no longer the start plus P3
    (lambda p, g: p["pnts"][1]["states"][1].append("rim/contact/P4"), "plan.pnt1.states[1]"),
    # ... or to its start state (R_0's record starts in {P2} only)
    (lambda p, g: p["pnts"][1]["states"][0].append("rim/contact/P4"),
     "plan.pnt1/rim/step0"),
    # a contact block left out of PNT 0's contact list (so P4 would not be undesired)
    (lambda p, g: p["pnts"][0]["contacts"].remove("rim/contact/P4"), "plan.pnt0.contacts"),
    # the chain changed: PNT 1 starts in {} and makes P3 (PNT 0 ended in {P2})
    (lambda p, g: p["pnts"][1].update(states=[[], ["rim/contact/P3"]]), "plan.pnt1"),
    # a step's projection replaced by another PNT's
    (lambda p, g: p["pnts"][1].update(projections=["pnt0/rim/step0/F"]), "plan.pnt1"),
    # the target removed from a state
    (lambda p, g: p["pnts"][0]["states"][1].clear(), "plan.pnt0.states[1]"),
])
def test_changed_plan_records_are_rejected(box, edit, where) -> None:
    failed = _geometry_failure(_edited(box, edit))
    assert failed.startswith(where), failed


def _drop_contact(cert: dict[str, Any], block: str) -> dict[str, Any]:
    """``cert`` with contact block ``block``, its record and its exclusion items deleted."""
    c = copy.deepcopy(cert)
    g = c["items"][0]
    del g["blocks"][block]
    del g["contacts"][block]
    c["items"] = [it for it in c["items"] if block not in it.get("derivation", {}).get(
        "blocks", [])]
    assert len(c["items"]) < len(cert["items"])
    return c


def test_a_removed_contact_block_is_rejected(box) -> None:
    """Deleting a contact block with its record and its exclusion items: the LEGAL cell's
    rows name it (``fmkernel certify``); without the lattice (``verify --certificate``) the
    PNT's contact list names a block the geometry does not hold."""
    failed = _geometry_failure(_drop_contact(box, "rim/contact/P4"))
    assert failed.startswith("cells.rim/cell/L1: ") and "rim/contact/P4" in failed
    from fmkernel.plan_certificate import verification_certificate_items
    from fmkernel.verify import verify_plan

    rep = verify_plan(load_plan(EX / "box_peg_rim_verify.toml"), mode=Mode.EXACT, certify=True)
    cert = build_certificate(verification_certificate_items(rep))
    assert check_certificate(cert).valid
    assert cert["claim"]["covers"] == ["exclusions", "step-claims"]
    assert {k: set(v) for k, v in undesired_contacts(cert["items"][0]["plan"]).items()} == \
        BOX_UNDESIRED
    failed = _geometry_failure(_drop_contact(cert, "rim/contact/P4"))
    assert failed.startswith("plan.pnt0.contacts: ") and "rim/contact/P4" in failed
    # a contact block kept but left out of the list would no longer be undesired: rejected
    c = copy.deepcopy(cert)
    c["items"][0]["plan"]["pnts"][1]["contacts"].remove("rim/contact/P5")
    failed = _geometry_failure(c)
    assert failed.startswith("plan.pnt1.contacts: ") and "rim/contact/P5" in failed


def test_an_extra_exclusion_item_is_rejected(box) -> None:
    """An exclusion item over a contact of the next state (not undesired) is rejected."""
    c = copy.deepcopy(box)
    it = next(i for i in c["items"] if i["id"] == "pnt1/rim/step0/P1")
    extra = copy.deepcopy(it)
    extra["id"] = "pnt1/rim/step0/P2 (extra)"
    extra["derivation"]["blocks"][1] = "rim/contact/P2"
    c["items"].append(extra)
    rep = check_certificate(c)
    assert not rep.valid
    geo = [f for f in rep.failures if f.kind == "geometry"]
    assert geo and geo[0].failed == "plan.pnt1/rim/step0/rim/contact/P2"
    assert "not an undesired contact" in geo[0].reason


def test_the_claim_must_be_the_supported_one(box, tmp_path) -> None:
    c = copy.deepcopy(box)
    c["claim"]["pnts"][1]["steps"] = 2
    rep = check_certificate(c)
    assert not rep.valid and rep.failures == () and "claim" in str(rep.claim_failure)
    p = tmp_path / "c.json"
    p.write_text(json.dumps(c))
    r = CliRunner().invoke(main, ["check-certificate", str(p)])
    assert r.exit_code == 1 and "claim fails" in r.stderr
    # a claim without the plan record is not supported either
    c = copy.deepcopy(box)
    del c["items"][0]["plan"]
    assert not check_certificate(c).valid
    # without both, the certificate proves its items only, and says so
    del c["claim"]
    rep = check_certificate(c)
    assert rep.valid and rep.claim is None
    assert rep.proves == "its items only (no plan claim)"


def test_a_malformed_plan_record_is_a_format_error(box) -> None:
    c = copy.deepcopy(box)
    c["items"][0]["plan"]["pnts"][0]["index"] = 3
    with pytest.raises(CertificateFormatError, match="pnts"):
        check_certificate(c)


def test_a_chain_across_critical_points_is_matched_by_feature_pairs() -> None:
    """planar_peg_rim_slide_chain: PNT 0 at ``rim`` ends in {peg.V2 ~ slot.E6} (rim's P1);
    PNT 1 at ``rim_left`` starts from that region in {peg.V2 ~ slot.E6} (rim_left's P1).  The
    blocks differ, the feature pairs of their records match; renaming the moving vertex of
    rim_left's P1 (a name its block does not depend on: the peg has no tolerance) breaks only
    the chain."""
    cert = _cert("planar_peg_rim_slide_chain")
    rep = check_certificate(cert)
    assert rep.valid and rep.claim is not None
    assert [p["critical_point"] for p in rep.claim["pnts"]] == ["rim", "rim_left"]
    plan = cert["items"][0]["plan"]
    assert plan["pnts"][1]["carried_from"] == 0
    # by hand: rim has P1 (peg.V2 ~ slot.E6), P2 (peg.E1 ~ slot.V5); {} -> {P1} leaves P2
    # undesired; rim_left {P1} -> {P1, P2} leaves nothing
    assert {k: set(v) for k, v in undesired_contacts(plan).items()} == {
        (0, 0): {"rim/contact/P2"}, (1, 0): set()}
    c = copy.deepcopy(cert)
    c["items"][0]["contacts"]["rim_left/contact/P1"]["moving"]["name"] = "peg.V3"
    failed = _geometry_failure(c)
    assert failed.startswith("plan.pnt1.states[0]: ") and "last state" in failed
