"""Linearized C-surfaces and contact polytopes (paper §3–4).

* the sympy-derived rows equal eq. (2) and eq. (3) symbolically, in the paper's variables;
* hand derivations for face–vertex, parallel edge–edge and the planar types;
* tolerance and clearance composition (rows in the generalized space) by hand;
* extent rows against brute-force ground truth (points inside / outside the face polygon,
  closest points inside both segments), including the split annular rim face;
* float and exact modes agree; slanted faces report their rational-normal model change.
"""

from __future__ import annotations

import importlib.util
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import fmkernel_plugins.contacts_builtin as cb
import numpy as np
import pytest
import sympy as sp

from fmkernel import generators as G
from fmkernel.contacts import (
    ContactGeometry,
    ContactType,
    build_contact,
    compile_function,
    convex_pieces,
    get_contact_type,
    linearize,
    linearize_contact,
)
from fmkernel.errors import InputError
from fmkernel.numbers import Mode
from fmkernel.parts import face_offset_displacements
from fmkernel.space import Space, Variable


def S(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def vec(name: str, comps: str = "xyz") -> sp.Matrix:
    return sp.Matrix([S(f"{name}_{c}") for c in comps])


def linear_form(lin, errors):
    """value + grad · (pose, errors) of a kernel linearization, errors in declaration order."""
    out = lin.value
    out += sum(g * x for g, x in zip(lin.grad_pose, lin.pose, strict=True))
    out += sum(g * e for g, e in zip(lin.grad_errors, errors, strict=True))
    return out


def unit(a: sp.Symbol, b: sp.Symbol) -> sp.Matrix:
    """A symbolic unit vector (inverse stereographic projection of (a, b))."""
    d = 1 + a**2 + b**2
    return sp.Matrix([2 * a / d, 2 * b / d, (1 - a**2 - b**2) / d])


# ------------------------------------------------------------------------------------------------
# symbolic: eq. (2), eq. (3) and hand derivations
# ------------------------------------------------------------------------------------------------

def test_vertex_face_row_is_eq2():
    lin = linearize(cb.VERTEX_FACE_GAP)
    a, b = S("a"), S("b")
    n = unit(a, b)
    r = vec("r")
    dx = sp.Matrix(lin.pose[:3])
    dlt = sp.Matrix(lin.pose[3:])
    dr = sp.Matrix(sp.symbols("dr_x dr_y dr_z", real=True))
    dr_w, dc = S("dr_w"), S("dc")
    # eq. (1): the face is displaced to p + r − (dc + dr_w) n; our w is the outward offset
    w = -(dc + dr_w)
    derived = linear_form(lin, [*dr, w])
    # the vertex lies in the face plane at the critical point: take the face point f = r
    sub = {S(f"n_{c}"): n[i] for i, c in enumerate("xyz")}
    sub.update({S(f"r_{c}"): r[i] for i, c in enumerate("xyz")})
    sub.update({S(f"f_{c}"): r[i] for i, c in enumerate("xyz")})
    derived = derived.xreplace(sub)
    # eq. (2): [n; r × n; 1; n] · [dx; δx; dr_w; dr] = −dc, gap = lhs − rhs
    N = sp.Matrix([*n, *r.cross(n), 1, *n])
    X = sp.Matrix([*dx, *dlt, dr_w, *dr])
    eq2 = N.dot(X) - (-dc)
    assert sp.simplify(derived - eq2) == 0


def test_edge_edge_row_is_eq3():
    lin = linearize(cb.EDGE_EDGE_GAP)
    v1, v2, r1 = vec("v1"), vec("v2"), vec("r1")
    dx = sp.Matrix(lin.pose[:3])
    dlt = sp.Matrix(lin.pose[3:])
    dr1 = sp.Matrix(sp.symbols("dr1_x dr1_y dr1_z", real=True))
    dr2 = sp.Matrix(sp.symbols("dr2_x dr2_y dr2_z", real=True))
    dc = vec("dc")
    # q1 coincides with q2 before the clearance: r2 = r1; the clearance vector dc displaces E2
    derived = linear_form(lin, [*dr1, *(dr2 + dc)])
    derived = derived.xreplace({S(f"r2_{c}"): S(f"r1_{c}") for c in "xyz"})
    u = v1.cross(v2)
    N = sp.Matrix([*u, *r1.cross(u), *u, *(-u)])
    X = sp.Matrix([*dx, *dlt, *dr1, *dr2])
    eq3 = N.dot(X) - u.dot(dc)
    assert sp.simplify(sp.expand(derived - eq3)) == 0


def test_face_vertex_row_by_hand():
    # moving face (normal n, through p + f) against a stationary vertex at p + q:
    # g = (q + dq − dx − R(f + w n)) · R n ≈ n·(q − f) − n·dx − (q × n)·δx + n·dq − w
    lin = linearize(cb.FACE_VERTEX_GAP)
    a, b = S("a"), S("b")
    n, q, f = unit(a, b), vec("q"), vec("f")
    dx, dlt = sp.Matrix(lin.pose[:3]), sp.Matrix(lin.pose[3:])
    dq, w = sp.Matrix(sp.symbols("dq_x dq_y dq_z", real=True)), S("w")
    derived = linear_form(lin, [*dq, w]).xreplace({S(f"n_{c}"): n[i] for i, c in enumerate("xyz")})
    hand = n.dot(q - f) - n.dot(dx) - q.cross(n).dot(dlt) + n.dot(dq) - w
    assert sp.simplify(derived - hand) == 0


def test_parallel_edge_edge_row_by_hand():
    lin = linearize(cb.PARALLEL_EDGE_EDGE_GAP)
    u, r1 = vec("u"), vec("r1")
    dx, dlt = sp.Matrix(lin.pose[:3]), sp.Matrix(lin.pose[3:])
    dr1 = sp.Matrix(sp.symbols("dr1_x dr1_y dr1_z", real=True))
    dr2 = sp.Matrix(sp.symbols("dr2_x dr2_y dr2_z", real=True))
    derived = linear_form(lin, [*dr1, *dr2]).xreplace({S(f"r2_{c}"): S(f"r1_{c}") for c in "xyz"})
    hand = sp.Matrix([*u, *r1.cross(u), *u, *(-u)]).dot(sp.Matrix([*dx, *dlt, *dr1, *dr2]))
    assert sp.expand(derived - hand) == 0


def test_planar_rows_are_the_spatial_rows_restricted_to_the_xz_plane():
    # planar: a point at (rx, rz) moves by (dx − θ rz, dz + θ rx); spatial: δx = (0, −θ, 0)
    dX, dZ, th = (S(n) for n in ("dx", "dz", "dtheta"))
    for planar, spatial, errs_p, errs_s in (
        (cb.VERTEX_EDGE_GAP, cb.VERTEX_FACE_GAP, ["dr_x", "dr_z", "w"],
         ["dr_x", "dr_y", "dr_z", "w"]),
        (cb.EDGE_VERTEX_GAP, cb.FACE_VERTEX_GAP, ["dq_x", "dq_z", "w"],
         ["dq_x", "dq_y", "dq_z", "w"]),
    ):
        lp, ls = linearize(planar), linearize(spatial)
        ep = [S(e) for e in errs_p]
        es = [S(e) for e in errs_s]
        flat = {S(n): 0 for n in ("dy", "rx", "rz", "dr_y", "dq_y", "n_y", "r_y", "f_y", "q_y")}
        flat[S("ry")] = -th
        restricted = linear_form(ls, es).xreplace(flat)
        assert sp.expand(linear_form(lp, ep) - restricted) == 0
    # and by hand for vertex_edge: n·(dx, dz) + θ (rx n_z − rz n_x) + n·dr − w |n|²
    lp = linearize(cb.VERTEX_EDGE_GAP)
    nx, nz, rx, rz = S("n_x"), S("n_z"), S("r_x"), S("r_z")
    hand_theta = rx * nz - rz * nx
    assert sp.expand(lp.grad_pose[2] - hand_theta) == 0
    assert (lp.grad_pose[0], lp.grad_pose[1]) == (nx, nz)
    assert dX in lp.pose and dZ in lp.pose


# ------------------------------------------------------------------------------------------------
# tolerance / clearance composition
# ------------------------------------------------------------------------------------------------

SPACE_T2 = Space.pose().extend([Variable("t1", -1, 1, kind="tolerance"),
                                Variable("t2", -1, 1, kind="tolerance")])


def vf_geometry(mode=Mode.FLOAT, n=(0.0, 0.0, 1.0), V=(0.5, 0.25, 0.0), p=(0.0, 0.0, 1.0)):
    face = {"name": "S.F", "kind": "face", "normal": np.array(n), "point": np.zeros(3),
            "loops": [np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])],
            "loop_edges": [["S.E0", "S.E1", "S.E2", "S.E3"]]}
    vertex = {"name": "M.V", "kind": "vertex", "position": np.array(V)}
    return ContactGeometry(vertex, face, np.array(p), mode)


def test_vertex_face_tolerance_and_clearance_by_hand():
    # vertex V = (0.5, 0.25, 0), p = (0, 0, 1) so r = (0.5, 0.25, −1); face z = 0, n = +z.
    # vertex dr = M τ, face offset m·τ, clearance: the face recedes by dc = 0.1 (offset −0.1)
    M = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, -1.0]])
    m = np.array([0.5, 4.0])
    [c] = linearize_contact(cb.VertexFace(), vf_geometry(), space=SPACE_T2,
                            displacements={"M.V": M, "S.F": m}, clearances={"S.F": [-0.1]})
    r = np.array([0.5, 0.25, -1.0])
    n = np.array([0.0, 0.0, 1.0])
    expect = np.concatenate([n, np.cross(r, n), n @ M - m])
    assert np.allclose(c.row, expect)
    assert c.rhs == pytest.approx(-0.1)  # eq. (2): rhs = −dc
    # separated side: lifting the part (dz > 0) separates, pushing it down penetrates
    up = np.zeros(8)
    up[2] = 0.2
    assert c.halfspace("separated").contains(up) and not c.halfspace("penetrating").contains(up)
    assert c.polytope().contains(np.zeros(8)) is False  # at X = 0 the clearance leaves a gap
    assert c.gap(np.zeros(8)) == pytest.approx(0.1)


def test_hole_widening_tolerance_on_real_parts_moves_the_rim_barrier():
    # block with a 2x2 hole; peg vertex resting on the rim at (1.4, -0.4, 0)
    blk = G.block_with_hole("block", size=(4, 4, 2), hole=(2, 2))
    peg = G.box("peg", size=(1.8, 1.8, 2), center=(0.5, 0.5, 1))
    V = next(v.name for v in peg.vertices
             if np.allclose(v.position, [1.4, -0.4, 0]))
    space = Space.pose().extend([Variable("tw", -0.1, 0.1, kind="tolerance")])
    # tw moves the wall at x = +1 (normal −x, into the hole) outward along its normal
    disp = face_offset_displacements(blk, {"block.wall_xp": [1.0]})
    c = build_contact(SimpleNamespace(type="vertex_face", moving=V, stationary="block.rim"),
                      peg, blk, space=space, reference_point=(0, 0, 0), displacements=disp)
    assert not isinstance(c, list)
    assert np.allclose(c.row, [0, 0, 1, -0.4, -1.4, 0, 0]) and c.rhs == 0
    # the piece containing V is the slab x in [1, 2] bounded by the cut x = 1 through the hole
    # corner; the corner moves with the wall by −tw in x, so V must satisfy x >= 1 − tw
    cut = [i for i, lab in enumerate(c.extent_labels) if "artificial cut x = 1" in lab]
    assert len(cut) == 1
    row, rhs = c.extent_A[cut[0]], c.extent_b[cut[0]]
    # x_V = 1.4 + dx + (δx × r)_x = 1.4 + dx + 0.4 rz >= 1 − tw  ⇔  −dx − 0.4 rz − tw <= 0.4
    assert np.allclose(row, [-1, 0, 0, 0, 0, -0.4, -1]) and rhs == pytest.approx(0.4)


# ------------------------------------------------------------------------------------------------
# extent rows against ground truth
# ------------------------------------------------------------------------------------------------

def in_annulus(x: float, y: float) -> bool:
    return max(abs(x), abs(y)) <= 2 and not (abs(x) < 1 and abs(y) < 1)


def test_annular_rim_is_split_and_covers_the_face_near_a_hole_corner():
    blk = G.block_with_hole("block", size=(4, 4, 2), hole=(2, 2))
    peg = G.box("peg", size=(1, 1, 1), center=(1.5, 1.5, 0.5))  # a corner at the hole corner
    V = next(v.name for v in peg.vertices if np.allclose(v.position, [1, 1, 0]))
    res = build_contact(SimpleNamespace(type="vertex_face", moving=V, stationary="block.rim"),
                        peg, blk, space=Space.pose(), reference_point=(1, 1, 0))
    assert isinstance(res, list) and len(res) >= 2  # the concave corner touches several pieces
    assert all(any("artificial cut" in lab for lab in c.extent_labels) for c in res)
    assert len({c.id for c in res}) == len(res)
    rng = np.random.default_rng(5)
    n_in = n_out = 0
    for _ in range(2000):
        d = rng.uniform(-0.6, 0.6, size=2)
        if min(abs(d[0]), abs(d[1])) < 1e-6:
            continue
        X = np.array([d[0], d[1], 0, 0, 0, 0])  # translations: the vertex moves by exactly d
        linear = any(np.all(c.extent_A @ X <= c.extent_b + 1e-12) for c in res)
        truth = in_annulus(1 + d[0], 1 + d[1])
        assert linear == truth, d
        n_in += truth
        n_out += not truth
    assert n_in > 500 and n_out > 300


def test_convex_face_is_one_piece_and_its_rows_are_the_polygon():
    top = G.box("b", size=(2, 2, 2))
    peg = G.box("peg", size=(0.5, 0.5, 0.5), center=(0.25, 0.25, 1.25))
    V = next(v.name for v in peg.vertices if np.allclose(v.position, [0, 0, 1]))
    c = build_contact(SimpleNamespace(type="vertex_face", moving=V, stationary="b.top"),
                      peg, top, space=Space.pose(), reference_point=(0, 0, 1))
    assert not isinstance(c, list) and len(c.extent_labels) == 4
    assert not any("artificial" in lab for lab in c.extent_labels)
    rng = np.random.default_rng(2)
    for _ in range(500):
        d = rng.uniform(-1.5, 1.5, size=2)
        X = np.array([d[0], d[1], 0, 0, 0, 0])
        inside = bool(np.all(c.extent_A @ X <= c.extent_b + 1e-12))
        assert inside == (max(abs(d[0]), abs(d[1])) <= 1)


def test_convex_pieces_of_an_l_shape_and_an_annulus():
    L = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], dtype=float)
    pieces = convex_pieces([L], (0, 0, 1))
    assert len(pieces) == 2
    ring = [np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], dtype=float),
            np.array([[-1, -1, 0], [-1, 1, 0], [1, 1, 0], [1, -1, 0]], dtype=float)]
    pieces = convex_pieces(ring, (0, 0, 1))
    assert len(pieces) == 4
    # every sample point of the ring is in exactly one piece's interior (or on a boundary)
    rng = np.random.default_rng(0)
    for _ in range(500):
        x = np.array([*rng.uniform(-2.5, 2.5, size=2), 0.0])
        hits = [all((sd.point - x) @ sd.m >= 0 for sd in pc) for pc in pieces]
        assert any(hits) == in_annulus(x[0], x[1])


def edge_geometry(mode=Mode.FLOAT):
    # moving edge E1 along x at height 0 (its faces: −z bottom, +y side); stationary edge E2
    # along y (faces +z top, +x side): crossing at the origin
    E1 = {"name": "M.E", "kind": "edge", "p0": np.array([-1.0, 0, 0]), "p1": np.array([1.0, 0, 0]),
          "face_normals": [np.array([0, 0, -1.0]), np.array([0, 1.0, 0])]}
    E2 = {"name": "S.E", "kind": "edge", "p0": np.array([0, -2.0, 0]), "p1": np.array([0, 1.0, 0]),
          "face_normals": [np.array([0, 0, 1.0]), np.array([1.0, 0, 0])]}
    return ContactGeometry(E1, E2, np.array([0.5, 0.0, 1.0]), mode)


def closest_params(a1, e1, a2, e2):
    A = np.array([e1, -e2]).T
    s, t = np.linalg.lstsq(A, a2 - a1, rcond=None)[0]
    return s, t


def test_edge_edge_row_sign_and_extent_against_closest_points():
    [c] = linearize_contact(cb.EdgeEdge(), edge_geometry(), space=Space.pose())
    # lifting the moving edge separates
    assert c.gap([0, 0, 0.1, 0, 0, 0]) > 0 and c.gap([0, 0, -0.1, 0, 0, 0]) < 0
    g = edge_geometry()
    rng = np.random.default_rng(9)
    for _ in range(1000):
        d = rng.uniform(-2.5, 2.5, size=3)
        s, t = closest_params(g.moving["p0"] + d, g.moving["p1"] - g.moving["p0"],
                              g.stationary["p0"], g.stationary["p1"] - g.stationary["p0"])
        if min(abs(s), abs(s - 1), abs(t), abs(t - 1)) < 1e-9:
            continue
        X = np.array([*d, 0, 0, 0])
        linear = bool(np.all(c.extent_A @ X <= c.extent_b + 1e-12))
        assert linear == (0 <= s <= 1 and 0 <= t <= 1)


def test_edge_edge_full_row_against_finite_differences_with_tolerances():
    # rows over (pose, τ) against the nonlinear gap composed with dr = M τ
    g = edge_geometry()
    M1 = np.array([[0.1, 0.0], [0.0, 0.2], [1.0, -0.3]])
    M2 = np.array([[0.5, 0.1], [0.0, 1.0], [-2.0, 0.4]])
    [c] = linearize_contact(cb.EdgeEdge(), g, space=SPACE_T2,
                            displacements={"M.E": M1, "S.E": M2})
    gap = compile_function(cb.EDGE_EDGE_GAP)
    params = cb.EdgeEdge().gap_term(g).params
    rng = np.random.default_rng(4)
    for _ in range(50):
        X = rng.normal(size=8)
        h = 1e-5

        def at(s, X=X):
            x = s * X
            return gap(x[:6], params, {"dr1": M1 @ x[6:], "dr2": M2 @ x[6:]})

        assert (at(h) - at(-h)) / (2 * h) == pytest.approx(float(c.row @ X), rel=1e-7, abs=1e-9)


# ------------------------------------------------------------------------------------------------
# planar
# ------------------------------------------------------------------------------------------------

def test_planar_peg_in_slot_rows():
    peg = G.planar_peg("peg", width=1.8, height=2)
    slot = G.planar_slot("slot", width=2, depth=2, outer_width=6, outer_depth=3)
    # peg spans x in [0.1 - 0.9, 0.1 + 0.9]: its right side lies on the wall x = 1
    peg = peg.transformed(np.eye(3), [0.1, 0, -0.5])
    space = Space.pose(planar=True)
    V = next(v.name for v in peg.vertices if np.allclose(v.position, [1.0, 0, -0.5]))
    c = build_contact(SimpleNamespace(type="vertex_edge", moving=V, stationary="slot.wall_xp"),
                      peg, slot, space=space, reference_point=(0.1, 0, 0))
    # wall normal −x (into the slot); r = (0.9, −0.5): row = [n_x, n_z, rx n_z − rz n_x]
    assert np.allclose(c.row, [-1, 0, -0.5]) and c.rhs == pytest.approx(0)
    # extent: the vertex stays on the wall segment z in [−2, 0]: sliding down by dz is fine
    assert np.all(c.extent_A @ np.array([0, -1.0, 0]) <= c.extent_b)
    assert not np.all(c.extent_A @ np.array([0, 0.6, 0]) <= c.extent_b)
    assert not np.all(c.extent_A @ np.array([0, -1.6, 0]) <= c.extent_b)
    with pytest.raises(InputError, match="pose variable"):
        build_contact(SimpleNamespace(type="vertex_edge", moving=V, stationary="slot.wall_xp"),
                      peg, slot, space=Space.pose(), reference_point=(0.1, 0, 0))


# ------------------------------------------------------------------------------------------------
# exact mode
# ------------------------------------------------------------------------------------------------

def test_exact_rows_are_fractions_and_agree_with_float():
    blk = G.block_with_hole("block", size=(4, 4, 2), hole=(2, 2))
    peg = G.box("peg", size=(1.8, 1.8, 2), center=(0.5, 0.5, 1))
    V = next(v.name for v in peg.vertices if np.allclose(v.position, [1.4, -0.4, 0]))
    disp = face_offset_displacements(blk, {"block.wall_xp": [1.0], "block.rim": [0.5]})
    clr = face_offset_displacements(blk, {"block.wall_xp": [-0.1]})
    space = Space.pose().extend([Variable("tw", -0.1, 0.1, kind="tolerance")])
    kw = dict(space=space, reference_point=("0.1", 0, "0.3"), displacements=disp,
              clearances=clr)
    pair = SimpleNamespace(type="vertex_face", moving=V, stationary="block.rim")
    cf = build_contact(pair, peg, blk, mode=Mode.FLOAT, **kw)
    cq = build_contact(pair, peg, blk, mode=Mode.EXACT, **kw)
    assert all(isinstance(x, Fraction) for x in (*cq.row, cq.rhs, *cq.extent_b))
    assert cq.row[5] == 0 and cq.row[3] == Fraction(-2, 5)  # r = (1.3, −0.4, −0.3), exact
    assert np.allclose(np.array(cq.row, dtype=float), cf.row, atol=1e-12)
    assert np.allclose(np.array(cq.extent_A, dtype=float), cf.extent_A, atol=1e-12)
    assert np.allclose(np.array(cq.extent_b, dtype=float), cf.extent_b, atol=1e-12)
    assert cf.extent_labels == cq.extent_labels
    assert cq.model_changes == ()
    js = cq.to_json()
    assert js["row"]["rx"] == "-2/5" and js["variables"][-1] == "tw"


def test_slanted_face_gets_a_rational_unit_normal_and_reports_it():
    # a prism over the triangle (0,0), (2,0), (0,1): the hypotenuse face has the irrational
    # unit normal (1, 2, 0)/√5
    pr = G.prism("w", [[0, 0], [2, 0], [0, 1]], height=1)
    face = next(f for f in pr.faces if abs(f.normal[0]) > 0.1 and abs(f.normal[1]) > 0.1)
    assert np.allclose(face.normal, np.array([1, 2, 0]) / np.sqrt(5))
    mid = np.mean(np.asarray(face.polygon, float), axis=0)  # centre of the rectangular face
    peg = G.box("peg", size=(0.2, 0.2, 0.2))
    Vpos = min((v.position for v in peg.vertices), key=lambda x: float(x @ face.normal))
    peg = peg.transformed(np.eye(3), mid - Vpos)
    V = next(v.name for v in peg.vertices if np.allclose(v.position, mid))
    pair = SimpleNamespace(type="vertex_face", moving=V, stationary=face.name)
    cf = build_contact(pair, peg, pr, space=Space.pose(), reference_point=mid, mode=Mode.FLOAT)
    cq = build_contact(pair, peg, pr, space=Space.pose(), reference_point=mid, mode=Mode.EXACT)
    assert isinstance(cq.model_changes[0].angle, float)
    assert len(cq.model_changes) == 1 and cq.model_changes[0].angle <= 1e-12
    assert face.name in cq.model_changes[0].what
    n_q = np.array(cq.row[:3])
    assert sum(x * x for x in n_q) == 1
    assert np.allclose(np.array(cq.row, dtype=float), cf.row, atol=1e-9)
    assert abs(float(cq.rhs) - cf.rhs) <= 1e-9


# ------------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------------

def test_bad_pairs_are_input_errors():
    g = edge_geometry()
    with pytest.raises(InputError, match="needs a vertex"):
        linearize_contact(cb.VertexFace(), g, space=Space.pose())
    par = ContactGeometry({**g.moving, "p1": np.array([-1.0, 2.0, 0])},
                          {**g.stationary}, g.reference_point)
    with pytest.raises(InputError, match="parallel"):
        linearize_contact(cb.EdgeEdge(), par, space=Space.pose())
    with pytest.raises(InputError, match="not inside the face polygon"):
        linearize_contact(cb.VertexFace(), vf_geometry(V=(3.0, 0.0, 0.0)), space=Space.pose())
    with pytest.raises(InputError, match="columns"):
        linearize_contact(cb.VertexFace(), vf_geometry(), space=SPACE_T2,
                          displacements={"S.F": [1.0, 2.0, 3.0]})
    with pytest.raises(InputError, match="unknown side"):
        linearize_contact(cb.VertexFace(), vf_geometry(), space=Space.pose())[0].halfspace("up")


# ------------------------------------------------------------------------------------------------
# the worked third-party plugin (docs/contacts.md), end to end
# ------------------------------------------------------------------------------------------------

def load_example_plugin():
    path = Path(__file__).parent / "example_plugins" / "vertex_cylinder.py"
    spec = importlib.util.spec_from_file_location("vertex_cylinder", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_third_party_vertex_cylinder_plugin_end_to_end(fresh_registry):
    mod = load_example_plugin()
    reg = fresh_registry.reset_registry(plugins=[mod], load_entry_points=False)
    assert set(reg.contact_types) == {"vertex_cylinder"}
    ct = get_contact_type("vertex_cylinder")
    assert isinstance(ct, ContactType)
    # a hole of radius 1 along z through (0, 0, −3), 3 deep; the vertex touches the wall at
    # (0.6, 0.8, −1); reference point p = (0, 0, 1); one tolerance variable moves the vertex
    # by (1, 0, 0)·τ and the wall by 0.5·τ along its outward normal (towards the axis)
    V = {"name": "peg.V0", "kind": "vertex", "position": np.array([0.6, 0.8, -1.0])}
    C = {"name": "hole.cyl", "kind": "cylinder", "center": np.array([0, 0, -3.0]),
         "axis": np.array([0, 0, 1.0]), "radius": 1.0, "length": 3.0}
    geom = ContactGeometry(V, C, np.array([0, 0, 1.0]))
    space = Space.pose().extend([Variable("tau", -0.01, 0.01, kind="tolerance")])
    [c] = linearize_contact(ct, geom, space=space,
                            displacements={"peg.V0": np.array([[1.0], [0], [0]]),
                                           "hole.cyl": np.array([0.5])})
    # hand derivation: g ≈ ρ − |d| − ρ̂ · (dx + δx × r + dr) − w, ρ̂ = (0.6, 0.8, 0), r = V − p
    rho_hat = np.array([0.6, 0.8, 0.0])
    r = np.array([0.6, 0.8, -2.0])
    expect = np.concatenate([-rho_hat, -np.cross(r, rho_hat), [-0.6 - 0.5]])
    assert np.allclose(c.row, expect) and c.rhs == pytest.approx(0, abs=1e-15)
    # extent: 0 <= z_V + 3 <= 3, i.e. the vertex may go down 2 and up 1
    for dz, ok in ((-1.9, True), (0.9, True), (-2.1, False), (1.1, False)):
        X = np.array([0, 0, dz, 0, 0, 0, 0])
        assert bool(np.all(c.extent_A @ X <= c.extent_b)) is ok
    # the row against central differences of the plugin's nonlinear gap
    gap = compile_function(ct.gap)
    params = ct.gap_term(geom).params
    rng = np.random.default_rng(8)
    for _ in range(50):
        X = rng.normal(size=7)
        h = 1e-6

        def at(s, X=X):
            x = s * X
            return gap(x[:6], params, {"dr": np.array([x[6], 0, 0]), "w": 0.5 * x[6]})

        assert (at(h) - at(-h)) / (2 * h) == pytest.approx(float(c.row @ X), rel=1e-6, abs=1e-8)
    # H_i as a polytope: a pose on the C-surface inside the extent belongs to it
    on = np.array([0.06, 0.08, 0, 0, 0, 0, 0])  # slide radially: g drops by 0.1 → penetrating
    assert c.gap(on) == pytest.approx(-0.1)
    assert c.halfspace("penetrating").contains(on)
    tangent = np.array([-0.8, 0.6, 0.5, 0, 0, 0, 0]) * 0.01  # tangential: stays on the surface
    assert c.polytope().contains(tangent)


def test_edge_edge_extent_follows_the_end_vertices_of_the_rim_edge():
    # peg bottom edge y = −0.4 crosses the rim edge x = 1 (y in [−1, 1]) at (1, −0.4, 0).  τ moves
    # the wall y = −1 (outward normal +y, into the hole) by τ: the rim edge now starts at
    # y = −1 + τ, so translating the peg by dy keeps the contact iff −0.4 + dy >= −1 + τ
    blk = G.block_with_hole("block", size=(4, 4, 2), hole=(2, 2))
    peg = G.box("peg", size=(1.8, 1.8, 2), center=(0.5, 0.5, 1))
    E1 = next(e.name for e in peg.edges if np.allclose([e.p0, e.p1], [[-0.4, -0.4, 0],
                                                                      [1.4, -0.4, 0]]))
    space = Space.pose().extend([Variable("tau", -0.1, 0.1, kind="tolerance")])
    disp = face_offset_displacements(blk, {"block.wall_yn": [1.0]})
    c = build_contact(SimpleNamespace(type="edge_edge", moving=E1,
                                      stationary="block.rim_edge_xp"),
                      peg, blk, space=space, reference_point=(0.5, 0.5, 0), displacements=disp)
    assert not isinstance(c, list)
    rng = np.random.default_rng(12)
    for _ in range(400):
        tau, dy = rng.uniform(-0.1, 0.1), rng.uniform(-0.8, -0.4)
        lo = -0.6 + tau
        if abs(dy - lo) < 1e-9:
            continue
        X = np.array([0, dy, 0, 0, 0, 0, tau])
        assert bool(np.all(c.extent_A @ X <= c.extent_b + 1e-12)) is (dy >= lo), (dy, tau)


def test_linearization_is_derived_once_per_function_and_exact_mode_refuses_irrational_rows():
    assert linearize(cb.VERTEX_FACE_GAP) is linearize(cb.VERTEX_FACE_GAP)
    mod = load_example_plugin()
    ct = mod.VertexCylinder()
    # the vertex at radius √2 from the axis: the radial unit vector (1, 1, 0)/√2 is irrational
    V = {"name": "peg.V0", "kind": "vertex", "position": [Fraction(1), Fraction(1), Fraction(0)]}
    C = {"name": "hole.cyl", "kind": "cylinder", "center": [0, 0, -3], "axis": [0, 0, 1],
         "radius": 2, "length": 3}
    geom = ContactGeometry(V, C, np.zeros(3), Mode.EXACT)
    with pytest.raises(InputError, match="non-rational"):
        linearize_contact(ct, geom, space=Space.pose())


def test_contact_features_are_read_only():
    [c] = linearize_contact(cb.VertexFace(), vf_geometry(), space=Space.pose())
    with pytest.raises(ValueError):
        c.features["moving"]["position"][0] = 5.0
    with pytest.raises(ValueError):
        c.row[0] = 1.0


def point_in_polygon(x: float, y: float, P: np.ndarray) -> bool:
    """Even-odd ray casting (ground truth, independent of convex_pieces)."""
    inside = False
    k = len(P)
    for i in range(k):
        (x0, y0), (x1, y1) = P[i][:2], P[(i + 1) % k][:2]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def test_convex_pieces_cover_random_star_polygons_exactly():
    rng = np.random.default_rng(17)
    for _ in range(20):
        k = int(rng.integers(5, 12))
        ang = np.sort(rng.uniform(0, 2 * np.pi, size=k))
        rad = rng.uniform(0.3, 1.0, size=k)
        P = np.array([[r * np.cos(a), r * np.sin(a), 0.0] for r, a in zip(rad, ang, strict=True)])
        pieces = convex_pieces([P], (0, 0, 1), tol=1e-12)
        assert len(pieces) <= k
        for _ in range(200):
            x = np.array([*rng.uniform(-1, 1, size=2), 0.0])
            hit = any(all((sd.point - x) @ sd.m >= -1e-12 for sd in pc) for pc in pieces)
            assert hit == point_in_polygon(x[0], x[1], P)
