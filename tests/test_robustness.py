"""Robustness of every command (issue 7, deliverable 6).

Malformed input, broken meshes, extreme values and truncated certificates are fed to every
``fmkernel`` command.  Whatever the input, a command either succeeds (exit 0, or the documented
1 for a plan/certificate that fails) or says what is wrong on ONE line of stderr and exits 2 --
never a traceback, never a partial or stray output file (the directory is listed afterwards).

The harness is table-driven: :data:`COMMANDS` has one line per command invocation, naming the
kind of file it reads (``"plan"``, ``"lp"``, ``"certificate"``, ``"wrench"``).  A newly landed
command is covered by adding one line there (its argv with ``{in}`` for the input file and
``{out}`` for an output file); until then, :func:`test_every_command_survives_generic_bad_files`
already feeds garbage to every command found in the click tree that takes a file argument.

Corpora (each file is one case): ``tests/corpus/bad_json`` (fed to every JSON reader),
``bad_certificates`` (``fails_*`` are well-formed certificates with a false claim: exit 1; all
others exit 2), ``bad_meshes`` (the moving part of a plan loaded from that file),
``bad_wrench``, and ``bad_plans`` (owned by the plan-format tests, used here through the CLI).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import click
import pytest
from click.testing import CliRunner, Result
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fmkernel.cli import main
from fmkernel.errors import InputError
from fmkernel.numbers import MAX_DECIMAL_EXPONENT, load_json_exact, parse_exact, parse_float

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "corpus"
EXAMPLES = ROOT / "examples"


# ------------------------------------------------------------------------------------------
# The command table: one line per command (invocation).  A new command is one more line.
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Cmd:
    """One command invocation: argv with ``{in}`` (input file) and ``{out}`` (output file)."""

    argv: tuple[str, ...]
    kind: str                                   # "plan" | "lp" | "certificate" | "wrench"
    ok: frozenset[int] = frozenset({0})         # exit codes a well-formed input may give
    out: str | None = None                      # file name that {out} stands for
    fuzz: bool = True                           # also in the (many-example) property tests
    seed: str | None = None                     # a valid input in examples/ (else the kind's)

    @property
    def name(self) -> str:
        return " ".join(a for a in self.argv if a not in ("{in}", "{out}"))


COMMANDS: list[Cmd] = [
    Cmd(("polytope", "check", "{in}"), "lp"),
    Cmd(("polytope", "check", "--certify", "--json", "-o", "{out}", "{in}"), "lp",
        out="cert.json"),
    Cmd(("polytope", "check", "--backend", "cdd-gmp", "{in}"), "lp"),
    Cmd(("check-certificate", "{in}"), "certificate", ok=frozenset({0, 1})),
    Cmd(("check-certificate", "--json", "{in}"), "certificate", ok=frozenset({0, 1})),
    Cmd(("wrench", "{in}"), "wrench"),
    Cmd(("wrench", "--exact", "--json", "--plot", "{out}", "{in}"), "wrench", out="jam.png"),
    Cmd(("contacts", "{in}"), "plan"),
    Cmd(("contacts", "--exact", "--json", "{in}"), "plan"),
    Cmd(("states", "{in}"), "plan", fuzz=False),
    Cmd(("states", "--certify", "--json", "-o", "{out}", "{in}"), "plan", out="cert.json",
        fuzz=False),
    Cmd(("lattice", "-o", "{out}", "{in}"), "plan", out="lattice.dot", fuzz=False),
    Cmd(("verify", "{in}"), "plan", ok=frozenset({0, 1}), fuzz=False,
        seed="box_peg_rim_verify.toml"),
    Cmd(("verify", "--certify", "--certificate", "{out}", "{in}"), "plan", ok=frozenset({0, 1}),
        out="cert.json", fuzz=False, seed="box_peg_rim_verify.toml"),
    Cmd(("plan", "--json", "-o", "{out}", "{in}"), "plan", ok=frozenset({0, 1}), out="r.json",
        fuzz=False, seed="box_peg_rim_verify.toml"),
    Cmd(("certify", "{in}", "-o", "{out}"), "plan", ok=frozenset({0, 1}), out="cert.json",
        fuzz=False, seed="box_peg_rim_verify.toml"),
]

#: Commands that read no file (checked separately).
NO_FILE_COMMANDS = {"plugins"}

#: Known bugs in files this test does not own, as (command name, case) -> reason.  Each is an
#: xfail(strict=True): when the bug is fixed the test says so and the entry must go.
KNOWN_BUGS: dict[tuple[str, str], str] = {}


def by_kind(kind: str) -> list[Cmd]:
    return [c for c in COMMANDS if c.kind == kind]


# ------------------------------------------------------------------------------------------
# Valid seed inputs (mutated by the property tests)
# ------------------------------------------------------------------------------------------

#: A feasible triangle (x + y <= 1, x >= 0, y >= 0) and an infeasible pair (x <= -1/3, x >= 1/3).
LP_SEED = json.dumps([
    {"variables": ["x", "y"], "A_ub": [[1, 1], [-1, 0], [0, -1]], "b_ub": [1, 0, 0]},
    {"variables": ["x"], "A_ub": [[1], [-1]], "b_ub": ["-1/3", "-1/3"]},
], indent=1) + "\n"

WRENCH_SEED = (EXAMPLES / "wrench" / "peg_two_point.json").read_text(encoding="utf-8")
PLAN_SEED = (EXAMPLES / "box_peg_rim.toml").read_text(encoding="utf-8")

_RUNNER = CliRunner()


def _certificate_seed() -> str:
    with tempfile.TemporaryDirectory() as d:
        src, cert = Path(d, "lp.json"), Path(d, "cert.json")
        src.write_text(LP_SEED, encoding="utf-8")
        r = _RUNNER.invoke(main, ["polytope", "check", "--certify", "-o", str(cert), str(src)])
        assert r.exit_code == 0, r.output
        return cert.read_text(encoding="utf-8")


CERT_SEED = _certificate_seed()
SEEDS = {"lp": LP_SEED, "certificate": CERT_SEED, "wrench": WRENCH_SEED, "plan": PLAN_SEED}
SUFFIX = {"lp": ".json", "certificate": ".json", "wrench": ".json", "plan": ".toml"}


# ------------------------------------------------------------------------------------------
# Running a command and checking the invariants
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    result: Result
    files_before: frozenset[str]
    files_after: frozenset[str]
    out: Path | None


def run_in_dir(cmd: Cmd, data: bytes | str, suffix: str, directory: Path) -> Run:
    """Write ``data`` as the input file in ``directory`` and run ``cmd`` on it there."""
    inp = directory / f"input{suffix}"
    if isinstance(data, bytes):
        inp.write_bytes(data)
    else:
        inp.write_text(data, encoding="utf-8")
    return run_on(cmd, inp, directory)


def run_on(cmd: Cmd, inp: Path, directory: Path) -> Run:
    out = directory / cmd.out if cmd.out else None
    argv = [str(inp) if a == "{in}" else str(out) if a == "{out}" else a for a in cmd.argv]
    before = frozenset(os.listdir(directory))
    result = _RUNNER.invoke(main, argv, catch_exceptions=True)
    after = frozenset(os.listdir(directory))
    return Run(result, before, after, out)


def check_invariants(cmd: Cmd, run: Run, *, expect: set[int] | None = None) -> None:
    """Exit 0/documented or 2 with one clean line; no traceback; no partial output file."""
    r = run.result
    label = f"fmkernel {' '.join(cmd.argv)}"
    exc = r.exception
    assert exc is None or isinstance(exc, SystemExit), (
        f"{label}: uncaught {type(exc).__name__}: {exc}\nstderr: {r.stderr}")
    allowed = set(cmd.ok) | {2} if expect is None else expect
    assert r.exit_code in allowed, f"{label}: exit {r.exit_code}\n{r.output}"
    assert "Traceback" not in r.output, f"{label}: traceback\n{r.output}"
    stray = {f for f in run.files_after - run.files_before if f.endswith(".tmp")}
    assert not stray, f"{label}: stray temporary files {stray}"
    if r.exit_code == 2:
        err = r.stderr.strip().splitlines()
        # Our own errors are one line "fmkernel: error: ..."; click's usage errors end with
        # one "Error: ..." line after the usage synopsis.
        assert err, f"{label}: exit 2 without a message"
        if err[0].startswith("fmkernel: error:"):
            assert len(err) == 1, f"{label}: message is not one line:\n{r.stderr}"
        else:
            assert err[-1].startswith("Error: "), f"{label}: unclear message:\n{r.stderr}"
        assert r.stdout == "", f"{label}: partial output on stdout:\n{r.stdout}"
        new = run.files_after - run.files_before
        assert not new, f"{label}: failed but left files {new}"
    elif run.out is not None and run.out.exists():
        # A complete output file: a JSON output must parse.
        if run.out.suffix == ".json":
            json.loads(run.out.read_text(encoding="utf-8"))
        else:
            assert run.out.stat().st_size > 0


def _params(cmds: list[Cmd], cases: list[str]) -> Iterator[object]:
    for c in cmds:
        for case in cases:
            reason = KNOWN_BUGS.get((c.name, case))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            yield pytest.param(c, case, id=f"{c.name}:{case}", marks=marks)


def _corpus(folder: str, pattern: str = "*") -> list[str]:
    return sorted(f"{folder}/{p.name}" for p in (CORPUS / folder).glob(pattern) if p.is_file())


# ------------------------------------------------------------------------------------------
# Corpus-driven tests
# ------------------------------------------------------------------------------------------

JSON_READERS = [c for c in COMMANDS if c.kind in ("lp", "certificate", "wrench")]


@pytest.mark.parametrize(("cmd", "case"), list(_params(JSON_READERS,
                                                          _corpus("bad_json"))))
def test_bad_json_to_every_json_reader(cmd: Cmd, case: str, tmp_path: Path) -> None:
    data = (CORPUS / case).read_bytes()
    run = run_in_dir(cmd, data, ".json", tmp_path)
    check_invariants(cmd, run, expect={2})
    assert run.result.stderr.startswith("fmkernel: error: ")
    assert "input.json" in run.result.stderr         # the message names the file


@pytest.mark.parametrize(("cmd", "case"), list(_params(by_kind("certificate"),
                                                          _corpus("bad_certificates"))))
def test_bad_certificates(cmd: Cmd, case: str, tmp_path: Path) -> None:
    run = run_in_dir(cmd, (CORPUS / case).read_bytes(), ".json", tmp_path)
    expected = 1 if Path(case).name.startswith("fails_") else 2
    check_invariants(cmd, run, expect={expected})
    err = run.result.stderr.strip().splitlines()
    assert len(err) == 1, run.result.stderr
    if expected == 1:
        assert "item" in err[0] and "fails" in err[0]   # names the item that failed


@pytest.mark.parametrize(("cmd", "case"), list(_params(by_kind("wrench"),
                                                          _corpus("bad_wrench"))))
def test_bad_wrench_files(cmd: Cmd, case: str, tmp_path: Path) -> None:
    suffix = Path(case).suffix
    run = run_in_dir(cmd, (CORPUS / case).read_bytes(), suffix, tmp_path)
    check_invariants(cmd, run, expect={2})
    assert run.result.stderr.startswith("fmkernel: error: ")


#: Expected words in the message for some broken meshes (the rest: any clean input error).
MESH_MESSAGES = {
    "not_closed.off": "not closed",
    "non_manifold.off": "not manifold",
    "zero_area.off": "zero-area",
    "all_degenerate.off": "zero-area",
    "inverted.off": "inside out",
    "empty.stl": "no triangle mesh",
    "garbage.stl": "no triangle mesh",
    "index_out_of_range.off": "face index",
}

MESH_PLAN = """\
units = "mm"
reference_point = [0, 0, 0]

[parts.peg]
role = "moving"
file = "{mesh}"

[parts.block]
role = "stationary"
generator = "block_with_hole"
size = [40, 40, 20]
hole = [10, 10]

[trajectory]
poses = [{{translation = [3, 3, 15]}}, {{translation = [3, 3, 0]}}]

[[critical_points]]
id = "rim"
at = 1
"""


def _mesh_plan(tmp_path: Path, mesh: str) -> Path:
    shutil.copy(CORPUS / "bad_meshes" / mesh, tmp_path / mesh)
    plan = tmp_path / "plan.toml"
    plan.write_text(MESH_PLAN.format(mesh=mesh), encoding="utf-8")
    return plan


def test_mesh_plan_template_loads_with_a_closed_box(tmp_path: Path) -> None:
    """Control: with a closed 10 x 10 x 20 box the template works, so the failures below are
    the meshes' fault.  At the rim pose (3, 3) three base vertices lie on the rim face and two
    base edges cross the hole's rim edges (the example's own derivation): 3 + 2 contacts."""
    plan = _mesh_plan(tmp_path, "control_box.off")
    r = _RUNNER.invoke(main, ["contacts", "--json", str(plan)])
    assert r.exit_code == 0, r.output
    types = [c["type"] for c in json.loads(r.stdout)["critical_points"][0]["contacts"]]
    assert sorted(types) == ["edge_edge"] * 2 + ["vertex_face"] * 3


@pytest.mark.parametrize(
    ("cmd", "case"),
    list(_params(by_kind("plan"),
                 [c for c in _corpus("bad_meshes") if not c.endswith("control_box.off")])))
def test_bad_meshes(cmd: Cmd, case: str, tmp_path: Path) -> None:
    mesh = Path(case).name
    plan = _mesh_plan(tmp_path, mesh)
    run = run_on(cmd, plan, tmp_path)
    check_invariants(cmd, run, expect={2})
    err = run.result.stderr
    if cmd.seed:
        return      # needs sections the template lacks (verify: [[pnt]]), rejected first
    assert mesh in err, err                                    # names the mesh file
    if mesh in MESH_MESSAGES:
        assert MESH_MESSAGES[mesh] in err, err


def _bad_plan_cases() -> list[str]:
    return _corpus("bad_plans", "*.toml")


@pytest.mark.parametrize(("cmd", "case"), list(_params(by_kind("plan"),
                                                          _bad_plan_cases())))
def test_bad_plans_through_the_cli(cmd: Cmd, case: str, tmp_path: Path) -> None:
    """The plan-format corpus, through every command that reads a plan (exit 2, one line,
    and the ``expect-message`` its header promises)."""
    src = CORPUS / case
    for f in (CORPUS / "bad_plans").iterdir():       # meshes referenced by relative path
        if f.suffix != ".toml":
            shutil.copy(f, tmp_path / f.name)
    plan = tmp_path / src.name
    shutil.copy(src, plan)
    run = run_on(cmd, plan, tmp_path)
    check_invariants(cmd, run, expect={2})
    text = src.read_text(encoding="utf-8")
    m = re.search(r"^# expect-message: (.+)$", text, re.MULTILINE)
    if m and not cmd.seed:          # (verify first asks for the [[pnt]] these plans lack)
        assert m.group(1).strip() in run.result.stderr, run.result.stderr


#: Plans with one value replaced (the known-bug cases are named in KNOWN_BUGS).
PLAN_EDITS: dict[str, tuple[str, str]] = {
    "dc_billion_exponent": ("dc = 0.05", "dc = 1e999999999"),
    "dc_beyond_decimal": ("dc = 0.05", "dc = 1e99999999999999999999"),
    "bound_1e400": ("bound = 0.02", "bound = 1e400"),
    "deep_nesting": ('title = "box peg at the rim of a square hole"',
                     "title = " + "[" * 3000 + "]" * 3000),
    "translation_huge": ("{translation = [3, 3, 0]}", "{translation = [3, 3, 1e300]}"),
    "truncated": ("[[tolerances]]\nname = \"tau_y\"", "[[tolerances]]\nname = \"tau_y"),
}


@pytest.mark.parametrize(("cmd", "case"), list(_params(by_kind("plan"),
                                                          [f"plan:{k}" for k in PLAN_EDITS])))
def test_plan_extreme_values(cmd: Cmd, case: str, tmp_path: Path) -> None:
    old, new = PLAN_EDITS[case.removeprefix("plan:")]
    assert old in PLAN_SEED
    t0 = time.perf_counter()
    run = run_in_dir(cmd, PLAN_SEED.replace(old, new, 1), ".toml", tmp_path)
    check_invariants(cmd, run)
    assert time.perf_counter() - t0 < 20.0


# ------------------------------------------------------------------------------------------
# Extreme but legal values: the answer must be the one derived by hand
# ------------------------------------------------------------------------------------------


def _contact_types(plan_text: str, tmp_path: Path, *extra: str) -> list[str]:
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text, encoding="utf-8")
    r = _RUNNER.invoke(main, ["contacts", "--json", *extra, str(plan)])
    assert r.exit_code == 0, r.output
    return sorted(c["type"] for c in json.loads(r.stdout)["critical_points"][0]["contacts"])


RIM_CONTACTS = ["edge_edge"] * 2 + ["vertex_face"] * 3   # 3 base vertices on the rim, 2 edges


@pytest.mark.parametrize("exact", [False, True])
def test_tiny_clearance_keeps_the_rim_contacts(exact: bool, tmp_path: Path) -> None:
    """Contacts are enumerated on the clearance-free parts: dc = 1e-12 changes nothing."""
    text = PLAN_SEED.replace("dc = 0.05", "dc = 1e-12")
    assert _contact_types(text, tmp_path, *(["--exact"] if exact else [])) == RIM_CONTACTS


def test_1e6_sizes_keep_the_rim_contacts(tmp_path: Path) -> None:
    """Scaling every length by 1e6 (sizes, poses, clearances) scales the geometry only."""
    text = PLAN_SEED
    for old, new in [("size = [10, 10, 20]", "size = [1e7, 1e7, 2e7]"),
                     ("center = [0, 0, 10]", "center = [0, 0, 1e7]"),
                     ("size = [40, 40, 20]", "size = [4e7, 4e7, 2e7]"),
                     ("hole = [10, 10]", "hole = [1e7, 1e7]"),
                     ("[3, 3, 15]", "[3e6, 3e6, 15e6]"), ("[3, 3, 0]", "[3e6, 3e6, 0]"),
                     ("[0, 0, -15]", "[0, 0, -15e6]"), ("dc = 0.05", "dc = 5e4")]:
        assert old in text
        text = text.replace(old, new)
    assert _contact_types(text, tmp_path) == RIM_CONTACTS


@pytest.mark.parametrize("rotation", ["{axis = [0, 0, 1], angle_deg = 90}",
                                      "{axis = [0, 0, 1], angle_deg = -270}",
                                      "{matrix = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}"])
def test_90_degree_rotation_of_the_square_peg(rotation: str, tmp_path: Path) -> None:
    """A 10 x 10 peg turned by 90° about z is the same square: the same 5 rim contacts."""
    old = "{translation = [3, 3, 0]},"
    new = f"{{translation = [3, 3, 0], rotation = {rotation}}},"
    assert old in PLAN_SEED
    assert _contact_types(PLAN_SEED.replace(old, new), tmp_path) == RIM_CONTACTS


# ------------------------------------------------------------------------------------------
# Property tests (hypothesis): truncations, byte damage, extreme numbers
# ------------------------------------------------------------------------------------------

FAST = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

EXTREMES = ["1e-12", "1e6", "-0", "0", "1e400", "-1e400", "1e-400", "1e999999999",
            "1e99999999999999999999", "1e308", "-1e-999999999", "\"1/0\"", "\"nan\"", "true",
            "null", "[]", "{}", "\"\"", "123456789012345678901234567890"]
_NUMBER = re.compile(r"(?<![\w.\"/])-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?(?![\w.\"/])")


def _property_cmds() -> list[Cmd]:
    # The exact-mode plot variant is slow (matplotlib); its float sibling covers the reader.
    # Commands with fuzz=False (a whole lattice per run) read plans with the same loader as
    # contacts, which is fuzzed; they get the corpora and the generic bad files.
    return [c for c in COMMANDS if c.out != "jam.png" and c.fuzz]


@pytest.mark.parametrize("cmd", _property_cmds(), ids=lambda c: c.name)
@FAST
@given(data=st.data())
def test_truncated_inputs(cmd: Cmd, data: st.DataObject) -> None:
    """Every proper prefix of a valid input: a clean error, never a traceback."""
    seed = SEEDS[cmd.kind].encode()
    cut = data.draw(st.integers(0, len(seed.rstrip()) - 1), label="cut")
    with tempfile.TemporaryDirectory() as d:
        run = run_in_dir(cmd, seed[:cut], SUFFIX[cmd.kind], Path(d))
    # A JSON prefix is never valid JSON; a TOML prefix may be a smaller valid plan.
    check_invariants(cmd, run, expect={2} if cmd.kind != "plan" else None)


@pytest.mark.parametrize("cmd", [c for c in _property_cmds() if c.kind != "plan"],
                         ids=lambda c: c.name)
@FAST
@given(data=st.data())
def test_extreme_numbers(cmd: Cmd, data: st.DataObject) -> None:
    """One number of a valid input replaced by an extreme value (1e-12 ... 1e999999999)."""
    _extreme_number_case(cmd, data)


@pytest.mark.parametrize("cmd", [c for c in _property_cmds() if c.kind == "plan"],
                         ids=lambda c: c.name)
@settings(FAST, max_examples=20)
@given(data=st.data())
def test_extreme_numbers_in_plans(cmd: Cmd, data: st.DataObject) -> None:
    """The same for plans (fewer examples: each runs contact enumeration)."""
    _extreme_number_case(cmd, data)


def _extreme_number_case(cmd: Cmd, data: st.DataObject) -> None:
    seed = SEEDS[cmd.kind]
    spots = list(_NUMBER.finditer(seed))
    m = data.draw(st.sampled_from(spots), label="number")
    value = data.draw(st.sampled_from(EXTREMES), label="value")
    if cmd.kind == "plan" and value == "null":
        value = "{}"                                  # TOML has no null
    text = seed[:m.start()] + value + seed[m.end():]
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run = run_in_dir(cmd, text, SUFFIX[cmd.kind], Path(d))
        elapsed = time.perf_counter() - t0
        check_invariants(cmd, run)
    assert elapsed < 20.0, f"{cmd.name}: {elapsed:.1f} s on {value}"


@pytest.mark.parametrize("cmd", [c for c in _property_cmds() if c.kind != "plan"],
                         ids=lambda c: c.name)
@FAST
@given(data=st.data())
def test_damaged_bytes(cmd: Cmd, data: st.DataObject) -> None:
    """A few bytes of a valid input overwritten with arbitrary bytes."""
    seed = bytearray(SEEDS[cmd.kind].encode())
    for _ in range(data.draw(st.integers(1, 4), label="n")):
        i = data.draw(st.integers(0, len(seed) - 1), label="at")
        seed[i] = data.draw(st.integers(0, 255), label="byte")
    with tempfile.TemporaryDirectory() as d:
        run = run_in_dir(cmd, bytes(seed), SUFFIX[cmd.kind], Path(d))
    check_invariants(cmd, run)


def test_wrench_near_float_max(tmp_path: Path) -> None:
    data = json.loads(WRENCH_SEED)
    data["origin"] = ["1e308", 0]
    cmd = by_kind("wrench")[0]
    run = run_in_dir(cmd, json.dumps(data), ".json", tmp_path)
    check_invariants(cmd, run)
    assert run.result.exit_code == 2
    assert "origin" in run.result.stderr, run.result.stderr


def test_wrench_exact_normal_beyond_float(tmp_path: Path) -> None:
    data = json.loads(WRENCH_SEED)
    data["contacts"][1]["normal"] = [1, "1e400"]
    cmd = Cmd(("wrench", "--exact", "{in}"), "wrench")
    run = run_in_dir(cmd, json.dumps(data), ".json", tmp_path)
    check_invariants(cmd, run, expect={2})
    assert "contacts[1].normal" in run.result.stderr


def test_plan_far_from_the_origin(tmp_path: Path) -> None:
    cmd = by_kind("plan")[0]
    text = PLAN_SEED.replace("center = [0, 0, 10]", "center = [0, 0, 1e15]")
    run = run_in_dir(cmd, text, ".toml", tmp_path)
    check_invariants(cmd, run, expect={2})
    assert "from the origin" in run.result.stderr, run.result.stderr


# ------------------------------------------------------------------------------------------
# Generic bad files to every command in the click tree (new commands are covered at once)
# ------------------------------------------------------------------------------------------


def _leaf_commands() -> list[tuple[list[str], click.Command]]:
    out: list[tuple[list[str], click.Command]] = []

    def walk(path: list[str], cmd: click.Command) -> None:
        if isinstance(cmd, click.Group):
            for name, sub in sorted(cmd.commands.items()):
                walk([*path, name], sub)
        else:
            out.append((path, cmd))

    walk([], main)
    return out


def _file_commands() -> list[tuple[list[str], click.Command]]:
    return [(p, c) for p, c in _leaf_commands()
            if any(isinstance(a, click.Argument) and isinstance(a.type, click.Path)
                   for a in c.params)]


GENERIC_CASES = {
    "empty": b"",
    "garbage": bytes(range(256)),
    "missing": None,
    "directory": "dir",
}


@pytest.mark.parametrize("case", sorted(GENERIC_CASES))
@pytest.mark.parametrize("path", [p for p, _ in _file_commands()], ids=" ".join)
def test_every_command_survives_generic_bad_files(path: list[str], case: str,
                                                  tmp_path: Path) -> None:
    data = GENERIC_CASES[case]
    target = tmp_path / "input.txt"
    if isinstance(data, bytes):
        target.write_bytes(data)
    elif data == "dir":
        target.mkdir()
    before = set(os.listdir(tmp_path))
    r = _RUNNER.invoke(main, [*path, str(target)])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert r.stderr.strip().splitlines()[-1].startswith(("fmkernel: error:", "Error: "))
    assert set(os.listdir(tmp_path)) == before


def test_the_table_names_only_real_commands() -> None:
    """Every COMMANDS line names a command that exists (so a rename cannot hide a gap)."""
    names = {" ".join(p) for p, _ in _leaf_commands()}
    for c in COMMANDS:
        words = [a for a in c.argv if not a.startswith("-") and "{" not in a]
        assert any(" ".join(words[:k]) in names for k in range(1, len(words) + 1)), c
    assert NO_FILE_COMMANDS <= names


@pytest.mark.parametrize("env", [None, "", "no_such_plugin"])
@pytest.mark.parametrize("as_json", [False, True])
def test_plugins_command(env: str | None, as_json: bool,
                         monkeypatch: pytest.MonkeyPatch) -> None:
    from fmkernel import registry

    if env is None:
        monkeypatch.delenv(registry.ENV_LOAD, raising=False)
    else:
        monkeypatch.setenv(registry.ENV_LOAD, env)
    monkeypatch.setattr(registry, "_REGISTRY", None)     # reloaded under this environment
    r = _RUNNER.invoke(main, ["plugins", *(["--json"] if as_json else [])])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert r.exit_code in (0, 2), r.output
    if as_json and r.exit_code == 0:
        assert isinstance(json.loads(r.stdout), list)


# ------------------------------------------------------------------------------------------
# Output files: a failure after the output was requested leaves nothing behind
# ------------------------------------------------------------------------------------------


def _output_params() -> Iterator[object]:
    for c in COMMANDS:
        if not c.out:
            continue
        for where in ("missing_directory", "is_a_directory"):
            reason = KNOWN_BUGS.get((c.name, f"output:{where}"))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            yield pytest.param(c, where, id=f"{c.name}:{where}", marks=marks)




@pytest.mark.parametrize(("cmd", "where"), list(_output_params()))
def test_output_path_problems(cmd: Cmd, where: str, tmp_path: Path) -> None:
    """Every output option: a missing directory or a directory as the file is a clean exit 2
    (found: ``wrench --plot nodir/x.png`` was a FileNotFoundError traceback)."""
    inp = tmp_path / f"input{SUFFIX[cmd.kind]}"
    seed = (EXAMPLES / cmd.seed).read_text(encoding="utf-8") if cmd.seed else SEEDS[cmd.kind]
    inp.write_text(seed, encoding="utf-8")
    out = tmp_path / "nodir" / cmd.out if where == "missing_directory" else tmp_path / "adir"
    if where == "is_a_directory":
        out.mkdir()
    before = set(os.listdir(tmp_path))
    argv = [str(inp) if a == "{in}" else str(out) if a == "{out}" else a for a in cmd.argv]
    r = _RUNNER.invoke(main, argv)
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert r.exit_code == 2, r.output
    assert r.stderr.strip().splitlines()[-1].startswith(("fmkernel: error:", "Error: "))
    assert r.stdout == ""
    assert set(os.listdir(tmp_path)) == before
    if where == "is_a_directory":
        assert os.listdir(out) == []


def test_certificate_not_written_for_bad_input(tmp_path: Path) -> None:
    cmd = COMMANDS[1]
    bad = LP_SEED.replace('"-1/3"', '"1/0"', 1)
    run = run_in_dir(cmd, bad, ".json", tmp_path)
    check_invariants(cmd, run, expect={2})
    assert sorted(run.files_after) == ["input.json"]


def test_certificate_written_whole_for_good_input(tmp_path: Path) -> None:
    cmd = COMMANDS[1]
    run = run_in_dir(cmd, LP_SEED, ".json", tmp_path)
    check_invariants(cmd, run, expect={0})
    assert sorted(run.files_after) == ["cert.json", "input.json"]
    r = _RUNNER.invoke(main, ["check-certificate", str(tmp_path / "cert.json")])
    assert r.exit_code == 0, r.output


def test_certificate_into_missing_directory(tmp_path: Path) -> None:
    src = tmp_path / "lp.json"
    src.write_text(LP_SEED, encoding="utf-8")
    r = _RUNNER.invoke(main, ["polytope", "check", "--certify", "-o",
                              str(tmp_path / "nope" / "cert.json"), str(src)])
    assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1, r.output
    assert sorted(os.listdir(tmp_path)) == ["lp.json"]


# ------------------------------------------------------------------------------------------
# The exponent limit of parse_exact (fmkernel/numbers.py)
# ------------------------------------------------------------------------------------------


def test_exponent_limit_is_an_input_error_and_fast() -> None:
    t0 = time.perf_counter()
    for s in ["1e999999999", "-1e999999999", "1e-999999999", "1E+1001", "1e99999999999999999999"]:
        with pytest.raises(InputError, match="exponent out of range"):
            parse_exact(s, field="x")
    assert time.perf_counter() - t0 < 1.0
    # At the limit the value is exact: 10**1000 and 10**-1000, written out independently.
    assert parse_exact(f"1e{MAX_DECIMAL_EXPONENT}") == Fraction(10**1000)
    assert parse_exact(f"1e-{MAX_DECIMAL_EXPONENT}") == Fraction(1, 10**1000)
    assert parse_exact("2.5e3") == 2500
    assert parse_exact("-0") == 0 and parse_exact("0e999999999") == 0
    with pytest.raises(InputError, match="too large for a float64"):
        parse_float("1e400")
    # JSON numbers arrive as Decimal: the same limit applies.
    (big,) = load_json_exact("[1e999999999]")
    with pytest.raises(InputError, match="exponent out of range"):
        parse_exact(big)
    with pytest.raises(ValueError, match="exponent out of range"):
        load_json_exact("[1e99999999999999999999]")


# ------------------------------------------------------------------------------------------
# A few real processes: the installed console script, stdout/stderr as a shell sees them
# ------------------------------------------------------------------------------------------

FMKERNEL = [str(Path(sys.executable).with_name("fmkernel"))]   # the installed console script


@pytest.mark.parametrize(("argv", "name"), [
    (["polytope", "check", "--certify", "-o", "{d}/cert.json", "{corpus}/bad_json/"
      "exponent_billion.json"], "exponent"),
    (["check-certificate", "{corpus}/bad_certificates/truncated_half.json"], "truncated"),
    (["contacts", "{d}/mesh_plan.toml"], "mesh"),
    (["wrench", "{corpus}/bad_wrench/mu_billion_exponent.json"], "wrench"),
])
def test_real_process(argv: list[str], name: str, tmp_path: Path) -> None:
    _mesh_plan(tmp_path, "non_manifold.off").rename(tmp_path / "mesh_plan.toml")
    before = set(os.listdir(tmp_path))
    args = [a.format(d=tmp_path, corpus=CORPUS) for a in argv]
    p = subprocess.run([*FMKERNEL, *args], capture_output=True, text=True, timeout=60,
                       check=False)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fmkernel: error: "), p.stderr
    assert p.stdout == ""
    assert set(os.listdir(tmp_path)) == before
