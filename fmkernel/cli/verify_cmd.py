"""``fmkernel verify PLAN``: verify the plan's PNTs (paper §6–7).

The logic is :func:`fmkernel.verify.verify_plan` and :func:`fmkernel.designer.design_report`;
this module only parses, calls and prints.  Exit 0 when the plan verifies, 1 when some step
fails (an undesired contact possible, a landing outside the extent, ...), 2 on bad input.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import click

from ..io import check_output_path, dumps_json, write_output
from ..numbers import Mode
from ..plan import load_plan
from ..verify import Method, VerifyReport, num, verdict_of, verify_plan

__all__ = ["register", "report_json"]


def _vec(x: Any, mode: Mode) -> list[str]:
    return [num(q, mode) for q in x]


def _named(space: Any, x: Any, mode: Mode) -> dict[str, str]:
    return {n: num(q, mode) for n, q in zip(space.names, x, strict=True)}


def _wrench_json(w: Any, mode: Mode) -> dict[str, Any]:
    out: dict[str, Any] = {"state": list(w.state)}
    if w.constraints is None:
        out["reason"] = w.reason
        return out
    from ..wrench import constraints_to_json

    out.update(constraints_to_json(w.constraints))
    return out


def report_json(rep: VerifyReport, design: Any = ()) -> dict[str, Any]:
    """The JSON report (numbers as strings, ``"p/q"`` in exact mode)."""
    mode = rep.mode
    cps = []
    for cp in rep.critical_points:
        space = cp.R0.space
        steps = []
        for i in range(len(cp.pnt.velocities)):
            st: dict[str, Any] = {"index": i, "from": list(cp.pnt.states[i]),
                                  "new_contact": cp.pnt.new_contacts[i],
                                  "velocity": _vec(cp.pnt.velocities[i], mode)}
            if cp.sound is not None:
                s = cp.sound[i]
                contacts = []
                for c in s.contacts:
                    item: dict[str, Any] = {"contact": c.label, "verdict": verdict_of(c)}
                    if cp.legal is not None and (i, c.label) in cp.legal:
                        item["legal_cells"] = list(cp.legal[(i, c.label)])
                    if c.witness is not None:
                        w = c.witness
                        item["witness"] = {"start": _named(space, w.start, mode),
                                           "velocity": _named(space, w.velocity, mode),
                                           "hit": _named(space, w.hit, mode),
                                           "tolerances": {k: num(v, mode)
                                                          for k, v in w.tolerances.items()},
                                           "angle_deg": repr(w.angle * 57.29577951308232),
                                           "in_velocity_cone": w.in_velocity_cone}
                    else:
                        item["proof"] = ("farkas certificate" if c.lp.farkas is not None
                                         else "LP infeasible") + (
                            " (exact)" if c.lp.exact else "")
                    contacts.append(item)
                st["sound"] = {
                    "ok": s.ok, "contacts": contacts, "start_clear": s.start_clear,
                    "all_generators_approach": s.step.all_generators_approach,
                    "cone": s.step.cone.note,
                    "extent": [{"row": e.label, "ok": e.ok, "bound": num(e.bound, mode),
                                "maximum": None if e.maximum is None else num(e.maximum, mode),
                                "witness": None if e.witness is None else
                                _named(space, e.witness, mode)} for e in s.extent]}
            if cp.paper is not None:
                p = cp.paper[i]
                st["paper"] = {
                    "ok": p.ok,
                    "contacts": [{"contact": lab, "verdict": "possible" if v else "excluded"}
                                 for lab, v in p.possible.items()],
                    "misses": [{"start": _named(space, m.start, Mode.FLOAT),
                                "velocity": _named(space, m.velocity, Mode.FLOAT),
                                "hit": _named(space, m.hit, Mode.FLOAT),
                                "excess": repr(m.excess)} for m in p.misses]}
                if cp.sound is not None:
                    sv = {c.label: verdict_of(c) for c in cp.sound[i].contacts}
                    st["methods_agree"] = all(
                        sv.get(lab) == ("possible" if v else "excluded")
                        for lab, v in p.possible.items())
            steps.append(st)
        entry: dict[str, Any] = {
            "critical_point": cp.critical_point,
            "states": [list(s) for s in cp.pnt.states],
            "targets": [_named(space, cp.pnt.target_points()[j], mode)
                        for j in range(len(cp.pnt.targets))],
            "steps": steps,
            "wrench": [_wrench_json(w, mode) for w in cp.wrench]}
        if cp.paper_error:
            entry["paper_not_applicable"] = cp.paper_error
        cps.append(entry)
    out: dict[str, Any] = {"plan": rep.plan.source, "mode": mode.value,
                           "certified": rep.certify, "method": rep.method.value, "ok": rep.ok,
                           "critical_points": cps}
    out["designer"] = [{"critical_point": a.critical_point, "step": a.step, "knob": a.knob,
                        "variables": list(a.variables),
                        "threshold": None if a.threshold is None else num(a.threshold, mode),
                        "passing_scale": None if a.passing_scale is None else
                        num(a.passing_scale, mode),
                        "limiting": a.limiting, "fixable": a.fixable} for a in design]
    return out


def _text(js: dict[str, Any]) -> str:
    lines = [f"plan {js['plan']} ({js['mode']} mode, method {js['method']}): "
             + ("VERIFIED" if js["ok"] else "FAILS")]
    for cp in js["critical_points"]:
        lines.append(f"\ncritical point {cp['critical_point']}: states "
                     + " -> ".join("{" + ", ".join(s) + "}" for s in cp["states"]))
        if "paper_not_applicable" in cp:
            lines.append(f"  paper method not applicable: {cp['paper_not_applicable']}")
        for st in cp["steps"]:
            lines.append(f"  step {st['index']}: make {st['new_contact']}")
            if "sound" in st:
                s = st["sound"]
                lines.append(f"    sound: {'ok' if s['ok'] else 'FAILS'}"
                             + ("" if s["start_clear"] else "; R_i is not clear of the contact")
                             + ("" if s["all_generators_approach"] else
                                "; some admissible velocity does not approach the contact"))
                for c in s["contacts"]:
                    if c["verdict"] == "possible":
                        w = c["witness"]
                        lines.append(f"      {c['contact']}: POSSIBLE  start {w['start']} "
                                     f"velocity {w['velocity']} hit {w['hit']} "
                                     f"tolerances {w['tolerances']}")
                        if "legal_cells" in c:
                            lines.append("        LEGAL cells met: "
                                         + (", ".join(c["legal_cells"]) or "none"))
                    else:
                        lines.append(f"      {c['contact']}: excluded ({c['proof']})")
                for e in s["extent"]:
                    if not e["ok"]:
                        lines.append(f"      extent {e['row']}: LANDS OUTSIDE (max "
                                     f"{e['maximum']} > {e['bound']}) at {e['witness']}")
            if "paper" in st:
                p = st["paper"]
                lines.append(f"    paper: {'ok' if p['ok'] else 'FAILS'}; "
                             f"{len(p['misses'])} reachable pose(s) outside its F_i")
        for w in cp["wrench"]:
            head = "    wrench {" + ", ".join(w["state"]) + "}: "
            if "reason" in w:
                lines.append(head + w["reason"])
            else:
                lines.append(head + f"{len(w.get('jamming', []))} jamming, "
                             f"{len(w.get('maintenance', []))} maintenance halfspace(s)")
    for a in js["designer"]:
        lines.append(f"  designer: {a['critical_point']} step {a['step']} knob {a['knob']}: "
                     + ("no scale of it limits the step" if a["threshold"] is None else
                        f"no scale of it alone makes the step pass ({a['limiting']} stays "
                        "possible)" if Fraction(a["threshold"]) == 0 else
                        f"passes for scale < {a['threshold']} (limited by {a['limiting']})"))
    return "\n".join(lines) + "\n"


def register(group: click.Group) -> None:
    """Add ``verify`` to the CLI group."""

    @group.command("verify")
    @click.argument("plan", type=click.Path(dir_okay=False))
    @click.option("--exact", is_flag=True, help="Exact rational arithmetic (cdd-gmp).")
    @click.option("--certify", is_flag=True,
                  help="Certified mode: float LPs checked exactly, Farkas certificates.")
    @click.option("--method", type=click.Choice(["paper", "sound", "both"]), default="sound",
                  show_default=True, help="Forward projection deciding the verdict.")
    @click.option("--json", "as_json", is_flag=True, help="JSON report on stdout.")
    @click.option("--legal", is_flag=True,
                  help="Also report the LEGAL cells each possible contact's hit poses meet.")
    @click.option("--certificate", "cert_path", type=click.Path(dir_okay=False), default=None,
                  help="With --certify: write the certificate of the verification "
                       "(exclusions with their geometry, step claims; not the lattice or "
                       "wrench items: use `fmkernel certify` for those).")
    def verify_cmd(plan: str, exact: bool, certify: bool, method: str, as_json: bool,
                   legal: bool, cert_path: str | None) -> None:
        """Verify the PNTs of PLAN: exit 0 verified, 1 fails, 2 bad input."""
        from ..designer import design_report
        from ..errors import InputError

        if cert_path is not None and not certify:
            raise InputError("--certificate needs --certify", field="--certificate",
                             fix="add --certify")
        if cert_path is not None:
            check_output_path(cert_path, field="--certificate", what="certificate")
        mode = Mode.EXACT if (exact or certify) else Mode.FLOAT
        rep = verify_plan(load_plan(plan), mode=mode, method=Method(method), certify=certify,
                          legal=legal)
        design = design_report(rep) if not rep.ok and rep.method is not Method.PAPER else ()
        js = report_json(rep, design)
        cert_text = None
        if cert_path is not None:
            from ..certificate import build_certificate, dumps_certificate
            from ..errors import FmkernelError
            from ..plan_certificate import verification_certificate_items

            try:
                cert_text = dumps_certificate(build_certificate(
                    verification_certificate_items(rep)))
            except InputError:
                raise
            except FmkernelError as exc:
                raise InputError(f"cannot write the certificate: {exc}",
                                 field="--certificate", fix="run without --certificate and "
                                 "report the plan") from None
        out = dumps_json(js) if as_json else _text(js)
        if cert_path is not None and cert_text is not None:
            write_output(cert_path, cert_text, field="--certificate")
        click.echo(out, nl=False)
        if not rep.ok:
            raise click.exceptions.Exit(1)
