"""The plan-file reference ``docs/plan-format.md`` lists every key the loader accepts, each in
the table of its own section, and no key the loader rejects (issue 7: "every plan-file field
appears in the reference").

The accepted keys are not read from the docs nor from a list kept next to them: each table of a
plan is **probed** through :func:`fmkernel.plan.loads_plan`.  A plan that is valid up to the
probed table gets one unknown key there; the loader rejects it with an ``InputError`` whose fix
lists the keys it allows at that place (``allowed: a, b, ...``).  So a key a colleague adds to a
loader table shows up here by itself.  A loader table the probes do not reach is caught by
:func:`test_every_key_table_of_the_loader_is_probed`: every ``_check_keys(..., _X_KEYS, ...)``
of ``fmkernel/plan.py`` must be one of the probed tables.  Generator parameters are checked
against :data:`fmkernel.generators.GENERATORS` (the table ``build_part`` checks them with).

On the docs side, a section is a ``## `` heading and a table is a block of ``|`` rows; the keys a
table documents are the code spans of its first column (``[parts.<name>]`` is ``parts``,
``[[pnt]]`` is ``pnt``, "`velocity_error_deg` / `velocity_error_rad`" two keys).  The virtual
constraints of ``[[pnt]]`` are documented as inline tables in a list (``{row = ..., d = ...}``):
their keys are the top-level keys of those inline tables.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from fmkernel import plan as plan_mod
from fmkernel.errors import InputError
from fmkernel.generators import GENERATORS
from fmkernel.plan import loads_plan

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "plan-format.md"

BOGUS = "qqqqqqqqqqqq"          # no close match to any key (difflib would suggest it instead)

# A plan valid in every table, with a slot ``@name@`` in each table to probe.  The moving part
# is a mesh part (its keys are checked; generator parts take every other key as a parameter),
# the uncertainty uses the direction-table form of the velocity error.
BASE = """\
title = "probe"
units = "mm"
planar = false
reference_point = [0, 0, 0]
@top@

[parts.peg]
role = "moving"
file = "peg.stl"
scale = 1
pose = {translation = [0, 0, 0]}
@part@

[parts.block]
role = "stationary"
generator = "block_with_hole"
size = [40, 40, 20]
hole = [10, 10]

[trajectory]
poses = [{translation = [3, 3, 15]}, {translation = [3, 3, 0]}]
@trajectory@

[[critical_points]]
id = "rim"
at = 1
@critical_point@

[[critical_points]]
id = "turned"
pose = {translation = [3, 3, 0], rotation = {axis = [0, 0, 1], angle_deg = 90 @rotation@} @pose@}

[[clearances]]
features = "block.walls"
dc = 0.05
@clearance@

[[tolerances]]
name = "tau_x"
bound = 0.02
displaces = [{feature = "block.wall_xp", offset = 1 @displaces@}]
@tolerance@

[[pnt]]
critical_point = "rim"
states = [["P1"], ["P1", "P2"]]
virtual = [[{row = {dx = 1}, d = 0 @virtual@}], [{contact = "P1", offset = 0}]]
@pnt@

[uncertainty]
pose_error = {dz = 0.01}
velocity_error = [{direction = {dx = 1}, angle_deg = 2 @velocity_error@}]
mu = 0.25
@uncertainty@
"""


@dataclass(frozen=True)
class Probe:
    """One loader table: its slot in :data:`BASE` and where the reference documents it."""

    slot: str
    section: str          # the ``## `` heading of plan-format.md, without backquotes
    table: str            # the first header cell of its table ("" = inline tables in a list)


PROBES = (
    Probe("top", "Top level", "key"),
    Probe("part", "[parts.<name>]", "key"),
    Probe("pose", "Poses", "pose key"),
    Probe("rotation", "Poses", "rotation key"),
    Probe("trajectory", "[trajectory]", "key"),
    Probe("critical_point", "Critical points", "key"),
    Probe("clearance", "[[clearances]]", "key"),
    Probe("tolerance", "[[tolerances]]", "key"),
    Probe("displaces", "[[tolerances]]", "displaces key"),
    Probe("pnt", "[[pnt]]", "key"),
    Probe("virtual", "[[pnt]]", ""),
    Probe("uncertainty", "[uncertainty]", "key"),
    Probe("velocity_error", "[uncertainty]", "velocity_error key"),
)


def _plan_text(slot: str | None) -> str:
    text = BASE
    for p in PROBES:
        inline = f"@{p.slot}@" in text and not re.search(rf"^@{p.slot}@$", text, re.M)
        fill = "" if p.slot != slot else (f", {BOGUS} = 1" if inline else f"{BOGUS} = 1")
        text = text.replace(f"@{p.slot}@", fill)
    return text


def accepted_keys(slot: str) -> tuple[str, ...]:
    """The keys the loader allows in the table of ``slot`` (from its unknown-key error)."""
    with pytest.raises(InputError) as info:
        loads_plan(_plan_text(slot), source="probe.toml")
    exc = info.value
    assert exc.field is not None and exc.field.endswith(BOGUS), \
        f"probe {slot}: the loader failed elsewhere: {exc}"
    assert exc.fix is not None and exc.fix.startswith("allowed: "), exc.fix
    return tuple(exc.fix.removeprefix("allowed: ").split(", "))


# ---------------------------------------------------------------------------------------------
# The reference, parsed
# ---------------------------------------------------------------------------------------------
def _sections() -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    name = ""
    for line in DOC.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            name = line[3:].strip().replace("`", "")
            out[name] = []
        elif name:
            out[name].append(line)
    return out


def _tables(lines: list[str]) -> list[list[list[str]]]:
    """The ``|`` tables of a section: rows of cells (header first, separator dropped)."""
    tables: list[list[list[str]]] = []
    current: list[list[str]] | None = None
    for line in lines:
        if line.startswith("|"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if current is None:
                current = []
                tables.append(current)
            if not all(re.fullmatch(r":?-+:?", c) for c in cells):
                current.append(cells)
        else:
            current = None
    return tables


def _key_of(code: str) -> str:
    """``[parts.<name>]`` → ``parts``, ``[[pnt]]`` → ``pnt``, ``key`` → ``key``."""
    return re.sub(r"\.<\w+>", "", code).strip("[]")


def _inline_keys(code: str) -> set[str]:
    """Top-level keys of an inline table written in a code span (``{row = {dx = 1}, d = 0}``)."""
    keys, depth = set(), 0
    for m in re.finditer(r"[{}\[\]]|([A-Za-z_]\w*)\s*=", code):
        tok = m.group(0)
        if tok in "{[":
            depth += 1
        elif tok in "}]":
            depth -= 1
        elif depth == 1:
            keys.add(m.group(1))
    return keys


def documented_keys(probe: Probe) -> set[str]:
    sections = _sections()
    assert probe.section in sections, \
        f"docs/plan-format.md has no section '## {probe.section}' (sections: {list(sections)})"
    lines = sections[probe.section]
    if not probe.table:
        keys: set[str] = set()
        for line in lines:
            if line.lstrip().startswith("* "):
                for code in re.findall(r"`(\{[^`]*\})`", line):
                    keys |= _inline_keys(code)
        return keys
    tables = [t for t in _tables(lines) if t and t[0][0].replace("`", "") == probe.table]
    assert len(tables) == 1, (f"section '{probe.section}' of docs/plan-format.md needs exactly "
                              f"one table headed '| {probe.table} |', found {len(tables)}")
    return {_key_of(code) for row in tables[0][1:] for code in re.findall(r"`([^`]+)`", row[0])}


# ---------------------------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("probe", PROBES, ids=lambda p: p.slot)
def test_every_accepted_key_is_in_its_table_and_every_documented_key_is_accepted(
        probe: Probe) -> None:
    accepted = set(accepted_keys(probe.slot))
    documented = documented_keys(probe)
    where = f"docs/plan-format.md, section '{probe.section}'" + \
        (f", table '{probe.table}'" if probe.table else ", virtual-constraint list")
    assert not accepted - documented, f"{where}: accepted by the loader, not documented: " \
        f"{sorted(accepted - documented)}"
    assert not documented - accepted, f"{where}: documented, rejected by the loader: " \
        f"{sorted(documented - accepted)}"


def test_the_base_plan_is_valid() -> None:
    """Every probe fails only because of its one unknown key."""
    plan = loads_plan(_plan_text(None), source="probe.toml")
    assert [c.id for c in plan.critical_points] == ["rim", "turned"]
    assert plan.pnt and plan.uncertainty is not None


def test_a_probe_sees_a_key_the_loader_rejects() -> None:
    """The probe's view is the loader's: the fix names real keys, never the unknown one."""
    top = accepted_keys("top")
    assert BOGUS not in top and {"parts", "critical_points", "title"} <= set(top)
    with pytest.raises(InputError, match="unknown"):
        loads_plan(_plan_text(None).replace('title = "probe"', 'titel = "probe"'))


def test_every_key_table_of_the_loader_is_probed() -> None:
    """Each key table ``fmkernel/plan.py`` checks a plan table against is one of the probed
    tables, so a new table (with new keys) cannot go unnoticed by this file."""
    src = Path(plan_mod.__file__).read_text(encoding="utf-8")
    names = set(re.findall(r"_check_keys\(\s*rd,\s*\w+,\s*(_[A-Z0-9_]+)\s*,", src))
    assert len(names) >= 10, names                     # the pattern still finds the calls
    probed = {frozenset(accepted_keys(p.slot)) for p in PROBES}
    unprobed = [n for n in sorted(names) if frozenset(getattr(plan_mod, n)) not in probed]
    assert not unprobed, (f"fmkernel.plan checks keys against {unprobed}, which no probe of "
                          "tests/test_plan_reference.py reaches: add a Probe (slot in BASE, "
                          "section and table of docs/plan-format.md)")


def test_every_generator_and_parameter_is_in_the_generator_table() -> None:
    tables = [t for t in _tables(_sections()["[parts.<name>]"])
              if t and t[0][0] == "generator"]
    assert len(tables) == 1, "one '| generator |' table in section [parts.<name>]"
    rows = {row[0].strip("`"): row[1] for row in tables[0][1:]}
    assert set(rows) == set(GENERATORS), \
        f"generators documented {sorted(rows)}, built in {sorted(GENERATORS)}"
    for name, gen in GENERATORS.items():
        documented = {m.group(1) for m in re.finditer(r"`([A-Za-z_]\w*)", rows[name])}
        allowed = set(gen.required) | set(gen.optional)
        assert documented == allowed, \
            f"generator {name}: documented {sorted(documented)}, accepted {sorted(allowed)}"


def test_the_docs_parser_finds_what_it_is_given() -> None:
    """The parsing rules on a hand-written page (so a passing comparison is not an empty one)."""
    lines = ["| key | type |", "|---|---|", "| `a` / `b` | x `c` |", "| `[[pnt]]` | t |",
             "", "| pose key | t |", "|---|---|", "| `translation` | t |"]
    t = _tables(lines)
    assert [r[0] for r in t[0]] == ["key", "`a` / `b`", "`[[pnt]]`"]
    assert [r[0] for r in t[1]] == ["pose key", "`translation`"]
    assert _key_of("[parts.<name>]") == "parts" and _key_of("[[pnt]]") == "pnt"
    assert _inline_keys("{row = {dx = 1}, d = -0.45}") == {"row", "d"}
    assert _inline_keys('{contact = "P1", offset = 0.05}') == {"contact", "offset"}
