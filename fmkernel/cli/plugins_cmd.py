"""``fmkernel plugins``: what is installed and usable."""

from __future__ import annotations

from typing import Any

import click

from ..io import dumps_json
from ..registry import get_registry


def plugins_report() -> list[dict[str, Any]]:
    """One entry per loaded plugin: version, contact types, LP backends (exact, available)."""
    reg = get_registry()
    out = []
    for info in reg.plugins:
        backends = []
        for name in info.provides.get("lp_backends", []):
            be = reg.lp_backends[name]
            ok, why = be.available()
            backends.append({"name": name, "exact": bool(be.exact), "available": ok,
                             **({} if ok else {"reason": why})})
        out.append({
            "name": info.name,
            "distribution": info.distribution,
            "version": info.version,
            "contact_types": list(info.provides.get("contact_types", [])),
            "lp_backends": backends,
            "certifiers": list(info.provides.get("certifiers", [])),
        })
    return out


def register(group: click.Group) -> None:
    @group.command("plugins")
    @click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
    def plugins(as_json: bool) -> None:
        """List plugins, their versions, contact types and LP backends."""
        report = plugins_report()
        if as_json:
            click.echo(dumps_json(report), nl=False)
            return
        for p in report:
            click.echo(f"{p['name']} ({p['distribution'] or '-'} {p['version'] or ''})".rstrip())
            if p["contact_types"]:
                click.echo(f"  contact types: {', '.join(p['contact_types'])}")
            for b in p["lp_backends"]:
                state = "available" if b["available"] else f"NOT available: {b['reason']}"
                kind = "exact" if b["exact"] else "float"
                click.echo(f"  LP backend {b['name']}: {kind}, {state}")
            if p["certifiers"]:
                click.echo(f"  certifiers: {', '.join(p['certifiers'])}")
