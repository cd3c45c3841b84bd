"""Contact-state lattice benchmark (issue 4, deliverable 5).

Enumerates the lattice of

* ``box``: the 3-D box peg at the rim of a square hole with the hole-width tolerance variables
  ``tau_x``, ``tau_y`` (``examples/box_peg_rim.toml``, critical point ``rim``), LEGAL from
  :func:`fmkernel.legal.legal_at`;
* ``box-split``: the same contacts with the *temporary* LEGAL of :func:`split_cells` (below):
  the all-separated cell plus one "past extent row e" cell per (contact, extent row), 21 cells,
  so that every candidate set is tested in many cells;
* ``box at the rim edges``: the box peg half-way into the hole (``box_peg_rim_walls.toml``,
  critical point ``inrim``): 16 contacts with the wall tolerances, LEGAL from ``legal_at``
  (:func:`walls_inputs`; not in ``--quick``);
* ``prism``: a regular-ish N-sided prism peg (octagon by default) inserted halfway into a
  matching hole of an N-sided prism block, wall clearance 0.02, two wall tolerance variables;
  LEGAL is the all-separated cell of :func:`split_cells`.  ``legal_at`` on this plan takes
  about 4 s and gives that same all-separated cell with a neighbourhood box added
  (``|dx|, … <= 0.05``), whose lattice is smaller (20,898 valid sets against 36,543); the
  stand-in cell is kept so that the prism's figures compare with the earlier rounds';

side by side, in one process, with a naive baseline: one cold ``scipy.optimize.linprog``
(HiGHS) per candidate ``(C, cell)``, built with :func:`fmkernel.lattice.max_slack_problem`,
with the SAME apriori pruning (written out independently here, so the two lattices are also
compared: valid sets and exact sets must agree).  Float mode is
:func:`fmkernel.lattice.contact_lattice` (hot shared HiGHS model per cell plus verdict
inference, ``dimensions=False``); certified mode the same with ``certify=True``.

Prints per example: candidate verdicts ``(C, cell)``, LPs actually solved, µs per verdict, the
total, and the speed-ups.  Float runs are the best of ``--repeat`` runs, interleaved with the
certified runs (one of each in turn: a ratio is measured in one stretch of time on a machine
whose speed drifts); on the two small box examples the naive and certified runs are best of
``--repeat`` too (the 16-contact box: naive once, certified best of
2; the prism's naive and certified runs once).

Usage::

    python benchmarks/lattice.py              # box, box-split, box at the rim edges, prism
    python benchmarks/lattice.py --quick      # box and box-split only, no certified prism
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linprog

from fmkernel.lattice import (
    FLOAT_SLACK_TOL,
    Cell,
    Contact,
    Lattice,
    contact_from_primitive,
    contact_lattice,
    max_slack_problem,
)
from fmkernel.polytope import HPolytope

ROOT = Path(__file__).resolve().parent.parent

__all__ = ["box_inputs", "naive_lattice", "prism_inputs", "prism_plan_from_ring", "prism_plan_text",
           "run", "split_cells", "walls_inputs"]


# ---------------------------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------------------------

def split_cells(contacts: Sequence[Contact], extent_cells: bool = True) -> list[Cell]:
    """A simple sound LEGAL approximation (temporary; the benchmark's stand-in cells).

    ``L0`` = every contact on its separated side (separation rows: those halfspaces).  With
    ``extent_cells``, for every contact ``l`` and extent row ``e·x <= f`` of ``l`` a cell with
    ``l``'s halfspace replaced by ``−e·x <= −f`` ("past the extent", its separation row).  Every
    separation row is sound (``H_l`` lies on the C-surface, resp. inside its extent rows).
    """
    space = contacts[0].polytope.space
    for c in contacts:
        space = space.join(c.polytope.space).join(c.separated.space)
    mode = contacts[0].polytope.mode          # exact contacts (certified mode) keep exact cells
    seps = [c.separated.lift(space).to_mode(mode) for c in contacts]
    A = np.concatenate([s.A_ub for s in seps])
    b = np.concatenate([s.b_ub for s in seps])
    labels = [f"{c.id} separated" for c in contacts]
    sep = {c.id: k for k, c in enumerate(contacts)}
    cells = [Cell("L0", HPolytope.build(space, A_ub=A, b_ub=b, labels_ub=labels, mode=mode),
                  sep)]
    if not extent_cells:
        return cells
    for k, c in enumerate(contacts):
        H = c.polytope.lift(space).to_mode(mode)
        for e in range(H.A_ub.shape[0]):
            A2, b2, lab = A.copy(), b.copy(), list(labels)
            A2[k], b2[k] = -H.A_ub[e], -H.b_ub[e]
            lab[k] = f"{c.id} past extent {e}"
            cells.append(Cell(f"L{c.id}.{e}", HPolytope.build(space, A_ub=A2, b_ub=b2,
                                                              labels_ub=lab, mode=mode), sep))
    return cells


def box_inputs(split: bool = False, exact: bool = False) -> tuple[list[Contact], list[Cell]]:
    """The box peg at the rim: contacts and LEGAL cells (legal.py, or :func:`split_cells`).

    ``exact``: the plan's exact geometry (what ``fmkernel states --certify`` uses: decimal
    numbers such as the 0.01 tolerances as Fractions, not their binary floats)."""
    from fmkernel.numbers import Mode
    from fmkernel.plan import load_plan

    plan = load_plan(ROOT / "examples" / "box_peg_rim.toml")
    if not split:
        from fmkernel.legal import legal_at

        leg = legal_at(plan, "rim", certify=exact)
        return list(leg.contacts), list(leg.cells)
    from fmkernel.plan import contacts_at

    cts = [contact_from_primitive(p)
           for p in contacts_at(plan, "rim", Mode.EXACT if exact else Mode.FLOAT)]
    return cts, split_cells(cts)


def walls_inputs(exact: bool = False) -> tuple[list[Contact], list[Cell]]:
    """The box peg half-way into the hole, at the rim edges (``examples/box_peg_rim_walls.toml``,
    critical point ``inrim``): 16 contacts (every base vertex on two receding walls, every
    vertical edge across two rim edges), the wall tolerances ``tau_x``, ``tau_y``, LEGAL from
    :func:`fmkernel.legal.legal_at` (one cell).  ``exact``: the plan's exact geometry."""
    from fmkernel.legal import legal_at
    from fmkernel.plan import load_plan

    leg = legal_at(load_plan(ROOT / "examples" / "box_peg_rim_walls.toml"), "inrim",
                   certify=exact)
    return list(leg.contacts), list(leg.cells)


_RINGS: dict[int, list[list[float]]] = {
    6: [[1, 0], [0.5, 1], [-0.5, 1], [-1, 0], [-0.5, -1], [0.5, -1]],
    8: [[1, 0.5], [0.5, 1], [-0.5, 1], [-1, 0.5], [-1, -0.5], [-0.5, -1], [0.5, -1], [1, -0.5]],
    12: [[1, 0], [0.8, 0.6], [0.6, 0.8], [0, 1], [-0.6, 0.8], [-0.8, 0.6], [-1, 0],
         [-0.8, -0.6], [-0.6, -0.8], [0, -1], [0.6, -0.8], [0.8, -0.6]],
}


def prism_plan_text(sides: int = 8, depth: float = 0.5) -> str:
    """Plan file text: an N-gon prism peg ``depth`` deep in a matching N-gon hole.

    The polygons have simple coordinates (no rounded trigonometry, whose 1e-7 residues make
    near-degenerate LPs); the hole walls recede by 0.02 and walls 0 and N/2 carry tolerance
    variables ``tau_0``, ``tau_<N/2>`` (bound 0.01).
    """
    if sides not in _RINGS:
        raise ValueError(f"sides must be one of {sorted(_RINGS)}")
    return prism_plan_from_ring(_RINGS[sides], depth)


def prism_plan_from_ring(ring: Sequence[Sequence[float]], depth: float = 0.5) -> str:
    """:func:`prism_plan_text` for any convex polygon ``ring`` (the peg; the block is twice it)."""
    sides = len(ring)
    outer = [[2 * a, 2 * b] for a, b in ring]
    tol = "\n".join(
        f'[[tolerances]]\nname = "tau_{k}"\nbound = 0.01\n'
        f'displaces = [{{feature = "block.wall_{k}", offset = 1}}]\n'
        for k in (0, sides // 2))
    return f'''title = "{sides}-gon prism peg in a matching hole"
units = "mm"
reference_point = [0, 0, 0]
[parts.peg]
role = "moving"
generator = "prism"
polygon = {ring}
height = 2
[parts.block]
role = "stationary"
generator = "prism_with_hole"
polygon = {outer}
hole = {ring}
height = 1
z0 = -1
[trajectory]
poses = [{{translation = [0, 0, 1]}}, {{translation = [0, 0, {-depth}]}}]
[[critical_points]]
id = "inserted"
at = 1
[[clearances]]
features = "block.walls"
dc = 0.02
{tol}'''


def prism_inputs(sides: int = 8) -> tuple[list[Contact], list[Cell]]:
    """Contacts of the inserted prism peg and the all-separated cell."""
    from fmkernel.plan import contacts_at, loads_plan

    plan = loads_plan(prism_plan_text(sides), source=f"<prism {sides}>")
    cts = [contact_from_primitive(p) for p in contacts_at(plan, "inserted")]
    return cts, split_cells(cts, extent_cells=False)


# ---------------------------------------------------------------------------------------------
# the naive baseline
# ---------------------------------------------------------------------------------------------

def naive_lattice(contacts: Sequence[Contact], cells: Sequence[Cell]
                  ) -> tuple[dict[frozenset[int], set[int]], dict[frozenset[int], set[int]], int]:
    """One cold ``scipy.optimize.linprog`` per candidate (C, cell), same apriori pruning.

    Returns
    -------
    (valid, exact, lps)
        Contact-index sets → cells where valid / exact (``t* > FLOAT_SLACK_TOL``), LP count.
    """
    space = cells[0].polytope.space
    for c in contacts:
        space = space.join(c.polytope.space).join(c.separated.space)
    for cell in cells:
        space = space.join(cell.polytope.space)
    valid: dict[frozenset[int], set[int]] = {}
    exact: dict[frozenset[int], set[int]] = {}
    lps = 0
    level: dict[frozenset[int], set[int]] = {frozenset(): set(range(len(cells)))}
    while level:
        ok_level = []
        for C, cand in level.items():
            ok = set()
            for j in sorted(cand):
                p = max_slack_problem([contacts[i] for i in sorted(C)],
                                      [c for k, c in enumerate(contacts) if k not in C],
                                      cells[j], space)
                bounds = [(None if lo is None else float(lo), None if hi is None else float(hi))
                          for lo, hi in zip(p.lower, p.upper, strict=True)]
                r = linprog(p.c, A_ub=p.A_ub if p.m_ub else None,
                            b_ub=p.b_ub if p.m_ub else None,
                            A_eq=p.A_eq if p.m_eq else None, b_eq=p.b_eq if p.m_eq else None,
                            bounds=bounds, method="highs")
                lps += 1
                if r.status == 0:
                    ok.add(j)
                    if r.x[-1] > FLOAT_SLACK_TOL:
                        exact.setdefault(C, set()).add(j)
                elif r.status != 2:
                    raise RuntimeError(f"linprog: {r.message}")
            if ok:
                valid[C] = ok
                ok_level.append(C)
        nxt: dict[frozenset[int], set[int]] = {}
        for C in ok_level:
            for ell in range((max(C) if C else -1) + 1, len(contacts)):
                D = C | {ell}
                cand = set(valid[C])
                for k in D:
                    cand &= valid.get(D - {k}, set())
                    if not cand:
                        break
                if cand:
                    nxt[D] = cand
        level = nxt
    return valid, exact, lps


# ---------------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------------

def _index_sets(lat: Lattice) -> tuple[dict[frozenset[int], set[int]],
                                       dict[frozenset[int], set[int]]]:
    pos = {c.id: k for k, c in enumerate(lat.contacts)}
    cpos = {c.id: k for k, c in enumerate(lat.cells)}
    valid = {frozenset(pos[i] for i in s.contacts): {cpos[c] for c in s.cells}
             for s in lat.states if s.valid}
    exact = {frozenset(pos[i] for i in s.contacts): {cpos[c] for c in s.exact_cells}
             for s in lat.states if s.exact}
    return valid, exact


def _best(fn: Any, repeat: int) -> tuple[float, Any]:
    """The shortest of ``repeat`` runs of ``fn`` and that run's result."""
    return _best_interleaved([fn], [repeat])[0]


def _best_interleaved(fns: Sequence[Any], repeats: Sequence[int]
                      ) -> list[tuple[float, Any]]:
    """:func:`_best` of several functions, their runs interleaved (one run of each in turn,
    until each has had its repeat count), so that each ratio between them is measured in the
    same stretch of time on a machine whose speed drifts."""
    best: list[tuple[float, Any]] = [(float("inf"), None) for _ in fns]
    for k in range(max(repeats, default=0)):
        for i, (fn, rep) in enumerate(zip(fns, repeats, strict=True)):
            if k < rep:
                t0 = time.perf_counter()
                out = fn()
                dt = time.perf_counter() - t0
                if dt < best[i][0]:
                    best[i] = (dt, out)
    return best


def run(name: str, contacts: Sequence[Contact], cells: Sequence[Cell], *, repeat: int = 1,
        certified: bool = True, naive_repeat: int = 1, cert_repeat: int = 1,
        exact_inputs: tuple[Sequence[Contact], Sequence[Cell]] | None = None
        ) -> dict[str, Any]:
    """Time naive, float and certified enumeration of one example; check they agree.

    Each is the best of its repeat count (``naive_repeat``, ``repeat``, ``cert_repeat``); the
    float and certified runs are interleaved (:func:`_best_interleaved`).
    ``exact_inputs``: the same contacts and cells in the plan's exact geometry, certified
    as ``fmkernel states --certify`` does (decimal rows scaled to integers,
    :mod:`fmkernel.lattice_scaling`), timed and compared with the float lattice too."""
    contact_lattice(contacts, cells, dimensions=False)       # warm-up (imports, HiGHS banner)
    t_naive, (nv, ne, n_lps) = _best(lambda: naive_lattice(contacts, cells), naive_repeat)
    # float, certified and certified on the exact geometry interleaved (their ratios)
    fns: list[Any] = [lambda: contact_lattice(contacts, cells, dimensions=False)]
    reps = [repeat]
    if certified:
        fns.append(lambda: contact_lattice(contacts, cells, dimensions=False, certify=True))
        reps.append(cert_repeat)
    if exact_inputs is not None:
        ce_in, le_in = exact_inputs
        fns.append(lambda: contact_lattice(ce_in, le_in, dimensions=False, certify=True))
        reps.append(cert_repeat)
    timed = _best_interleaved(fns, reps)
    t_float, lat = timed[0]
    fv, fe = _index_sets(lat)
    verdicts = (sum(len(s.verdicts) for s in lat.states if s.valid)
                + sum(len(s.verdicts) for s in lat.invalid))
    row: dict[str, Any] = {
        "example": name, "contacts": len(contacts), "cells": len(cells),
        "states": sum(s.valid for s in lat.states), "exact": len(lat.contact_states),
        "verdicts": verdicts, "naive_lps": n_lps, "naive_s": t_naive,
        "float_lps": lat.stats.lattice_lps, "float_inferred": lat.stats.inferred,
        "float_discarded": lat.stats.discarded,
        "float_s": t_float, "agree_float": (fv, fe) == (nv, ne),
    }
    if certified:
        t_cert, lc = timed[1]
        cv, ce = _index_sets(lc)
        row.update(cert_s=t_cert, cert_lps=lc.stats.lattice_lps + lc.stats.certify_lps
                   + lc.stats.exact_lps, agree_cert=(cv, ce) == (fv, fe),
                   cert_batch=lc.stats.batch_certified, cert_point=lc.stats.point_certified,
                   cert_resolved=lc.stats.certify_lps, disagreements=list(lc.stats.disagreements))
    if exact_inputs is not None:
        t_ex, lx = timed[-1]
        row.update(exact_s=t_ex, exact_scaled=lx.row_scales is not None,
                   exact_resolved=lx.stats.certify_lps, agree_exact=_index_sets(lx) == (fv, fe))
    return row


def _print(rows: Sequence[dict[str, Any]]) -> None:
    print("| example | contacts | cells | valid sets (exact) | verdicts (C, cell) | naive: LPs, "
          "µs/verdict, total | float: LPs (+inferred), µs/verdict, total | speed-up | "
          "certified: total, × float | certified, plan's exact geometry: total, × float "
          "| float = naive | certified = float |")
    print("| --- " * 12 + "|")
    for r in rows:
        v = r["verdicts"]
        cert = (f"{r['cert_s']:.3f} s, {r['cert_s'] / r['float_s']:.1f}×"
                if "cert_s" in r else "—")
        ex = (f"{r['exact_s']:.3f} s, {r['exact_s'] / r['float_s']:.1f}× "
              f"({'scaled rows' if r['exact_scaled'] else 'not scaled'}, "
              f"{r['exact_resolved']} re-solves{'' if r['agree_exact'] else ', DIFFERS'})"
              if "exact_s" in r else "—")
        print(f"| {r['example']} | {r['contacts']} | {r['cells']} | {r['states']} ({r['exact']}) "
              f"| {v} | {r['naive_lps']}, {r['naive_s'] / v * 1e6:.0f}, {r['naive_s']:.3f} s "
              f"| {r['float_lps']} (+{r['float_inferred']}), {r['float_s'] / v * 1e6:.0f}, "
              f"{r['float_s']:.3f} s | **{r['naive_s'] / r['float_s']:.1f}×** | {cert} "
              f"| {ex} | {r['agree_float']} | {_agree_cert(r)} |")
    for r in rows:
        ds = r.get("disagreements", ())
        for d in ds[:5]:
            print(f"# {r['example']}: {d}")
        if len(ds) > 5:
            kinds: dict[str, int] = {}
            for d in ds:
                k = d.split(": ", 1)[1]
                kinds[k] = kinds.get(k, 0) + 1
            print(f"# {r['example']}: … {len(ds) - 5} more; all {len(ds)}: "
                  + "; ".join(f"{n}× {k}" for k, n in sorted(kinds.items())))


def _agree_cert(r: dict[str, Any]) -> str:
    if "agree_cert" not in r:
        return "—"
    if r["agree_cert"] and not r["disagreements"]:
        return "True"
    return f"{r['agree_cert']} (exact wins on {len(r['disagreements'])} verdicts, listed below)"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="box examples only (smoke run)")
    ap.add_argument("--sides", type=int, default=8, choices=sorted(_RINGS))
    ap.add_argument("--repeat", type=int, default=3, help="best of R float runs")
    ap.add_argument("--no-certified-prism", action="store_true")
    args = ap.parse_args(argv)
    print(f"# {platform.python_version()} on {platform.machine()}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    rows = []
    # the small examples: naive, float and certified each the best of --repeat runs (on a
    # shared machine one run of each can land in a busy moment); the prism: float best of
    # --repeat, naive (~1 min) and certified once
    cts, cells = box_inputs()
    rows.append(run("box (legal.py)", cts, cells, repeat=args.repeat, naive_repeat=args.repeat,
                    cert_repeat=args.repeat, exact_inputs=box_inputs(exact=True)))
    cts, cells = box_inputs(split=True)
    rows.append(run("box (split cells)", cts, cells, repeat=args.repeat,
                    naive_repeat=args.repeat, cert_repeat=args.repeat,
                    exact_inputs=box_inputs(split=True, exact=True)))
    if not args.quick:
        # the 16-contact box at the rim edges: naive (~5 s) once, certified best of 2
        cts, cells = walls_inputs()
        rows.append(run("box at the rim edges, 16 contacts (legal.py)", cts, cells,
                        repeat=args.repeat, cert_repeat=2,
                        exact_inputs=walls_inputs(exact=True)))
        cts, cells = prism_inputs(args.sides)
        rows.append(run(f"prism {args.sides}-gon", cts, cells, repeat=args.repeat,
                        certified=not args.no_certified_prism))
    _print(rows)
    print(f"# load average at the end {os.getloadavg()[0]:.2f}")
    # certified may differ from float only where the stats name the overturned verdicts
    ok = all(r["agree_float"] and (r.get("agree_cert", True) or r["disagreements"])
             and r.get("agree_exact", True) for r in rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
