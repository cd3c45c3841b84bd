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

import copy
import dataclasses
import math
import random
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import numpy as np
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


def _number_paths(obj: Any, path: tuple[Any, ...]) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k in ("id", "kind", "note", "sense", "state", "verdict", "variables"):
                continue
            out.extend(_number_paths(v, (*path, k)))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out.extend(_number_paths(v, (*path, i)))
    elif isinstance(obj, int) and not isinstance(obj, bool):
        out.append(path)
    elif isinstance(obj, str):
        try:
            F(obj)
        except ValueError:
            return out
        out.append(path)
    return out


def _tampered(cert: dict[str, Any], path: tuple[Any, ...]) -> dict[str, Any]:
    c = copy.deepcopy(cert)
    o: Any = c
    for k in path[:-1]:
        o = o[k]
    v = o[path[-1]]
    o[path[-1]] = v + 1 if isinstance(v, int) else str(F(v) + 1)
    return c


def _rejected(cert: dict[str, Any], path: tuple[Any, ...]) -> bool:
    """Rejected, and the message names the changed item — for a geometry block number, the
    items whose rebuilt rows disagree and the block's name; for a contact's feature record,
    the geometry item and the contact block."""
    index = path[1]
    geo = cert["items"][index]["kind"] == "geometry"
    block = path[3] if geo else None
    try:
        rep = check_certificate(cert)
    except CertificateFormatError as exc:
        return f"item {index} " in str(exc) or (block is not None and block in str(exc))
    if rep.valid:
        return False
    if block is None:
        return [f.index for f in rep.failures] == [index]
    if path[2] == "contacts":
        return [(f.index, f.failed) for f in rep.failures] == [(0, f"contacts.{block}")]
    return all(f.failed.startswith(("derivation", "contacts")) and f"{block} " in f.reason
               for f in rep.failures)


def test_tampering_any_number_is_rejected_naming_the_item(box_certified) -> None:
    """Issue 7 acceptance: each number of the 3-D certificate — proofs, recorded problem rows,
    derivations and geometry blocks — +1 in turn over a random sample of 400 (plus every
    wrench and derivation number), is rejected, and the message names the changed item (for a
    geometry number: the item whose rebuilt rows disagree, and the block)."""
    cert = build_certificate(certificate_items(box_certified))
    paths = [("items", k, *p) for k, it in enumerate(cert["items"])
             for p in _number_paths(it, ())]
    assert len(paths) > 6000
    kinds = {cert["items"][p[1]]["kind"] for p in paths}
    assert kinds == {"geometry", "lp-feasibility", KIND_WRENCH}
    # the contacts' feature records are covered by the tests below (not every one of their
    # numbers moves the C-surface row)
    paths = [p for p in paths if not (cert["items"][p[1]]["kind"] == "geometry"
                                      and p[2] == "contacts")]
    sample = random.Random(7).sample(paths, 400)
    sample += [p for p in paths if (cert["items"][p[1]]["kind"] == KIND_WRENCH
                                    or "derivation" in p) and p not in sample]
    # the sample reaches all four parts: geometry blocks, problems, proofs, derivations
    assert {p[2] for p in sample} >= {"blocks", "problem", "farkas", "witness", "derivation",
                                      "contacts", "jamming"}
    bad = [p for p in sample if not _rejected(_tampered(cert, p), p)]
    assert bad == []


def _feature_paths(cert: dict[str, Any]) -> list[tuple[Any, ...]]:
    return [("items", 0, "contacts", *p) for p in _number_paths(cert["items"][0]["contacts"], ())]


def test_every_contact_block_row_is_re_derived_from_its_features(box_certified) -> None:
    """Each contact block of the 3-D certificate carries its features, and the C-surface row
    [N; r × N] (eq. (2) vertex–face, eq. (3) edge–edge) follows from them: moving the
    vertex of P2 sideways, the reference point, the rim normal, or turning the rim edge of P4
    is rejected by the geometry item naming the contact."""
    cert = build_certificate(certificate_items(box_certified))
    geo = cert["items"][0]
    assert sorted(geo["contacts"]) == sorted(b for b in geo["blocks"] if "/contact/" in b)
    assert {r["type"] for r in geo["contacts"].values()} == {"vertex_face", "edge_edge"}
    for path in [("rim/contact/P2", "moving", "position", 0),
                 ("rim/contact/P2", "reference_point", 1),
                 ("rim/contact/P2", "stationary", "normal", 0),
                 ("rim/contact/P4", "stationary", "p1", 1),
                 ("rim/contact/P4", "moving", "p0", 0)]:
        assert _rejected(_tampered(cert, ("items", 0, "contacts", *path)),
                         ("items", 0, "contacts", *path)), path


def test_wrench_rows_are_the_contact_blocks_c_surface_rows(box_certified) -> None:
    """The wrench items name the contact blocks of their state; the C-surface row of P2
    changed in the geometry (M_x: -5 -> 7) is rejected by the features check, by both lattice
    items using P2 and by both wrench items."""
    cert = build_certificate(certificate_items(box_certified))
    w = [it for it in cert["items"] if it["kind"] == KIND_WRENCH]
    assert [it["blocks"] for it in w] == [["rim/contact/P2"], ["rim/contact/P2",
                                                               "rim/contact/P3"]]
    block = cert["items"][0]["blocks"]["rim/contact/P2"]
    col = block["variables"].index("rx")
    # P2: vertex r = (5, -5, 0) from p, rim normal n = z: r × n = (r_y, -r_x, 0) = (-5, -5, 0)
    assert [block["A_eq"][0][block["variables"].index(v)] for v in ("rx", "ry")] == ["-5", "-5"]
    c = copy.deepcopy(cert)
    c["items"][0]["blocks"]["rim/contact/P2"]["A_eq"][0][col] = "7"
    failed = {(c["items"][f.index]["kind"], f.failed) for f in check_certificate(c).failures}
    assert ("geometry", "contacts.rim/contact/P2") in failed
    assert (KIND_WRENCH, "contacts[0].row") in failed
    assert ("lp-feasibility", f"derivation: A_eq[0][{col}]") in failed


@pytest.mark.xfail(strict=True, reason="issue 7: only the C-surface row's pose part is "
                   "re-derived from the features, up to a positive factor; a vertex moved along "
                   "the normal, an edge end moved along its edge, a normal rescaled, or the "
                   "face normals that only orient an edge-edge row leave it unchanged (the "
                   "right-hand side, tolerance columns and extent rows are not re-derived)")
def test_every_feature_number_change_is_rejected(box_certified) -> None:
    cert = build_certificate(certificate_items(box_certified))
    assert all(_rejected(_tampered(cert, p), p) for p in _feature_paths(cert))


def test_every_lp_item_of_a_certificate_is_rebuilt_from_geometry(box_certified) -> None:
    """Every lp-feasibility item of the 3-D certificate has a derivation (so none is taken
    as recorded), and a deleted geometry block or an unused one is refused."""
    cert = build_certificate(certificate_items(box_certified))
    lp = [it for it in cert["items"] if it["kind"] == "lp-feasibility"]
    assert lp and all("derivation" in it for it in lp)
    assert all(b.startswith("rim/") or "/step0/F" in b for b in cert["items"][0]["blocks"])
    c = copy.deepcopy(cert)
    name = lp[-1]["derivation"]["blocks"][-1]
    del c["items"][0]["blocks"][name]
    rep = check_certificate(c)
    assert not rep.valid and all(f.failed in ("derivation", f"contacts.{name}")
                                 and name in f.reason for f in rep.failures)
    c = copy.deepcopy(cert)
    c["items"][0]["blocks"]["extra"] = c["items"][0]["blocks"][name]
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(0, "blocks.extra")]


def test_a_valid_proof_of_a_different_problem_is_rejected(box_certified) -> None:
    """The gap issue 7 names: change a coefficient of a row whose Farkas multiplier is 0 —
    the proof still holds for the changed problem, but the rows no longer follow from the
    recorded geometry."""
    from fmkernel.certificate import problem_from_json
    from fmkernel.exactcheck import check_farkas
    from fmkernel.lp import Farkas

    cert = build_certificate(certificate_items(box_certified))
    k, it = next((k, it) for k, it in enumerate(cert["items"]) if it.get("verdict")
                 == "infeasible" and "0" in it["farkas"]["ub"])
    r = it["farkas"]["ub"].index("0")
    c = copy.deepcopy(cert)
    row = c["items"][k]["problem"]["A_ub"][r]
    row[0] = str(F(row[0]) + 1)
    p = problem_from_json(c["items"][k]["problem"])
    fk = {q: [F(x) for x in v] for q, v in it["farkas"].items()}
    assert check_farkas(p, Farkas(*(np.array(fk[q], dtype=object) for q in
                                    ("eq", "ub", "lower", "upper")), exact=True)).ok
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(k, f"derivation: A_ub[{r}][0]")]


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
