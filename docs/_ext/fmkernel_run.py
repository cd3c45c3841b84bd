"""``fmkernel-run``: run an ``fmkernel`` command while the docs build and show its real output.

Usage in a MyST page::

    ```{fmkernel-run} contacts examples/box_peg_rim.toml
    ```

    ```{fmkernel-run} polytope check --certify -o {tmp}/cert.json {tmp}/rim.json
    :input: rim.json
    :exit: 0
    [{"variables": ["x"], ...}]
    ```

The command runs in the repository root through click's test runner (no subprocess, no
shell).  ``{tmp}`` is one temporary directory shared by all commands of a build (so a
certificate written by one command can be checked by the next) and is left out of the text
shown.  ``:input: NAME`` writes the directive's content to ``{tmp}/NAME`` first and shows it;
``:head: N`` / ``:tail: N`` show only the first / last N lines of a long output.
An exit code other than ``:exit:`` (default 0) is a build warning, hence an error under ``-W``:
the tutorial can never show output that the current code does not produce.

``fmkernel-plot``: run ``fmkernel plan PLAN --plot DIR`` while the docs build and embed the
pictures it writes (issue 7, deliverable 4)::

    ```{fmkernel-plot} examples/box_peg_rim_verify.toml
    :only: lattice-pnt0-rim parts-rim
    ```

``DIR`` is a directory of the build (under the doctree directory, one per directive), so the
pictures are made by the code being documented, headless (``fmkernel.plots`` draws with
matplotlib's Agg backend; without graphviz ``dot`` the lattice falls back to a matplotlib
drawing as it does on the command line), and copied into the HTML's ``_images`` by Sphinx.
Every PNG the command writes is shown as a figure with a caption saying what it is, in the
order lattice, parts, region slices; ``:only: STEM ...`` picks some by file name without
``.png``.  A non-zero exit (or ``:exit:``), a picture asked for but not written, or no picture at
all is a build warning, hence an error under ``-W``.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import tempfile
from pathlib import Path
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

__all__ = ["FmkernelPlot", "FmkernelRun", "caption", "run_plot", "setup"]

ROOT = Path(__file__).resolve().parents[2]


def _invoke(argv: list[str]) -> Any:
    """``fmkernel ARGV`` in the repository root through click's test runner (a click Result)."""
    from click.testing import CliRunner

    from fmkernel.cli import main

    cwd = os.getcwd()
    try:
        os.chdir(ROOT)
        return CliRunner().invoke(main, argv, catch_exceptions=True)
    finally:
        os.chdir(cwd)


def _tmpdir(app: Sphinx) -> Path:
    d = getattr(app, "_fmkernel_run_tmp", None)
    if d is None:
        d = tempfile.TemporaryDirectory(prefix="fmkernel-docs-")
        app._fmkernel_run_tmp = d  # type: ignore[attr-defined]
    return Path(d.name)


class FmkernelRun(SphinxDirective):
    """Run ``fmkernel ARGS`` and insert ``$ fmkernel ARGS`` with its stdout (and stderr)."""

    required_arguments = 1
    final_argument_whitespace = True
    has_content = True
    option_spec: ClassVar[dict[str, Any]] = {"exit": int, "input": directives.unchanged,
                                              "head": int, "tail": int}

    def run(self) -> list[nodes.Node]:
        tmp = _tmpdir(self.env.app)
        out: list[nodes.Node] = []
        if "input" in self.options:
            text = "\n".join(self.content) + "\n"
            (tmp / self.options["input"]).write_text(text, encoding="utf-8")
            title = nodes.paragraph(text=f"{self.options['input']}:")
            out += [title, nodes.literal_block(text, text, language="json")]
        argv = [a.replace("{tmp}", str(tmp)) for a in shlex.split(self.arguments[0])]
        shown = "$ fmkernel " + self.arguments[0].replace("{tmp}/", "")
        result = _invoke(argv)
        want = self.options.get("exit", 0)
        if result.exit_code != want or (result.exception is not None
                                        and not isinstance(result.exception, SystemExit)):
            return [self.state.document.reporter.warning(
                f"fmkernel {self.arguments[0]}: exit {result.exit_code}, expected {want}: "
                f"{result.exception!r} {result.output[-500:]}", line=self.lineno)]
        body = result.stdout + result.stderr
        body = body.replace(str(tmp) + os.sep, "")
        lines = body.rstrip().splitlines()
        if "head" in self.options and len(lines) > self.options["head"]:
            lines = [*lines[:self.options["head"]], "..."]
        if "tail" in self.options and len(lines) > self.options["tail"]:
            lines = ["...", *lines[-self.options["tail"]:]]
        body = "\n".join(lines)
        text = f"{shown}\n{body.rstrip()}" + (f"\n$ echo $?\n{want}" if want else "")
        out.append(nodes.literal_block(text, text, language="text"))
        return out


_ORDER = ("lattice", "parts", "regions")


def caption(stem: str) -> str:
    """What the picture ``STEM.png`` of ``fmkernel plan --plot`` shows (from its file name:
    ``lattice-pnt{k}-{cp}``, ``parts-{cp}``, ``regions-pnt{k}-{cp}``, see
    :func:`fmkernel.plots.write_plots`)."""
    if m := re.fullmatch(r"lattice-pnt(\d+)-(.+)", stem):
        return (f"The contact-state lattice at critical point {m[2]}, the path of pnt[{m[1]}] "
                "in red; solid boxes are contact states, dashed ones valid sets that always "
                "come with more contacts.")
    if m := re.fullmatch(r"parts-(.+)", stem):
        return (f"The parts at critical point {m[1]}, the moving part's features in contact "
                "marked red.")
    if m := re.fullmatch(r"regions-pnt(\d+)-(.+)", stem):
        return (f"The (dx, dz) slices of the uncertainty regions R_i and forward projections "
                f"F_i of pnt[{m[1]}] at {m[2]} (tolerance variables 0, dtheta free).")
    return stem


def run_plot(args: list[str], directory: Path) -> tuple[Any, list[Path]]:
    """Run ``fmkernel plan ARGS --plot DIRECTORY`` (emptied first); return the click result and
    the PNG pictures written, lattice first, then parts, then region slices."""
    directory.mkdir(parents=True, exist_ok=True)
    for old in directory.iterdir():
        if old.is_file():
            old.unlink()
    result = _invoke(["plan", *args, "--plot", str(directory)])
    pngs = sorted(directory.glob("*.png"),
                  key=lambda p: (_ORDER.index(p.stem.split("-")[0])
                                 if p.stem.split("-")[0] in _ORDER else len(_ORDER), p.name))
    return result, pngs


class FmkernelPlot(SphinxDirective):
    """Run ``fmkernel plan ARGS --plot DIR`` and embed the pictures as figures."""

    required_arguments = 1
    final_argument_whitespace = True
    has_content = False
    option_spec: ClassVar[dict[str, Any]] = {"exit": int, "only": directives.unchanged}

    def run(self) -> list[nodes.Node]:
        app = self.env.app
        args = shlex.split(self.arguments[0])
        key = hashlib.sha256(f"{self.env.docname}:{self.lineno}:{self.arguments[0]}"
                             .encode()).hexdigest()[:12]
        directory = Path(app.doctreedir) / "fmkernel-plot" / key
        plan = ROOT / args[0]
        if plan.is_file():
            self.env.note_dependency(str(plan))
        result, pngs = run_plot(args, directory)
        want = self.options.get("exit", 0)
        if result.exit_code != want or (result.exception is not None
                                        and not isinstance(result.exception, SystemExit)):
            return [self.state.document.reporter.warning(
                f"fmkernel plan {self.arguments[0]} --plot: exit {result.exit_code}, expected "
                f"{want}: {result.exception!r} {result.output[-500:]}", line=self.lineno)]
        only = self.options.get("only", "").split()
        if only:
            by_stem = {p.stem: p for p in pngs}
            lost = [s for s in only if s not in by_stem]
            if lost:
                return [self.state.document.reporter.warning(
                    f"fmkernel plan {self.arguments[0]} --plot wrote no {', '.join(lost)} "
                    f"(it wrote {', '.join(sorted(by_stem)) or 'nothing'})", line=self.lineno)]
            pngs = [by_stem[s] for s in only]
        if not pngs:
            return [self.state.document.reporter.warning(
                f"fmkernel plan {self.arguments[0]} --plot wrote no picture", line=self.lineno)]
        verdict = (result.stdout.rstrip().splitlines() or [""])[-1]
        text = (f"$ fmkernel plan {self.arguments[0]} --plot pictures\n...\n{verdict}\n"
                f"$ ls pictures\n" + "\n".join(sorted(p.name for p in directory.iterdir())))
        out: list[nodes.Node] = [nodes.literal_block(text, text, language="text")]
        docdir = (Path(self.env.srcdir) / self.env.docname).parent
        for png in pngs:
            uri = Path(os.path.relpath(png, docdir)).as_posix()
            figure = nodes.figure(classes=["fmkernel-plot"])
            figure += nodes.image(uri=uri, alt=caption(png.stem), width="100%")
            figure += nodes.caption(text=f"{png.name}: {caption(png.stem)}")
            out.append(figure)
        return out


def setup(app: Sphinx) -> dict[str, Any]:
    os.environ.setdefault("MPLBACKEND", "Agg")            # headless, whatever the caller has
    app.add_directive("fmkernel-run", FmkernelRun)
    app.add_directive("fmkernel-plot", FmkernelPlot)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
