"""``fmkernel polytope check`` and ``fmkernel check-certificate`` (CliRunner and a real run)."""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction as Fr

import pytest
from click.testing import CliRunner

from fmkernel.cli import main
from fmkernel.hookspecs import hookimpl

PROBLEMS = [
    # the triangle x + y <= 1/2, x, y >= 0
    {"variables": ["x", "y"], "A_ub": [[1, 1]], "b_ub": ["1/2"], "bounds": [[0, None], [0, None]]},
    # x + y <= −1/3 with x >= 0, 0.1 <= y <= 2: infeasible
    {"variables": ["x", "y"], "A_ub": [[1, 1]], "b_ub": ["-1/3"], "bounds": [[0, None], [0.1, 2]]},
    # x − y = 0.1 and x fixed at 0.1 (the JSON number 0.1 must mean 1/10)
    {"variables": ["x", "y"], "A_eq": [[1, -1]], "b_eq": [0.1], "bounds": [[0.1, 0.1], None]},
]


def _write(tmp_path, obj, name="p.json"):
    f = tmp_path / name
    f.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return str(f)


def _run(*args):
    return CliRunner().invoke(main, list(args))


def _check_witness_by_hand(prob, w):
    x = [Fr(v) for v in w]
    for r, b in zip(prob.get("A_ub", []), prob.get("b_ub", []), strict=True):
        assert sum(Fr(str(a)) * v for a, v in zip(r, x, strict=True)) <= Fr(str(b))
    for r, b in zip(prob.get("A_eq", []), prob.get("b_eq", []), strict=True):
        assert sum(Fr(str(a)) * v for a, v in zip(r, x, strict=True)) == Fr(str(b))
    for v, bd in zip(x, prob.get("bounds") or [None] * len(x), strict=True):
        if bd is not None:
            assert bd[0] is None or v >= Fr(str(bd[0]))
            assert bd[1] is None or v <= Fr(str(bd[1]))


def test_certified_json_output(tmp_path):
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--certify", "--json")
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert [o["status"] for o in out] == ["feasible", "infeasible", "feasible"]
    for o in out:
        assert o["exact"] is True and o["certified"] is True
        assert o["backend"] == "certified(highs)"
    _check_witness_by_hand(PROBLEMS[0], out[0]["witness"])
    assert out[2]["witness"] == ["1/10", "0"]
    assert all(isinstance(v, str) for v in out[0]["witness"])
    fk = {k: [Fr(v) for v in vals] for k, vals in out[1]["farkas"].items()}
    # identity and sign by hand: y_ub (1, 1) − y_lower + y_upper = 0; value < 0
    assert fk["eq"] == [] and all(v >= 0 for v in fk["ub"] + fk["lower"] + fk["upper"])
    assert fk["upper"][0] == 0                       # x has no upper bound
    for j in range(2):
        assert fk["ub"][0] - fk["lower"][j] + fk["upper"][j] == 0
    value = fk["ub"][0] * Fr(-1, 3) - fk["lower"][1] * Fr(1, 10) + fk["upper"][1] * 2
    assert value < 0
    assert out[1]["witness"] is None


def test_float_json_output_and_single_object(tmp_path):
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS[0]), "--json")
    assert r.exit_code == 0, r.output
    o = json.loads(r.stdout)
    assert isinstance(o, dict)                       # one problem in, one object out
    assert o["status"] == "feasible" and o["exact"] is False and o["certified"] is False
    assert all(isinstance(v, float) for v in o["witness"])
    assert "farkas" not in o


def test_exact_backend_reads_decimals_exactly(tmp_path):
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--backend", "cdd-gmp", "--json")
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert [o["status"] for o in out] == ["feasible", "infeasible", "feasible"]
    assert out[2]["witness"] == ["1/10", "0"] and out[0]["exact"] is True


def test_human_output_one_line_per_problem(tmp_path):
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--certify")
    assert r.exit_code == 0, r.output
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("problem 0: feasible") and "infeasible" in lines[1]
    assert "x=1/10 y=0" in lines[2]


def test_certificate_written_and_checked(tmp_path):
    cert = tmp_path / "c.json"
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--certify", "-o", str(cert))
    assert r.exit_code == 0, r.output
    r = _run("check-certificate", str(cert))
    assert r.exit_code == 0, r.output
    assert "valid certificate (3 items)" in r.stdout
    r = _run("check-certificate", str(cert), "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["valid"] is True
    # tamper with the witness of problem 2: x = 1/10 → 1/5 violates its bound
    obj = json.loads(cert.read_text())
    obj["items"][2]["witness"][0] = "1/5"
    bad = _write(tmp_path, obj, "bad.json")
    r = _run("check-certificate", bad)
    assert r.exit_code == 1
    assert "item 2 (problem 2)" in r.stderr and "upper[0]" in r.stderr
    r = _run("check-certificate", bad, "--json")
    rep = json.loads(r.stdout)
    assert r.exit_code == 1 and rep["valid"] is False
    assert [i["ok"] for i in rep["items"]] == [True, True, False]


def test_certificate_from_exact_backend(tmp_path):
    cert = tmp_path / "c.json"
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--backend", "cdd-gmp",
             "-o", str(cert))
    assert r.exit_code == 0, r.output
    assert _run("check-certificate", str(cert)).exit_code == 0


def test_certificate_into_a_missing_directory(tmp_path):
    cert = tmp_path / "no" / "c.json"
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--certify", "-o", str(cert))
    assert r.exit_code == 2 and "does not exist" in r.stderr and r.stdout == ""


def test_certificate_onto_a_directory(tmp_path):
    """Checked before solving: the message names the directory, not an internal temp file."""
    out = tmp_path / "adir"
    out.mkdir()
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--certify", "-o", str(out))
    assert r.exit_code == 2 and "is a directory" in r.stderr and ".tmp" not in r.stderr
    assert list(out.iterdir()) == []


def test_certificate_needs_exact_mode(tmp_path):
    cert = tmp_path / "c.json"
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "-o", str(cert))
    assert r.exit_code == 2
    assert "--certify" in r.stderr and not cert.exists()


@pytest.mark.parametrize("text", ["{", "", '{"format": "x"}', "[]", '{"format": '
                                  '"fmkernel-certificate", "version": 1, "items": [{"kind": '
                                  '"lp-feasibility", "id": "a"}]}'])
def test_check_certificate_not_a_certificate(tmp_path, text):
    r = _run("check-certificate", _write(tmp_path, text))
    assert r.exit_code == 2
    assert r.stderr.startswith("fmkernel: error:") and "Traceback" not in r.output


def test_check_certificate_missing_file(tmp_path):
    r = _run("check-certificate", str(tmp_path / "none.json"))
    assert r.exit_code == 2 and "cannot read" in r.stderr


BAD_INPUTS = [
    ("{not json", None, "not valid JSON"),
    ('[{"variables": ["x"], "A_ub": [[1]], "b_ub": [NaN]}]', None, "not valid JSON"),
    ('[{"variables": ["x"], "A_ub": [[1]], "b_ub": [Infinity]}]', None, "not valid JSON"),
    ([PROBLEMS[0], {"variables": ["x", "y"], "A_ub": [[1, 1, 1]], "b_ub": [1]}],
     "problem 1", "A_ub[0]"),
    ([{"variables": ["x"], "A_ub": [[1]], "b_ub": ["nan"]}], "problem 0", "b_ub"),
    ([{"variables": ["x"], "A_ub": [["inf"]], "b_ub": [1]}], "problem 0", "A_ub"),
    ([{"variables": ["x"], "A_ub": [[1]], "b_ub": [1, 2]}], "problem 0", "b_ub"),
    ([{"A_ub": [[1]], "b_ub": [1]}], "problem 0", "variables"),
    ([{"variables": ["x"], "bounds": [[2, 1]]}], "problem 0", "bounds[0]"),
    ([{"variables": ["x"], "bounds": [[1]]}], "problem 0", "bounds[0]"),
    ([{"variables": ["x"], "A_ub": 3}], "problem 0", "A_ub"),
    ([{"variables": ["x"], "typo": 3}], "problem 0", "typo"),
    ([], None, "empty"),
    ([{"variables": ["x"], "A_ub": [[1]], "b_ub": [[]]}], "problem 0", "b_ub[0]"),
    ([{"variables": ["x"], "A_ub": [[{"a": 1}]], "b_ub": [1]}], "problem 0", "A_ub[0][0]"),
    ("7", "problem 0", "JSON object"),
]


@pytest.mark.parametrize("certify", [False, True])
@pytest.mark.parametrize(("data", "where", "what"), BAD_INPUTS)
def test_bad_input_exit_2_with_index_and_field(tmp_path, data, where, what, certify):
    args = ["polytope", "check", _write(tmp_path, data), "--json"]
    r = _run(*args, *(["--certify"] if certify else []))
    assert r.exit_code == 2, r.output
    assert r.stdout == ""                            # no half-written output
    assert r.stderr.startswith("fmkernel: error:") and r.stderr.count("\n") == 1
    assert what in r.stderr
    if where:
        assert where in r.stderr
    assert "Traceback" not in r.output and isinstance(r.exception, SystemExit)


def test_number_beyond_float64(tmp_path):
    f = _write(tmp_path, '[{"variables": ["x"], "A_ub": [[1]], "b_ub": [1e400], '
                         '"bounds": [["1e399", null]]}]')
    r = _run("polytope", "check", f)                 # float mode: not representable
    assert r.exit_code == 2 and "problem 0" in r.stderr and "b_ub" in r.stderr
    assert "float64" in r.stderr and "Traceback" not in r.output
    r = _run("polytope", "check", f, "--certify", "--json")   # exact mode: fine
    assert r.exit_code == 0, r.output
    (o,) = json.loads(r.stdout)
    assert o["status"] == "feasible" and o["certified"]
    assert 10**399 <= Fr(o["witness"][0]) <= 10**400


def test_unknown_backend(tmp_path):
    r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--backend", "nope")
    assert r.exit_code == 2 and "unknown LP backend 'nope'" in r.stderr
    assert "highs" in r.stderr                       # the fix lists the known ones


def test_missing_file(tmp_path):
    r = _run("polytope", "check", str(tmp_path / "none.json"))
    assert r.exit_code == 2 and "cannot read" in r.stderr


class _Ghost:
    name = "ghost"
    exact = False

    def available(self):
        return False, "ghostlib is not installed: pip install ghostlib"

    def solve(self, problem):  # pragma: no cover - never called
        raise AssertionError("an unavailable backend must not be called")


class _GhostPlugin:
    @hookimpl
    def fmkernel_register_lp_backends(self, register):
        register(_Ghost())


def test_backend_not_available(tmp_path, fresh_registry):
    fresh_registry.reset_registry(plugins=[_GhostPlugin()], load_entry_points=True)
    for extra in ([], ["--certify"]):
        r = _run("polytope", "check", _write(tmp_path, PROBLEMS), "--backend", "ghost", *extra)
        assert r.exit_code == 2
        assert "not available" in r.stderr and "pip install ghostlib" in r.stderr
        assert "Traceback" not in r.output


def test_real_process_stdout_is_clean_json(tmp_path, repo_root):
    exe = repo_root / ".venv" / "bin" / "fmkernel"
    f = _write(tmp_path, PROBLEMS)
    for extra in ([], ["--certify"]):
        proc = subprocess.run([str(exe), "polytope", "check", f, "--json", *extra],
                              capture_output=True, text=True, timeout=120, check=False)
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout)                # fails on any banner text
        assert [o["status"] for o in out] == ["feasible", "infeasible", "feasible"]
        assert "HiGHS" not in proc.stdout
    proc = subprocess.run([str(exe), "polytope", "check", _write(tmp_path, "{", "b.json")],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and proc.stdout == ""
