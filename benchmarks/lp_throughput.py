"""LP throughput benchmark (issue 2, deliverable 9).

Runs the reproducible suite of :mod:`lp_suite` (2000 small dense feasibility LPs, six
categories) side by side in one process through

* ``scipy.optimize.linprog(method="highs")`` — the baseline a user would reach for;
* every registered LP backend (``highs``, ``cdd``, ``cdd-gmp``), found through the plugin
  registry exactly as the kernel finds them;
* certified mode, ``fmkernel.lp.solve(p, certify=True)`` one problem at a time, and
  ``certified-batch``: the same proofs through the batch path
  ``fmkernel.lp.solve_many(problems, certify=True)`` (every float solve, then every proof);

and prints, per category and overall, the median µs per LP, the total time and the number of
verdicts that differ from the exact answer (``cdd-gmp``, itself checked against the answer
known by construction), also counted only where the construction gap exceeds 1e-6.

Usage::

    python benchmarks/lp_throughput.py            # the full suite (2000 problems)
    python benchmarks/lp_throughput.py --quick    # the first 200 problems (smoke run)
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lp_suite import CATEGORIES, DEFAULT_COUNT, DEFAULT_SEED, SuiteProblem, make_suite

from fmkernel.errors import FmkernelError
from fmkernel.lp import LPProblem, LPStatus
from fmkernel.lp import solve as lp_solve
from fmkernel.registry import get_registry

__all__ = ["main", "run"]

QUICK_COUNT = 200
GAP_RULE = 1e-6
EXACT = "cdd-gmp"

Verdict = str  # "feasible" | "infeasible" | "error"


def _verdict(status: LPStatus) -> Verdict:
    if status in (LPStatus.FEASIBLE, LPStatus.OPTIMAL, LPStatus.UNBOUNDED):
        return "feasible"
    if status is LPStatus.INFEASIBLE:
        return "infeasible"
    return "error"


def _scipy_solver() -> Callable[[LPProblem], Verdict]:
    from scipy.optimize import linprog

    def solve(p: LPProblem) -> Verdict:
        res = linprog(np.zeros(p.n), A_ub=p.A_ub if p.m_ub else None,
                      b_ub=p.b_ub if p.m_ub else None, A_eq=p.A_eq if p.m_eq else None,
                      b_eq=p.b_eq if p.m_eq else None,
                      bounds=list(zip(p.lower, p.upper, strict=True)), method="highs")
        return {0: "feasible", 2: "infeasible"}.get(res.status, "error")

    return solve


def _backend_solver(name: str) -> Callable[[LPProblem], Verdict]:
    be = get_registry().lp_backend(name)
    return lambda p: _verdict(be.solve(p).status)


def _certified_solver() -> Callable[[LPProblem], Verdict]:
    def solve(p: LPProblem) -> Verdict:
        r = lp_solve(p, certify=True)
        return _verdict(r.status) if r.certified else "error"

    return solve


def _time_certified_batch(suite: list[SuiteProblem]) -> tuple[np.ndarray, list[Verdict]]:
    """Certified mode through the batch path (``fmkernel.lp.solve_many(..., certify=True)``).

    Per-problem times are the sum of its float solve and its exact proof, timed in the two
    loops the batch path runs (every float solve, then every proof:
    ``certify_float_result``); the batch call itself is also run, and must give the same
    verdicts.
    """
    from fmkernel_plugins.certifier_flint import certify_float_result

    from fmkernel.lp import solve_many

    be = get_registry().lp_backend("highs")
    problems = [sp.problem for sp in suite]
    certify_float_result(problems[0], be.solve(problems[0]), "highs")     # warm-up
    gc.collect()
    clock = time.perf_counter
    t_float = np.empty(len(suite))
    floats = []
    for i, p in enumerate(problems):
        t0 = clock()
        floats.append(be.solve(p))
        t_float[i] = clock() - t0
    t_proof = np.empty(len(suite))
    verdicts: list[Verdict] = []
    for i, (p, r) in enumerate(zip(problems, floats, strict=True)):
        t0 = clock()
        c = certify_float_result(p, r, "highs")
        t_proof[i] = clock() - t0
        verdicts.append(_verdict(c.status) if c.certified else "error")
    batch = [_verdict(c.status) if c.certified else "error"
             for c in solve_many(problems, certify=True)]
    if batch != verdicts:
        raise SystemExit("certified batch path disagrees with its two timed loops")
    return t_float + t_proof, verdicts


def _time_all(solve: Callable[[LPProblem], Verdict], suite: list[SuiteProblem]
              ) -> tuple[np.ndarray, list[Verdict]]:
    solve(suite[0].problem)  # warm-up (lazy solver objects, imports), not timed
    gc.collect()
    times = np.empty(len(suite))
    verdicts: list[Verdict] = []
    clock = time.perf_counter
    for i, sp in enumerate(suite):
        t0 = clock()
        v = solve(sp.problem)
        times[i] = clock() - t0
        verdicts.append(v)
    return times, verdicts


def run(count: int, seed: int, out: Callable[[str], None] = print) -> dict[str, object]:
    """Run the benchmark on the first ``count`` suite problems and print the table.

    Returns
    -------
    dict
        ``{"solvers": {name: {"median_us", "total_s", "wrong", "wrong_gap"}}, ...}`` overall
        figures (``None`` for a solver that is not available).
    """
    suite = make_suite(count, seed)
    solvers: list[tuple[str, Callable[[], Callable[[LPProblem], Verdict]]]] = [
        (EXACT, lambda: _backend_solver(EXACT)),
        ("scipy-linprog", _scipy_solver),
        ("highs", lambda: _backend_solver("highs")),
        ("cdd", lambda: _backend_solver("cdd")),
        ("certified", _certified_solver),
    ]
    results: dict[str, tuple[np.ndarray, list[Verdict]] | None] = {}
    notes: list[str] = []
    for name, make in solvers:
        try:
            solve = make()
            results[name] = _time_all(solve, suite)
            if name == "certified":
                results["certified-batch"] = _time_certified_batch(suite)
        except (FmkernelError, NotImplementedError, AttributeError) as exc:
            results[name] = None
            notes.append(f"{'certified' if name == 'certified' else name}: not available "
                         f"({exc})")
    exact = results[EXACT]
    if exact is None:
        raise SystemExit(f"the exact backend {EXACT} is needed for the ground truth")
    truth = exact[1]
    cats = np.array([sp.category for sp in suite])
    gaps = np.array([sp.gap for sp in suite])
    construction = ["feasible" if sp.feasible else "infeasible" for sp in suite]
    confirmed = sum(t == c for t, c in zip(truth, construction, strict=True))

    out(f"LP throughput: {count} problems (seed {seed}), one process; "
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}")
    out(f"ground truth {EXACT}; answers by construction confirmed: {confirmed}/{count}")
    header = (f"{'solver':<15} {'category':<18} {'LPs':>5} {'median µs':>10} {'total s':>9} "
              f"{'wrong':>6} {'wrong gap>1e-6':>15}")
    out(header)
    out("-" * len(header))
    summary: dict[str, object] = {}
    for name in [n for n, _ in solvers] + ["certified-batch"]:
        res = results.get(name)
        if res is None:
            summary[name] = None
            continue
        times, verdicts = res
        wrong = np.array([v != t for v, t in zip(verdicts, truth, strict=True)])
        for cat in (*CATEGORIES, "all"):
            sel = np.ones(count, bool) if cat == "all" else cats == cat
            if not sel.any():
                continue
            w = int(wrong[sel].sum())
            wg = int((wrong & (gaps > GAP_RULE))[sel].sum())
            out(f"{name:<15} {cat:<18} {int(sel.sum()):>5} {np.median(times[sel]) * 1e6:>10.1f} "
                f"{times[sel].sum():>9.3f} {w:>6} {wg:>15}")
        summary[name] = {"median_us": float(np.median(times) * 1e6),
                         "total_s": float(times.sum()), "wrong": int(wrong.sum()),
                         "wrong_gap": int((wrong & (gaps > GAP_RULE)).sum())}
        out("")
    for note in notes:
        out(note)
    return {"count": count, "seed": seed, "confirmed": confirmed, "solvers": summary}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--quick", action="store_true",
                    help=f"run the first {QUICK_COUNT} problems only (smoke run)")
    ap.add_argument("--count", type=int, default=None, help="number of problems")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    args = ap.parse_args(argv)
    count = args.count or (QUICK_COUNT if args.quick else DEFAULT_COUNT)
    run(count, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
