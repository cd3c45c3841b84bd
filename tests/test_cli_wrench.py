"""``fmkernel wrench``: the CLI contract, the plot, and bad input (exit 2, one line)."""

from __future__ import annotations

import json
from fractions import Fraction as Q
from pathlib import Path

import pytest
from click.testing import CliRunner

from fmkernel.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "wrench"
PEG = EXAMPLES / "peg_two_point.json"

PEG_DATA = {
    "mu": "1/2", "planar": True, "origin": [0, 0], "radius": 1,
    "contacts": [{"point": [1, 0], "normal": [-1, 0], "velocity": [0, -1]},
                 {"point": [-1, 2], "normal": [1, 0], "velocity": [0, -1]}],
    "wrenches": [[1, -1, 0], [0, "-1/2", 2], ["1/10", -1, "-1/5"]],
}


def run(*args):
    return CliRunner().invoke(main, ["wrench", *map(str, args)])


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_exact_json_matches_hand_derivation(tmp_path):
    res = run(write(tmp_path, "peg.json", json.dumps(PEG_DATA)), "--exact", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert list(out) == ["jamming", "maintenance", "classification"]
    # hand derivation in tests/test_wrench.py::test_two_point_planar_peg_hand_derived
    assert out["jamming"] == [{"normal": ["-24/29", "-32/29", "-16/29"], "offset": "0",
                               "sense": ">="}]
    assert out["maintenance"] == [
        {"normal": ["20/29", "0", "8/29"], "offset": "0", "sense": ">"},
        {"normal": ["4/5", "0", "8/5"], "offset": "0", "sense": ">"}]
    cl = out["classification"]
    # (1, −1, 0) = (5/4) u0 + (1/4) u1 + (1/8) s: check by hand:
    # F_x = 5/4 − 1/4 = 1, F_z = −5/8 − 1/8 − 1/4 = −1, M = −5/8 + 5/8 = 0.
    assert cl[0] == {"wrench": ["1", "-1", "0"], "result": "slides", "contacts_lost": [],
                     "f": ["5/4", "1/4"], "delta": "1/8", "unresolved": ["0", "0", "0"]}
    # (0, −1/2, 2) = u0 + u1 − (1/4) s
    assert cl[1]["result"] == "jams" and cl[1]["f"] == ["1", "1"] and cl[1]["delta"] == "-1/4"
    assert cl[2]["result"] == "breaks" and cl[2]["contacts_lost"] == [1]
    for item in cl:
        assert set(item) >= {"wrench", "result", "contacts_lost", "f", "delta"}


def test_float_json_close_to_exact_and_toml_equivalent(tmp_path):
    exact = json.loads(run(PEG, "--exact", "--json").stdout)
    flt = json.loads(run(PEG, "--json").stdout)
    assert flt["jamming"][0]["offset"] == "0" and flt["jamming"][0]["sense"] == ">="
    assert [h["sense"] for h in flt["maintenance"]] == [">", ">"]
    for a, b in zip(exact["jamming"][0]["normal"], flt["jamming"][0]["normal"], strict=True):
        assert float(b) == pytest.approx(float(Q(a)), rel=1e-12)
    assert [c["result"] for c in exact["classification"]] == \
        [c["result"] for c in flt["classification"]]
    toml = """mu = "1/2"
planar = true
origin = [0, 0]
radius = 1
wrenches = [[1, -1, 0], [0, "-1/2", 2], ["1/10", -1, "-1/5"], [-1, 1, 0]]
[[contacts]]
point = [1, 0]
normal = [-1.0, 0]
velocity = [0, -1]
[[contacts]]
point = [-1, 2]
normal = [1, 0]
velocity = [0, -1]
"""
    res = run(write(tmp_path, "peg.toml", toml), "--exact", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout) == exact


def test_examples_run_and_human_output():
    for f in sorted([*EXAMPLES.glob("*.json"), *EXAMPLES.glob("*.toml")]):
        for extra in ([], ["--exact"]):
            res = run(f, *extra)
            assert res.exit_code == 0, (f, res.output)
            assert "jamming avoidance" in res.stdout and "contact maintenance" in res.stdout
    res = run(EXAMPLES / "box_three_point.toml", "--exact")
    assert "12/5*F_x + 6/5*F_z >= 0" in res.stdout
    assert "slides" in res.stdout and "jams" in res.stdout and "breaks" in res.stdout


@pytest.mark.parametrize("suffix,magic", [(".png", b"\x89PNG"), (".svg", b"<?xml")])
def test_plot_written(tmp_path, suffix, magic):
    out = tmp_path / f"diagram{suffix}"
    res = run(PEG, "--plot", out)
    assert res.exit_code == 0, res.output
    data = out.read_bytes()
    assert data.startswith(magic) and len(data) > 10_000
    if suffix == ".svg":
        assert b"<svg" in data
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary left behind


def bad_cases():
    def mod(fn):
        d = json.loads(json.dumps(PEG_DATA))
        fn(d)
        return json.dumps(d)

    def set_(path, value):
        def f(d):
            obj = d
            for p in path[:-1]:
                obj = obj[p]
            obj[path[-1]] = value
        return f

    return [
        ("zero normal", mod(set_(["contacts", 0, "normal"], [0, 0])), "contacts[0].normal"),
        ("not tangent", mod(set_(["contacts", 1, "velocity"], [1, -1])),
         "contacts[1].velocity"),
        ("negative mu", mod(set_(["mu"], "-0.1")), "mu"),
        ("extra contains [V;W]", mod(set_(["extra_vectors"], [[0, -2, 0]])),
         "extra_vectors[0]"),
        ("NaN literal", json.dumps(PEG_DATA).replace('"1/2"', "NaN"), None),
        ("overflow", json.dumps(PEG_DATA).replace('"1/2"', "1e400"), "mu"),
        ("NaN string", mod(set_(["contacts", 0, "point", 0], "nan")), "contacts[0].point[0]"),
        ("short vector", mod(set_(["contacts", 0, "point"], [1])), "contacts[0].point"),
        ("long wrench", mod(set_(["wrenches", 0], [1, 2, 3, 4])), "wrenches[0]"),
        ("malformed", '{"mu": 1, "contacts": [', None),
        ("unknown key", mod(set_(["friction"], 1)), "friction"),
        ("missing contacts", mod(lambda d: d.pop("contacts")), "contacts"),
        ("three planar contacts", mod(lambda d: d["contacts"].append(d["contacts"][0])),
         "contacts"),
        ("planar not bool", mod(set_(["planar"], "yes")), "planar"),
        ("contact not object", mod(set_(["contacts", 0], [1, 2])), "contacts[0]"),
    ]


@pytest.mark.parametrize("name,text,field", bad_cases(), ids=[c[0] for c in bad_cases()])
def test_bad_input_exit_2_one_line(tmp_path, name, text, field):
    path = write(tmp_path, "state.json", text)
    res = run(path, "--json", "--plot", tmp_path / "out.png")
    assert res.exit_code == 2, (name, res.output)
    assert res.stdout == ""
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"fmkernel: error: {path}:")
    if field is not None:
        assert f"field {field}:" in err
    assert not (tmp_path / "out.png").exists()


def test_bad_toml_and_missing_file(tmp_path):
    res = run(write(tmp_path, "s.toml", "mu = \n"))
    assert res.exit_code == 2 and "malformed TOML" in res.stderr
    res = run(write(tmp_path, "n.toml", 'mu = nan\nplanar = true\n'
                    '[[contacts]]\npoint=[0,0]\nnormal=[0,1]\nvelocity=[1,0]\n'))
    assert res.exit_code == 2 and "field mu" in res.stderr
    res = run(tmp_path / "absent.json")
    assert res.exit_code == 2 and "cannot read" in res.stderr


def test_plot_refusals(tmp_path):
    out = tmp_path / "d.png"
    res = run(EXAMPLES / "box_three_point.toml", "--plot", out)
    assert res.exit_code == 2 and "planar 2-point" in res.stderr and not out.exists()
    d = dict(PEG_DATA)
    d.pop("radius")
    res = run(write(tmp_path, "p.json", json.dumps(d)), "--plot", out)
    assert res.exit_code == 2 and "field radius" in res.stderr and not out.exists()
    res = run(PEG, "--plot", tmp_path / "d.pdf")
    assert res.exit_code == 2 and ".png or .svg" in res.stderr
