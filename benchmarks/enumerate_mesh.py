"""Benchmark: enumeration of primitive contacts on a real mesh of thousands of triangles.

A regular n-gon prism peg (base in the rim plane, z = 0) over a matching n-gon hole in an n-gon
tube block (clearance-free, the rim critical point of a round-ish peg-in-hole).  Both parts are
generated, exported to STL and loaded back with :func:`fmkernel.parts.load_part` (so the timed
enumeration works on parts read from mesh files), then enumerated with spatial pruning and with
the naive all-pairs baseline on the same parts, side by side.

Usage::

    .venv/bin/python benchmarks/enumerate_mesh.py [--sides 1000] [--repeat 3]

The expected contact counts are derived by hand: each of the n bottom corners of the peg lies in
the rim face and in its two adjacent hole walls (3n vertex-face), each bottom edge lies on a rim
edge (n parallel edge-edge); the rim corners of the hole are saddles (no face-vertex) and every
edge pair meeting at a corner is covered by a vertex-face contact (the skip rule).
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time

import numpy as np

from fmkernel.enumerate import enumerate_contacts
from fmkernel.generators import prism, prism_with_hole
from fmkernel.parts import load_part


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sides", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n = args.sides
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    t0 = time.perf_counter()
    peg_gen = prism("peg", ring, 1.0)
    block_gen = prism_with_hole("block", 2 * ring, ring, 1.0, z0=-1.0)
    t_gen = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for part in (peg_gen, block_gen):
            paths[part.name] = os.path.join(tmp, f"{part.name}.stl")
            part.mesh.export(paths[part.name])
        t0 = time.perf_counter()
        peg = load_part(paths["peg"], "peg")
        block = load_part(paths["block"], "block")
        t_load = time.perf_counter() - t0
    tris = (len(peg.mesh.faces), len(block.mesh.faces))
    print(f"n = {n} sides; triangles: peg {tris[0]}, block {tris[1]} (total {sum(tris)})")
    print(f"features: peg {len(peg.vertices)} V / {len(peg.edges)} E / {len(peg.faces)} F, "
          f"block {len(block.vertices)} V / {len(block.edges)} E / {len(block.faces)} F")
    print(f"generate both parts: {t_gen:.3f} s; load both STL files: {t_load:.3f} s")
    timings: dict[str, float] = {}
    results = {}
    for label, pruning in (("pruned (k-d trees)", True), ("naive all pairs", False)):
        best = float("inf")
        for _ in range(args.repeat if pruning else 1):
            t0 = time.perf_counter()
            res = enumerate_contacts(peg, block, pruning=pruning, progress=False)
            best = min(best, time.perf_counter() - t0)
        timings[label] = best
        results[label] = res
    counts = collections.Counter(p.type for p in results["pruned (k-d trees)"])
    expected = {"vertex_face": 3 * n, "parallel_edge_edge": n}
    print(f"{'method':<22}{'time [s]':>10}{'contacts':>10}")
    for label, t in timings.items():
        print(f"{label:<22}{t:>10.3f}{len(results[label]):>10}")
    print(f"speed-up: {timings['naive all pairs'] / timings['pruned (k-d trees)']:.1f}x")
    print(f"contact types: {dict(counts)}; hand-derived: {expected}")
    same = results["pruned (k-d trees)"] == results["naive all pairs"]
    ok = same and dict(counts) == expected
    print(f"pruned == naive: {same}; counts match the hand derivation: {dict(counts) == expected}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
