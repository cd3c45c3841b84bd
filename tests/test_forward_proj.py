"""The paper's Forward-Proj (§6): boundary-model counts, fig. 6, fig. 5a counts, exact mode."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction as Fr

import numpy as np
import pytest

from fmkernel.errors import InputError
from fmkernel.forward_proj import (
    BoxModel,
    exterior,
    forward_polytope,
    forward_proj,
    forward_proj_chain,
    halfspace,
    initial_paper_region,
    perp,
    projpoint,
    region_polytope,
    solvesys,
    top,
)
from fmkernel.numbers import Mode
from fmkernel.space import Space, Variable
from fmkernel.uncertainty import VelocityError, initial_region


def six_dof_space(t: int) -> Space:
    return Space.pose().extend(
        [Variable(f"tau{k}", "-1/100", "1/100", kind="tolerance") for k in range(t)])


# ---------------------------------------------------------------------------------------------
# R_0 counts (paper §6: 2t + 12 facets of dimension t + 5, 12 pose-related; 60 of dim t + 4)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("t", [0, 1, 3])
def test_R0_counts_match_the_paper(t: int) -> None:
    space = six_dof_space(t)
    R0 = initial_region(space, ["1/10"] * 6, mode=Mode.EXACT)
    # 2t + 12 halfspaces, 12 of them pose-related
    assert R0.A_ub.shape[0] == 2 * t + 12
    pose_rows = [lab for lab in R0.labels_ub if lab[:-1] in space.names_of_kind("pose")]
    assert len(pose_rows) == 12
    P = initial_paper_region(space, ["1/10"] * 6, mode=Mode.EXACT)
    # independent count: sign vectors with exactly one (two) nonzero entries
    n_faces = sum(1 for s in itertools.product((-1, 0, 1), repeat=6)
                  if sum(x != 0 for x in s) == 1)
    n_edges = sum(1 for s in itertools.product((-1, 0, 1), repeat=6)
                  if sum(x != 0 for x in s) == 2)
    assert (n_faces, n_edges) == (12, 60)
    assert len(P.faces) == 12 and len(P.edges) == 60 and len(P.region) == 12
    for f in P.faces.values():
        B = np.array(f.basis, dtype=float)
        assert B.shape == (t + 5, t + 6) and np.linalg.matrix_rank(B) == t + 5
    for g in P.edges.values():
        B = np.array(g.basis, dtype=float)
        assert B.shape == (t + 4, t + 6) and np.linalg.matrix_rank(B) == t + 4
        # each (t+4)-facet is adjacent to exactly two (t+5)-facets
        assert sum(1 for f in BoxModel.superfaces(g.face) if f in P.faces) == 2
    # point(f) + span(basis(f)) lies on the facet's bounding hyperplane
    for f in P.faces.values():
        N, D = f.halfspace
        assert all(sum(a * b for a, b in zip(N, r, strict=True)) == 0 for r in f.basis)
        assert sum(a * b for a, b in zip(N, f.point, strict=True)) == D == Fr(1, 10)


def test_box_model_adjacency_planar() -> None:
    m = BoxModel(3, 1)
    assert [len(m.faces_of_dim(d)) for d in (2, 1, 0)] == [6, 12, 8]
    # a vertex lies in 3 edges, an edge contains 2 vertices
    assert all(len(m.superfaces(v)) == 3 for v in m.faces_of_dim(0))
    assert all(len(m.subfaces(e)) == 2 for e in m.faces_of_dim(1))


# ---------------------------------------------------------------------------------------------
# subroutines
# ---------------------------------------------------------------------------------------------
def test_subroutines_by_hand() -> None:
    N = np.array([Fr(0), Fr(1), Fr(-1)], dtype=object)
    assert halfspace(N, Fr(0), np.array([Fr(0), Fr(3), Fr(0)], dtype=object))[1] == 0
    assert list(halfspace(N, Fr(0), np.array([Fr(0), Fr(3), Fr(0)], dtype=object))[0]) == [
        0, -1, 1]
    p = projpoint(np.array([Fr(0), Fr(4), Fr(1)], dtype=object),
                  np.array([Fr(1), Fr(-2), Fr(0)], dtype=object), N, Fr(0))
    assert list(p) == [Fr(3, 2), Fr(1), Fr(1)]           # 4 - 2s = 1 at s = 3/2
    P = perp([np.array([Fr(1), Fr(1), Fr(0)], dtype=object)], 3, Mode.EXACT)
    assert P.shape == (2, 3)
    assert all(P[i][0] + P[i][1] == 0 for i in range(2))
    assert sum(a * b for a, b in zip(P[0], P[1], strict=True)) == 0   # Gram–Schmidt
    x = solvesys([(np.array([1, 1, 0], dtype=object), Fr(2)),
                  (np.array([0, 0, 1], dtype=object), Fr(5))], 3, Mode.EXACT)
    assert list(x) == [1, 1, 5]                          # least-norm point
    assert exterior(np.array([1.0, -1.0]), np.array([-1.0, 0.0]), np.array([0.0, -1.0]))
    assert not exterior(np.array([1.0, -1.0]), np.array([1.0, 0.0]), np.array([0.0, -1.0]))
    assert top((np.array([0.0, 1.0]), 1.0), np.array([0.3, -1.0]))
    assert not top((np.array([0.0, -1.0]), 1.0), np.array([0.3, -1.0]))


# ---------------------------------------------------------------------------------------------
# fig. 6b: x, y and one tolerance T; S: y = T; R_0 = [-1, 1] x [5/2, 7/2] x [-1/10, 1/10]
# ---------------------------------------------------------------------------------------------
FIG6 = Space((Variable("x", kind="pose"), Variable("y", kind="pose"),
              Variable("T", "-1/10", "1/10", kind="tolerance")))
S = ([0, 1, -1], 0)          # y - T = 0: the surface moves with T
V0 = [1, -2]


def fig6_bounds(eps: float, T: float) -> tuple[float, float]:
    """Hand derivation: v̂ = (1, -2)/√5; the outward lateral directions are
    u1 = (-2, -1)/√5 at g1 = (-1, 5/2) and u2 = (2, 1)/√5 at g2 = (1, 7/2), so
    w1 ∝ (cos ε − 2 sin ε, −2 cos ε − sin ε), w2 ∝ (cos ε + 2 sin ε, −2 cos ε + sin ε);
    the rays from g1, g2 along w1, w2 reach y = T at x_left(T), x_right(T)."""
    c, s = math.cos(eps), math.sin(eps)
    xl = -1 + (2.5 - T) * (c - 2 * s) / (2 * c + s)
    xr = 1 + (3.5 - T) * (c + 2 * s) / (2 * c - s)
    return xl, xr


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_fig6_projection_onto_a_toleranced_surface(mode: Mode) -> None:
    eps = 0.1
    R0 = initial_paper_region(FIG6, [1, "1/2"], [0, 3], mode=mode)
    step = forward_proj(R0, V0, S, ["3/2", 0], VelocityError(half_angle="0.1"))
    # g1 = vertex (-1, 5/2) and g2 = vertex (1, 7/2) (lifted: lines along T) are exterior
    assert set(step.exterior_facets) == {(-1, -1), (1, 1)}
    assert set(step.region.faces) == {(-1, -1), (1, 1)} and not step.region.edges
    assert (len(step.notes) > 0) == (mode is Mode.EXACT)
    # the images g1', g2' take on all values of T: their basis has a T component
    for g, f in step.region.faces.items():
        b = np.array(f.basis, dtype=float).reshape(-1)
        b = b / np.linalg.norm(b)
        assert f.basis.shape[0] == 1 and abs(b[2]) > 0.1
        for s in (-3.0, 0.0, 2.0):
            q = np.array(f.point, dtype=float) + s * b
            xl, xr = fig6_bounds(eps, q[2])
            assert q[1] == pytest.approx(q[2], abs=1e-12)                  # on S
            assert q[0] == pytest.approx(xl if g == (-1, -1) else xr, abs=1e-9)
    R1 = region_polytope(step.region).to_mode(Mode.FLOAT)
    rng = np.random.default_rng(1)
    for _ in range(300):
        T = rng.uniform(-0.1, 0.1)
        x = rng.uniform(-2.0, 6.0)
        xl, xr = fig6_bounds(eps, T)
        if min(abs(x - xl), abs(x - xr)) < 1e-7:
            continue
        assert R1.contains([x, T, T], tol=1e-12) == (xl < x < xr)
    assert not R1.contains([0.5, 0.2, 0.2])                              # |T| <= 1/10
    # FORWARD_0: Γ_g1, Γ_g2, the 2 top facets x >= -1 and y <= 7/2, and the bottom
    F = step.forward
    assert len(F) == 5
    tops = {tuple(float(q) for q in N) for N, _ in F[2:4]}
    assert tops == {(-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)}
    assert [float(q) for q in F[4][0]] == [0.0, -1.0, 1.0] and float(F[4][1]) == 0.0


def test_fig6_exact_zero_angle_is_the_exact_projection() -> None:
    """ε = 0: w = v exactly, x_left(T) = -1 + (5/2 - T)/2, x_right(T) = 1 + (7/2 - T)/2."""
    R0 = initial_paper_region(FIG6, [1, "1/2"], [0, 3], mode=Mode.EXACT)
    step = forward_proj(R0, V0, S, ["3/2", 0], VelocityError(half_angle=0))
    R1 = region_polytope(step.region)
    assert R1.mode is Mode.EXACT
    for T in (Fr(-1, 10), Fr(0), Fr(1, 20), Fr(1, 10)):
        xl, xr = -1 + (Fr(5, 2) - T) / 2, 1 + (Fr(7, 2) - T) / 2
        assert R1.contains([xl, T, T]) and R1.contains([xr, T, T])
        assert not R1.contains([xl - Fr(1, 10**9), T, T])
        assert not R1.contains([xr + Fr(1, 10**9), T, T])


def test_fig6_float_and_exact_agree() -> None:
    err = VelocityError(half_angle="0.1")
    steps = [forward_proj(initial_paper_region(FIG6, [1, "1/2"], [0, 3], mode=m), V0, S,
                          ["3/2", 0], err) for m in (Mode.FLOAT, Mode.EXACT)]
    Fs = [forward_polytope(s).to_mode(Mode.FLOAT) for s in steps]
    rng = np.random.default_rng(2)
    n = 0
    for _ in range(400):
        p = [rng.uniform(-2, 6), rng.uniform(-0.5, 4), rng.uniform(-0.1, 0.1)]
        a, b = Fs[0].contains(p, tol=-1e-9), Fs[1].contains(p, tol=-1e-9)
        c, d = Fs[0].contains(p, tol=1e-9), Fs[1].contains(p, tol=1e-9)
        if a == c and b == d:                  # away from the boundary
            assert a == b
            n += 1
    assert n > 350


# ---------------------------------------------------------------------------------------------
# fig. 5a: a 3-D box, generic v: 6 of 12 edges qualify, F bounded by 6 Γ + 3 top + 1 bottom
# ---------------------------------------------------------------------------------------------
BOX3 = Space((Variable("x", kind="pose"), Variable("y", kind="pose"),
              Variable("z", kind="pose")))
V3 = [Fr(1, 2), Fr(1, 3), -1]


def test_fig5a_counts_and_zero_angle_hexagon() -> None:
    R0 = initial_paper_region(BOX3, [1, 1, 1], [0, 0, 4], mode=Mode.EXACT)
    step = forward_proj(R0, V3, ([0, 0, 1], 0), [2, Fr(4, 3), 0], VelocityError(half_angle=0))
    assert len(step.exterior_facets) == 6
    assert len(step.forward) == 6 + 3 + 1
    assert len(step.region.faces) == 6 and len(step.region.edges) == 6
    # ε = 0: R_1 is the parallel projection of the box onto z = 0 (a hexagon):
    # corner (a, b, c) lands at (a + c/2, b + c/3, 0) (z = c - s = 0 at s = c).
    R1 = region_polytope(step.region)
    corners = [(a, b, 4 + c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]
    images = [(Fr(a) + Fr(c, 2), Fr(b) + Fr(c, 3), Fr(0)) for a, b, c in corners]
    for q in images:
        assert R1.contains(list(q))
    cx = sum(q[0] for q in images) / 8
    cy = sum(q[1] for q in images) / 8
    outside = 0
    for q in images:                     # push each image slightly away from the centroid
        r = (cx + (q[0] - cx) * Fr(1001, 1000), cy + (q[1] - cy) * Fr(1001, 1000), Fr(0))
        outside += not R1.contains(list(r))
    assert outside == 6                  # the 6 silhouette vertices; 2 images are interior


def test_chain_two_steps_planar_mode() -> None:
    """Free space → floor → wall: step 2 projects the hexagon within the floor onto a wall;
    2 of its 6 vertices (lifted) are exterior."""
    space = Space.pose(planar=True).extend([Variable("tau", "-1/50", "1/50", kind="tolerance")])
    R0 = initial_paper_region(space, ["1/10", "1/10", "1/20"], [0, 1, 0], mode=Mode.FLOAT)
    floor = ([0, 1, "0.3", -1], 0)
    wall = ([1, 0, "0.2", "0.5"], 2)
    s0 = 1 / (1 - 0.3 / 50)                       # 1 - s + 0.3 s/50 = 0
    p1 = [s0 / 5, 1 - s0, s0 / 50]
    s1 = 2 - p1[0] - 0.2 * p1[2]                   # p1_x + s1 + 0.2 p1_θ = 2
    p2 = [p1[0] + s1, p1[1], p1[2]]
    steps = forward_proj_chain(R0, [[Fr(1, 5), -1, Fr(1, 50)], [1, 0, 0]], [floor, wall],
                               [p1, p2], VelocityError(half_angle="0.05"))
    assert len(steps[0].exterior_facets) == 6
    assert len(steps[1].exterior_facets) == 2
    assert len(steps[1].region.faces) == 2 and not steps[1].region.edges
    R1, R2 = region_polytope(steps[0].region), region_polytope(steps[1].region)
    assert R2.A_eq.shape[0] == 2
    # the nominal trajectory's target poses lie in R_1 and R_2
    assert R1.contains([*p1, 0.0], tol=1e-9)
    assert R2.contains([*p2, 0.0], tol=1e-9)
    # and a pose far along the wall does not
    assert not R2.contains([p2[0], p2[1] + 1.0, p2[2] - 5.0, 0.0])


def test_velocity_must_move_pose_only() -> None:
    R0 = initial_paper_region(FIG6, [1, "1/2"], [0, 3])
    with pytest.raises(InputError, match="pose variables only"):
        forward_proj(R0, [1, -2, 1], S, ["3/2", 0], VelocityError(half_angle="0.1"))


def test_projdir_accepts_a_direction_dependent_error() -> None:
    """ε_v(u) = 0.1 for lateral directions with u_x < 0, 0.2 otherwise: g1 (u1 = (−2, −1)/√5)
    tilts by 0.1, g2 (u2 = (2, 1)/√5) by 0.2 — the hand formulas of fig6_bounds per side."""
    err = VelocityError(func=lambda u: 0.1 if u[0] < 0 else 0.2)
    for mode in (Mode.FLOAT, Mode.EXACT):
        R0 = initial_paper_region(FIG6, [1, "1/2"], [0, 3], mode=mode)
        step = forward_proj(R0, V0, S, ["3/2", 0], err)
        R1 = region_polytope(step.region).to_mode(Mode.FLOAT)
        for T in (-0.1, 0.0, 0.1):
            xl, xr = fig6_bounds(0.1, T)[0], fig6_bounds(0.2, T)[1]
            assert R1.contains([xl + 1e-7, T, T]) and not R1.contains([xl - 1e-7, T, T])
            assert R1.contains([xr - 1e-7, T, T]) and not R1.contains([xr + 1e-7, T, T])


def test_paper_tilt_has_tolerance_components_after_the_first_contact() -> None:
    """A finding, documented in docs/projection.md: with k >= 1 the lateral direction
    u ⊥ v, basis(g), N_1..N_k of projdir is taken in R^{t+6} and can have a tolerance
    component, although motion moves pose variables only."""
    space = Space.pose(planar=True).extend([Variable("tau", "-1/50", "1/50", kind="tolerance")])
    R0 = initial_paper_region(space, ["1/10", "1/10", "1/20"], [0, 1, 0])
    s0 = 1 / (1 - 0.3 / 50)
    p1 = [s0 / 5, 1 - s0, s0 / 50]
    steps = forward_proj_chain(R0, [[Fr(1, 5), -1, Fr(1, 50)], [1, 0, 0]],
                               [([0, 1, "0.3", -1], 0), ([1, 0, "0.2", "0.5"], 2)],
                               [p1, [2 - 0.2 * p1[2], p1[1], p1[2]]],
                               VelocityError(half_angle="0.05"))
    assert all(abs(float(w[3])) < 1e-15 for w in steps[0].directions.values())
    assert max(abs(float(w[3])) for w in steps[1].directions.values()) > 1e-3


def zonotope_faces(m: int, d: int, k: int) -> int:
    """Number of k-faces of a zonotope of m generic generators in R^d:
    2 C(m, k) Σ_{i=0}^{d-1-k} C(m-1-k, i).  The image of the 6-cube under a generic projection
    along v_0 (then v_1) is such a zonotope with m = 6 in the (lifted) surface."""
    return 2 * math.comb(m, k) * sum(math.comb(m - 1 - k, i) for i in range(d - k))


@pytest.mark.parametrize(("mode", "eps"), [(Mode.FLOAT, "0"), (Mode.FLOAT, "0.01"),
                                           (Mode.EXACT, "0"), (Mode.EXACT, "0.01")])
def test_six_dof_two_steps_match_zonotope_face_counts(mode: Mode, eps: str) -> None:
    """6 pose dofs + 1 tolerance.  Step 1 (free space → S1): the exterior (t+4)-facets are the
    facets of a 5-D zonotope (2·C(6,4) = 30) and EDGES_1 its ridges (120); step 2 (S1 → S1 ∩ S2):
    40 facets of a 4-D zonotope and 120 ridges; FORWARD_1 = 40 Γ + 15 top + 1 bottom."""
    from fmkernel.uncertainty import as_vector, dot, tangent_velocity

    space = six_dof_space(1)
    S1 = ([Fr(1, 10), Fr(1, 20), 1, Fr(1, 30), Fr(-1, 40), Fr(1, 50), -1], 0)
    S2 = ([1, Fr(1, 9), Fr(1, 5), Fr(-1, 8), Fr(1, 6), Fr(1, 7), Fr(1, 2)], 3)
    v0 = as_vector([Fr(1, 7), Fr(-1, 5), -1, Fr(1, 11), Fr(1, 13), Fr(-1, 17), 0], mode)
    p0 = as_vector([0, 0, 2, 0, 0, 0, 0], mode)
    N1, N2 = as_vector(S1[0], mode), as_vector(S2[0], mode)
    p1 = p0 + v0 * ((0 - dot(N1, p0)) / dot(N1, v0))
    v1 = tangent_velocity(space, [1, Fr(1, 3), 0, Fr(1, 5), Fr(1, 7), Fr(1, 9)], [S1[0]], mode)
    p2 = p1 + v1 * ((3 - dot(N2, p1)) / dot(N2, v1))
    err = VelocityError(half_angle=eps)
    R0 = initial_paper_region(space, ["1/20"] * 6, [0, 0, 2, 0, 0, 0], mode=mode)
    st1 = forward_proj(R0, v0, S1, p1, err)
    st2 = forward_proj(st1.region, v1, S2, p2, err)
    assert len(st1.exterior_facets) == zonotope_faces(6, 5, 4) == 30
    assert len(st1.region.edges) == zonotope_faces(6, 5, 3) == 120
    assert len(st2.exterior_facets) == zonotope_faces(6, 4, 3) == 40
    assert len(st2.region.edges) == zonotope_faces(6, 4, 2) == 120
    assert len(st2.forward) == 40 + 15 + 1
    # the nominal target lies in R_2 (on both surfaces)
    assert region_polytope(st2.region).to_mode(Mode.FLOAT).contains(
        [float(q) for q in p2], tol=1e-9)


def test_target_pose_must_lie_on_the_new_surface() -> None:
    R0 = initial_paper_region(FIG6, [1, "1/2"], [0, 3])
    with pytest.raises(InputError, match="off C-surface 1"):
        forward_proj(R0, V0, S, [0, 1], VelocityError(half_angle="0.1"))


# ---------------------------------------------------------------------------------------------
# axis-aligned descent: edges parallel to v (v ∈ span(basis(g))) are not exterior
# ---------------------------------------------------------------------------------------------
def _unit_row(N, D) -> tuple[tuple[float, ...], float]:
    Nf = np.array([float(q) for q in N])
    s = float(np.linalg.norm(Nf))
    return tuple(np.round(Nf / s, 12) + 0.0), round(float(D) / s, 12) + 0.0


@pytest.mark.parametrize(("mode", "eps"), [(Mode.FLOAT, "0.1"), (Mode.FLOAT, "0"),
                                           (Mode.EXACT, "0")])
def test_axis_aligned_box_descent_forward_is_the_hand_prism(mode: Mode, eps: str) -> None:
    """6 pose dofs + 1 tolerance, box |x_j − c_j| <= h_j, v = −z onto the floor z = z_f.

    Hand derivation: the 40 edges fixing two non-z coordinates contain v (2-D lateral space,
    never exterior); of the 20 edges fixing z and one x_j (j ≠ z) the top ones (z = c_z + h_z)
    are exterior, and Γ_g through the top edge at x_j = c_j + s h_j, tilted out by ε, is
    ``s (x_j − c_j) <= h_j + (c_z + h_z − z) tan ε``.  With the top face ``z <= c_z + h_z`` and
    the bottom ``z >= z_f`` this is the swept prism (ε = 0) / frustum (ε > 0).  At ε = 0 the
    bottom edges are exterior too (w_g = v is orthogonal to their side face), giving the same
    side planes a second time."""
    space = six_dof_space(1)
    c = [Fr(1, 10), Fr(-1, 5), 2, Fr(1, 50), Fr(-1, 100), Fr(1, 200)]
    h = [Fr(1, 20), Fr(1, 40), Fr(1, 10), Fr(1, 100), Fr(1, 50), Fr(1, 500)]
    zf = Fr(1, 2)
    R0 = initial_paper_region(space, h, c, mode=mode)
    p1 = [*c[:2], zf, *c[3:], 0]
    st = forward_proj(R0, [0, 0, -3, 0, 0, 0], ([0, 0, 1, 0, 0, 0, 0], zf), p1,
                      VelocityError(half_angle=eps))
    te = math.tan(float(eps))
    hand: set[tuple[tuple[float, ...], float]] = set()
    for j in (0, 1, 3, 4, 5):
        for s in (-1, 1):
            N = [0.0] * 7
            N[j], N[2] = s, te                       # s x_j + tan ε z <= ...
            hand.add(_unit_row(N, s * float(c[j]) + float(h[j]) + te * float(c[2] + h[2])))
    hand.add(_unit_row([0, 0, 1, 0, 0, 0, 0], c[2] + h[2]))          # top
    hand.add(_unit_row([0, 0, -1, 0, 0, 0, 0], -zf))                 # bottom
    got = [_unit_row(N, D) for N, D in st.forward]
    assert set(got) == hand
    n_ext = 10 if eps != "0" else 20
    assert len(st.exterior_facets) == n_ext and len(got) == n_ext + 2
    assert all(BoxModel.pose_dim(g) == 4 and g[2] != 0 for g in st.exterior_facets)
    if eps != "0":
        assert all(g[2] == 1 for g in st.exterior_facets)          # the top edges only
    # R_1 on the floor: x_j within c_j ± (h_j + (c_z + h_z − z_f) tan ε), checked by LP bounds
    R1 = region_polytope(st.region).to_mode(Mode.FLOAT)
    from fmkernel.lp import solve
    for j in (0, 1, 3, 4, 5):
        e = [0.0] * 7
        e[j] = 1.0
        hi = -solve(R1.to_lp([-x for x in e])).objective
        assert hi == pytest.approx(float(c[j] + h[j]) + te * float(c[2] + h[2] - zf), abs=1e-9)


def test_projdir_edge_parallel_to_v_is_not_exterior() -> None:
    """An edge g of the 3-D box parallel to v = −z: the lateral space ⊥ v, basis(g) is 2-D;
    projdir tilts toward the outward bisector of its two side faces, so w_g has the same sign
    against both normals and exterior() is False."""
    from fmkernel.forward_proj import projdir

    space = Space((Variable("x", kind="pose"), Variable("y", kind="pose"),
                   Variable("z", kind="pose")))
    N1, N2 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    w, _ = projdir(np.array([[0.0, 0, 1]]), np.array([0, 0, -1.0]), [],
                   VelocityError(half_angle="0.2"), N1 * 1.0 + N2 * 1.0, space)
    assert w == pytest.approx([math.sin(0.2) / math.sqrt(2)] * 2 + [-math.cos(0.2)])
    assert not exterior(w, N1, N2)
