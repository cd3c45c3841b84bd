"""``fmkernel wrench FILE [--exact] [--json] [--plot FILE]``: applied-wrench constraints (§7).

The command parses the state file, calls :mod:`fmkernel.wrench` and prints; bad input becomes a
one-line message and exit code 2 (through the group's handler), and no output file is written.
"""

from __future__ import annotations

from typing import Any

import click

from ..errors import InputError
from ..io import check_output_path, dumps_json
from ..numbers import Mode, format_number
from ..wrench import (
    Classification,
    Halfspace,
    WrenchConstraints,
    classify_wrench,
    constraints_to_json,
    load_wrench_file,
    plot_jamming_diagram,
    wrench_constraints_for_state,
)

__all__ = ["register"]


def _vec(x: Any) -> str:
    return "(" + ", ".join(format_number(t) for t in list(x)) + ")"


def _linear(h: Halfspace, names: list[str]) -> str:
    terms = [f"{format_number(c)}*{n}" for c, n in zip(h.normal.tolist(), names, strict=True)
             if c != 0]
    return " + ".join(terms).replace("+ -", "- ") or "0"


def _human(cons: WrenchConstraints, results: list[Classification], source: str) -> list[str]:
    st = cons.state
    names = ["F_x", "F_z", "M"] if st.planar else ["F_x", "F_y", "F_z", "M_x", "M_y", "M_z"]
    mode = "exact" if st.mode is Mode.EXACT else "float"
    lines = [f"{source}: {'planar' if st.planar else '6-dof'} {st.k}-point contact state, "
             f"mu = {format_number(st.mu)} ({mode})",
             f"  wrench w = ({', '.join(names)})"]
    for i in range(st.k):
        lines.append(f"  contact {i}: r = {_vec(st.r[i])}  A = {_vec(st.A[i])}  "
                     f"B = {_vec(st.B[i])}")
    lines.append(f"  [V;W] = {_vec(st.s)}")
    for j in range(st.E.shape[0]):
        lines.append(f"  extra vector in H: {_vec(st.E[j])}")
    if st.extras_dropped:
        lines.append("  extra vectors already in H (ignored): "
                     + ", ".join(f"extra_vectors[{j}]" for j in st.extras_dropped))
    lines.append("jamming avoidance (w not in the sticking region, delta >= 0):")
    lines.append(f"  {_linear(cons.jamming, names)} {cons.jamming.sense.value} "
                 f"{format_number(cons.jamming.offset)}")
    lines.append("contact maintenance (f_i > 0):")
    for i, h in enumerate(cons.maintenance):
        lines.append(f"  contact {i}: {_linear(h, names)} {h.sense.value} "
                     f"{format_number(h.offset)}")
    if results:
        lines.append("classification:")
    for c in results:
        lost = ", ".join(map(str, c.contacts_lost))
        extra = f" (contacts lost: {lost})" if c.contacts_lost else ""
        lines.append(f"  w = {_vec(c.wrench)}: {c.result.value}{extra}; f = {_vec(c.f)}, "
                     f"delta = {format_number(c.delta)}")
        if any(t != 0 for t in c.unresolved.tolist()):
            lines.append(f"    unresolved part (outside span of the model): {_vec(c.unresolved)}")
    return lines


def register(group: click.Group) -> None:
    @group.command("wrench")
    @click.argument("file", type=click.Path(dir_okay=False))
    @click.option("--exact", is_flag=True, help="Exact rational arithmetic (output as p/q).")
    @click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
    @click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
                  help="Write the jamming diagram of a planar 2-point state (.png or .svg).")
    def wrench(file: str, exact: bool, as_json: bool, plot_path: str | None) -> None:
        """Jamming-avoidance and contact-maintenance constraints on the applied wrench (§7).

        FILE (JSON, or TOML by suffix) gives mu, planar, origin, contacts (point, normal,
        velocity), and optionally extra_vectors, wrenches to classify and radius (for --plot).
        """
        if plot_path is not None:
            check_output_path(plot_path, field="--plot", what="diagram")
        mode = Mode.EXACT if exact else Mode.FLOAT
        problem = load_wrench_file(file, mode=mode)
        try:
            cons = wrench_constraints_for_state(
                problem.contacts, problem.mu, planar=problem.planar, origin=problem.origin,
                extra_vectors=problem.extra_vectors, mode=mode)
            results = [classify_wrench(cons, w, field=f"wrenches[{j}]")
                       for j, w in enumerate(problem.wrenches)]
        except InputError as exc:
            raise exc.with_context(source=problem.source) from None
        if plot_path is not None:
            plot_jamming_diagram(problem, plot_path)
        if as_json:
            click.echo(dumps_json(constraints_to_json(cons, results)), nl=False)
        else:
            click.echo("\n".join(_human(cons, results, problem.source)))
            if plot_path is not None:
                click.echo(f"jamming diagram written to {plot_path}")
