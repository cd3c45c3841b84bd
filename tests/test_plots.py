"""``fmkernel plan --plot DIR`` and :mod:`fmkernel.plots` (issue 7, deliverable 4).

Independent checks:

* the (dx, dz) slice of R_0 of ``examples/planar_peg_rim_chain.toml``'s first PNT is, by hand,
  the pose-error box about dX_0 = (-0.40, 0.05): [-0.405, -0.395] x [0.04, 0.06];
* every vertex of every slice polygon (R_0, F_0, R_1) is a point of its region: an LP
  feasibility problem (scipy, the region's rows with dx, dz fixed at the vertex and the
  tolerance variable at 0) has a solution; a point 10 % beyond a vertex, away from the
  polygon's centroid, is not in the region (the check can fail);
* F_0 contains R_0 (a trajectory starts at its start pose): R_0's corners are in F_0;
* R_1 lies on P2's C-surface dz + dθ/2 = 0 with dθ within the start's 0.1 ± 0.01 widened by the
  cone: its vertices have dz in [-0.065, -0.035];
* the DOT file colours exactly the path's nodes (∅ and {P2} for the first PNT);
* the files are PNG (signature and IHDR chunk with a positive size).
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import linprog

from fmkernel import plots
from fmkernel.cli import main
from fmkernel.pipeline import run_pipeline
from fmkernel.plan import load_plan

EX = Path(__file__).resolve().parent.parent / "examples"
CHAIN = EX / "planar_peg_rim_chain.toml"


@pytest.fixture(scope="module")
def chain_report() -> Any:
    return run_pipeline(load_plan(CHAIN))


def _is_png(p: Path) -> bool:
    data = p.read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        return False
    w, h = struct.unpack(">II", data[16:24])
    return w > 0 and h > 0 and data[-8:-4] == b"IEND"


def _member(region: Any, dx: float, dz: float) -> bool:
    P = getattr(region, "lifted", region)
    names = list(P.space.names)
    n = len(names)
    A_eq = np.asarray(P.A_eq, dtype=float).reshape(-1, n)
    b_eq = np.asarray(P.b_eq, dtype=float).reshape(-1)
    A_ub = np.asarray(P.A_ub, dtype=float).reshape(-1, n)
    b_ub = np.asarray(P.b_ub, dtype=float).reshape(-1)
    bounds = []
    for v in P.space.variables:
        lo = None if v.lower is None else float(v.lower)
        hi = None if v.upper is None else float(v.upper)
        if v.name == "dx":
            lo = hi = dx
        elif v.name == "dz":
            lo = hi = dz
        elif v.kind == "tolerance":
            lo = hi = 0.0
        bounds.append((lo, hi))
    res = linprog(np.zeros(n), A_ub=A_ub if len(A_ub) else None,
                  b_ub=b_ub if len(b_ub) else None, A_eq=A_eq if len(A_eq) else None,
                  b_eq=b_eq if len(b_eq) else None, bounds=bounds, method="highs",
                  options={"primal_feasibility_tolerance": 1e-9})
    return bool(res.status == 0)


# ---------------------------------------------------------------------------------------------
def test_R0_slice_is_the_hand_box(chain_report) -> None:
    cp = chain_report.critical_points[0].verify
    fixed = {"tau_w": 0.0}
    V = plots.slice_polygon(cp.R0, ("dx", "dz"), fixed)
    got = sorted((round(float(a), 9), round(float(b), 9)) for a, b in V)
    assert got == [(-0.405, 0.04), (-0.405, 0.06), (-0.395, 0.04), (-0.395, 0.06)]


def test_slice_vertices_lie_in_their_regions_and_beyond_them_do_not(chain_report) -> None:
    cp = chain_report.critical_points[0].verify
    regions = {"R_0": cp.R0, "F_0": cp.sound[0].step.F, "R_1": cp.sound[0].step.R_next}
    slices = plots.region_slices(cp)
    assert [s.label for s in slices] == ["R_0", "F_0", "R_1"]
    for s in slices:
        V = s.vertices
        assert len(V) >= 3, s.label
        centre = V.mean(axis=0)
        for a, b in V:
            assert _member(regions[s.label], a, b), (s.label, a, b)
            out = centre + 1.1 * (np.array([a, b]) - centre)
            assert not _member(regions[s.label], *out), (s.label, out)
    r0 = slices[0].vertices
    assert all(_member(regions["F_0"], a, b) for a, b in r0)
    assert all(-0.065 <= b <= -0.035 for _, b in slices[2].vertices)


def test_cli_plot_writes_dot_and_pngs(tmp_path: Path) -> None:
    out = tmp_path / "pics"
    res = CliRunner().invoke(main, ["plan", str(CHAIN), "--plot", str(out)])
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["lattice-pnt0-rim.dot", "lattice-pnt0-rim.png", "lattice-pnt1-rim.dot",
                     "lattice-pnt1-rim.png", "parts-rim.png", "regions-pnt0-rim.png",
                     "regions-pnt1-rim.png"]
    for p in out.glob("*.png"):
        assert _is_png(p), p
    dot = (out / "lattice-pnt0-rim.dot").read_text()
    red = sorted(line.split()[0] for line in dot.splitlines()
                 if "penwidth=2.5]" in line and "->" not in line)
    labels = {line.split()[0]: line for line in dot.splitlines() if "label=" in line}
    assert sorted(labels[r].split('label="')[1].split("\\n")[0] for r in red) == ["{P2}", "∅"]
    assert sum("->" in line and plots.PATH_COLOR in line for line in dot.splitlines()) == 1


def test_lattice_png_without_graphviz(chain_report, monkeypatch) -> None:
    monkeypatch.setattr(plots.shutil, "which", lambda _name: None)
    c = chain_report.critical_points[1]
    png = plots._lattice_png("", c.lattice, c.path.nodes, "t")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_chamfer_plan_files(tmp_path: Path) -> None:
    out = tmp_path / "chamfer"
    res = CliRunner().invoke(main, ["plan", str(EX / "planar_peg_chamfer_descent.toml"),
                                    "--plot", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "lattice-pnt0-chamfer.dot", "lattice-pnt0-chamfer.png", "parts-chamfer.png",
        "regions-pnt0-chamfer.png"]


def test_3d_plan_draws_parts_and_lattice_but_no_slices(tmp_path: Path) -> None:
    out = tmp_path / "blind"
    res = CliRunner().invoke(main, ["plan", str(EX / "box_peg_blind_hole.toml"),
                                    "--plot", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "lattice-pnt0-bottom.dot", "lattice-pnt0-bottom.png", "parts-bottom.png"]
    assert all(_is_png(p) for p in out.glob("*.png"))


def test_plot_dir_is_a_file_is_exit_2(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    res = CliRunner().invoke(main, ["plan", str(CHAIN), "--plot", str(f)])
    assert res.exit_code == 2
    assert "--plot" in res.output and "is a file" in res.output
    assert "Traceback" not in res.output


def test_missing_matplotlib_is_exit_2_before_any_output(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    report = tmp_path / "r.json"
    res = CliRunner().invoke(main, ["plan", str(CHAIN), "--plot", str(tmp_path / "p"),
                                    "-o", str(report)])
    assert res.exit_code == 2
    assert "matplotlib" in res.output and "pip install matplotlib" in res.output
    assert not report.exists() and not (tmp_path / "p").exists()
