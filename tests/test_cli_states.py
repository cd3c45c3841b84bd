"""``fmkernel states`` and ``fmkernel lattice`` (CLI): outputs, certificates, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from fmkernel.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SLOT = str(EXAMPLES / "planar_peg_slot.toml")
BOX = str(EXAMPLES / "box_peg_rim.toml")


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, list(args))
    return r.exit_code, r.stdout, r.stderr


def _json(text: str) -> dict:
    """The JSON document of stdout (HiGHS may print its banner once per process first)."""
    return json.loads(text[text.index("{"):])


def test_states_human_lists_states_dimensions_witness_adjacency() -> None:
    code, out, _ = run("states", SLOT, "--critical-point", "rim")
    assert code == 0
    # hand (planar rim): P1 = peg corner on the rim, P2 = rim corner under the peg; gaps
    # dz + θ and dz + θ/2: all four subsets are contact states, dims 4, 3, 3, 2
    assert "critical point rim: 2 contacts, 1 LEGAL cells, 4 valid sets, 4 contact states" in out
    assert "s3 {P1, P2}: contact state, dim 2, cell L1, adjacent s1 s2" in out
    assert "s0 {}: contact state, dim 4" in out


def test_states_json_every_critical_point() -> None:
    code, out, _ = run("states", SLOT, "--json")
    assert code == 0
    rep = _json(out)
    assert [cp["critical_point"] for cp in rep["critical_points"]] == ["rim", "inside"]
    inside = rep["critical_points"][1]
    states = [s for s in inside["states"] if s["valid"]]
    assert len(states) == 9
    s = next(s for s in states if s["contacts"] == ["P1", "P3"])
    assert s["exact"] and s["dimension"] == 2 and s["rank_dimension"] == 2
    assert set(s["witness"]) == {"dx", "dz", "dtheta", "tau_w"}
    assert s["witness_cell"] == "L1"
    # neighbourhood at the rim, by hand: the tightest extent rows (-0.5 dx - 0.5 tau <= 0.245,
    # the corners' distances to the rim edges' ends) keep slack 0.245 - 0.5*0.005 = 0.2425
    # up to |dx| = 0.2425/0.5 = 0.485; half of it, rounded down to 1/2/5*10^k: 0.2
    legal = rep["critical_points"][0]["legal"]
    assert legal["neighbourhood"] == {"translation": 0.2, "rotation": 0.2, "arm": 1.0}
    assert legal["cells"] == 1 and [g["axes"] for g in legal["groups"]] == [[["P1"]], [["P2"]]]
    assert all(g["idle"] == [] for g in legal["groups"])


def test_states_certify_slot_invalid_sets_have_farkas_items(tmp_path: Path) -> None:
    """Inside the slot {P1, P2} (both corners on both walls) is invalid: its certificate item
    is a Farkas vector, checked like the rest."""
    cert = tmp_path / "slot.cert.json"
    code, _, err = run("states", SLOT, "--certify", "-o", str(cert))
    assert code == 0, err
    ids = [it["id"] for it in json.loads(cert.read_text())["items"]]
    assert "inside: {P1,P2} in L1: invalid" in ids
    code, out, err = run("check-certificate", str(cert))
    assert code == 0, err
    assert "valid certificate" in out


def test_states_certify_writes_a_certificate_that_checks(tmp_path: Path) -> None:
    cert = tmp_path / "box.cert.json"
    code, out, err = run("states", BOX, "--certify", "-o", str(cert))
    assert code == 0, err
    doc = json.loads(cert.read_text())
    ids = [it["id"] for it in doc["items"]]
    # 32 valid sets: a validity (or exactness) witness each; 20 "not exactly" Farkas proofs
    assert any(i.startswith("rim: {P4,P5} in L1: exact") for i in ids)
    assert sum(i.endswith(": not-exact") for i in ids) == 20
    code, out, err = run("check-certificate", str(cert))
    assert code == 0, err
    assert "valid certificate" in out


def test_states_radius_option() -> None:
    """--radius replaces the automatic neighbourhood (0.2 at the slot rim); the rim states do
    not depend on it (they all occur arbitrarily close to the critical point)."""
    code, out, _ = run("states", SLOT, "--critical-point", "rim", "--radius", "0.05", "--json")
    assert code == 0
    cp = _json(out)["critical_points"][0]
    assert cp["legal"]["neighbourhood"]["translation"] == 0.05
    assert len([s for s in cp["states"] if s["exact"]]) == 4
    assert all(abs(float(v)) <= 0.05 + 1e-12 for s in cp["states"] for v in s["witness"].values()
               if v is not None)


def test_lattice_dot_and_svg(tmp_path: Path) -> None:
    dot = tmp_path / "rim.dot"
    code, _, _ = run("lattice", SLOT, "-o", str(dot), "--critical-point", "rim")
    assert code == 0
    text = dot.read_text()
    assert text.startswith("digraph")
    assert '"{P1, P2}\\ndim 2"' in text and '"∅\\ndim 4"' in text
    assert "dim 2" in text
    if shutil.which("dot") is None:
        pytest.fail("graphviz 'dot' is not installed (Makefile APT_PACKAGES installs it)")
    svg = tmp_path / "rim.svg"
    code, _, err = run("lattice", SLOT, "-o", str(svg), "--critical-point", "rim")
    assert code == 0, err
    assert "<svg" in svg.read_text()


@pytest.mark.parametrize(("args", "needle"), [
    (("states", SLOT, "--exact", "--certify"), "exclude each other"),
    (("states", SLOT, "-o", "x.json"), "only --certify produces"),
    (("states", SLOT, "--critical-point", "nope"), "no critical point 'nope'"),
    (("lattice", SLOT, "-o", "x.dot"), "choose one with --critical-point"),
    (("lattice", SLOT, "-o", "x.txt", "--critical-point", "rim"), "unknown output type"),
    (("states", "/no/such/plan.toml"), "plan"),
    (("states", SLOT, "--radius", "-1"), "--radius must be a positive number"),
    (("lattice", SLOT, "--critical-point", "rim", "-o", "x.dot", "--radius", "inf"),
     "--radius must be a positive number"),
    (("states", SLOT, "--certify", "-o", "nodir/x.json"), "does not exist"),
    (("lattice", SLOT, "--critical-point", "rim", "-o", "nodir/x.dot"), "does not exist"),
])
def test_bad_input_exit_2_one_line_nothing_written(tmp_path: Path, args, needle) -> None:
    args = tuple(str(tmp_path / a) if a in ("x.json", "x.dot", "x.txt", "nodir/x.json",
                                            "nodir/x.dot") else a for a in args)
    code, _, err = run(*args)
    assert code == 2
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
