"""``fmkernel plan`` and ``fmkernel certify``: exit codes, text and JSON, -o, certificates.

Verdicts as in ``tests/test_pipeline.py``: the planar rim example verifies for
tan² ε < 36/605 (ε* ≈ 13.71°) and fails above; the 3-D rim example verifies at |τ| <= 0.02
and fails at 0.05 (P5 possible).
"""

from __future__ import annotations

import json
from fractions import Fraction as F
from pathlib import Path

from click.testing import CliRunner

from fmkernel.cli import main

EX = Path(__file__).resolve().parent.parent / "examples"
RIM = EX / "planar_peg_rim_verify.toml"
BOX = EX / "box_peg_rim_verify.toml"


def run(*args: object):
    return CliRunner().invoke(main, [str(a) for a in args])


def rim_at(tmp_path: Path, deg: str) -> Path:
    p = tmp_path / f"rim{deg}.toml"
    p.write_text(RIM.read_text().replace("velocity_error_deg = 5", f"velocity_error_deg = {deg}"))
    return p


def test_plan_verified_text_and_json(tmp_path: Path) -> None:
    r = run("plan", rim_at(tmp_path, "12"))
    assert r.exit_code == 0, r.output
    assert "path {P2} -> {P2, P1}: valid, adjacent" in r.stdout
    assert "initial target dX_0 (dx=-0.45, dz=-0.05, dtheta=0.1, tau_w=0)" in r.stdout
    assert r.stdout.rstrip().endswith("VERIFIED: 1 PNT(s)")
    out = tmp_path / "r.json"
    r = run("plan", "--exact", "--json", "-o", out, rim_at(tmp_path, "12"))
    assert r.exit_code == 0, r.output
    js = json.loads(r.stdout)
    assert json.loads(out.read_text()) == js
    assert js["ok"] is True and js["mode"] == "exact" and js["reasons"] == []
    (cp,) = js["critical_points"]
    assert set(cp) >= {"contacts", "legal", "lattice", "path", "strategy", "verification"}
    assert [c["id"] for c in cp["contacts"]] == ["P1", "P2"]
    assert cp["lattice"]["valid_states"] == 4 and cp["lattice"]["edges"] == 4
    # hand: dX_0 = (−0.45, −0.05, 0.1), then v along dz + dθ/2 = 0 waiting for P1
    st = cp["strategy"]
    assert st["initial_target"] == {"dx": "-9/20", "dz": "-1/20", "dtheta": "1/10", "tau_w": "0"}
    (step,) = st["steps"]
    v = {k: F(x) for k, x in step["velocity"].items()}
    assert step["waits_for"] == "P1" and v["dz"] + v["dtheta"] / 2 == 0
    assert [s["contacts"] for s in cp["path"]["states"]] == [["P2"], ["P2", "P1"]]


def test_plan_not_verified_exit_1_with_reason(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    r = run("plan", "-o", out, rim_at(tmp_path, "15.5"))
    assert r.exit_code == 1, r.output
    assert "NOT VERIFIED" in r.stdout
    assert "the landing on P1 can leave its extent" in r.stdout
    assert json.loads(out.read_text())["ok"] is False


def test_plan_3d_tolerances(tmp_path: Path) -> None:
    r = run("plan", BOX)
    assert r.exit_code == 0, r.output
    wide = tmp_path / "wide.toml"
    wide.write_text(BOX.read_text().replace("bound = 0.02", "bound = 0.05"))
    r = run("plan", "--json", wide)
    assert r.exit_code == 1
    assert json.loads(r.stdout)["reasons"][0] == ("pnt[0] at rim step 0: undesired contact P5 "
                                                  "is possible")


def test_bad_input_exit_2_no_output(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    for args in (("plan", tmp_path / "missing.toml", "-o", out),
                 ("plan", EX / "box_peg_rim.toml", "-o", out),        # no [[pnt]]
                 ("certify", EX / "box_peg_rim.toml", "-o", out),
                 ("plan", RIM, "-o", tmp_path / "no" / "dir" / "r.json")):
        r = run(*args)
        assert r.exit_code == 2, (args, r.output)
        assert "Traceback" not in r.output and "error" in r.stderr
        assert not out.exists()
    r = run("certify", RIM)                                          # -o is required
    assert r.exit_code == 2


def test_certify_then_check_certificate(tmp_path: Path) -> None:
    cert = tmp_path / "c.json"
    r = run("certify", BOX, "-o", cert)
    assert r.exit_code == 0, r.output
    assert "VERIFIED: 2 PNT(s)" in r.stdout and "wrench-halfspaces" in r.stdout
    r = run("check-certificate", cert)
    assert r.exit_code == 0, r.output
    # 12 proof items, 12 step claims (per PNT: approach, start, 4 extent rows) and the geometry
    # item their rows are rebuilt from
    assert "valid certificate (25 items)" in r.stdout
    assert "item 0 (geometry, geometry, blocks): ok" in r.stdout
    # change one Farkas multiplier: rejected, and the message names the item
    obj = json.loads(cert.read_text())
    k, it = next((k, it) for k, it in enumerate(obj["items"])
                 if it["id"] == "pnt0/rim/step0/P5")
    j = next(j for j, y in enumerate(it["farkas"]["ub"]) if F(y) != 0)
    it["farkas"]["ub"][j] = str(F(it["farkas"]["ub"][j]) * 2)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(obj))
    r = run("check-certificate", bad)
    assert r.exit_code == 1
    assert f"item {k} (pnt0/rim/step0/P5) fails" in r.stderr


def test_certify_failing_plan_exit_1_writes_nothing(tmp_path: Path) -> None:
    cert = tmp_path / "c.json"
    r = run("certify", rim_at(tmp_path, "15.5"), "-o", cert)
    assert r.exit_code == 1, r.output
    assert "no certificate written" in r.stderr
    assert not cert.exists()


def test_library_checker_knows_every_builtin_item_kind(tmp_path: Path) -> None:
    """A third party calling ``fmkernel.certificate.check_certificate`` in a fresh process,
    without importing the pipeline, still checks the wrench items and the step claims."""
    import subprocess
    import sys

    cert = tmp_path / "c.json"
    assert run("certify", BOX, "-o", cert).exit_code == 0
    code = ("import json, sys; from fmkernel.certificate import check_certificate;"
            "r = check_certificate(json.load(open(sys.argv[1])));"
            "print(sorted({i.kind for i in r.items}), all(i.ok for i in r.items))")
    out = subprocess.run([sys.executable, "-c", code, str(cert)], capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "['geometry', 'lp-feasibility', 'step-claim', 'wrench-halfspaces'] True"


def test_check_certificate_rejects_a_changed_geometry_number(tmp_path: Path) -> None:
    """A number of a contact block (an extent row of P5), changed in the written file, makes
    the rebuilt rows of the items using P5 disagree: exit 1, the message names the items."""
    cert = tmp_path / "c.json"
    assert run("certify", BOX, "-o", cert).exit_code == 0
    obj = json.loads(cert.read_text())
    block = obj["items"][0]["blocks"]["rim/contact/P5"]
    block["b_ub"][0] = str(F(block["b_ub"][0]) + 1)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(obj))
    r = run("check-certificate", bad)
    assert r.exit_code == 1, r.output
    assert "item 7 (pnt0/rim/step0/P5)" in r.stderr and "item 10 (pnt1/rim/step0/P5)" in r.stderr
    assert "derivation: b_ub" in r.stderr
    assert "rim/contact/P5 ub[0]" in r.stderr
