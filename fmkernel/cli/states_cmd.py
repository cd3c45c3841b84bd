"""``fmkernel states PLAN`` and ``fmkernel lattice PLAN -o FILE``: contact states (paper §5).

The logic is :func:`fmkernel.legal.contact_states` (LEGAL from the primitive contacts, then
:func:`fmkernel.lattice.contact_lattice`); this module only parses, calls and prints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from ..errors import InputError
from ..io import check_output_path, dumps_json, write_output
from ..lattice import (
    Lattice,
    contact_lattice,
    lattice_certificate,
    lattice_to_dot,
    lattice_to_json,
    render,
)
from ..legal import Legal, legal_at, legal_to_json
from ..numbers import Mode, format_number
from ..plan import Assembly, load_assembly, load_plan

__all__ = ["register", "states_report"]

_IMAGE = (".dot", ".gv", ".svg", ".png", ".pdf")


def _mode(exact: bool, certify: bool) -> tuple[Mode, bool]:
    if exact and certify:
        raise InputError("--exact and --certify exclude each other",
                         fix="use --exact (every LP in rationals) or --certify (float solves, "
                         "every verdict proved exactly)")
    return (Mode.EXACT if exact else Mode.FLOAT), certify


def _ids(asm: Assembly, cp_id: str | None) -> list[str]:
    ids = [cp.id for cp in asm.critical_points]
    if cp_id is None:
        return ids
    if cp_id not in ids:
        raise InputError(f"no critical point {cp_id!r} (the plan has {', '.join(ids) or 'none'})",
                         source=str(asm.plan.source), field="--critical-point",
                         fix="give one of the plan's critical point ids")
    return [cp_id]


def _radius(value: str | None) -> float | None:
    if value is None:
        return None
    try:
        r = float(value)
    except ValueError:
        r = math.nan
    if not (math.isfinite(r) and r > 0):
        raise InputError(f"--radius must be a positive number, not {value!r}", field="--radius",
                         fix="give the neighbourhood's translation radius in plan units, "
                         "e.g. --radius 0.05")
    return r


def _lattice(asm: Assembly, cid: str, mode: Mode, certify: bool,
             radius: float | None = None) -> tuple[Legal, Lattice]:
    legal = legal_at(asm, cid, mode, certify, radius)
    return legal, contact_lattice(list(legal.contacts), list(legal.cells), mode=mode,
                                  certify=certify, critical_point=cid)


def _lattices(plan: str, cp_id: str | None, mode: Mode, certify: bool,
              radius: float | None) -> tuple[Assembly, list[tuple[Legal, Lattice]]]:
    asm = load_assembly(load_plan(plan))
    return asm, [_lattice(asm, cid, mode, certify, radius) for cid in _ids(asm, cp_id)]


def states_report(asm: Assembly, lattices: list[tuple[Legal, Lattice]], mode: Mode,
                  certify: bool) -> dict[str, Any]:
    """The JSON report: per critical point :func:`fmkernel.lattice.lattice_to_json` plus
    ``legal`` (:func:`fmkernel.legal.legal_to_json`)."""
    return {"plan": str(asm.plan.source), "mode": mode.value, "certified": certify,
            "planar": asm.plan.planar,
            "critical_points": [{**lattice_to_json(lat), "legal": legal_to_json(legal)}
                                for legal, lat in lattices]}


def _combined_certificate(lattices: list[Lattice]) -> dict[str, Any]:
    from ..certificate import build_certificate

    items: list[dict[str, Any]] = []
    unsupported: list[str] = []
    for lat in lattices:
        cert = lattice_certificate(lat)
        for it in cert["items"]:
            it = dict(it)
            it["id"] = f"{lat.critical_point}: {it.get('id', '')}"
            items.append(it)
        unsupported += [f"{lat.critical_point}: {u}" for u in cert.get("unsupported", [])]
    out = build_certificate(items)
    if unsupported:
        out["unsupported"] = unsupported
    return out


def _num(x: Any) -> str:
    if isinstance(x, float):
        return f"{x + 0.0:.6g}"
    return format_number(x)


def _print_human(legal: Legal, lat: Lattice) -> None:
    names = lat.space.names
    valid = [s for s in lat.states if s.valid]
    click.echo(f"\ncritical point {lat.critical_point}: {len(lat.contacts)} contacts, "
               f"{len(lat.cells)} LEGAL cells, {len(valid)} valid sets, "
               f"{len(lat.contact_states)} contact states, {lat.stats.total} LPs")
    click.echo(f"  LEGAL within |translation| <= {legal.radius:.6g}, |rotation| <= "
               f"{legal.radius / legal.arm:.6g} rad; {len(legal.groups)} contact groups, "
               f"{legal.lps} LPs to build the cells")
    for c in lat.contacts:
        click.echo(f"  {c.id}: {' '.join(f for f in c.features if f)}")
    index = {s.key: k for k, s in enumerate(lat.states)}
    for k, s in enumerate(lat.states):
        label = "{" + ", ".join(s.contacts) + "}"
        if not s.valid:
            click.echo(f"  s{k} {label}: not valid (formal top element)")
            continue
        kind = "contact state" if s.exact else "valid, never exactly"
        dims = f"dim {s.dimension}" + (f" (rank-based {s.rank_dimension})"
                                        if s.dimension_differs else "")
        adj = sorted(index[t.key] for t in lat.adjacent(s))
        wit = ("" if s.witness is None else
               " witness " + ", ".join(f"{n}={_num(v)}" for n, v in zip(names, s.witness,
                                                                        strict=True)
                                       if v != 0))
        click.echo(f"  s{k} {label}: {kind}, {dims}, cell {s.witness_cell}, adjacent "
                   f"{' '.join(f's{a}' for a in adj) or '-'};{wit or ' witness 0'}")


def register(group: click.Group) -> None:
    @group.command("states")
    @click.argument("plan", type=click.Path(dir_okay=False))
    @click.option("--critical-point", "cp_id", default=None, metavar="ID",
                  help="Only this critical point (default: all).")
    @click.option("--exact", is_flag=True, help="Every LP in exact rational arithmetic.")
    @click.option("--certify", is_flag=True,
                  help="Float solves, every verdict proved exactly (certificates in the JSON).")
    @click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
    @click.option("-o", "--output", "cert_out", default=None, metavar="CERT",
                  type=click.Path(dir_okay=False),
                  help="With --certify: write every verdict's certificate to CERT "
                  "(check it with fmkernel check-certificate).")
    @click.option("--radius", "radius", default=None, metavar="R",
                  help="Neighbourhood radius (plan units; rotations R/arm) instead of the "
                  "automatic one.")
    def states(plan: str, cp_id: str | None, exact: bool, certify: bool, as_json: bool,
               cert_out: str | None, radius: str | None) -> None:
        """Contact states and their lattice at the critical points of PLAN (paper §5).

        LEGAL is built from the primitive contacts (separating planes, convex cells); a set
        of contacts is valid if its polytopes meet a cell, a contact state if some point of
        that region keeps every other contact strictly separated.  Per state: its contacts,
        true and rank-based dimension, a witness pose, its cell and its adjacent states.
        """
        mode, cert = _mode(exact, certify)
        r = _radius(radius)
        if cert_out is not None and not cert:
            raise InputError("-o CERT writes certificates, which only --certify produces",
                             field="-o", fix="add --certify")
        if cert_out is not None:
            check_output_path(cert_out, field="-o", what="certificate")
        asm, lattices = _lattices(plan, cp_id, mode, cert, r)
        if cert_out is not None:
            combined = _combined_certificate([lat for _, lat in lattices])
            write_output(cert_out, dumps_json(combined), field="-o")
        if as_json:
            click.echo(dumps_json(states_report(asm, lattices, mode, cert)), nl=False)
            return
        click.echo(f"plan {asm.plan.source} ({'certified' if cert else mode.value} mode, "
                   f"{'planar' if asm.plan.planar else '3-D'}); variables: "
                   f"{' '.join(asm.plan.space().names)}")
        for legal, lat in lattices:
            _print_human(legal, lat)
        if cert_out is not None:
            click.echo(f"\ncertificate written to {cert_out}")

    @group.command("lattice")
    @click.argument("plan", type=click.Path(dir_okay=False))
    @click.option("-o", "--output", "out", required=True, metavar="FILE",
                  type=click.Path(dir_okay=False),
                  help="FILE.dot (Graphviz source) or FILE.svg / .png / .pdf (needs graphviz).")
    @click.option("--critical-point", "cp_id", default=None, metavar="ID",
                  help="The critical point to draw (required when the plan has several).")
    @click.option("--exact", is_flag=True, help="Every LP in exact rational arithmetic.")
    @click.option("--certify", is_flag=True, help="Float solves, every verdict proved exactly.")
    @click.option("--radius", "radius", default=None, metavar="R",
                  help="Neighbourhood radius (plan units; rotations R/arm) instead of the "
                  "automatic one.")
    def lattice(plan: str, out: str, cp_id: str | None, exact: bool, certify: bool,
                radius: str | None) -> None:
        """Draw the contact-state lattice of one critical point of PLAN.

        States are labeled by their contacts and dimension; contact states solid, valid sets
        that never occur exactly dashed, an invalid top element dotted.
        """
        mode, cert = _mode(exact, certify)
        r = _radius(radius)
        suffix = Path(out).suffix.lower()
        if suffix not in _IMAGE:
            raise InputError(f"unknown output type {suffix or '(none)'!r}", field="-o",
                             fix="name the file .dot, .gv, .svg, .png or .pdf")
        check_output_path(out, field="-o", what="drawing")
        asm = load_assembly(load_plan(plan))
        ids = _ids(asm, cp_id)
        if len(ids) != 1:
            raise InputError(f"the plan has {len(ids)} critical points ({', '.join(ids)})",
                             field="--critical-point", fix="choose one with --critical-point ID")
        _, lat = _lattice(asm, ids[0], mode, cert, r)
        render(lattice_to_dot(lat), out)
        click.echo(f"{out}: lattice of {ids[0]} ({len([s for s in lat.states if s.valid])} "
                   f"valid sets, {len(lat.contact_states)} contact states)")
