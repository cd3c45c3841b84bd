"""The documentation builds clean and its CLI reference covers the whole click tree (issue 7,
deliverable 5).

The docs are built exactly as CI does (``sphinx -W --keep-going``: every warning -- a broken
cross-reference, a page left out of the table of contents, a docstring autodoc cannot parse -- is
an error) into a temporary directory.  The CLI reference is generated from ``fmkernel.cli.main``
by sphinx-click; the test walks the same click tree independently and requires an anchor in the
built page for every command, every option and every argument, so a command whose reference did
not render (or an option documented under the wrong command) fails here.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import click
import pytest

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


def _commands() -> list[tuple[list[str], click.Command]]:
    """Every command of the click tree with its path below ``fmkernel`` (groups included)."""
    out: list[tuple[list[str], click.Command]] = []

    def walk(path: list[str], cmd: click.Command) -> None:
        out.append((path, cmd))
        if isinstance(cmd, click.Group):
            for name, sub in sorted(cmd.commands.items()):
                walk([*path, name], sub)

    walk([], main)
    return out


def test_docs_build_without_warnings(html: Path) -> None:
    for page in ("contents", "index", "installation", "tutorial", "cli", "api"):
        assert (html / f"{page}.html").is_file(), page
    # Every Markdown page of docs/ is part of the site (Sphinx also warns about orphans).
    for md in DOCS.glob("*.md"):
        assert (html / f"{md.stem}.html").is_file(), md.name


def test_cli_reference_has_every_command_option_and_argument(html: Path) -> None:
    ids = _ids(html / "cli.html")
    missing = []
    n_options = 0
    for path, cmd in _commands():
        prog = "-".join(["fmkernel", *path])
        if path and prog not in ids:
            missing.append(f"command {' '.join(path)}")
        for param in cmd.params:
            if isinstance(param, click.Argument):
                anchor = f"cmdoption-{prog}-arg-{param.name.upper() if param.name else ''}"
                if anchor not in ids:
                    missing.append(f"argument {param.name} of {' '.join(path) or 'fmkernel'}")
                continue
            assert isinstance(param, click.Option)
            names = [*param.opts, *param.secondary_opts]
            if "--help" in names:
                continue                                     # click's own, not listed
            n_options += 1
            if not any(f"cmdoption-{prog}-{o.lstrip('-')}" in ids for o in names):
                missing.append(f"option {'/'.join(names)} of {' '.join(path) or 'fmkernel'}")
    assert not missing, "not in the CLI reference: " + "; ".join(missing)
    assert n_options >= 10                 # the walk itself found the options it checked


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
