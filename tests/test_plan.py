"""Plan files: parsing, exact numbers, poses, round trips, the bad-plan corpus, critical points and
the interpenetration check (issue 3, deliverable 2)."""

from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fmkernel.cli import main
from fmkernel.critical import interpenetration, pose_at
from fmkernel.errors import InputError
from fmkernel.plan import Pose, dumps_plan, load_assembly, load_plan, loads_plan

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
CORPUS = ROOT / "tests" / "corpus" / "bad_plans"
F = Fraction

BOX = """
units = "mm"
reference_point = [0, 0, 0]
{extra}

[parts.peg]
role = "moving"
generator = "box"
size = [10, 10, 20]
center = [0, 0, 10]

[parts.block]
role = "stationary"
generator = "block_with_hole"
size = [40, 40, 20]
hole = [10, 10]

[trajectory]
poses = [{poses}]
{cps}
"""


def box_plan(poses: str, cps: str = "", extra: str = "") -> str:
    return BOX.format(poses=poses, cps=cps, extra=extra)


PLANAR = """
planar = true
reference_point = [0, 0]
critical_points = "auto"

[parts.peg]
role = "moving"
generator = "planar_peg"
width = 2
height = 2

[parts.slot]
role = "stationary"
generator = "planar_slot"
width = 2
depth = 2
outer_width = 6
outer_depth = 3

[trajectory]
poses = [{poses}]
"""


# ------------------------------------------------------------------------------------------------
# Reading: exact numbers, poses, defaults
# ------------------------------------------------------------------------------------------------
def test_decimals_are_read_exactly() -> None:
    text = box_plan("{translation = [0.1, 0.2, 15]}",
                    cps='[[critical_points]]\nid = "a"\npose = {translation = ["1/3", 0, 0.7]}\n'
                    '[[clearances]]\nfeatures = "block.walls"\ndc = 0.01\n'
                    '[[tolerances]]\nname = "t"\nbound = 1e-3\n'
                    'displaces = [{feature = "block.wall_xp", offset = -0.5}]\n')
    plan = loads_plan(text)
    assert plan.trajectory[0].translation == (F(1, 10), F(1, 5), F(15))
    assert plan.critical_points[0].pose is not None
    assert plan.critical_points[0].pose.translation == (F(1, 3), F(0), F(7, 10))
    assert plan.clearances[0].dc == F(1, 100)
    assert plan.tolerances[0].bound == F(1, 1000)
    assert plan.tolerances[0].displaces[0].offset == F(-1, 2)
    space = plan.space()
    assert space.names == ("dx", "dy", "dz", "rx", "ry", "rz", "t")
    assert (space["t"].lower, space["t"].upper) == (F(-1, 1000), F(1, 1000))
    assert plan.units == "mm" and plan.planar is False


def _rot(text: str, planar: bool = False) -> Pose:
    extra = "planar = true" if planar else ""
    trans = "[0, 0]" if planar else "[0, 0, 0]"
    src = (f"{extra}\ncritical_points = \"auto\"\n[parts.a]\nrole = \"moving\"\n"
           "generator = \"box\"\n"
           f"[parts.b]\nrole = \"stationary\"\ngenerator = \"box\"\n[trajectory]\n"
           f"poses = [{{translation = {trans}, rotation = {text}}}, {{translation = {trans}}}]\n")
    return loads_plan(src).trajectory[0]


def test_rotations_by_hand() -> None:
    # 90° about z: x -> y, y -> -x, exactly
    rz90 = ((0, -1, 0), (1, 0, 0), (0, 0, 1))
    p = _rot("{axis = [0, 0, 2], angle_deg = 90}")
    assert p.rotation_exact and p.rotation == tuple(tuple(F(v) for v in r) for r in rz90)
    # the same rotation as an (unnormalized) quaternion w = z = 1 and as a matrix
    assert _rot("{quaternion = [1, 0, 0, 1]}").rotation == p.rotation
    assert _rot("{matrix = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}").rotation == p.rotation
    # 30° about x, compared with cos/sin written out
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    q = _rot("{axis = [1, 0, 0], angle_deg = 30}")
    assert not q.rotation_exact
    assert np.allclose(q.R, [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-15)
    # the same as angle_rad
    assert np.allclose(_rot(f"{{axis = [1, 0, 0], angle_rad = {math.pi / 6!r}}}").R, q.R)
    # planar: counter-clockwise in the x–z plane (x right, z up): x -> z, z -> -x
    r = _rot("{angle_deg = 90}", planar=True)
    assert r.rotation_exact
    assert r.R @ np.array([1.0, 0, 0]) == pytest.approx([0, 0, 1])
    assert r.R @ np.array([0, 0, 1.0]) == pytest.approx([-1, 0, 0])


def test_planar_points_and_poses_take_x_z() -> None:
    plan = loads_plan(PLANAR.format(poses="{translation = [0.5, 4]}, {translation = [0.5, 0]}")
                      .replace("reference_point = [0, 0]", "reference_point = [0.25, 1]"))
    assert plan.reference_point == (F(1, 4), F(0), F(1))
    assert plan.trajectory[0].translation == (F(1, 2), F(0), F(4))
    assert plan.space().names == ("dx", "dz", "dtheta")


def test_pose_at_interpolates_pure_translations_exactly() -> None:
    plan = loads_plan(box_plan("{translation = [3, 3, 15]}, {translation = [3, 3, 0]}, "
                               "{translation = [0, 0, 0]}", cps='[[critical_points]]\n'
                               'id = "a"\nat = 1.5\n'))
    p = pose_at(plan.trajectory, F(3, 2))
    assert p.translation == (F(3, 2), F(3, 2), F(0))
    asm = load_assembly(plan)
    assert asm.critical_points[0].pose.translation == (F(3, 2), F(3, 2), F(0))
    assert asm.critical_points[0].origin == "trajectory"


# ------------------------------------------------------------------------------------------------
# Round trip
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["box_peg_rim.toml", "planar_peg_slot.toml"])
def test_examples_round_trip(name: str) -> None:
    plan = load_plan(EXAMPLES / name)
    again = loads_plan(dumps_plan(plan), source=plan.source)
    assert again == plan
    # and the text is stable
    assert dumps_plan(again) == dumps_plan(plan)


def test_round_trip_of_rotations_rationals_files_and_auto(tmp_path: Path) -> None:
    import trimesh

    mesh = trimesh.creation.box(extents=(1, 1, 2))
    mesh.export(tmp_path / "peg.stl")
    text = f"""
title = "round trip"
units = "mm"
reference_point = ["1/3", 0, 0.125]
critical_points = "auto"

[parts.peg]
role = "moving"
file = "{tmp_path / 'peg.stl'}"
units = "in"
scale = 0.5
repair = true
pose = {{translation = [0, 0, 1], rotation = {{axis = [1, 1, 0], angle_deg = 17}}}}

[parts.block]
role = "stationary"
generator = "block_with_hole"
size = [40, 40, 20]
hole = [10, 10]
chamfer = 0.5

[trajectory]
poses = [{{translation = [0, 0, 30], rotation = {{quaternion = [1, 2, 3, 4]}}}},
         {{translation = ["2/7", 0, 20]}}]

[[clearances]]
features = ["block.wall_xp", "block.wall_yp"]
dc = "1/30"

[[tolerances]]
name = "w"
bound = 0.002
displaces = [{{feature = "block.walls", offset = 0.5}},
             {{feature = "peg.V0", direction = [0, 0, 1]}}]
"""
    plan = loads_plan(text, source="rt.toml")
    again = loads_plan(dumps_plan(plan), source="rt.toml")
    assert again == plan
    assert plan.clearances[0].dc == F(1, 30)
    assert '"1/30"' in dumps_plan(plan)
    assert plan.trajectory[0].rotation_exact  # a rational quaternion gives a rational matrix
    # quaternion [1, 2, 3, 4] by hand: R = I + 2/|q|² (w [v]x + [v]x²), |q|² = 30
    w, v = 1, np.array([2.0, 3.0, 4.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    assert np.allclose(plan.trajectory[0].R, np.eye(3) + (2 / 30) * (w * K + K @ K))


def test_units_scale_mesh_parts(tmp_path: Path) -> None:
    import trimesh

    mesh = trimesh.creation.box(extents=(1, 1, 1))
    mesh.export(tmp_path / "cube.stl")
    text = """
units = "mm"
[[critical_points]]
id = "far"
pose = {translation = [0, 0, 100]}
[parts.peg]
role = "moving"
file = "cube.stl"
units = "in"
[parts.block]
role = "stationary"
generator = "box"
size = [40, 40, 20]
center = [0, 0, -10]
"""
    path = tmp_path / "plan.toml"
    path.write_text(text)
    asm = load_assembly(load_plan(path))
    # a 1-inch cube is 25.4 mm on a side: bounding-box diagonal 25.4·√3
    assert asm.moving.scale == pytest.approx(25.4 * math.sqrt(3), rel=1e-12)


# ------------------------------------------------------------------------------------------------
# The bad-plan corpus: exit 2, the field in the message, no traceback, no output
# ------------------------------------------------------------------------------------------------
CORPUS_FILES = sorted(CORPUS.glob("*.toml"))


def test_corpus_is_not_empty() -> None:
    assert len(CORPUS_FILES) >= 40


@pytest.mark.parametrize("path", CORPUS_FILES, ids=[p.stem for p in CORPUS_FILES])
def test_bad_plan_exits_2_naming_the_field(path: Path) -> None:
    text = path.read_text()
    m = re.search(r"^# expect-field: (.+)$", text, re.M)
    assert m, f"{path.name} lacks an '# expect-field:' line"
    field = m.group(1).strip()
    msg = re.search(r"^# expect-message: (.+)$", text, re.M)
    result = CliRunner().invoke(main, ["contacts", str(path), "--json"])
    err = result.stderr
    assert result.exit_code == 2, (result.exit_code, err, result.stdout)
    assert result.stdout == ""
    assert "Traceback" not in err
    assert err.startswith("fmkernel: error: ") and err.count("\n") == 1
    assert field in err, err
    if msg:
        assert msg.group(1).strip() in err, err
    # the message names the file it came from (the plan, or the mesh it loads)
    assert str(path) in err or ".off" in err


def test_line_numbers_point_at_the_field() -> None:
    text = box_plan("{translation = [3, 3, 15]}", cps='[[critical_points]]\nid = "a"\nat = 0\n'
                    '[[tolerances]]\nname = "a"\nbound = 0.1\n'
                    'displaces = [{feature = "block.wall_xp", offset = 1}]\n'
                    '[[tolerances]]\nname = "b"\nbound = -0.1\n'
                    'displaces = [{feature = "block.wall_xp", offset = 1}]\n')
    lines = text.splitlines()
    want = next(i for i, ln in enumerate(lines, 1) if ln.strip() == "bound = -0.1")
    with pytest.raises(InputError) as exc:
        loads_plan(text, source="p.toml")
    assert exc.value.source == f"p.toml:{want}"
    assert exc.value.field == "tolerances[1].bound"


def test_unknown_critical_point_id_is_input_error() -> None:
    result = CliRunner().invoke(main, ["contacts", str(EXAMPLES / "box_peg_rim.toml"),
                                       "--critical-point", "rimm"])
    assert result.exit_code == 2
    assert "rimm" in result.stderr and "rim" in result.stderr and "Traceback" not in result.stderr


def test_missing_plan_file_is_input_error(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["contacts", str(tmp_path / "none.toml")])
    assert result.exit_code == 2 and "not found" in result.stderr


# ------------------------------------------------------------------------------------------------
# Critical points found along pure translations (hand-derived parameters)
# ------------------------------------------------------------------------------------------------
def test_auto_critical_points_box_rim_and_alignment() -> None:
    # Down onto the rim at (3, 3) [contact begins at the end of segment 0: s = 1], slide to the
    # axis [the touching features stay the same pairs while the corner hangs over the hole, and
    # change when the peg aligns with the hole at s = 2], insert [unchanged inside the hole].
    text = box_plan("{translation = [3, 3, 15]}, {translation = [3, 3, 0]}, "
                    "{translation = [0, 0, 0]}, {translation = [0, 0, -15]}",
                    extra='critical_points = "auto"')
    asm = load_assembly(loads_plan(text))
    assert [(c.id, c.parameter) for c in asm.critical_points] == [("cp1", 1), ("cp2", 2)]
    assert asm.critical_points[0].pose.translation == (3, 3, 0)
    assert asm.critical_points[1].pose.translation == (0, 0, 0)
    assert all(c.origin == "auto" for c in asm.critical_points)


def test_auto_critical_point_between_grid_samples_is_snapped_exactly() -> None:
    # Straight down from z = 4 to z = -3/2 over the slot: the peg's bottom reaches the rim plane
    # z = 0 at s = 4 / (11/2) = 8/11 (not a grid point); nothing else changes.
    plan = loads_plan(PLANAR.format(poses="{translation = [0, 4]}, {translation = [0, -1.5]}"))
    asm = load_assembly(plan)
    assert [c.parameter for c in asm.critical_points] == [F(8, 11)]
    assert asm.critical_points[0].pose.translation == (0, 0, 0)


def test_auto_without_any_contact_change_is_an_input_error() -> None:
    plan = loads_plan(PLANAR.format(poses="{translation = [0, 9]}, {translation = [0, 5]}"))
    with pytest.raises(InputError, match="found no change"):
        load_assembly(plan)


# ------------------------------------------------------------------------------------------------
# Interpenetration (hand-placed poses)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("t", "overlap"), [
    ((3, 3, 0), False),        # resting on the rim
    ((0, 0, -5), False),       # exact fit in the hole
    ((30, 0, -5), False),      # beside the block (x from 25 to 35, block to x = 20)
    ((25, 0, -5), False),      # touching the block's outer side face
    ((3, 3, -0.01), True),     # 0.01 mm into the rim
    ((0.01, 0, -5), True),     # 0.01 mm into the wall at x = 5
    ((24.99, 0, -10), True),   # 0.01 mm into the outer side
])
def test_interpenetration_3d(t: tuple[float, float, float], overlap: bool) -> None:
    asm = load_assembly(load_plan(EXAMPLES / "box_peg_rim.toml"))
    pose = Pose(translation=tuple(F(v) for v in t))  # type: ignore[arg-type]
    hit = interpenetration(asm.moving_at(pose), asm.stationary)
    assert (hit is not None) is overlap
    if hit is not None:
        # the witness is inside both solids: within the peg's box and at least 0.01·(1 - 1e-3)
        # deep, which for these placements is the true penetration depth 0.01
        point, depth = hit
        lo = np.array(t, dtype=float) + np.array([-5.0, -5.0, 0.0])
        hi = lo + np.array([10.0, 10.0, 20.0])
        assert np.all(point >= lo - 1e-9) and np.all(point <= hi + 1e-9)
        assert depth == pytest.approx(0.01, rel=1e-3)


@pytest.mark.parametrize(("t", "overlap"), [
    ((0.5, 0, 0), False), ((0, 0, -1), False), ((4, 0, -1), False),
    ((0.5, 0, -0.05), True), ((0.02, 0, -1), True),
])
def test_interpenetration_planar(t: tuple[float, float, float], overlap: bool) -> None:
    asm = load_assembly(load_plan(EXAMPLES / "planar_peg_slot.toml"))
    pose = Pose(translation=tuple(F(v) for v in t))  # type: ignore[arg-type]
    assert (interpenetration(asm.moving_at(pose), asm.stationary) is not None) is overlap


# ------------------------------------------------------------------------------------------------
# Exact displacements from face offsets
# ------------------------------------------------------------------------------------------------
def test_exact_face_offset_displacements_by_hand() -> None:
    from fmkernel.parts import face_offset_displacements
    from fmkernel.plan import exact_face_offset_displacements

    blk = load_assembly(load_plan(EXAMPLES / "box_peg_rim.toml")).stationary
    xp, yn = blk.feature("block.wall_xp").name, blk.feature("block.wall_yn").name
    offs = {xp: [F(1), F(0)], yn: [F(0), F(1, 3)]}
    out = exact_face_offset_displacements(blk, offs)
    corner = next(v.name for v in blk.vertices if tuple(v.position) == (5.0, -5.0, 0.0))
    edge = blk.feature("block.rim_edge_xp").name
    # wall_xp's outward normal is -x: the corner moves by -m_xp along x; wall_yn's is +y.
    assert out[corner].tolist() == [[-1, 0], [0, F(1, 3)], [0, 0]]
    assert out[edge].tolist() == [[-1, 0], [0, 0], [0, 0]]
    assert out[xp].tolist() == [1, 0]
    flt = face_offset_displacements(blk, {k: np.array([float(x) for x in v])
                                          for k, v in offs.items()})
    assert set(flt) == set(out)
    for k in flt:
        assert np.allclose(np.asarray(out[k], dtype=float), flt[k], atol=1e-15)


def test_exact_displacements_of_a_chamfer_agree_with_float() -> None:
    from fmkernel.generators import build_part
    from fmkernel.parts import face_offset_displacements
    from fmkernel.plan import exact_face_offset_displacements

    blk = build_part("block_with_hole", {"size": [40, 40, 20], "hole": [10, 10],
                                         "chamfer": 1}, "b")
    names = blk.select("b.chamfers")
    offs = {n: [F(i + 1, 7)] for i, n in enumerate(names)}
    out = exact_face_offset_displacements(blk, offs)
    flt = face_offset_displacements(blk, {k: np.array([float(v[0])]) for k, v in offs.items()})
    assert set(out) == set(flt)
    for k in flt:
        assert np.allclose(np.asarray(out[k], dtype=float), flt[k], atol=1e-12), k


def test_exact_mode_keeps_a_non_decimal_clearance_exact(tmp_path: Path) -> None:
    text = (EXAMPLES / "planar_peg_slot.toml").read_text().replace("dc = 0.01", 'dc = "1/30"')
    plan = tmp_path / "p.toml"
    plan.write_text(text)
    result = CliRunner().invoke(main, ["contacts", str(plan), "--exact", "--json",
                                       "--critical-point", "inside"])
    assert result.exit_code == 0, result.stderr
    import json

    contacts = json.loads(result.stdout)["critical_points"][0]["contacts"]
    # every contact at "inside" touches a wall or a wall's corner: rhs = -dc exactly
    assert [c["rhs"] for c in contacts] == ["-1/30"] * 4


def test_pose_at_on_a_rotating_segment_is_the_geodesic_midpoint() -> None:
    plan = loads_plan(box_plan("{translation = [0, 0, 40]}, {translation = [0, 0, 30], "
                               "rotation = {axis = [0, 0, 1], angle_deg = 90}}",
                               cps='[[critical_points]]\nid = "a"\nat = 0\n'))
    mid = pose_at(plan.trajectory, F(1, 2))
    c = s = math.sqrt(0.5)                     # 45° about z
    assert np.allclose(mid.R, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)
    assert mid.translation == (0, 0, 35) and not mid.rotation_exact


def test_translation_events_by_hand() -> None:
    from fmkernel.critical import translation_events

    asm = load_assembly(load_plan(EXAMPLES / "box_peg_rim.toml"))
    start = Pose(translation=(F(3), F(3), F(15)))
    ev = translation_events(asm.moving_at(start), asm.stationary, np.array([0.0, 0.0, -20.0]))
    # going down 20 from z = 15: the peg's base (z = 0 in its frame) reaches the rim plane
    # z = 0 at s = 15/20 and the block's bottom plane z = -20 beyond s = 1; the peg's top
    # (z = 20) reaches the rim plane at s = 35/20 > 1.  The hole walls are vertical (parallel to
    # the motion).  The base corner over the hole, (-2, -2), reaches the plane z = -20 of the
    # block's bottom only for s > 1.  So the only event in [0, 1] is 3/4.
    assert ev.tolist() == [0.75]


# ------------------------------------------------------------------------------------------------
# Robustness: any one value of a valid plan replaced by junk gives a plan or an InputError
# ------------------------------------------------------------------------------------------------
def _leaves(obj: object, path: tuple = ()) -> list[tuple]:
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in _leaves(v, (*path, k))] + [path]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in _leaves(v, (*path, i))] + [path]
    return [path]


def _inline(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f'"{k}" = {_inline(x)}' for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _replace(doc: object, path: tuple, value: object) -> object:
    if not path:
        return value
    if isinstance(doc, dict):
        return {k: (_replace(v, path[1:], value) if k == path[0] else v) for k, v in doc.items()}
    assert isinstance(doc, list)
    return [(_replace(v, path[1:], value) if i == path[0] else v) for i, v in enumerate(doc)]


def test_junk_values_give_input_errors_only() -> None:
    import tomllib

    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    doc = tomllib.loads((EXAMPLES / "planar_peg_slot.toml").read_text())
    leaves = [p for p in _leaves(doc) if p]
    junk = st.one_of(
        st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True, width=32),
        st.text(alphabet="ab*._/1", max_size=6), st.booleans(),
        st.lists(st.integers(-2, 2), max_size=4), st.just({}), st.just([]),
        st.just({"x": 1}), st.just("1/0"), st.just([[0, 0]]))

    @settings(max_examples=120, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(leaves), junk)
    def check(path: tuple, value: object) -> None:
        bad = _replace(doc, path, value)
        assert isinstance(bad, dict)
        text = "\n".join(f'"{k}" = {_inline(v)}' for k, v in bad.items())
        try:
            plan = loads_plan(text, source="fuzz.toml", base_dir=EXAMPLES)
            load_assembly(plan)
        except InputError as exc:
            assert str(exc).startswith("fuzz.toml")
    check()


@pytest.mark.parametrize("value", ["1e400", "-1e400", "1e-400", "1e999999999", "1e308",
                                   "1e99999999999999999999", '"1e-999999999"',
                                   "123456789012345678901234567890", '"1/0"'])
def test_out_of_range_numbers_are_input_errors(value: str) -> None:
    text = (EXAMPLES / "box_peg_rim.toml").read_text().replace("dc = 0.05", f"dc = {value}")
    with pytest.raises(InputError, match=r"out of range|zero denominator"):
        loads_plan(text, source="p.toml")


@pytest.mark.parametrize("value", ["1e-12", "1e6", "0"])
def test_extreme_but_valid_clearances_are_read(value: str) -> None:
    text = (EXAMPLES / "box_peg_rim.toml").read_text().replace("dc = 0.05", f"dc = {value}")
    assert loads_plan(text).clearances[0].dc == Fraction(value)


def test_deep_nesting_is_an_input_error() -> None:
    with pytest.raises(InputError, match="nested too deeply"):
        loads_plan("title = " + "[" * 100_000 + "]" * 100_000)
