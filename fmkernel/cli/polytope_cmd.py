"""``fmkernel polytope check``: LP feasibility of polytopes given as JSON (issue 2, item 8).

FILE holds one problem or a list of problems (see :func:`fmkernel.certificate.
problem_from_json`).  Exact mode (an exact backend, or ``--certify``) reads every number
exactly; float mode rounds to float64.  Output is one line per problem, or with ``--json`` one
object (a list for a list input) with ``status``, ``backend``, ``exact``, ``certified``,
``witness``, ``farkas`` (infeasible only) and ``message``.  ``-o CERT`` writes an exact
certificate (atomically).  Exit 0 when it ran, 2 on bad input.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from ..certificate import build_certificate, dumps_certificate, lp_item, problem_from_json
from ..errors import FmkernelError, InputError
from ..io import check_output_path, dumps_json, write_output
from ..lp import LPProblem, LPResult, LPStatus
from ..numbers import Mode, format_number, load_json_exact
from ..registry import get_registry

__all__ = ["check_problems", "read_problems", "register", "result_to_json"]


@contextlib.contextmanager
def _c_stdout_to_stderr() -> Iterator[None]:
    """Send C-level writes to file descriptor 1 (solver banners) to stderr meanwhile."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):       # no real fd 1 (embedded use)
        yield
        return
    try:
        os.dup2(2, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def read_problems(path: str, mode: Mode) -> tuple[list[LPProblem], bool]:
    """Read FILE: ``(problems, was_a_list)``; errors name the file, problem index and field."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc})", source=path) from None
    try:
        obj = load_json_exact(text)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"not valid JSON ({exc})", source=path,
                         fix="give one problem object or a list of them; NaN and Infinity "
                             "are not allowed") from None
    as_list = isinstance(obj, list)
    items = obj if as_list else [obj]
    if as_list and not items:
        raise InputError("the list of problems is empty", source=path)
    problems = [problem_from_json(it, mode=mode, source=f"{path}: problem {i}")
                for i, it in enumerate(items)]
    return problems, as_list


def _num(v: Any, exact: bool) -> Any:
    return format_number(v) if exact else float(v)


def result_to_json(r: LPResult) -> dict[str, Any]:
    """The ``--json`` object of one result (strings for exact numbers, floats otherwise)."""
    if r.status.has_point:
        status = "feasible"
    elif r.status is LPStatus.INFEASIBLE:
        status = "infeasible"
    else:
        status = "error"
    out: dict[str, Any] = {
        "status": status, "backend": r.backend, "exact": bool(r.exact),
        "certified": bool(r.certified),
        "witness": None if r.witness is None else [_num(v, r.exact) for v in r.witness],
    }
    if status == "infeasible":
        f = r.farkas
        out["farkas"] = None if f is None else {
            k: [_num(v, r.exact) for v in getattr(f, k)] for k in ("eq", "ub", "lower", "upper")}
    out["message"] = r.message
    return out


def check_problems(problems: list[LPProblem], backend: str | None,
                   certify: bool) -> list[LPResult]:
    """Solve every problem (certified or with the backend), banner-free on stdout."""
    reg = get_registry()
    with _c_stdout_to_stderr():
        if certify:
            cert = reg.certifier()
            return [cert.certify(p, backend=backend) for p in problems]
        be = reg.lp_backend(backend or "highs")
        return [be.solve(p) for p in problems]


def _human(i: int, p: LPProblem, r: LPResult) -> str:
    d = result_to_json(r)
    flags = ", ".join(f for f, on in (("exact", r.exact), ("certified", r.certified)) if on)
    head = f"problem {i}: {d['status']} [{r.backend}{', ' + flags if flags else ''}]"
    if d["witness"]:
        pts = " ".join(f"{name}={v}" for name, v in zip(p.variables, d["witness"], strict=True))
        head += f" {pts}"
    if r.message:
        head += f" ({r.message})"
    return head


def register(group: click.Group) -> None:
    @group.group("polytope")
    def polytope() -> None:
        """H-polytopes given as JSON linear programs."""

    @polytope.command("check")
    @click.argument("file", type=click.Path(dir_okay=False))
    @click.option("--backend", default=None, metavar="NAME",
                  help="LP backend (default highs; see 'fmkernel plugins').")
    @click.option("--certify", is_flag=True,
                  help="Solve in float, then prove the verdict in exact arithmetic.")
    @click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
    @click.option("-o", "cert_path", default=None, metavar="CERT",
                  help="Write an exact certificate (needs --certify or an exact backend).")
    def check(file: str, backend: str | None, certify: bool, as_json: bool,
              cert_path: str | None) -> None:
        """Decide feasibility of each problem in FILE (one problem or a list).

        A problem is {"variables": [names], "A_eq": [[...]], "b_eq": [...], "A_ub": [[...]],
        "b_ub": [...], "bounds": [[lo, hi] or null per variable]} meaning A_eq x = b_eq,
        A_ub x <= b_ub, lo <= x <= hi.
        """
        reg = get_registry()
        with _c_stdout_to_stderr():
            be = reg.lp_backend(backend or "highs")
            if certify:
                reg.certifier()
        exact = certify or bool(be.exact)
        if cert_path is not None and not exact:
            raise InputError("a certificate needs exact verdicts", field="-o",
                             fix="add --certify, or use an exact backend: --backend cdd-gmp")
        if cert_path is not None:
            check_output_path(cert_path, field="-o", what="certificate")
        problems, as_list = read_problems(file, Mode.EXACT if exact else Mode.FLOAT)
        results = check_problems(problems, backend, certify)
        if cert_path is not None:
            items = []
            for i, (p, r) in enumerate(zip(problems, results, strict=True)):
                try:
                    items.append(lp_item(p, r, f"problem {i}"))
                except FmkernelError as exc:
                    click.echo(f"fmkernel: warning: problem {i} left out of the certificate: "
                               f"{exc}", err=True)
            if items:
                write_output(cert_path, dumps_certificate(build_certificate(items)), field="-o")
            else:
                click.echo("fmkernel: warning: no exact verdict, no certificate written",
                           err=True)
        if as_json:
            out = [result_to_json(r) for r in results]
            click.echo(dumps_json(out if as_list else out[0]), nl=False)
        else:
            for i, (p, r) in enumerate(zip(problems, results, strict=True)):
                click.echo(_human(i, p, r))
