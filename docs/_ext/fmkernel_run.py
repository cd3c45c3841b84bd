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
"""

from __future__ import annotations

import os
import shlex
import tempfile
from pathlib import Path
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

__all__ = ["FmkernelRun", "setup"]

ROOT = Path(__file__).resolve().parents[2]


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
        from click.testing import CliRunner

        from fmkernel.cli import main

        tmp = _tmpdir(self.env.app)
        out: list[nodes.Node] = []
        if "input" in self.options:
            text = "\n".join(self.content) + "\n"
            (tmp / self.options["input"]).write_text(text, encoding="utf-8")
            title = nodes.paragraph(text=f"{self.options['input']}:")
            out += [title, nodes.literal_block(text, text, language="json")]
        argv = [a.replace("{tmp}", str(tmp)) for a in shlex.split(self.arguments[0])]
        shown = "$ fmkernel " + self.arguments[0].replace("{tmp}/", "")
        cwd = os.getcwd()
        try:
            os.chdir(ROOT)
            result = CliRunner().invoke(main, argv, catch_exceptions=True)
        finally:
            os.chdir(cwd)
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


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("fmkernel-run", FmkernelRun)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
