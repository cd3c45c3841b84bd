"""``fmkernel verify``: exit codes, the JSON report, certificates, bad input."""

from __future__ import annotations

import json
import math
from fractions import Fraction as F
from pathlib import Path

import pytest
from click.testing import CliRunner

from fmkernel.cli import main

EX = Path(__file__).resolve().parent.parent / "examples"
RIM = EX / "planar_peg_rim_verify.toml"


def run(*args: str):
    return CliRunner().invoke(main, ["verify", *map(str, args)])


def with_angle(tmp_path: Path, deg: str) -> Path:
    p = tmp_path / "plan.toml"
    p.write_text(RIM.read_text().replace("velocity_error_deg = 5", f"velocity_error_deg = {deg}"))
    return p


def test_verifies_exit_0_text_and_json() -> None:
    r = run(RIM)
    assert r.exit_code == 0, r.output
    assert "VERIFIED" in r.stdout
    r = run(RIM, "--json", "--exact")
    assert r.exit_code == 0
    js = json.loads(r.stdout)
    assert js["ok"] is True and js["mode"] == "exact"
    step = js["critical_points"][0]["steps"][0]
    assert step["new_contact"] == "P1" and step["sound"]["ok"] is True
    # by hand: the highest rim-extent value −dx/2 − τ/2 over the landings, at ε = 5°, is
    # 0.455/2 + 0.0025 + tan(5°)·sqrt(1.25)·0.11/2 (< 0.245)
    ext = {e["row"]: e for e in step["sound"]["extent"]}
    row = ext["peg.V2 on slot.E6 before its end p1"]
    hand = 0.2275 + 0.0025 + math.tan(math.radians(5)) * math.sqrt(1.25) * 0.11 / 2
    assert abs(float(F(row["maximum"])) - hand) < 1e-12
    assert js["designer"] == []


def Fraction(s: str):
    from fractions import Fraction as F
    return F(s)


def test_fails_exit_1_with_witness_and_designer(tmp_path: Path) -> None:
    r = run(with_angle(tmp_path, "20"), "--json")
    assert r.exit_code == 1, r.output
    js = json.loads(r.stdout)
    assert js["ok"] is False
    ext = [e for e in js["critical_points"][0]["steps"][0]["sound"]["extent"] if not e["ok"]]
    assert len(ext) == 1
    w = {k: float(v) for k, v in ext[0]["witness"].items()}
    assert w["dx"] < -0.49 - w["tau_w"]            # the corner lands off the rim
    assert any(a["knob"] == "all" and a["threshold"] is not None for a in js["designer"])
    r = run(with_angle(tmp_path, "20"))
    assert r.exit_code == 1 and "LANDS OUTSIDE" in r.stdout and "designer" in r.stdout


def test_possible_contact_is_listed_with_a_witness(tmp_path: Path) -> None:
    text = (EX / "planar_peg_rim_chain.toml").read_text().replace(
        "velocity_error_deg = 5", "velocity_error_deg = 60")
    p = tmp_path / "c.toml"
    p.write_text(text)
    r = run(p, "--json")
    assert r.exit_code == 1
    js = json.loads(r.stdout)
    c = js["critical_points"][0]["steps"][0]["sound"]["contacts"][0]
    assert c["contact"] == "P1" and c["verdict"] == "possible"
    w = c["witness"]
    # replay on the linearized model: hit = start + velocity, on P1's C-surface dz + dθ = 0,
    # and not past P2's (dz + dθ/2 >= 0)
    hit = {k: float(v) for k, v in w["hit"].items()}
    start = {k: float(v) for k, v in w["start"].items()}
    vel = {k: float(v) for k, v in w["velocity"].items()}
    for k in hit:
        assert abs(start[k] + vel[k] - hit[k]) < 1e-9
    assert abs(hit["dz"] + hit["dtheta"]) < 1e-9 and hit["dz"] + hit["dtheta"] / 2 >= -1e-9


def test_certify_writes_a_checkable_certificate(tmp_path: Path) -> None:
    cert = tmp_path / "c.json"
    r = run(EX / "planar_peg_rim_chain.toml", "--certify", "--certificate", cert, "--json")
    assert r.exit_code == 0, r.output
    js = json.loads(r.stdout)
    assert js["certified"] is True
    c = js["critical_points"][0]["steps"][0]["sound"]["contacts"][0]
    assert c["verdict"] == "excluded" and "farkas" in c["proof"]
    chk = CliRunner().invoke(main, ["check-certificate", str(cert)])
    assert chk.exit_code == 0, chk.output
    cert_js = json.loads(cert.read_text())
    items = cert_js["items"]
    # the verification part of `fmkernel certify`: the geometry, the one exclusion (P1 at PNT
    # 0's step: the chain has contacts P1, P2; PNT 1 ends in {P2, P1}, so nothing is
    # undesired there) and the 4 step claims of each of the 2 steps (approach, start, two
    # extent rows); no lattice item, so the claim does not cover the path's states
    assert [i["kind"] for i in items] == ["geometry", "lp-feasibility"] + ["step-claim"] * 8
    assert items[1]["id"] == "pnt0/rim/step0/P1" and items[1]["verdict"] == "infeasible"
    assert cert_js["claim"]["covers"] == ["exclusions", "step-claims"]
    assert ("certificate proves: plan " in chk.output and "verified over 2 PNTs" in chk.output
            and "the lattice validity of the path's states is not covered" in chk.output)


def test_method_both_reports_paper_misses() -> None:
    r = run(EX / "planar_peg_rim_chain.toml", "--method", "both", "--json")
    assert r.exit_code == 0, r.output
    js = json.loads(r.stdout)
    st = js["critical_points"][0]["steps"][0]
    assert st["methods_agree"] is True and st["paper"]["misses"]
    assert "paper_not_applicable" in js["critical_points"][1]


@pytest.mark.parametrize("edit, field", [
    (('states = [["P2"], ["P2", "P1"]]', 'states = [["P9"], ["P2", "P1"]]'), "pnt[1].states[0]"),
    (("velocity_error_deg = 5", "velocity_error_deg = 95"), "uncertainty.velocity_error_deg"),
    (("mu = 0.25", "mu = -1"), "uncertainty.mu"),
    (('[{row = {dx = 1}, d = -0.45}],\n]', '[]\n]'), "pnt[1]"),
])
def test_bad_input_exit_2_one_line(tmp_path: Path, edit, field) -> None:
    text = (EX / "planar_peg_rim_chain.toml").read_text()
    assert edit[0] in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(edit[0], edit[1]))
    r = run(p, "--json")
    assert r.exit_code == 2, r.output
    assert r.stdout == "" and "Traceback" not in r.stderr
    assert r.stderr.startswith("fmkernel: error: ") and r.stderr.count("\n") == 1
    assert field in r.stderr and str(p) in r.stderr


def test_certificate_needs_certify(tmp_path: Path) -> None:
    r = run(RIM, "--certificate", tmp_path / "x.json")
    assert r.exit_code == 2 and not (tmp_path / "x.json").exists()


def test_method_paper(tmp_path: Path) -> None:
    # the chain's second PNT starts in contact: the paper's R_0 does not apply → exit 2
    r = run(EX / "planar_peg_rim_chain.toml", "--method", "paper")
    assert r.exit_code == 2 and "free space" in r.stderr and "--method sound" in r.stderr
    # only the free-space PNT: the paper's method decides, and verifies it
    text = (EX / "planar_peg_rim_chain.toml").read_text()
    p = tmp_path / "free.toml"
    p.write_text(text[:text.rindex("[[pnt]]")])
    r = run(p, "--method", "paper", "--json")
    assert r.exit_code == 0, r.output
    st = json.loads(r.stdout)["critical_points"][0]["steps"][0]
    assert "sound" not in st and st["paper"]["contacts"] == [{"contact": "P1",
                                                             "verdict": "excluded"}]


def test_certified_failure_certifies_the_witness_too(tmp_path: Path) -> None:
    plan = tmp_path / "wide.toml"
    plan.write_text((EX / "box_peg_rim_verify.toml").read_text().replace("bound = 0.02",
                                                                          "bound = 0.05"))
    cert = tmp_path / "c.json"
    r = run(plan, "--certify", "--certificate", cert)
    assert r.exit_code == 1, r.output
    cert_js = json.loads(cert.read_text())
    items = [i for i in cert_js["items"] if i["kind"] == "lp-feasibility"]
    # PNT 0: P5 possible (its witness certified), P1, P3, P4 excluded; PNT 1 (sliding on
    # the rim with the wide hole): P5 possible again, P1, P4 excluded
    assert sorted(i["verdict"] for i in items) == ["feasible"] * 2 + ["infeasible"] * 5
    assert len({i["id"] for i in items}) == len(items)
    # a failing plan: its bare LP verdicts only (no geometry, no step claims, no plan claim)
    assert "claim" not in cert_js and len(items) == len(cert_js["items"])
    chk = CliRunner().invoke(main, ["check-certificate", str(cert)])
    assert chk.exit_code == 0, chk.output
    assert "certificate proves: its items only (no plan claim)" in chk.output
