"""JSON certificates: build, round trip, tampering, and what is not a certificate."""

from __future__ import annotations

import copy
import json
from fractions import Fraction as Fr

import pytest
from fmkernel_plugins.certifier_flint import certify

from fmkernel import certificate as C
from fmkernel.errors import FmkernelError
from fmkernel.exactcheck import Check
from fmkernel.lp import LPProblem
from fmkernel.numbers import Mode, load_json_exact

FEAS = {"variables": ["x", "y"], "A_ub": [[1, 1]], "b_ub": ["1/2"],
        "bounds": [[0, None], [0, None]]}
# x + y <= −1/3, x >= 0, 1/10 <= y <= 2: infeasible
INFEAS = {"variables": ["x", "y"], "A_ub": [[1, 1]], "b_ub": ["-1/3"],
          "bounds": [[0, None], ["0.1", 2]]}
# x − y = 1/10 with 1/10 <= x <= 1/10 (the single point (1/10, 0) with y free above)
EQ = {"variables": ["x", "y"], "A_eq": [[1, -1]], "b_eq": [0.1], "bounds": [[0.1, 0.1], None]}


def _problem(obj):
    return C.problem_from_json(load_json_exact(json.dumps(obj)), mode=Mode.EXACT)


def _cert():
    items = []
    for k, obj in enumerate((FEAS, INFEAS, EQ)):
        p = _problem(obj)
        items.append(C.lp_item(p, certify(p), f"problem {k}"))
    return C.build_certificate(items)


def _roundtrip(cert):
    return C.load_certificate(C.dumps_certificate(cert))


def test_valid_certificate_round_trip_and_fields():
    cert = _roundtrip(_cert())
    assert cert["format"] == C.FORMAT and cert["version"] == C.VERSION
    it0, it1, it2 = cert["items"]
    assert (it0["kind"], it0["id"], it0["verdict"]) == (C.KIND_LP, "problem 0", "feasible")
    assert it1["verdict"] == "infeasible" and set(it1["farkas"]) == {"eq", "ub", "lower", "upper"}
    assert it2["witness"] == ["1/10", "0"]                 # JSON 0.1 read as 1/10
    assert it2["problem"]["b_eq"] == ["1/10"] and it2["problem"]["bounds"][1] is None
    # every number is an exact string
    for it in cert["items"]:
        for row in it["problem"]["A_ub"] + it["problem"]["A_eq"]:
            assert all(isinstance(v, str) for v in row)
    rep = C.check_certificate(cert)
    assert rep.valid and [i.ok for i in rep.items] == [True, True, True]
    assert rep.to_json()["valid"] is True


def test_hand_written_certificate_is_checked():
    # the Farkas vector derived by hand: 1·(x + y <= −1/3) + (−x <= 0) + (−y <= −1/10)
    cert = {"format": C.FORMAT, "version": 1, "items": [
        {"kind": C.KIND_LP, "id": "hand", "problem": INFEAS, "verdict": "infeasible",
         "farkas": {"eq": [], "ub": ["1"], "lower": ["1", "1"], "upper": ["0", "0"]}},
        {"kind": C.KIND_LP, "id": "hand-feasible", "problem": FEAS, "verdict": "feasible",
         "witness": ["1/4", "1/4"]}]}
    assert C.check_certificate(_roundtrip(cert)).valid


def _failing(cert, item_id, failed):
    rep = C.check_certificate(_roundtrip(cert))
    assert not rep.valid
    (bad,) = rep.failures
    assert (bad.id, bad.failed) == (item_id, failed)
    return bad


def test_tampered_witness_value_is_rejected():
    cert = _cert()
    assert cert["items"][0]["witness"] == ["0", "0"]      # the float point (0, 0), certified
    cert["items"][0]["witness"][1] = "3/5"
    bad = _failing(cert, "problem 0", "ub[0]")
    assert "1/10" in bad.reason                     # 0 + 3/5 − 1/2 = 1/10
    cert["items"][0]["witness"] = ["-1/7", "0"]
    _failing(cert, "problem 0", "lower[0]")


def test_tampered_farkas_entry_is_rejected():
    cert = _cert()
    fk = cert["items"][1]["farkas"]
    fk["lower"][1] = str(Fr(fk["lower"][1]) + 1)   # breaks the identity in column y
    _failing(cert, "problem 1", "column y")


def test_tampered_farkas_sign_is_rejected():
    cert = _cert()
    fk = cert["items"][1]["farkas"]
    fk["ub"][0] = str(-Fr(fk["ub"][0]))
    _failing(cert, "problem 1", "farkas.ub[0]")


def test_tampered_matrix_row_is_rejected():
    cert = _cert()
    # witness (1/10, 0); change the equality row to x − 2y = 1/10 ... still satisfied, so
    # change the coefficient of x instead: 2x − y = 1/10 is violated by (1/10, 0)
    cert["items"][2]["problem"]["A_eq"][0] = ["2", "-1"]
    _failing(cert, "problem 2", "eq[0]")
    cert = _cert()
    cert["items"][1]["problem"]["A_ub"][0] = ["1", "2"]   # Farkas identity breaks in column y
    _failing(cert, "problem 1", "column y")
    cert = _cert()
    cert["items"][1]["problem"]["b_ub"][0] = "1"          # now feasible: y·b >= 0
    _failing(cert, "problem 1", "y·b")


@pytest.mark.parametrize("text", [
    "", "{", '{"format": "fmkernel-certificate", "version": 1, "items": [',   # truncated
    "[1, 2]", '{"format": "other", "version": 1, "items": [{}]}',
    '{"format": "fmkernel-certificate", "version": 2, "items": [{}]}',
    '{"format": "fmkernel-certificate", "version": 1, "items": []}',
    '{"format": "fmkernel-certificate", "version": 1}',
    '{"format": "fmkernel-certificate", "version": 1, "items": [NaN]}',
])
def test_not_a_certificate(text):
    with pytest.raises(C.CertificateFormatError):
        C.check_certificate(C.load_certificate(text))


def _mutate(fn):
    cert = copy.deepcopy(_cert())
    fn(cert)
    return C.load_certificate(json.dumps(cert))


@pytest.mark.parametrize(("mutation", "field"), [
    (lambda c: c["items"][0].pop("id"), "id"),
    (lambda c: c["items"][0].update(kind="contact-state"), "kind"),
    (lambda c: c["items"][0].pop("problem"), "problem"),
    (lambda c: c["items"][0].pop("witness"), "witness"),
    (lambda c: c["items"][0].update(verdict="maybe"), "verdict"),
    (lambda c: c["items"][0]["witness"].pop(), "witness"),              # wrong length
    (lambda c: c["items"][0]["witness"].__setitem__(0, True), "witness[0]"),
    (lambda c: c["items"][0]["witness"].__setitem__(0, "nan"), "witness[0]"),
    (lambda c: c["items"][1]["farkas"].pop("eq"), "farkas"),
    (lambda c: c["items"][1].update(id="problem 0"), "id"),              # repeated id
    (lambda c: c["items"][0]["problem"]["A_ub"].__setitem__(0, ["1"]), "A_ub[0]"),
    (lambda c: c["items"][0]["problem"].update(extra=1), "extra"),
])
def test_malformed_items_name_the_field(mutation, field):
    cert = _mutate(mutation)
    with pytest.raises(C.CertificateFormatError) as ei:
        C.check_certificate(cert)
    assert ei.value.field == field


def test_json_decimals_in_a_certificate_are_exact_but_python_floats_are_refused():
    cert = _cert()
    cert["items"][0]["witness"] = [0.25, 0.25]
    assert C.check_certificate(C.load_certificate(json.dumps(cert))).valid   # 1/4 + 1/4
    with pytest.raises(C.CertificateFormatError, match="binary floats"):
        C.check_certificate(cert)                                          # Python floats


def test_new_item_kinds_can_be_registered(monkeypatch):
    def check_parity(item, where):
        n = item.get("n")
        if not isinstance(n, int):
            raise C.CertificateFormatError("needs an integer", source=where, field="n")
        return "even", Check(n % 2 == 0, None if n % 2 == 0 else "n", "odd")

    monkeypatch.setitem(C._KINDS, "parity", check_parity)
    cert = {"format": C.FORMAT, "version": 1,
            "items": [{"kind": "parity", "id": "a", "n": 4}, {"kind": "parity", "id": "b", "n": 3}]}
    rep = C.check_certificate(cert)
    assert [i.ok for i in rep.items] == [True, False]
    with pytest.raises(ValueError, match="already registered"):
        C.register_item_kind(C.KIND_LP, check_parity)


def test_lp_item_refuses_inexact_or_wrong_results():
    p = _problem(FEAS)
    float_result = __import__("fmkernel.lp", fromlist=["solve"]).solve(p.float_view)
    with pytest.raises(FmkernelError, match="exact verdict"):
        C.lp_item(p, float_result, "f")
    r = certify(p)
    bad = type(r)(r.status, witness=r.witness * 0 + Fr(5), exact=True, certified=True)
    with pytest.raises(FmkernelError, match="fails its own check"):
        C.lp_item(p, bad, "bad")


def test_problem_json_round_trip_is_exact():
    p = _problem(EQ)
    js = C.problem_to_json(p)
    assert js["b_eq"] == ["1/10"] and js["bounds"][0] == ["1/10", "1/10"]
    q = C.problem_from_json(js, mode=Mode.EXACT)
    assert list(q.b_eq) == [Fr(1, 10)] and q.lower == (Fr(1, 10), None)
    # a float problem is written at its binary values
    f = LPProblem.build(["x"], A_ub=[[0.1]], b_ub=[1])
    assert C.problem_to_json(f)["A_ub"] == [[str(Fr(0.1))]]
