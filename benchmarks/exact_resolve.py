"""Exact re-solve benchmark: the exact simplex (fmkernel.exact_simplex) against cdd-gmp.

Certified mode re-solves a problem exactly only when the float answer's own data cannot prove
it.  This script times, side by side in one process, on the same problems:

* ``simplex (warm)``: :func:`fmkernel.exact_simplex.decide_feasibility` started from
  HiGHS's basis or ray (what the certifier does);
* ``simplex (cold)``: the same from the all-artificial basis;
* ``cdd-gmp``: the exact cddlib backend (the previous fallback), through the registry.

Problem sets:

* ``suite``: the first problems of :mod:`lp_suite` (six categories, 12–18 variables);
* ``box-split re-solves``: every problem the certified lattice of the split-cell box
  (``benchmarks/lattice.py``) hands to the exact fallback, captured while it runs.

Every answer is checked exactly (:mod:`fmkernel.exactcheck`) and the verdicts of the three
are compared.  Prints per set: problems, mean ms per problem, mean pivots, wrong/unchecked.

Usage::

    python benchmarks/exact_resolve.py            # suite of 200 + box-split re-solves
    python benchmarks/exact_resolve.py --quick    # suite of 40 only
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lp_suite import make_suite

from fmkernel.exact_simplex import decide_feasibility, hint_from_result
from fmkernel.exactcheck import check_farkas, check_witness, exact_system
from fmkernel.lp import LPProblem, LPResult, LPStatus
from fmkernel.registry import get_registry

__all__ = ["box_split_resolves", "main", "run"]


def box_split_resolves() -> list[tuple[LPProblem, LPResult]]:
    """The (problem, float result) pairs the certified split-box lattice re-solves exactly."""
    import fmkernel_plugins.certifier_flint as cf
    from lattice import box_inputs

    from fmkernel.lattice import contact_lattice

    got: list[tuple[LPProblem, LPResult]] = []
    orig = cf._fallback

    def spy(p: LPProblem, name: str, native: str, why: str,
            float_result: LPResult | None = None) -> LPResult:
        if p.c is None and float_result is not None:
            got.append((p, float_result))
        return orig(p, name, native, why, float_result)

    cts, cells = box_inputs(split=True)
    cf._fallback = spy  # type: ignore[assignment]
    try:
        contact_lattice(cts, cells, dimensions=False, certify=True)
    finally:
        cf._fallback = orig  # type: ignore[assignment]
    return got


def _verdict(p: LPProblem, r: Any) -> str:
    """'feasible' / 'infeasible' when the answer checks exactly, else 'unchecked'."""
    if r is None:
        return "unchecked"
    if isinstance(r, LPResult):
        if r.status.has_point and r.witness is not None:
            return "feasible" if check_witness(p, list(r.witness)).ok else "unchecked"
        if r.status is LPStatus.INFEASIBLE and r.farkas is not None:
            return "infeasible" if check_farkas(p, r.farkas).ok else "unchecked"
        return "unchecked"
    if r.witness is not None:
        return "feasible" if check_witness(p, r.witness).ok else "unchecked"
    return "infeasible" if r.farkas is not None and check_farkas(p, r.farkas).ok else "unchecked"


def run(pairs: Sequence[tuple[LPProblem, LPResult]]) -> dict[str, dict[str, float]]:
    """Time the three exact solvers on ``pairs``; verdicts checked and compared."""
    cdd = get_registry().lp_backend("cdd-gmp")
    for p, _ in pairs:
        exact_system(p)                  # shared by every solver's check: not timed
    solvers: dict[str, Callable[[LPProblem, LPResult], Any]] = {
        "simplex (warm)": lambda p, r: decide_feasibility(p, hint_from_result(p, r)),
        "simplex (cold)": lambda p, r: decide_feasibility(p),
        "cdd-gmp": lambda p, r: cdd.solve(p),
    }
    out: dict[str, dict[str, float]] = {}
    verdicts: dict[str, list[str]] = {}
    for name, fn in solvers.items():
        t = 0.0
        pivots = 0
        vs = []
        for p, r in pairs:
            t0 = time.perf_counter()
            res = fn(p, r)
            t += time.perf_counter() - t0
            pivots += getattr(res, "pivots", 0)
            vs.append(_verdict(p, res))
        verdicts[name] = vs
        out[name] = {"ms": 1e3 * t / max(len(pairs), 1), "pivots": pivots / max(len(pairs), 1),
                     "unchecked": float(vs.count("unchecked"))}
    ref = verdicts["cdd-gmp"]
    for name, vs in verdicts.items():
        out[name]["disagree"] = float(sum(a != b for a, b in zip(vs, ref, strict=True)))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="suite of 40 only")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {platform.python_version()} on {platform.machine()}, {os.cpu_count()} cores, "
          f"load average {load:.2f}")
    hs = get_registry().lp_backend("highs")
    suite = [sp.problem for sp in make_suite(40 if args.quick else 200)]
    sets = {"suite": [(p, hs.solve(p)) for p in suite if p.c is None]}
    if not args.quick:
        sets["box-split re-solves"] = box_split_resolves()
    print("| problems | count | solver | ms / problem | pivots | unchecked | ≠ cdd-gmp |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: |")
    for label, pairs in sets.items():
        for name, row in run(pairs).items():
            print(f"| {label} | {len(pairs)} | {name} | {row['ms']:.2f} | {row['pivots']:.1f} | "
                  f"{int(row['unchecked'])} | {int(row['disagree'])} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
