"""``fmkernel contacts PLAN``: the primitive contacts and their C-surfaces at each critical point.

The logic is :func:`fmkernel.plan.contacts_at`; this module only parses, calls and prints.
"""

from __future__ import annotations

from typing import Any

import click

from ..io import dumps_json
from ..numbers import Mode, format_number
from ..plan import Assembly, CriticalPoint, contacts_at, load_assembly, load_plan

__all__ = ["contacts_report", "register"]


def _num(x: Any, mode: Mode) -> str:
    if mode is Mode.EXACT:
        return format_number(x)
    return repr(float(x) + 0.0)  # + 0.0: no "-0.0"


def _strings(obj: Any, mode: Mode) -> Any:
    """Every number of a JSON-ready structure as a string (``"p/q"`` in exact mode)."""
    if isinstance(obj, dict):
        return {k: _strings(v, mode) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_strings(v, mode) for v in obj]
    if obj is None or isinstance(obj, str | bool):
        return obj
    return _num(obj, mode)


def _pose_json(cp: CriticalPoint, mode: Mode) -> dict[str, Any]:
    pose = cp.pose
    if mode is Mode.EXACT:
        t: list[Any] = list(pose.translation)
        r: list[Any] = [list(row) for row in pose.rotation]
    else:
        t, r = pose.t.tolist(), pose.R.tolist()
    return {"translation": _strings(t, mode), "rotation": _strings(r, mode)}


def contacts_report(asm: Assembly, cp_ids: list[str], mode: Mode) -> dict[str, Any]:
    """The JSON report: per critical point its pose, space and contacts (numbers as strings)."""
    space = asm.plan.space()
    lo, hi = space.bounds(Mode.EXACT)
    out: dict[str, Any] = {
        "plan": asm.plan.source,
        "mode": mode.value,
        "planar": asm.plan.planar,
        "units": asm.plan.units,
        "variables": [{"name": v.name, "kind": v.kind,
                       "lower": None if lo[i] is None else _num(lo[i], mode),
                       "upper": None if hi[i] is None else _num(hi[i], mode)}
                      for i, v in enumerate(space.variables)],
        "critical_points": [],
    }
    for cid in cp_ids:
        cp = asm.critical_point(cid)
        contacts = contacts_at(asm, cid, mode)
        out["critical_points"].append({
            "id": cp.id,
            "origin": cp.origin,
            "parameter": None if cp.parameter is None else _num(cp.parameter, mode),
            "pose": _pose_json(cp, mode),
            "contacts": [_strings(c.to_json(), mode) for c in contacts],
        })
    return out


def _row_text(row: dict[str, str], rhs: str) -> str:
    text = ""
    for n, c in row.items():
        if _frac(c) == 0.0:
            continue
        neg = c.startswith("-")
        mag = c[1:] if neg else c
        sign = ("-" if neg else "") if not text else (" - " if neg else " + ")
        text += f"{sign}{mag}*{n}"
    return (text or "0") + f" = {rhs}"


def _frac(s: str) -> float:
    if "/" in s:
        p, q = s.split("/")
        return int(p) / int(q)
    return float(s)


def _print_human(report: dict[str, Any]) -> None:
    names = [v["name"] for v in report["variables"]]
    click.echo(f"plan {report['plan']} ({report['mode']} mode, "
               f"{'planar' if report['planar'] else '3-D'}); variables: {' '.join(names)}")
    for cp in report["critical_points"]:
        contacts = cp["contacts"]
        click.echo(f"\ncritical point {cp['id']} ({cp['origin']}), translation "
                   f"[{', '.join(cp['pose']['translation'])}]: {len(contacts)} contacts")
        if not contacts:
            continue
        w_id = max(2, *(len(c["id"]) for c in contacts))
        w_ty = max(4, *(len(c["type"]) for c in contacts))
        w_mv = max(6, *(len(c["moving"]) for c in contacts))
        w_st = max(10, *(len(c["stationary"]) for c in contacts))
        click.echo(f"  {'id':<{w_id}}  {'type':<{w_ty}}  {'moving':<{w_mv}}  "
                   f"{'stationary':<{w_st}}  extent  C-surface")
        for c in contacts:
            click.echo(f"  {c['id']:<{w_id}}  {c['type']:<{w_ty}}  {c['moving']:<{w_mv}}  "
                       f"{c['stationary']:<{w_st}}  {len(c['extent']):>6}  "
                       f"{_row_text(c['row'], c['rhs'])}")


def register(group: click.Group) -> None:
    @group.command("contacts")
    @click.argument("plan", type=click.Path(dir_okay=False))
    @click.option("--critical-point", "cp_id", default=None, metavar="ID",
                  help="Only this critical point (default: all).")
    @click.option("--exact", is_flag=True, help="Exact rational arithmetic (numbers as p/q).")
    @click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
    def contacts(plan: str, cp_id: str | None, exact: bool, as_json: bool) -> None:
        """Primitive contacts and linearized C-surfaces at the critical points of PLAN.

        For each critical point: the contacts enumerated on the clearance-free parts, each
        with its features (world coordinates), the twist reference point, the C-surface row
        (coefficient per variable: dx dy dz rx ry rz, or dx dz dtheta in planar mode, then the
        tolerance variables) with its right-hand side, and the extent rows A x <= b.  The twist
        is the translation of the reference point followed by a small rotation vector about it.
        """
        mode = Mode.EXACT if exact else Mode.FLOAT
        asm = load_assembly(load_plan(plan))
        ids = [cp_id] if cp_id is not None else [cp.id for cp in asm.critical_points]
        report = contacts_report(asm, ids, mode)
        if as_json:
            click.echo(dumps_json(report), nl=False)
        else:
            _print_human(report)
