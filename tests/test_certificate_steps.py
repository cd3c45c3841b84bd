"""The step claims of a certificate (kind ``"step-claim"``, issue 7 deliverable 2): every
generator of K_i approaches the new C-surface, R_i lies before it, and every landing point
lies within each extent row of the new contact (``sound_proj.StepReport.ok`` besides the
excluded contacts).

The planar rim plan (``examples/planar_peg_rim_verify.toml``) is small enough to derive its
one step by hand:

* R_0 (block ``pnt0/rim/R0``): ``dz + dtheta/2 = 0`` (the edge contact P2) and the box
  ``-0.455 <= dx <= -0.445``, ``-0.06 <= dz <= -0.04``, ``0.09 <= dtheta <= 0.11``, ``|tau_w| <=
  0.005`` and P2's extent.
* The target P1 (``peg.V2 ~ slot.E6``): C-surface ``dz + dtheta = 0`` (gap ``dz + dtheta >= 0``
  is the separated side), extent rows ``dx/2 <= 3/4`` and ``-dx/2 - tau_w/2 <= 49/200`` (the
  corner stays on the rim: ``dx + tau_w >= -0.49``).
* The velocity v = (0, 1/20, -1/10) (rotation about the corner) with one lateral spoke
  q = (-c, 0, 0), c the spoke length of the cone record (≈ 0.00978, tan ε |v| for ε = 5°).

Start before the contact: max ``-(dz + dtheta)`` over R_0 = max ``-dtheta/2`` = -9/200, the
unique optimal dual is ``-1`` on P2's equality and ``1/2`` on ``-dtheta <= -9/100``.

Generators approach: ``-(N·(v ± q)) = -(1/20 - 1/10) = 1/20`` for both.

Landing within the rim: on landing ``s_dz + s_dtheta + L (1/20 - 1/10) = 0`` with ``L = lam_0 +
lam_1``, so ``L = 10 s_dtheta``; ``dx = s_dx + (lam_1 - lam_0) c`` is smallest with ``lam_0 =
L``: ``dx >= -91/200 - 10 c · 11/100``, and ``tau_w >= -1/200``, so max ``-(dx + tau_w)/2 =
23/100 + 11 c / 20`` (≈ 0.2354 <= 49/200 = 0.245).
"""

from __future__ import annotations

import copy
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from fmkernel.certgeom import BoundClaim, derive_step_claim, poly_of, poly_problem
from fmkernel.certificate import (
    KIND_STEP,
    CertificateFormatError,
    build_certificate,
    check_certificate,
    problem_from_json,
)
from fmkernel.errors import FmkernelError
from fmkernel.exactcheck import check_bound
from fmkernel.lp import Farkas, LPProblem
from fmkernel.numbers import Mode
from fmkernel.pipeline import certificate_items, run_pipeline
from fmkernel.plan import load_plan
from fmkernel.plan_certificate import bound_proof

EX = Path(__file__).resolve().parent.parent / "examples"
F0 = "pnt0/rim/step0/F"


@pytest.fixture(scope="module")
def rim_cert() -> dict[str, Any]:
    rep = run_pipeline(load_plan(EX / "planar_peg_rim_verify.toml"), certify=True)
    return build_certificate(certificate_items(rep))


def _item(cert: dict[str, Any], ident: str) -> tuple[int, dict[str, Any]]:
    return next((k, it) for k, it in enumerate(cert["items"]) if it["id"] == ident)


def _dual(it: dict[str, Any]) -> Farkas:
    return Farkas(*(np.array([F(x) for x in it["dual"][k]], dtype=object)
                    for k in ("eq", "ub", "lower", "upper")), exact=True)


def _vec(values: dict[str, Any], variables: list[str]) -> list[F]:
    return [F(values.get(v, 0)) for v in variables]


def test_every_step_claim_is_written_and_holds(rim_cert) -> None:
    steps = [it for it in rim_cert["items"] if it["kind"] == KIND_STEP]
    assert [(it["claim"], it.get("row")) for it in steps] == [
        ("generators-approach", None), ("starts-before-contact", None),
        ("lands-within-extent", 0), ("lands-within-extent", 1)]
    assert all(it["projection"] == F0 for it in steps)
    rep = check_certificate(rim_cert)
    assert rep.valid
    assert {r.verdict for r in rep.items if r.kind == KIND_STEP} == {
        "generators-approach", "starts-before-contact", "lands-within-extent"}


def test_generators_approach_rates_by_hand(rim_cert) -> None:
    _, it = _item(rim_cert, "pnt0/rim/step0/generators approach rim/contact/P1")
    assert it["rates"] == ["1/20", "1/20"]


def test_start_before_contact_dual_by_hand(rim_cert) -> None:
    """The recorded dual is the hand-derived unique optimum, and it proves exactly the
    hand-derived maximum -9/200 (not one rational below it)."""
    geo = rim_cert["items"][0]
    _, it = _item(rim_cert, "pnt0/rim/step0/starts before rim/contact/P1")
    R0 = geo["blocks"]["pnt0/rim/R0"]
    assert R0["A_ub"][5] == ["0", "0", "-1", "0"] and R0["b_ub"][5] == "-9/100"
    ub = ["0"] * 10
    ub[5] = "1/2"
    assert it["dual"] == {"eq": ["-1"], "ub": ub, "lower": ["0"] * 4, "upper": ["0"] * 4}
    P = problem_from_json(R0, mode=Mode.EXACT)
    c = _vec({"dz": -1, "dtheta": -1}, R0["variables"])
    assert check_bound(P, c, F(-9, 200), _dual(it)).ok
    assert check_bound(P, c, F(-9, 200) - F(1, 10**40), _dual(it)).failed == "y·b"
    # the checker rebuilds the same polytope, objective and bound from the geometry
    polys = {k: poly_of(problem_from_json(b)) for k, b in geo["blocks"].items()}
    got = derive_step_claim(geo, polys, F0, "starts-before-contact")
    assert isinstance(got, BoundClaim)
    assert (list(got.objective), got.bound) == (c, 0)
    assert got.polytope == polys["pnt0/rim/R0"]


def test_landing_within_the_rim_dual_by_hand(rim_cert) -> None:
    """max -(dx + tau_w)/2 over the landing set is 23/100 + 11 c / 20 (module docstring): the
    recorded dual proves exactly that value, and the landing set is F_0 with the C-surface
    dz + dtheta = 0 (as -dz - dtheta = 0) appended."""
    geo = rim_cert["items"][0]
    _, it = _item(rim_cert, "pnt0/rim/step0/lands within rim/contact/P1 ub[1]")
    Fb = geo["blocks"][F0]
    spokes = geo["projections"][F0]["cone"]["spokes"]
    c_len = -F(spokes[0][0])
    assert spokes[0][1:] == ["0", "0"] and 0.0097 < c_len < 0.0098
    hand_max = F(23, 100) + F(11, 20) * c_len
    R1 = {**Fb, "A_eq": [*Fb["A_eq"], [str(-F(x)) for x in _vec({"dz": 1, "dtheta": 1},
                                                               Fb["variables"])]],
          "b_eq": [*Fb["b_eq"], "0"]}
    P = problem_from_json(R1, mode=Mode.EXACT)
    a = _vec({"dx": F(-1, 2), "tau_w": F(-1, 2)}, Fb["variables"])
    assert check_bound(P, a, hand_max, _dual(it)).ok
    assert check_bound(P, a, hand_max - F(1, 10**60), _dual(it)).failed == "y·b"
    assert hand_max < F(49, 200)
    polys = {k: poly_of(problem_from_json(b)) for k, b in geo["blocks"].items()}
    got = derive_step_claim(geo, polys, F0, "lands-within-extent", 1)
    assert isinstance(got, BoundClaim)
    assert (list(got.objective), got.bound) == (a, F(49, 200))
    assert got.polytope == poly_of(P)


def test_a_false_landing_claim_is_rejected(rim_cert) -> None:
    """The rim extent's rhs lowered below the landing maximum (49/200 -> 9/40 < 0.2354): the
    landing claim fails at y·b, naming the item (and the features no longer give the row)."""
    c = copy.deepcopy(rim_cert)
    c["items"][0]["blocks"]["rim/contact/P1"]["b_ub"][1] = "9/40"
    k, _ = _item(c, "pnt0/rim/step0/lands within rim/contact/P1 ub[1]")
    failed = {(f.index, f.failed) for f in check_certificate(c).failures}
    assert (k, "y·b") in failed
    assert (0, "contacts.rim/contact/P1") in failed
    # lowered but still above the maximum (0.2354 < 0.24): the claim holds, the features fail
    c["items"][0]["blocks"]["rim/contact/P1"]["b_ub"][1] = "6/25"
    failed = {(f.index, f.failed) for f in check_certificate(c).failures}
    assert failed == {(0, "contacts.rim/contact/P1")} | {
        (i, "derivation: b_ub[9]") for i, it in enumerate(c["items"])
        if it["id"] == "lattice/rim/{P1,P2} in L1: valid"}


def test_a_plan_whose_landing_leaves_the_extent_is_not_certified(tmp_path) -> None:
    """With ε = 20° (above ε* = 13.71°, the plan's comment) the corner can miss the rim: the
    kernel does not verify, no dual proves the landing claim, and ``certify`` writes nothing."""
    text = (EX / "planar_peg_rim_verify.toml").read_text().replace(
        "velocity_error_deg = 5", "velocity_error_deg = 20")
    assert "velocity_error_deg = 20" in text
    plan = tmp_path / "wide.toml"
    plan.write_text(text)
    rep = run_pipeline(load_plan(plan), certify=True)
    assert not rep.ok
    with pytest.raises(FmkernelError, match=r"lands within rim/contact/P1 ub\[1\]: no exact dual"):
        certificate_items(rep)
    from fmkernel.cli import main

    out = tmp_path / "c.json"
    res = CliRunner().invoke(main, ["certify", str(plan), "-o", str(out)])
    assert res.exit_code == 1 and not out.exists()


def test_a_missing_step_claim_is_rejected(rim_cert) -> None:
    for ident, what in [("pnt0/rim/step0/lands within rim/contact/P1 ub[1]",
                         "lands-within-extent (extent row 1)"),
                        ("pnt0/rim/step0/starts before rim/contact/P1", "starts-before-contact"),
                        ("pnt0/rim/step0/generators approach rim/contact/P1",
                         "generators-approach")]:
        c = copy.deepcopy(rim_cert)
        c["items"] = [it for it in c["items"] if it["id"] != ident]
        rep = check_certificate(c)
        assert [(f.index, f.failed) for f in rep.failures] == [(0, f"claims.{F0}")]
        assert what in rep.failures[0].reason


@pytest.mark.parametrize("change, field", [
    ({"claim": "lands"}, "claim"),
    ({"rates": ["1/20", "1/20"]}, "dual"),
    ({"row": "1"}, "row"),
    ({"extra": 1}, "extra"),
])
def test_malformed_step_claims_are_format_errors(rim_cert, change, field) -> None:
    c = copy.deepcopy(rim_cert)
    k, _ = _item(c, "pnt0/rim/step0/lands within rim/contact/P1 ub[1]")
    c["items"][k].update(change)
    with pytest.raises(CertificateFormatError) as exc:
        check_certificate(c)
    assert exc.value.field == field


def test_dual_vector_lengths_are_format_errors(rim_cert) -> None:
    c = copy.deepcopy(rim_cert)
    k, _ = _item(c, "pnt0/rim/step0/lands within rim/contact/P1 ub[0]")
    c["items"][k]["dual"]["ub"].append("0")
    with pytest.raises(CertificateFormatError) as exc:
        check_certificate(c)
    assert exc.value.field == "dual.ub"


def test_check_bound_by_hand() -> None:
    """max x + y s.t. x <= 1, y <= 2 - x/2, x, y >= 0 is 5/2 at (1, 3/2): y_ub = (1/2, 1)."""
    P = LPProblem.build(["x", "y"], A_ub=[[1, 0], ["1/2", 1]], b_ub=[1, 2],
                        bounds=[[0, None], [0, None]], mode=Mode.EXACT)

    def d(ub: list[Any], lo: list[Any] = (0, 0), hi: list[Any] = (0, 0)) -> Farkas:
        return Farkas(np.zeros(0, dtype=object), *(np.array([F(x) for x in v], dtype=object)
                                                   for v in (ub, lo, hi)), exact=True)

    assert check_bound(P, [1, 1], F(5, 2), d(["1/2", 1])).ok
    assert check_bound(P, [1, 1], 3, d(["1/2", 1])).ok
    assert check_bound(P, [1, 1], F(12, 5), d(["1/2", 1])).failed == "y·b"
    assert check_bound(P, [1, 1], 3, d([1, 1])).failed == "column x"
    # a lower-bound multiplier: 1·(x <= 1) + 1·(x/2 + y <= 2) + 1/2·(−x <= 0): x + y <= 3
    assert check_bound(P, [1, 1], 3, d([1, 1], ["1/2", 0])).ok
    assert check_bound(P, [1, 1], 3, d([1, 1], ["1/2", 1])).failed == "column y"
    assert check_bound(P, [1, 1], 9, d(["-1", 1], [0, 0])).failed == "dual.ub[0]"
    assert check_bound(P, [1, 1], 9, d(["1/2", 1], [0, 0], [0, 1])).failed == "dual.upper[1]"
    assert check_bound(P, [1, 1, 1], 9, d(["1/2", 1])).failed == "objective"


def test_bound_proof_of_an_empty_polytope_is_a_farkas_vector() -> None:
    from fmkernel.certgeom import Poly

    P = Poly(("x",), (F(0),), (None,), (), (), ((F(1),),), (F(-1),))   # x >= 0, x <= -1
    out = bound_proof(BoundClaim(P, (F(1),), F(-100)), "empty")
    assert set(out) == {"farkas", "note"}
    assert out["farkas"]["ub"] == ["1"] and out["farkas"]["lower"] == ["1"]
    tight = Poly(("x", "y"), (F(0), F(0)), (None, None), (), (), ((F(1), F(1)),), (F(1, 3),))
    out = bound_proof(BoundClaim(tight, (F(1), F(1)), F(1, 3)), "tight")
    assert out["dual"]["ub"] == ["1"]
    assert check_bound(poly_problem(tight), [1, 1], F(1, 3), Farkas(
        *(np.array([F(x) for x in out["dual"][k]], dtype=object)
          for k in ("eq", "ub", "lower", "upper")), exact=True)).ok
    with pytest.raises(FmkernelError, match="no exact dual"):
        bound_proof(BoundClaim(tight, (F(1), F(1)), F(1, 3) - F(1, 10**30)), "false")


def test_a_second_step_starts_in_the_first_steps_landing_set() -> None:
    """``planar_peg_rim_goal``'s PNT has two steps: step 1's R_1 is F_0 with P1's C-surface
    appended (as ``−N·y = −D``), its objective the before-row of P2; every number of every
    step claim changed in turn is rejected naming the item."""
    from test_certificate_tamper import _all_paths, _rejected, _tampered

    rep = run_pipeline(load_plan(EX / "planar_peg_rim_goal.toml"), certify=True)
    cert = build_certificate(certificate_items(rep))
    assert check_certificate(cert).valid
    geo = cert["items"][0]
    F1 = "pnt0/rim/step1/F"
    assert geo["projections"][F1]["start"] == F0
    polys = {k: poly_of(problem_from_json(b)) for k, b in geo["blocks"].items()}
    got = derive_step_claim(geo, polys, F1, "starts-before-contact")
    assert isinstance(got, BoundClaim)
    Fb, P1, P2 = (geo["blocks"][b] for b in (F0, "rim/contact/P1", "rim/contact/P2"))
    lift = lambda blk, row: [F(dict(zip(blk["variables"], row, strict=True)).get(v, 0))  # noqa: E731
                             for v in Fb["variables"]]
    by_hand = {**Fb, "A_eq": [*Fb["A_eq"], [str(-x) for x in lift(P1, P1["A_eq"][0])]],
               "b_eq": [*Fb["b_eq"], str(-F(P1["b_eq"][0]))]}
    assert got.polytope == poly_of(problem_from_json(by_hand))
    assert list(got.objective) == [-x for x in lift(P2, P2["A_eq"][0])]
    assert got.bound == -F(P2["b_eq"][0])
    paths = [p for p in _all_paths(cert) if cert["items"][p[1]]["kind"] == KIND_STEP]
    assert len(paths) > 200
    assert [p for p in paths if not _rejected(_tampered(cert, p), p)] == []
