"""``fmkernel contacts``: the enumerated contacts of the issue-3 examples against a hand derivation,
and their rows against eq. (2) and eq. (3) written out here (paper §2–3).

Geometry (examples/box_peg_rim.toml): the block's rim face is z = 0 with the 10 × 10 hole
|x|, |y| <= 5; the peg is the box |x|, |y| <= 5, 0 <= z <= 20 of its frame, placed at (3, 3, 0),
so its base is [-2, 8] × [-2, 8] at z = 0 and the reference point p is (3, 3, 0).  By hand:

* vertex–face: the base corners (8, 8), (-2, 8), (8, -2) lie on the rim face; (-2, -2) is over
  the hole; no convex block vertex lies in the peg's base (the hole corners are saddles);
* edge–edge: the base edge y = -2 crosses the rim edge x = 5 at (5, -2); the base edge x = -2
  crosses the rim edge y = 5 at (-2, 5); no other base edge meets a rim edge.

Planar (examples/planar_peg_slot.toml): slot |x| <= 1, -2 <= z <= 0 in a block |x| <= 3; the
peg |x| <= 1, 0 <= z <= 2 of its frame.  At "rim" (peg at x = 0.5): the peg's corner (1.5, 0)
lies on the right rim edge and the slot's corner (1, 0) on the peg's bottom edge.  At "inside"
(peg at z = -0.75): the peg's bottom corners (±1, -0.75) lie on the walls and the slot's mouth
corners (±1, 0) on the peg's sides.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from fmkernel.cli import main
from fmkernel.numbers import parse_exact
from fmkernel.plan import load_assembly, load_plan

ROOT = Path(__file__).resolve().parent.parent
BOX = ROOT / "examples" / "box_peg_rim.toml"
PLANAR = ROOT / "examples" / "planar_peg_slot.toml"
F = Fraction

DC_BOX = F(5, 100)      # the hole walls' clearance in box_peg_rim.toml
DC_SLOT = F(1, 100)     # the slot walls' clearance in planar_peg_slot.toml


def run(plan: Path, *args: str) -> dict[str, Any]:
    result = CliRunner().invoke(main, ["contacts", str(plan), "--json", *args])
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)  # type: ignore[no-any-return]


def num(s: str) -> Fraction:
    assert isinstance(s, str)
    return parse_exact(s)


def vec(v: list[str]) -> tuple[Fraction, ...]:
    return tuple(num(x) for x in v)


def cross(a: Any, b: Any) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]], dtype=object)


@pytest.fixture(scope="module")
def box_names() -> dict[str, str]:
    blk = load_assembly(load_plan(BOX)).stationary
    return {a: blk.feature(f"block.{a}").name for a in ("rim", "rim_edge_xp", "rim_edge_yp")}


@pytest.fixture(scope="module", params=["float", "exact"])
def box_report(request: pytest.FixtureRequest) -> tuple[str, dict[str, Any]]:
    args = ("--exact",) if request.param == "exact" else ()
    return request.param, run(BOX, *args)


# ------------------------------------------------------------------------------------------------
# 3-D box peg at the rim
# ------------------------------------------------------------------------------------------------
def test_box_rim_features_and_types(box_report: tuple[str, dict[str, Any]],
                                    box_names: dict[str, str]) -> None:
    mode, rep = box_report
    assert rep["mode"] == mode
    assert [v["name"] for v in rep["variables"]] == ["dx", "dy", "dz", "rx", "ry", "rz",
                                                     "tau_x", "tau_y"]
    (cp,) = rep["critical_points"]
    assert cp["id"] == "rim" and vec(cp["pose"]["translation"]) == (3, 3, 0)
    got = set()
    for c in cp["contacts"]:
        f = c["features"]
        if c["type"] == "vertex_face":
            assert f["moving"]["kind"] == "vertex" and f["stationary"]["kind"] == "face"
            got.add(("vertex_face", vec(f["moving"]["position"]), c["stationary"]))
        else:
            ends = frozenset((vec(f["moving"]["p0"]), vec(f["moving"]["p1"])))
            got.add((c["type"], ends, c["stationary"]))
    rim, exp_, eyp = box_names["rim"], box_names["rim_edge_xp"], box_names["rim_edge_yp"]
    want = {
        ("vertex_face", (8, 8, 0), rim),
        ("vertex_face", (-2, 8, 0), rim),
        ("vertex_face", (8, -2, 0), rim),
        ("edge_edge", frozenset({(-2, -2, 0), (8, -2, 0)}), exp_),
        ("edge_edge", frozenset({(-2, -2, 0), (-2, 8, 0)}), eyp),
    }
    assert got == want
    assert len(cp["contacts"]) == 5
    for c in cp["contacts"]:
        assert vec(c["reference_point"]) == (3, 3, 0)
        assert c["variables"] == [v["name"] for v in rep["variables"]]


def _row(c: dict[str, Any]) -> dict[str, Fraction]:
    return {k: num(v) for k, v in c["row"].items()}


def _close(a: Fraction, b: Fraction, mode: str) -> bool:
    return a == b if mode == "exact" else abs(float(a) - float(b)) <= 1e-12


def test_box_rim_rows_are_eq2_and_eq3(box_report: tuple[str, dict[str, Any]]) -> None:
    mode, rep = box_report
    p = np.array([F(3), F(3), F(0)], dtype=object)
    n = np.array([F(0), F(0), F(1)], dtype=object)      # rim normal; also ±(v1 × v2) below
    for c in rep["critical_points"][0]["contacts"]:
        row = _row(c)
        if c["type"] == "vertex_face":
            # eq. (2): [n; r × n; 1; n]·[dx; δx; dr_w; dr] = -dc.  The rim face has neither
            # clearance nor tolerance, the peg vertex no tolerance: dr_w = 0, dr = 0, dc = 0.
            r = np.array(vec(c["features"]["moving"]["position"]), dtype=object) - p
            rn = cross(r, n)
            want = dict(zip(["dx", "dy", "dz", "rx", "ry", "rz"], [*n, *rn], strict=True))
            rhs = F(0)
        else:
            # eq. (3): [v1 × v2; r1 × (v1 × v2); v1 × v2; -v1 × v2]·[dx; δx; dr1; dr2]
            #          = (v1 × v2)·dc.  v1 is horizontal in the base, v2 the rim edge (⊥ v1,
            # horizontal), so v1 × v2 = ±z; the sign that makes lifting the peg (dz > 0)
            # separate is +z.  The contact point q is where the lines cross.
            f = c["features"]
            a0, a1 = vec(f["moving"]["p0"]), vec(f["moving"]["p1"])
            b0 = vec(f["stationary"]["p0"])
            if a0[1] == a1[1]:            # base edge along x at y = a0[1]; rim edge x = b0[0]
                q = (b0[0], a0[1], F(0))
            else:                          # base edge along y at x = a0[0]; rim edge y = b0[1]
                q = (a0[0], b0[1], F(0))
            r1 = np.array(q, dtype=object) - p
            rn = cross(r1, n)
            want = dict(zip(["dx", "dy", "dz", "rx", "ry", "rz"], [*n, *rn], strict=True))
            # dr2 of a rim edge is horizontal and ⊥ to it (its wall moves), dr1 = 0, and the
            # clearance moves the rim edge horizontally too: (v1 × v2)·dr2 = (v1 × v2)·dc = 0.
            rhs = F(0)
        want |= {"tau_x": F(0), "tau_y": F(0)}
        assert set(row) == set(want)
        for k in want:
            assert _close(row[k], want[k], mode), (c["id"], k, row[k], want[k])
        assert _close(num(c["rhs"]), rhs, mode)


def _extent_ok(c: dict[str, Any], x: dict[str, float]) -> bool:
    for e in c["extent"]:
        s = sum(float(num(v)) * x.get(k, 0.0) for k, v in e["row"].items())
        if s > float(num(e["rhs"])) + 1e-12:
            return False
    return True


def _crossing_contact(rep: dict[str, Any], q: tuple[int, int]) -> dict[str, Any]:
    """The edge–edge contact whose base edge passes through (q[0], q[1]) along the other axis."""
    for c in rep["critical_points"][0]["contacts"]:
        if c["type"] != "edge_edge":
            continue
        f = c["features"]["moving"]
        a0, a1 = vec(f["p0"]), vec(f["p1"])
        if q[1] == -2 and a0[1] == a1[1] == -2:
            return c
        if q[0] == -2 and a0[0] == a1[0] == -2:
            return c
    raise AssertionError("contact not found")


def test_box_rim_edge_edge_extent_along_the_peg_edge(box_report: tuple[str, dict[str, Any]]
                                                      ) -> None:
    """The crossing at (5, -2) slides along the peg's base edge y = -2 (x from -2 to 8) when the
    peg translates by dx.  The rim edge sits at x_c = 5 + dc - τx (wall_xp recedes by dc and
    moves by τx along its outward normal -x), so the contact point stays on the peg edge iff
    -2 + dx <= x_c <= 8 + dx, i.e. dx ∈ [x_c - 8, x_c + 2] = [-2.95 - τx, 7.05 - τx] for
    dc = 0.05 (dy = 0 keeps the rim-edge condition inactive)."""
    _, rep = box_report
    c = _crossing_contact(rep, (5, -2))
    rng = np.random.default_rng(3)
    for _ in range(400):
        tx = float(rng.uniform(-0.02, 0.02))
        dx = float(rng.uniform(-4.0, 8.0))
        xc = 5 + float(DC_BOX) - tx
        lo, hi = xc - 8, xc + 2
        if min(abs(dx - lo), abs(dx - hi)) < 1e-9:
            continue
        inside = lo <= dx <= hi
        assert _extent_ok(c, {"dx": dx, "tau_x": tx}) is inside, (dx, tx, lo, hi)


def test_box_rim_edge_edge_extent_along_the_rim_edge(box_report: tuple[str, dict[str, Any]]
                                                     ) -> None:
    """The crossing at (5, -2) slides along the rim edge x = 5 when the peg translates by dy.
    The rim edge ends where walls yn and yp meet it: y = -5 - dc + τy and y = 5 + dc - τy
    (each wall recedes by dc and moves by τy along its outward normal ±y).  So the contact
    point (5, -2 + dy) stays on the rim edge iff dy ∈ [-3 - dc + τy, 7 + dc - τy]."""
    _, rep = box_report
    c = _crossing_contact(rep, (5, -2))
    rng = np.random.default_rng(4)
    for _ in range(400):
        ty = float(rng.uniform(-0.02, 0.02))
        dy = float(rng.uniform(-3.2, -2.8)) if rng.random() < 0.5 else \
            float(rng.uniform(6.8, 7.2))
        lo, hi = -3 - float(DC_BOX) + ty, 7 + float(DC_BOX) - ty
        if min(abs(dy - lo), abs(dy - hi)) < 1e-9:
            continue
        assert _extent_ok(c, {"dy": dy, "tau_y": ty}) is (lo <= dy <= hi), (dy, ty, lo, hi)


def test_box_rim_vertex_face_extent_at_the_hole_edge(box_report: tuple[str, dict[str, Any]]
                                                     ) -> None:
    """The base corner (-2, 8) stays on the rim face, near it, while it keeps clear of the hole
    whose wall yp is at y = 5 + dc - τy: 8 + dy >= 5 + dc - τy, i.e. dy >= -3 + dc - τy (dx = 0,
    so the corner stays within the rim's x range)."""
    _, rep = box_report
    (c,) = [c for c in rep["critical_points"][0]["contacts"] if c["type"] == "vertex_face"
            and vec(c["features"]["moving"]["position"]) == (-2, 8, 0)]
    rng = np.random.default_rng(5)
    for _ in range(300):
        ty = float(rng.uniform(-0.02, 0.02))
        dy = float(rng.uniform(-3.5, -2.5))
        lo = -3 + float(DC_BOX) - ty
        if abs(dy - lo) < 1e-9:
            continue
        assert _extent_ok(c, {"dy": dy, "tau_y": ty}) is (dy >= lo), (dy, ty, lo)


def test_box_rim_human_table() -> None:
    result = CliRunner().invoke(main, ["contacts", str(BOX)])
    assert result.exit_code == 0, result.stderr
    out = result.stdout
    assert "critical point rim" in out and "5 contacts" in out
    assert out.count("vertex_face") == 3 and out.count("edge_edge") == 2


def test_exact_and_float_agree(box_report: tuple[str, dict[str, Any]]) -> None:
    mode, rep = box_report
    other = run(BOX) if mode == "exact" else run(BOX, "--exact")
    a = rep["critical_points"][0]["contacts"]
    b = other["critical_points"][0]["contacts"]
    assert [c["id"] for c in a] == [c["id"] for c in b]
    for x, y in zip(a, b, strict=True):
        for k in x["row"]:
            assert abs(float(num(x["row"][k])) - float(num(y["row"][k]))) <= 1e-12
        for ex, ey in zip(x["extent"], y["extent"], strict=True):
            assert abs(float(num(ex["rhs"])) - float(num(ey["rhs"]))) <= 1e-12


# ------------------------------------------------------------------------------------------------
# Planar peg in slot
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["float", "exact"])
def planar_report(request: pytest.FixtureRequest) -> tuple[str, dict[str, Any]]:
    args = ("--exact",) if request.param == "exact" else ()
    return request.param, run(PLANAR, *args)


@pytest.fixture(scope="module")
def slot_names() -> dict[str, str]:
    asm = load_assembly(load_plan(PLANAR))
    return {a: asm.stationary.feature(f"slot.{a}").name
            for a in ("rim_xp", "rim_corner_xp", "rim_corner_xn", "wall_xp", "wall_xn")} | {
        a: asm.moving.feature(f"peg.{a}").name for a in ("bottom", "side_xp", "side_xn")}


def _planar_motion(r: tuple[Fraction, Fraction]) -> dict[str, tuple[Fraction, Fraction]]:
    """First-order motion (x, z) of a moving point at offset r = (rx, rz) from p, per pose
    variable (docs/conventions.md): (dx − dθ·rz, dz + dθ·rx)."""
    return {"dx": (F(1), F(0)), "dz": (F(0), F(1)), "dtheta": (-r[1], r[0])}


def test_planar_rim(planar_report: tuple[str, dict[str, Any]], slot_names: dict[str, str]
                    ) -> None:
    mode, rep = planar_report
    cp = next(c for c in rep["critical_points"] if c["id"] == "rim")
    assert vec(cp["pose"]["translation"]) == (F(1, 2), 0, 0)
    got = {(c["type"], c["moving"], c["stationary"]) for c in cp["contacts"]}
    asm = load_assembly(load_plan(PLANAR))
    corner = next(v.name for v in asm.moving.vertices
                  if tuple(v.position) == (1.0, 0.0, 0.0))      # (1.5, 0) after the pose
    assert got == {("vertex_edge", corner, slot_names["rim_xp"]),
                   ("edge_vertex", slot_names["bottom"], slot_names["rim_corner_xp"])}
    p = (F(1, 2), F(0))
    for c in cp["contacts"]:
        row = _row(c)
        # eq. (2) in the plane: gap = n·(motion of the contact point) with n = +z (the peg is
        # above); no clearance or tolerance on the rim edge or the mouth corner's z.
        q = (F(3, 2), F(0)) if c["type"] == "vertex_edge" else (F(1), F(0))
        r = (q[0] - p[0], q[1] - p[1])
        mot = _planar_motion(r)
        for k in ("dx", "dz", "dtheta"):
            assert _close(row[k], mot[k][1], mode), (c["id"], k)
        assert _close(row["tau_w"], F(0), mode)
        assert _close(num(c["rhs"]), F(0), mode)


def test_planar_inside_rows_with_clearance_and_tolerance(
        planar_report: tuple[str, dict[str, Any]], slot_names: dict[str, str]) -> None:
    """Eq. (2) with a toleranced, clearanced face: gap = n·(motion of the vertex) − w, where the
    wall moves by w = m·τ − dc along its outward normal n (m = 1, dc = 0.01).  For the slot
    corner on a peg side (face–vertex in the plane), gap = n_e·(dv − motion of the peg point),
    n_e the peg side's outward normal and dv = w·n_wall the corner's displacement."""
    mode, rep = planar_report
    cp = next(c for c in rep["critical_points"] if c["id"] == "inside")
    assert vec(cp["pose"]["translation"]) == (0, 0, F(-3, 4))
    p = (F(0), F(-3, 4))
    got = {(c["type"], c["stationary"]) for c in cp["contacts"]}
    assert got == {("vertex_edge", slot_names["wall_xp"]), ("vertex_edge", slot_names["wall_xn"]),
                   ("edge_vertex", slot_names["rim_corner_xp"]),
                   ("edge_vertex", slot_names["rim_corner_xn"])}
    for c in cp["contacts"]:
        row = _row(c)
        want: dict[str, Fraction] = {}
        if c["type"] == "vertex_edge":
            side = 1 if c["stationary"] == slot_names["wall_xp"] else -1
            q = (F(side), F(-3, 4))                      # the peg corner on the wall
            n = (F(-side), F(0))                         # the wall's outward normal (into slot)
            mot = _planar_motion((q[0] - p[0], q[1] - p[1]))
            for k in ("dx", "dz", "dtheta"):
                want[k] = n[0] * mot[k][0] + n[1] * mot[k][1]
            want["tau_w"] = F(-1)                        # − m
        else:
            side = 1 if c["stationary"] == slot_names["rim_corner_xp"] else -1
            q = (F(side), F(0))                          # the mouth corner on the peg side
            n_e = (F(side), F(0))                        # the peg side's outward normal
            n_wall = (F(-side), F(0))
            mot = _planar_motion((q[0] - p[0], q[1] - p[1]))
            for k in ("dx", "dz", "dtheta"):
                want[k] = -(n_e[0] * mot[k][0] + n_e[1] * mot[k][1])
            want["tau_w"] = n_e[0] * n_wall[0] + n_e[1] * n_wall[1]   # n_e·(m n_wall)
        for k, v in want.items():
            assert _close(row[k], v, mode), (c["id"], k, row[k], v)
        # rhs = −(constant part of the gap) = −dc (from the wall's clearance, −dc·(n·n) or
        # n_e·(−dc n_wall) = dc·1 moved to the right-hand side with a minus sign)
        assert _close(num(c["rhs"]), -DC_SLOT, mode), (c["id"], c["rhs"])


def test_planar_inside_vertex_on_wall_extent(planar_report: tuple[str, dict[str, Any]],
                                             slot_names: dict[str, str]) -> None:
    """The peg's corner (1, -0.75) stays on the wall x = 1, which runs from z = -2 to 0: its z,
    -0.75 + dz + dθ·1, must stay in [-2, 0]."""
    _, rep = planar_report
    cp = next(c for c in rep["critical_points"] if c["id"] == "inside")
    (c,) = [c for c in cp["contacts"] if c["stationary"] == slot_names["wall_xp"]]
    rng = np.random.default_rng(6)
    for _ in range(300):
        dz, dth = float(rng.uniform(-2, 2)), float(rng.uniform(-1, 1))
        z = -0.75 + dz + dth
        if min(abs(z + 2), abs(z)) < 1e-9:
            continue
        assert _extent_ok(c, {"dz": dz, "dtheta": dth}) is (-2 <= z <= 0), (dz, dth)


def test_single_critical_point_option() -> None:
    rep = run(PLANAR, "--critical-point", "inside")
    assert [c["id"] for c in rep["critical_points"]] == ["inside"]


def test_numbers_are_strings_in_json() -> None:
    rep = run(PLANAR, "--exact")

    def walk(o: Any) -> None:
        if isinstance(o, dict):
            for v in o.values():
                walk(v)
        elif isinstance(o, list):
            for v in o:
                walk(v)
        else:
            assert o is None or isinstance(o, str | bool), o

    walk(rep["critical_points"])
    c = rep["critical_points"][1]["contacts"][0]
    assert c["rhs"] == "-1/100"


def test_explicit_vertex_direction_enters_eq2(tmp_path: Path) -> None:
    """A tolerance variable moving the peg's base corner at world (8, 8, 0) by d·τ: eq. (2)
    gives it the coefficient n·d on the rim (n = +z), here d = (1, 0, 2) → 2."""
    asm = load_assembly(load_plan(BOX))
    corner = next(v.name for v in asm.moving.vertices if tuple(v.position) == (5.0, 5.0, 0.0))
    text = BOX.read_text() + (
        '\n[[tolerances]]\nname = "tau_v"\nbound = 0.01\n'
        f'displaces = [{{feature = "{corner}", direction = [1, 0, 2]}}]\n')
    plan = tmp_path / "plan.toml"
    plan.write_text(text)
    rep = run(plan, "--exact")
    for c in rep["critical_points"][0]["contacts"]:
        want = F(2) if c["moving"] == corner and c["type"] == "vertex_face" else F(0)
        assert num(c["row"]["tau_v"]) == want, c["id"]
    assert any(c["moving"] == corner for c in rep["critical_points"][0]["contacts"])


def test_stl_export_gives_the_same_contacts(tmp_path: Path) -> None:
    """The peg and block exported to STL and loaded as mesh parts give the same contacts (types,
    feature geometry) and rows as the generated parts."""
    asm = load_assembly(load_plan(BOX))
    asm.moving.mesh.export(tmp_path / "peg.stl")
    asm.stationary.mesh.export(tmp_path / "block.stl")
    text = BOX.read_text()
    text = text.replace('generator = "box"\nsize = [10, 10, 20]\ncenter = [0, 0, 10]',
                        'file = "peg.stl"')
    text = text.replace('generator = "block_with_hole"\nsize = [40, 40, 20]\nhole = [10, 10]',
                        'file = "block.stl"')
    gen = asm.stationary
    for alias in ("walls", "wall_xp", "wall_xn", "wall_yp", "wall_yn"):
        names = gen.select(f"block.{alias}")
        text = text.replace(f'"block.{alias}"', "[" + ", ".join(f'"{n}"' for n in names) + "]"
                            if len(names) > 1 else f'"{names[0]}"')
    text = text.replace('feature = ["', 'feature = "').replace('"], offset', '", offset')
    plan = tmp_path / "plan.toml"
    plan.write_text(text)
    a = run(BOX)["critical_points"][0]["contacts"]
    b = run(plan)["critical_points"][0]["contacts"]

    def key(c: dict[str, Any]) -> tuple[Any, ...]:
        f = c["features"]["moving"]
        geo = tuple(tuple(f[k]) for k in ("position", "p0", "p1") if k in f)
        return (c["type"], geo, c["stationary"], tuple(sorted(c["row"].items())), c["rhs"])

    assert sorted(map(key, a)) == sorted(map(key, b))
