"""``fmkernel plan PLAN`` and ``fmkernel certify PLAN -o CERT``: the whole pipeline.

The logic is :func:`fmkernel.pipeline.run_pipeline` and :func:`fmkernel.pipeline.
certificate_items`; this module only parses, calls and prints.  Exit 0 when the plan verifies,
1 when it does not (the reasons are printed), 2 on bad input.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import click

from ..errors import FmkernelError, InputError
from ..io import check_output_path, dumps_json, write_output
from ..numbers import Mode
from ..path_search import PathSearch
from ..pipeline import PipelineReport, run_pipeline
from ..plan import load_plan
from ..uncertainty import pose_indices
from ..verify import num

__all__ = ["pipeline_json", "register", "search_json"]


def _named(names: Sequence[str], x: Any, mode: Mode) -> dict[str, str]:
    return {n: num(q, mode) for n, q in zip(names, x, strict=True)}


def search_json(search: PathSearch, pose: Sequence[str], mode: Mode) -> dict[str, Any]:
    """A path search as JSON: goal, start, every candidate tried with its targets dX_i,
    velocities v_i and verdict (the first failing check as ``reason``), and ``chosen`` (the
    index of the candidate that verifies, or null)."""
    chosen = next((k for k, c in enumerate(search.candidates) if c.ok), None)
    cands = []
    for k, c in enumerate(search.candidates):
        vel = c.velocities
        cands.append({
            "index": k, "states": [list(s) for s in c.states], "ok": c.ok,
            "reason": c.reason,
            "targets": None if c.targets is None else [_named(pose, t, mode) for t in c.targets],
            "velocities": None if vel is None else [_named(pose, v, mode) for v in vel]})
    return {"pnt": search.pnt_index, "critical_point": search.critical_point,
            "goal": list(search.goal), "start": list(search.start),
            "max_paths": search.max_paths, "paths": search.paths,
            "truncated": search.truncated, "chosen": chosen, "ok": search.ok,
            "candidates": cands}


def pipeline_json(rep: PipelineReport) -> dict[str, Any]:
    """The full report as JSON (numbers as strings, ``"p/q"`` in exact mode)."""
    from ..legal import legal_to_json
    from .verify_cmd import report_json

    mode = rep.mode
    vjs = report_json(rep.verify)
    cps = []
    for c, vcp in zip(rep.critical_points, vjs["critical_points"], strict=True):
        space = c.verify.R0.space
        pose = [space.names[k] for k in pose_indices(space)]
        lat = c.lattice
        ids = {s.key: f"s{k}" for k, s in enumerate(lat.states)}
        st = c.strategy
        cps.append({
            "pnt": c.pnt_index,
            "critical_point": c.critical_point,
            "contacts": [{"id": pc.id, "type": pc.type, "moving": pc.moving,
                          "stationary": pc.stationary} for pc in c.verify.contacts.values()],
            "legal": legal_to_json(c.legal),
            "lattice": {"states": len(lat.states),
                        "valid_states": sum(1 for s in lat.states if s.valid),
                        "contact_states": len(lat.contact_states), "edges": len(lat.edges),
                        "mode": lat.mode.value, "certified": lat.certified},
            "path": {"ok": c.path.ok, "reasons": list(c.path.reasons),
                     "states": [{"contacts": list(s), "node": None if n is None else ids[n.key],
                                 "valid": n is not None and n.valid,
                                 "exact": n is not None and n.exact}
                                for s, n in zip(c.verify.pnt.states, c.path.nodes,
                                                strict=True)]},
            "strategy": {
                "initial_target": _named(space.names, st.initial_target, mode),
                "steps": [{"index": s.index, "from": list(s.state),
                           "velocity": _named(pose, s.velocity, mode),
                           "waits_for": s.waits_for,
                           "target": _named(space.names, s.target, mode)} for s in st.steps],
                "wrench": vcp["wrench"]},
            "verification": {"steps": vcp["steps"], "targets": vcp["targets"]},
            "search": None if c.search is None else search_json(c.search, pose, mode),
            "ok": c.ok,
        })
    searches = []
    for s in rep.searches:
        run = next((c for c in rep.critical_points if c.search is s), None)
        if run is not None:
            sp = run.verify.R0.space
            names = [sp.names[k] for k in pose_indices(sp)]
        else:
            names = list(_pose_names(rep))
        searches.append(search_json(s, names, mode))
    return {"plan": rep.plan.source, "mode": mode.value, "certified": rep.certify,
            "ok": rep.ok, "reasons": list(rep.reasons), "critical_points": cps,
            "searches": searches}


def _pose_names(rep: PipelineReport) -> tuple[str, ...]:
    from ..space import Space

    return Space.pose(planar=rep.plan.planar).names


def _search_lines(s: dict[str, Any]) -> list[str]:
    head = (f"  path search from {_set(s['start'])} to goal {_set(s['goal'])}: "
            f"{len(s['candidates'])} of {s['paths']}{'+' if s['truncated'] else ''} candidate "
            f"path(s) tried, " + ("none verifies" if s["chosen"] is None
                                  else f"candidate {s['chosen']} chosen"))
    out = [head]
    for c in s["candidates"]:
        path = " -> ".join(_set(st) for st in c["states"])
        out.append(f"    {c['index']}: {path}: " + ("verifies" if c["ok"] else
                                                   f"rejected: {c['reason']}"))
        if c["targets"] is not None:
            out.append("       targets " + " ".join(_fmt(t) for t in c["targets"]))
    return out


def _fmt(d: dict[str, str]) -> str:
    return "(" + ", ".join(f"{k}={_short(v)}" for k, v in d.items()) + ")"


def _set(s: list[str]) -> str:
    return "{" + ", ".join(s) + "}"


def _text(js: dict[str, Any]) -> str:
    lines = [f"plan {js['plan']} ({js['mode']} mode{', certified' if js['certified'] else ''})"]
    for c in js["critical_points"]:
        lat = c["lattice"]
        lines.append(f"\npnt[{c['pnt']}] at critical point {c['critical_point']}: "
                     f"{len(c['contacts'])} contacts, {c['legal']['cells']} LEGAL cells, "
                     f"lattice {lat['valid_states']} valid states "
                     f"({lat['contact_states']} contact states), {lat['edges']} edges")
        path = " -> ".join(_set(s["contacts"]) + ("" if s["valid"] else " (NOT VALID)")
                           for s in c["path"]["states"])
        if c.get("search") is not None:
            lines.extend(_search_lines(c["search"]))
        lines.append(f"  path {path}: " + ("valid, adjacent" if c["path"]["ok"] else "INVALID"))
        st = c["strategy"]
        lines.append(f"  initial target dX_0 {_fmt(st['initial_target'])}")
        lines.append(f"  {'step':<5}{'from':<16}{'command velocity v_i':<56} {'waits for':<10}"
                     "verdict")
        vsteps = c["verification"]["steps"]
        for s, v in zip(st["steps"], vsteps, strict=True):
            ok = v.get("sound", {}).get("ok", True)
            lines.append(f"  {s['index']:<5}{_set(s['from']):<16}{_fmt(s['velocity']):<56} "
                         f"{s['waits_for']:<10}{'ok' if ok else 'FAILS'}")
        for w in st["wrench"]:
            head = f"  wrench {_set(w['state'])}: "
            if "reason" in w:
                lines.append(head + w["reason"])
                continue
            lines.append(head + "jamming " + "; ".join(
                f"{_vec(h['normal'])}·w {h['sense']} {h['offset']}" for h in w["jamming"]))
            for k, h in enumerate(w["maintenance"]):
                lines.append(f"    maintain contact {k}: {_vec(h['normal'])}·w {h['sense']} "
                             f"{h['offset']}")
    run = {c["pnt"] for c in js["critical_points"]}
    for s in js.get("searches", ()):
        if s["pnt"] not in run:
            lines.append(f"\npnt[{s['pnt']}] at critical point {s['critical_point']}:")
            lines.extend(_search_lines(s))
    if js["ok"]:
        lines.append(f"\nVERIFIED: {len(js['critical_points'])} PNT(s)")
    else:
        lines.append("\nNOT VERIFIED:")
        lines.extend(f"  {r}" for r in js["reasons"])
    return "\n".join(lines) + "\n"


def _vec(xs: list[str]) -> str:
    return "[" + ", ".join(_short(x) for x in xs) + "]"


def _short(x: str) -> str:
    from fractions import Fraction

    try:
        f = float(Fraction(x))
    except (ValueError, ZeroDivisionError):
        return x
    return "0" if abs(f) < 1e-12 else f"{f:.4g}"


def register(group: click.Group) -> None:
    """Add ``plan`` and ``certify`` to the CLI group."""

    @group.command("plan")
    @click.argument("plan", type=click.Path(dir_okay=False))
    @click.option("--exact", is_flag=True, help="Exact rational arithmetic (cdd-gmp).")
    @click.option("--certify", is_flag=True,
                  help="Certified mode: float LPs, every verdict proved exactly.")
    @click.option("-o", "--output", "out", type=click.Path(dir_okay=False), default=None,
                  help="Write the full JSON report to this file.")
    @click.option("--json", "as_json", is_flag=True, help="Full JSON report on stdout.")
    @click.option("--plot", "plot_dir", type=click.Path(file_okay=False), default=None,
                  help="Write the pictures (lattice with the path, parts at each critical "
                       "point, planar region slices) into this directory.")
    def plan_cmd(plan: str, exact: bool, certify: bool, out: str | None, as_json: bool,
                 plot_dir: str | None) -> None:
        """Run the whole pipeline on PLAN: exit 0 verified, 1 not verified, 2 bad input."""
        if out is not None:
            check_output_path(out, field="--output", what="report")
        if plot_dir is not None:
            from ..plots import prepare_plot_dir

            prepare_plot_dir(plot_dir)
        mode = Mode.EXACT if (exact or certify) else Mode.FLOAT
        rep = run_pipeline(load_plan(plan), mode=mode, certify=certify)
        js = pipeline_json(rep)
        text = dumps_json(js)
        if plot_dir is not None:
            from ..plots import write_plots

            write_plots(rep, plot_dir)
        if out is not None:
            write_output(out, text, field="--output")
        click.echo(text if as_json else _text(js), nl=False)
        if not rep.ok:
            raise click.exceptions.Exit(1)

    @group.command("certify")
    @click.argument("plan", type=click.Path(dir_okay=False))
    @click.option("-o", "--output", "out", type=click.Path(dir_okay=False), required=True,
                  help="The certificate file (checked by fmkernel check-certificate).")
    def certify_cmd(plan: str, out: str) -> None:
        """Certify PLAN: exit 0 verified and certificate written, 1 not verified, 2 bad input.

        The certificate (exact rationals) holds each traversed state's validity witness,
        each forward-projection emptiness proof and the wrench halfspaces of each sliding
        state.  No certificate is written for a plan that does not verify.
        """
        from ..certificate import build_certificate, check_certificate, dumps_certificate
        from ..pipeline import certificate_items

        if out is not None:
            check_output_path(out, field="--output", what="certificate")
        rep = run_pipeline(load_plan(plan), mode=Mode.EXACT, certify=True)
        js = pipeline_json(rep)
        if not rep.ok:
            click.echo(_text(js), nl=False)
            click.echo(f"fmkernel: {plan} does not verify: no certificate written", err=True)
            raise click.exceptions.Exit(1)
        try:
            cert = build_certificate(certificate_items(rep))
        except InputError:
            raise
        except FmkernelError as exc:
            raise InputError(f"cannot build the certificate: {exc}", field="--output",
                             fix="report the plan") from None
        chk = check_certificate(cert)
        if not chk.valid:  # pragma: no cover - every item is checked when it is built
            bad = chk.failures[0]
            raise InputError(f"the certificate fails its own check at item {bad.id}",
                             fix="report the plan")
        write_output(out, dumps_certificate(cert), field="--output")
        click.echo(_text(js), nl=False)
        kinds: dict[str, int] = {}
        for it in cert["items"]:
            kinds[it["kind"]] = kinds.get(it["kind"], 0) + 1
        click.echo(f"certificate {out}: {len(cert['items'])} items ("
                   + ", ".join(f"{n} {k}" for k, n in kinds.items()) + "), checked")
