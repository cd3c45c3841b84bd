"""The documentation builds clean and its CLI reference covers the whole click tree (issue 7,
deliverable 5).

The docs are built exactly as CI does (``sphinx -W --keep-going``: every warning -- a broken
cross-reference, a page left out of the table of contents, a docstring autodoc cannot parse -- is
an error) into a temporary directory.  The CLI reference is generated from ``fmkernel.cli.main``
by sphinx-click; the test walks the same click tree independently and requires an anchor in the
built page for every command, every option and every argument, so a command whose reference did
not render (or an option documented under the wrong command) fails here; the walk itself is
checked against what ``--help`` prints, and the check against a tree with parts the page lacks.

The tutorial and the examples page embed the pictures ``fmkernel plan --plot`` writes, made by
the ``fmkernel-plot`` directive of ``docs/_ext/fmkernel_run.py`` during the build: the built
pages must show exactly the pictures the plan file implies (one lattice per PNT, the parts per
critical point, region slices for a planar plan), each a real PNG file in the build.
"""

from __future__ import annotations

import copy
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import click
import pytest
from click.testing import CliRunner

import fmkernel
from fmkernel.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@pytest.fixture(scope="module")
def html(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("docs")
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-E", "-b", "html",
         "-d", str(out / "doctrees"), str(DOCS), str(out / "html")],
        capture_output=True, text=True, timeout=300, check=False, cwd=ROOT)
    elapsed = time.perf_counter() - t0
    assert p.returncode == 0, f"sphinx-build -W failed:\n{p.stderr}\n{p.stdout}"
    assert "WARNING" not in p.stderr and "ERROR" not in p.stderr, p.stderr
    print(f"docs built in {elapsed:.1f} s")
    return out / "html"


def _ids(page: Path) -> set[str]:
    return set(re.findall(r'\bid="([^"]+)"', page.read_text(encoding="utf-8")))


def _commands(root: click.Command = main) -> list[tuple[list[str], click.Command]]:
    """Every command of the click tree with its path below ``fmkernel`` (groups included).

    Subcommands are listed the way click itself resolves them (``list_commands`` and
    ``get_command``, so a lazily loaded group is walked too); hidden commands are left out
    (click's help does not list them and sphinx-click does not document them).
    """
    out: list[tuple[list[str], click.Command]] = []

    def walk(path: list[str], cmd: click.Command, parent: click.Context | None) -> None:
        out.append((path, cmd))
        if isinstance(cmd, click.Group):
            ctx = click.Context(cmd, info_name=path[-1] if path else "fmkernel", parent=parent)
            for name in cmd.list_commands(ctx):
                sub = cmd.get_command(ctx, name)
                if sub is not None and not sub.hidden:
                    walk([*path, name], sub, ctx)

    walk([], root, None)
    return out


def _missing_from_reference(ids: set[str], root: click.Command = main) -> list[str]:
    """What of the click tree under ``root`` has no anchor among ``ids`` (sphinx-click's:
    ``fmkernel-<path>`` per command, ``cmdoption-fmkernel-<path>-<name>`` per option name,
    ``cmdoption-fmkernel-<path>-arg-<NAME>`` per argument)."""
    missing = []
    for path, cmd in _commands(root):
        prog = "-".join(["fmkernel", *path])
        where = " ".join(path) or "fmkernel"
        if path and prog not in ids:
            missing.append(f"command {where}")
        for param in cmd.params:
            if isinstance(param, click.Argument):
                anchor = f"cmdoption-{prog}-arg-{(param.name or '').upper()}"
                if anchor not in ids:
                    missing.append(f"argument {(param.name or '').upper()} of {where}")
                continue
            assert isinstance(param, click.Option)
            if param.hidden:
                continue
            for o in [*param.opts, *param.secondary_opts]:
                if f"cmdoption-{prog}-{o.lstrip('-')}" not in ids:
                    missing.append(f"option {o} of {where}")
    return missing


def _help_listing(path: list[str]) -> tuple[set[str], set[str]]:
    """The subcommands and option names ``fmkernel PATH --help`` prints (click's own view of
    the tree, to check the walk of :func:`_commands` against)."""
    text = CliRunner().invoke(main, [*path, "--help"]).output
    commands, options, block = set(), set(), ""
    for line in text.splitlines():
        if re.match(r"^\S.*:$", line):
            block = line
        elif block == "Commands:" and (m := re.match(r"^  (\S+)", line)):
            commands.add(m.group(1))
        elif block == "Options:" and (m := re.match(r"^  (-[^\s,]+(?:(?:, | / )-[^\s,]+)*)", line)):
            options |= set(re.split(r", | / ", m.group(1)))
    return commands, options - {"-h", "--help"}


def test_docs_build_without_warnings(html: Path) -> None:
    for page in ("contents", "index", "installation", "tutorial", "cli", "api"):
        assert (html / f"{page}.html").is_file(), page
    # Every Markdown page of docs/ is part of the site (Sphinx also warns about orphans).
    for md in DOCS.glob("*.md"):
        assert (html / f"{md.stem}.html").is_file(), md.name


def test_the_walk_is_the_tree_click_prints() -> None:
    """Each group's --help lists exactly the subcommands the walk visits, and each command's
    --help exactly the option names it checks, so the reference test below checks all of it."""
    walked = _commands()
    assert len(walked) >= 12
    for path, cmd in walked:
        commands, options = _help_listing(path)
        subs = {p[-1] for p, _ in walked if len(p) == len(path) + 1 and p[:-1] == path}
        assert commands == subs, f"fmkernel {' '.join(path)} --help lists {sorted(commands)}"
        names = {o for prm in cmd.params if isinstance(prm, click.Option) and not prm.hidden
                 for o in [*prm.opts, *prm.secondary_opts]}
        assert options == names, f"fmkernel {' '.join(path)} --help: {sorted(options)}"


def test_cli_reference_has_every_command_option_and_argument(html: Path) -> None:
    ids = _ids(html / "cli.html")
    missing = _missing_from_reference(ids)
    assert not missing, "not in the CLI reference: " + "; ".join(missing)
    n_args = sum(isinstance(p, click.Argument) for _, c in _commands() for p in c.params)
    n_options = sum(isinstance(p, click.Option) for _, c in _commands() for p in c.params)
    assert n_args >= 8 and n_options >= 30      # the walk itself found what it checked


def test_cli_reference_check_reports_what_the_page_lacks(html: Path) -> None:
    """The check against the built page, on a tree with a command, a nested subcommand, an
    option and an argument the page cannot have (as if added after the docs were built)."""
    ids = _ids(html / "cli.html")
    fake = click.Command("zz-new", params=[click.Argument(["zzfile"]),
                                           click.Option(["-z", "--zz-opt"])])
    plan = copy.copy(main.commands["plan"])
    plan.params = [*plan.params, click.Option(["--zz-extra"])]
    poly = main.commands["polytope"]
    assert isinstance(poly, click.Group)
    nested = click.Group("polytope", commands={**poly.commands, "zz-sub": click.Command("zz-sub")})
    root = click.Group("fmkernel", params=main.params,
                       commands={**main.commands, "zz-new": fake, "plan": plan,
                                 "polytope": nested})
    assert sorted(_missing_from_reference(ids, root)) == sorted([
        "command zz-new", "argument ZZFILE of zz-new", "option -z of zz-new",
        "option --zz-opt of zz-new", "option --zz-extra of plan", "command polytope zz-sub"])


def test_cli_reference_shows_the_help_text(html: Path) -> None:
    """The rendered reference carries each command's own help (its first line)."""
    text = (html / "cli.html").read_text(encoding="utf-8")
    for path, cmd in _commands():
        if not path or not cmd.help:
            continue
        first = cmd.help.strip().splitlines()[0]
        words = re.findall(r"[A-Za-z]{4,}", first)[:4]
        for w in words:
            assert w in text, f"{' '.join(path)}: help word {w!r} missing"


def test_api_reference_has_every_top_level_name(html: Path) -> None:
    ids = _ids(html / "api.html")
    missing = [n for n in fmkernel.__all__ if f"fmkernel.{n}" not in ids]
    assert not missing, f"fmkernel.{missing} not in docs/api.md"


# ---------------------------------------------------------------------------------------------
# Pictures (issue 7, deliverable 4): ``fmkernel plan --plot`` run by the build, embedded
# ---------------------------------------------------------------------------------------------
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _figures(page: Path) -> dict[str, Path]:
    """The ``fmkernel-plot`` figures of a built page: the picture's file name as ``--plot``
    wrote it (the caption starts with it) → the image file the page shows."""
    text = page.read_text(encoding="utf-8")
    out = {}
    for block in re.findall(r'<figure class="fmkernel-plot.*?</figure>', text, re.S):
        src = re.search(r'<img [^>]*src="([^"]+)"', block)
        name = re.search(r'<span class="caption-text">([\w.-]+\.png):', block)
        assert src and name, block[:300]
        out[name.group(1)] = page.parent / src.group(1)
    return out


def _picture_ok(path: Path) -> tuple[int, int]:
    """A non-empty PNG (or SVG) file; returns its size in pixels (0, 0 for SVG)."""
    data = path.read_bytes()
    assert len(data) > 1000, f"{path} is {len(data)} bytes"
    if path.suffix == ".svg":
        assert b"<svg" in data[:2000], path
        return 0, 0
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR", f"{path} is not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _expected_pictures(plan_file: str) -> set[str]:
    """The pictures ``--plot`` must write for a plan, from the plan file alone: a lattice per
    PNT (``lattice-pnt{k}-{cp}``), the parts per critical point, region slices per PNT of a
    planar plan (docs/examples.md, section Pictures)."""
    from fmkernel.plan import load_plan

    plan = load_plan(ROOT / plan_file)
    names = {f"lattice-pnt{k}-{p.critical_point}.png" for k, p in enumerate(plan.pnt)}
    names |= {f"parts-{p.critical_point}.png" for p in plan.pnt}
    if plan.planar:
        names |= {f"regions-pnt{k}-{p.critical_point}.png" for k, p in enumerate(plan.pnt)}
    return names


@pytest.mark.parametrize(("page", "plan_file"), [
    ("tutorial", "examples/box_peg_rim_verify.toml"),
    ("examples", "examples/planar_peg_slot_descent.toml"),
])
def test_pages_show_the_pictures_of_plan_plot(html: Path, page: str, plan_file: str) -> None:
    figures = _figures(html / f"{page}.html")
    want = _expected_pictures(plan_file)
    assert len(want) >= 3
    assert set(figures) == want, f"{page}.html shows {sorted(figures)}, --plot writes {want}"
    for name, path in figures.items():
        assert path.is_file(), f"{page}.html: {name} → {path} missing"
        width, height = _picture_ok(path)
        assert width >= 100 and height >= 100, (name, width, height)     # a drawing, not a dot
    assert (DOCS / f"{page}.md").read_text(encoding="utf-8").count("{fmkernel-plot}") >= 1


def _fmkernel_run() -> Any:
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import fmkernel_run
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    return fmkernel_run


def test_plot_pictures_are_deterministic_and_need_no_graphviz(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The directive's run without ``dot`` on the PATH (the lattice is drawn by matplotlib, as
    fmkernel.plots falls back) gives valid pictures, the same bytes twice."""
    ext = _fmkernel_run()
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert shutil.which("dot") is None
    plan = "examples/planar_peg_slot_descent.toml"
    first, pngs = ext.run_plot([plan], tmp_path / "a")
    assert first.exit_code == 0, first.output
    assert {p.name for p in pngs} == _expected_pictures(plan)
    assert [p.name.split("-")[0] for p in pngs] == ["lattice", "parts", "regions"]
    for p in pngs:
        _picture_ok(p)
    second, again = ext.run_plot([plan], tmp_path / "b")
    assert second.exit_code == 0
    assert [p.read_bytes() for p in pngs] == [p.read_bytes() for p in again]


def test_plot_captions_name_what_each_picture_shows() -> None:
    ext = _fmkernel_run()
    assert "path of pnt[1] in red" in ext.caption("lattice-pnt1-rim")
    assert "critical point inrim" in ext.caption("parts-inrim")
    assert "R_i and forward projections F_i of pnt[0] at chamfer" in \
        ext.caption("regions-pnt0-chamfer")


# ---------------------------------------------------------------------------------------------
# The start pages against the current CLI
# ---------------------------------------------------------------------------------------------
START_PAGES = ("README.md", "docs/index.md", "docs/installation.md", "docs/tutorial.md",
               "docs/examples.md", "docs/plan-format.md")


def _command_lines(text: str) -> list[str]:
    """``fmkernel ...`` command lines of a page: inline code spans and indented or fenced code
    lines (a ``#`` comment cut off)."""
    snippets = re.findall(r"`([^`\n]+)`", text)
    snippets += [ln for ln in text.splitlines() if ln.startswith("    ")]
    out = []
    for s in snippets:
        s = s.split("#")[0]
        for m in re.finditer(r"(?:^|[\s/])fmkernel((?: [^\s;]+)+)", s):
            out.append(m.group(1).strip())
    return out


def _check_command_line(line: str) -> str | None:
    """None if ``fmkernel LINE`` names an existing command and only its options, else why not."""
    words = line.split()
    cmd: click.Command = main
    path: list[str] = []
    while isinstance(cmd, click.Group) and words and not words[0].startswith("-"):
        if words[0].isupper() or words[0] not in cmd.commands:
            break
        path.append(words.pop(0))
        cmd = cmd.commands[path[-1]]
    if isinstance(cmd, click.Group) and cmd is not main and not words:
        return None
    if cmd is main and words and not words[0].startswith("-"):
        if re.fullmatch(r"[a-z][a-z-]+", words[0]):
            return f"no command {words[0]!r}"
        return None
    names = {o for p in cmd.params if isinstance(p, click.Option)
             for o in [*p.opts, *p.secondary_opts]} | {"-h", "--help"}
    flags = {t for w in words for t in re.split(r"[\[\]|,()]", w)
             if re.fullmatch(r"--?[a-z][a-z-]*", t)}
    bad = sorted(flags - names)
    return f"fmkernel {' '.join(path)}: no option {', '.join(bad)}" if bad else None


@pytest.mark.parametrize("page", START_PAGES)
def test_pages_name_only_commands_and_options_that_exist(page: str) -> None:
    lines = _command_lines((ROOT / page).read_text(encoding="utf-8"))
    assert lines, f"{page} names no fmkernel command"
    stale = [f"`fmkernel {ln}`: {why}" for ln in lines if (why := _check_command_line(ln))]
    assert not stale, f"{page}: " + "; ".join(stale)


def test_the_command_line_check_catches_stale_text() -> None:
    assert _check_command_line("plan examples/a.toml --plot DIR") is None
    assert _check_command_line("polytope check --certify -o c.json p.json") is None
    assert _check_command_line("verify PLAN [--exact|--certify] [--json]") is None
    assert _check_command_line("plan PLAN --plots DIR") == "fmkernel plan: no option --plots"
    assert _check_command_line("solve PLAN") == "no command 'solve'"
    assert _check_command_line("certify PLAN --exact") == "fmkernel certify: no option --exact"


def test_readme_sets_up_with_exactly_make_demo_and_make_test() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Set-up on a fresh machine", 1)[1].split("\n## ", 1)[0]
    commands = [ln.strip() for ln in section.splitlines() if ln.startswith("    ")]
    assert commands == ["make demo", "make test"]
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^demo:", makefile, re.M) and re.search(r"^test:", makefile, re.M)


def test_the_overview_page_links_every_page() -> None:
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"\]\(([\w-]+)\.md\)", index))
    pages = {p.stem for p in DOCS.glob("*.md")} - {"index"}
    assert pages <= linked, f"docs/index.md does not link {sorted(pages - linked)}"
