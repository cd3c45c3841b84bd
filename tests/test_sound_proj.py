"""Sound forward projection (DESIGN §6): cone soundness, threshold angle, Monte-Carlo, the
paper's missing poses, emptiness proofs."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction as Fr

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import nnls

from fmkernel.errors import InputError
from fmkernel.forward_proj import forward_polytope, forward_proj, initial_paper_region
from fmkernel.lp import LPProblem, LPStatus, solve
from fmkernel.numbers import Mode
from fmkernel.polytope import HPolytope
from fmkernel.sound_proj import (
    ContactVerdict,
    contains_point,
    critical_half_angle,
    lands_within_extent,
    sound_chain,
    sound_step,
    starts_before_contact,
    verify_pnt,
    verify_step,
)
from fmkernel.space import Space, Variable
from fmkernel.uncertainty import VelocityError, initial_region, tangent_basis, velocity_cone


def random_cone_direction(rng: np.random.Generator, v: np.ndarray, lateral: np.ndarray,
                          eps: float) -> np.ndarray:
    """A unit direction at angle θ <= ε from v (θ uniform), lateral direction uniform."""
    u = lateral @ rng.normal(size=lateral.shape[1])
    u /= np.linalg.norm(u)
    th = eps * rng.uniform(0.0, 1.0)
    return math.cos(th) * v / np.linalg.norm(v) + math.sin(th) * u


# ---------------------------------------------------------------------------------------------
# the polyhedral cone contains every admissible velocity
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("k", [0, 1, 2])
@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_velocity_cone_contains_the_circular_cone(k: int, mode: Mode) -> None:
    rng = np.random.default_rng(10 + k)
    space = Space.pose().extend([Variable("tau", -1, 1, kind="tolerance")])
    normals = [np.round(rng.normal(size=7), 2) for _ in range(k)]
    Np = np.array([n[:6] for n in normals]).reshape(k, 6)
    T = null_space(Np) if k else np.eye(6)                 # independent tangent space
    v = T @ np.round(rng.normal(size=T.shape[1]), 2)
    eps = 0.2
    K = velocity_cone(space, [Fr(x) for x in v], VelocityError(half_angle="0.2"),
                      normals=[[Fr(x) for x in n] for n in normals], mode=mode)
    G = np.array(K.generators, dtype=float)
    assert np.allclose(G[:, 6], 0.0)                       # pose only
    assert np.allclose(G[:, :6] @ Np.T, 0.0)               # tangent
    n_lat = T.shape[1] - 1
    assert G.shape[0] == 2 * n_lat
    # hand formula: every generator makes the angle atan(sqrt(n) tan ε) with v
    for g in G[:, :6]:
        ang = math.acos(g @ v / (np.linalg.norm(g) * np.linalg.norm(v)))
        assert ang == pytest.approx(math.atan(math.sqrt(n_lat) * math.tan(eps)), rel=1e-9)
    lateral = null_space(np.vstack([Np, v.reshape(1, 6)]))
    for _ in range(300):
        w = random_cone_direction(rng, v, lateral, eps)
        _lam, res = nnls(G[:, :6].T, w)
        assert res < 1e-9
    # the cone edge itself (θ = ε exactly) is inside too
    u = lateral[:, 0]
    w = math.cos(eps) * v / np.linalg.norm(v) + math.sin(eps) * u
    assert nnls(G[:, :6].T, w)[1] < 1e-9


def test_exact_cone_contains_boundary_direction_exactly() -> None:
    """2 lateral dims: a rational direction just inside the cone is an exact conic combination."""
    space = Space.from_names(["x", "y", "z"], kind="pose")
    K = velocity_cone(space, [0, 0, -1], VelocityError(half_angle="0.3"), mode=Mode.EXACT)
    t = Fr(math.tan(0.3)) * Fr(999999, 1000000)
    for w in ([t, 0, -1], [0, -t, -1], [t * Fr(7, 10), t * Fr(7, 10), -1]):
        m = K.generators.shape[0]
        p = LPProblem.build([f"l{j}" for j in range(m)],
                            A_eq=[[K.generators[j][i] for j in range(m)] for i in range(3)],
                            b_eq=w, bounds=[[0, None]] * m, mode=Mode.EXACT)
        assert solve(p).status in (LPStatus.FEASIBLE, LPStatus.OPTIMAL)


# ---------------------------------------------------------------------------------------------
# 2-D threshold example (no tolerance): a square above a floor, a wall to the right
# ---------------------------------------------------------------------------------------------
XZ = Space((Variable("x", kind="pose"), Variable("z", kind="pose")))
A, H0, W, HW = Fr(1, 2), Fr(3), Fr(2), Fr(10)


def threshold_setup(mode: Mode) -> tuple[HPolytope, tuple, HPolytope, HPolytope]:
    R0 = initial_region(XZ, [A, A], [0, H0], mode=mode)        # [-1/2, 1/2] x [5/2, 7/2]
    floor = ([0, 1], 0)
    wall = HPolytope.from_rows(XZ, eq=[({"x": 1}, W)], ub=[({"z": -1}, 0), ({"z": 1}, HW)],
                               mode=mode, labels_ub=["wall z >= 0", "wall z <= 10"])
    floorP = HPolytope.from_rows(XZ, eq=[({"z": 1}, 0)], ub=[({"x": 1}, 2), ({"x": -1}, 2)],
                                 mode=mode, labels_ub=["floor x <= 2", "floor x >= -2"])
    return R0, floor, wall, floorP


def test_threshold_half_angle_matches_hand_derivation() -> None:
    """Moving down (v = (0, -1)) the right-most trajectory starts at the top-right corner
    (1/2, 7/2) and leans right by ε; it reaches the wall x = 2 before the floor z = 0 iff
    (7/2) tan ε >= 2 - 1/2, so ε* = atan(3/7)."""
    eps_star = math.atan((2 - 0.5) / (3 + 0.5))
    R0, floor, wall, _ = threshold_setup(Mode.EXACT)
    e = critical_half_angle(R0, [0, -1], floor, wall, lo="0.1", hi="0.8", tol="1e-12")
    assert abs(float(e) - eps_star) < 1e-9
    for mode in (Mode.FLOAT, Mode.EXACT):
        R0, floor, wall, _ = threshold_setup(mode)
        below = sound_step(R0, [0, -1], floor, VelocityError(half_angle=eps_star - 1e-6))
        above = sound_step(R0, [0, -1], floor, VelocityError(half_angle=eps_star + 1e-6))
        assert verify_step(below, {"wall": wall})[0].verdict is ContactVerdict.EXCLUDED
        assert verify_step(above, {"wall": wall})[0].verdict is ContactVerdict.POSSIBLE


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_witness_replays_on_the_linear_model(mode: Mode) -> None:
    R0, floor, wall, _ = threshold_setup(mode)
    err = VelocityError(half_angle="0.5")
    st = sound_step(R0, [0, -1], floor, err)
    chk = verify_step(st, {"wall": wall}, error=err)[0]
    assert chk.verdict is ContactVerdict.POSSIBLE and chk.label == "wall"
    wit = chk.witness
    start = np.array(wit.start, dtype=float)
    vel = np.array(wit.velocity, dtype=float)
    hit = np.array(wit.hit, dtype=float)
    assert R0.to_mode(Mode.FLOAT).contains(start, tol=1e-9)
    assert wall.to_mode(Mode.FLOAT).contains(hit, tol=1e-9)
    d = hit - start                                   # hit = start + s·velocity, s >= 0
    assert abs(d[0] * vel[1] - d[1] * vel[0]) < 1e-9 and d @ vel >= -1e-12
    ang = math.acos(-vel[1] / np.linalg.norm(vel))
    assert ang <= 0.5 + 1e-9 and wit.in_velocity_cone
    assert hit[1] >= -1e-9                            # before (or at) the floor
    if mode is Mode.EXACT:
        assert all(isinstance(q, Fr) for q in wit.hit)


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_lands_within_extent_by_hand(mode: Mode) -> None:
    """Landing points: |x| <= 1/2 + (7/2) tan ε; the floor extent is |x| <= 2."""
    R0, floor, _, floorP = threshold_setup(mode)
    for eps, ok in ((0.3, True), (0.5, False)):
        st = sound_step(R0, [0, -1], floor, VelocityError(half_angle=eps))
        checks = lands_within_extent(st, floorP)
        assert len(checks) == 2 and all(c.ok is ok for c in checks)
        for c in checks:
            assert float(c.maximum) == pytest.approx(0.5 + 3.5 * math.tan(eps), abs=1e-9)
            if mode is Mode.EXACT:      # outward rounding never under-estimates
                assert c.maximum >= Fr(1, 2) + Fr(7, 2) * Fr(math.tan(eps)) - Fr(1, 10**15)
        if not ok:
            assert all(c.witness is not None for c in checks)


def test_certified_emptiness_proof_is_a_valid_farkas_vector() -> None:
    R0, floor, wall, _ = threshold_setup(Mode.FLOAT)
    st = sound_step(R0, [0, -1], floor, VelocityError(half_angle="0.3"))
    chk = verify_step(st, {"wall": wall}, certify=True)[0]
    assert chk.verdict is ContactVerdict.EXCLUDED
    res = chk.lp
    assert res.certified and res.farkas is not None
    # check the identity y_eq A_eq + y_ub A_ub − y_lo + y_hi = 0, y·b < 0 by hand, exactly
    p = st.F.lifted.intersect(wall).to_lp().exact_view
    f = res.farkas
    yeq = [Fr(q) for q in f.eq]
    yub = [Fr(q) for q in f.ub]
    ylo = [Fr(q) for q in f.lower]
    yhi = [Fr(q) for q in f.upper]
    assert all(q >= 0 for q in yub + ylo + yhi)
    for j in range(p.n):
        r = sum(yeq[i] * p.A_eq[i][j] for i in range(p.m_eq))
        r += sum(yub[i] * p.A_ub[i][j] for i in range(p.m_ub))
        assert r - ylo[j] + yhi[j] == 0
    rhs = sum(yeq[i] * p.b_eq[i] for i in range(p.m_eq))
    rhs += sum(yub[i] * p.b_ub[i] for i in range(p.m_ub))
    rhs -= sum(ylo[j] * p.lower[j] for j in range(p.n) if p.lower[j] is not None)
    rhs += sum(yhi[j] * p.upper[j] for j in range(p.n) if p.upper[j] is not None)
    assert rhs < 0


# ---------------------------------------------------------------------------------------------
# Monte-Carlo: planar mode with a tolerance variable, two chained steps (floor, then wall)
# ---------------------------------------------------------------------------------------------
def test_monte_carlo_trajectories_stay_inside_the_sound_projection() -> None:
    space = Space.pose(planar=True).extend([Variable("tau", "-1/20", "1/20", kind="tolerance")])
    R0 = initial_region(space, ["1/50", "1/50", "1/100"], [0, 2, 0])
    floor = np.array([0.0, 1.0, 0.3, -1.0])          # dz + 0.3 dθ − τ = 0
    wall = np.array([1.0, 0.0, 0.2, 0.5])            # dx + 0.2 dθ + 0.5 τ = 2
    D_wall = 2.0
    v0, v1 = np.array([0.1, -1.0, 0.02]), np.array([1.0, 0.0, 0.0])
    eps = 0.2
    err = VelocityError(half_angle="0.2")
    steps = sound_chain(R0, [v0, v1], [(floor, 0), (wall, D_wall)], err)
    assert all(s.all_generators_approach for s in steps)
    rng = np.random.default_rng(7)
    lat0 = null_space(v0.reshape(1, 3))
    # tangent space of the floor for step 1 (independent of the kernel's basis)
    T1 = null_space(floor[:3].reshape(1, 3))
    v1t = T1 @ (T1.T @ v1)
    lat1 = null_space(np.vstack([floor[:3], v1t]))
    n_ok = 0
    for _ in range(150):
        x = np.array([rng.uniform(-0.02, 0.02), rng.uniform(1.98, 2.02),
                      rng.uniform(-0.01, 0.01), rng.uniform(-0.05, 0.05)])
        w = random_cone_direction(rng, v0, lat0, eps)
        wf = np.append(w, 0.0)
        s_hit = (0.0 - floor @ x) / (floor @ wf)
        assert s_hit > 0
        mid = x + rng.uniform(0, s_hit) * wf
        y = x + s_hit * wf
        assert contains_point(steps[0].F, mid)
        assert contains_point(steps[0].R_next, y)
        # continue along the floor to the wall
        w1 = random_cone_direction(rng, v1t, lat1, eps)
        w1f = np.append(w1, 0.0)
        assert abs(floor @ w1f) < 1e-12
        s2 = (D_wall - wall @ y) / (wall @ w1f)
        assert s2 > 0
        z = y + s2 * w1f
        assert abs(floor @ z) < 1e-9
        assert contains_point(steps[1].F, y + rng.uniform(0, s2) * w1f)
        assert contains_point(steps[1].R_next, z)
        n_ok += 1
    assert n_ok == 150
    # and a pose far outside is not in F_0 (the test can fail)
    assert not contains_point(steps[0].F, [3.0, 1.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# where the paper's construction leaves out reachable poses
# ---------------------------------------------------------------------------------------------
BOX3 = Space((Variable("x", kind="pose"), Variable("y", kind="pose"),
              Variable("z", kind="pose")))


def test_paper_forward_projection_misses_a_reachable_pose() -> None:
    """A 3-D box moving down along v = (1, 0, -1) (edges along x and z at 45° to v).  For the
    bounding plane Γ_g of an exterior edge g not orthogonal to v, the admissible direction
    that leans furthest across Γ_g is w* = cos ε' v̂ + sin ε' n̂_⊥ (n̂_⊥ the part of Γ_g's
    outward normal orthogonal to v, ε' slightly below ε); moving from the edge's start
    point along w* to the floor gives a pose outside the paper's F_0 but inside the sound F_0."""
    eps = 0.3
    err = VelocityError(half_angle=str(eps))
    v = np.array([1.0, 0.0, -1.0])
    vh = v / np.linalg.norm(v)
    center, half = np.array([0.0, 0.0, 4.0]), np.array([0.5, 0.5, 0.5])
    paper = forward_proj(initial_paper_region(BOX3, list(half), list(center)), list(v),
                         ([0, 0, 1], 0), [4.0, 0.0, 0.0], err)
    F_paper = forward_polytope(paper)
    R0 = initial_region(BOX3, list(half), list(center))
    sound = sound_step(R0, list(v), ([0, 0, 1], 0), err)
    corners = [center + half * np.array(s) for s in itertools.product((-1, 1), repeat=3)]
    found = []
    for g, (N, D) in zip(paper.exterior_facets, paper.forward, strict=False):
        N = np.array(N, dtype=float)
        nperp = N - (N @ vh) * vh
        if np.linalg.norm(nperp) < 1e-12:
            continue
        nperp /= np.linalg.norm(nperp)
        e = 0.98 * eps
        w = math.cos(e) * vh + math.sin(e) * nperp
        assert math.acos(w @ vh) <= eps                  # admissible by construction
        x = max(corners, key=lambda c: N @ c)            # start in R_0 nearest Γ_g's outside
        s = (0.0 - x[2]) / w[2]                          # until the floor z = 0
        y = x + s * w
        edge_dir = next(j for j in range(3) if g[j] == 0)
        if abs(vh[edge_dir]) > 0.1 and N @ y > float(D) + 1e-6:
            found.append((g, y, N @ y - float(D)))
    assert found, "expected a reachable pose outside the paper's F_0"
    for _, y, gap in found:
        assert not F_paper.contains(list(y), tol=1e-9)
        assert contains_point(sound.F, list(y))
        assert gap > 1e-3


def test_paper_and_sound_agree_when_facets_are_orthogonal_to_v() -> None:
    """Fig. 6 setting (2 pose dims: every lifted edge is a line along T, orthogonal to v):
    the paper's F_0 and the sound F_0 coincide (away from their common boundary)."""
    space = Space((Variable("x", kind="pose"), Variable("y", kind="pose"),
                   Variable("T", "-1/10", "1/10", kind="tolerance")))
    err = VelocityError(half_angle="0.1")
    S = ([0, 1, -1], 0)
    paper = forward_proj(initial_paper_region(space, [1, "1/2"], [0, 3]), [1, -2], S,
                         ["3/2", 0], err)
    Fp = forward_polytope(paper)
    sound = sound_step(initial_region(space, [1, "1/2"], [0, 3]), [1, -2], S, err)
    rng = np.random.default_rng(3)
    agree = 0
    for _ in range(150):
        p = [rng.uniform(-2, 5), rng.uniform(-0.3, 4), rng.uniform(-0.1, 0.1)]
        inner, outer = Fp.contains(p, tol=-1e-6), Fp.contains(p, tol=1e-6)
        if inner != outer:
            continue
        assert contains_point(sound.F, p) == inner
        agree += 1
    assert agree > 120


def test_float_and_exact_verdicts_agree() -> None:
    for eps in ("0.2", "0.35", "0.45", "0.7"):
        verdicts = []
        for mode in (Mode.FLOAT, Mode.EXACT):
            R0, floor, wall, _ = threshold_setup(mode)
            st = sound_step(R0, [0, -1], floor, VelocityError(half_angle=eps))
            verdicts.append(verify_step(st, [wall])[0].verdict)
        assert verdicts[0] is verdicts[1]


def test_tangent_basis_is_pose_only_and_orthogonal_to_the_contacts() -> None:
    space = Space.pose(planar=True).extend([Variable("tau", -1, 1, kind="tolerance")])
    B = tangent_basis(space, [[0, 1, "0.3", -1]], Mode.EXACT)
    assert B.shape == (2, 4)
    for b in B:
        assert b[3] == 0 and b[1] + Fr(3, 10) * b[2] == 0


@pytest.mark.parametrize("eps", [0.3, 0.5])
def test_monte_carlo_first_contacts_10000(eps: float) -> None:
    """10,000 straight-line trajectories in the threshold example (start uniform in R_0,
    direction uniform in the ε-cone): every first contact is the target (floor), or one that
    verification listed as possible."""
    R0, floor, wall, _ = threshold_setup(Mode.FLOAT)
    st = sound_step(R0, [0, -1], floor, VelocityError(half_angle=eps))
    possible = {c.label for c in verify_step(st, {"wall": wall})
                if c.verdict is ContactVerdict.POSSIBLE}
    rng = np.random.default_rng(11)
    n = 10_000
    x = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(2.5, 3.5, n)])
    th = rng.uniform(-eps, eps, n)
    w = np.column_stack([np.sin(th), -np.cos(th)])
    s_floor = x[:, 1] / np.cos(th)                       # z reaches 0
    with np.errstate(divide="ignore"):
        s_wall = np.where(w[:, 0] > 0, (2.0 - x[:, 0]) / w[:, 0], np.inf)
    z_wall = x[:, 1] + s_wall * w[:, 1]
    hits_wall = (s_wall < s_floor) & (z_wall >= 0) & (z_wall <= 10)
    first = {"wall"} if hits_wall.any() else set()
    assert first <= possible
    assert (eps == 0.5) == bool(hits_wall.any())         # the sample does reach it at 0.5


def xz_pnt_setup(mode: Mode) -> tuple[HPolytope, dict[str, HPolytope]]:
    R0 = initial_region(XZ, ["1/10", "1/10"], [0, 3], mode=mode)
    floor = HPolytope.from_rows(XZ, eq=[({"z": 1}, 0)], ub=[({"x": 1}, 5), ({"x": -1}, 5)],
                                mode=mode, labels_ub=["floor x <= 5", "floor x >= -5"])
    # gap convention (docs/contacts.md): row · X >= rhs is the separated side, so the wall at
    # x = 2, approached from x < 2, is the row -x = -2
    wall = HPolytope.from_rows(XZ, eq=[({"x": -1}, -2)], ub=[({"z": -1}, 0), ({"z": 1}, 10)],
                               mode=mode, labels_ub=["wall z >= 0", "wall z <= 10"])
    return R0, {"floor": floor, "wall": wall}


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_a_start_on_the_penetrating_side_is_not_clear(mode: Mode) -> None:
    """The free side of a contact is fixed by its gap, not by the motion: R_0 around (3, 3)
    lies beyond the wall x = 2 (penetrating it, gap 2 − x < 0), and moving with (−1, −1)
    back toward x = 2 opens no gap — so the step neither starts clear nor approaches, although
    the motion does reach the plane from the side R_0 is on.  The same motion from (0, 3)
    toward (+1, −1) starts clear and approaches."""
    _, C = xz_pnt_setup(mode)
    err = VelocityError(half_angle="1/100")
    inside = initial_region(XZ, ["1/10", "1/10"], [3, 3], mode=mode)
    st = sound_step(inside, [-1, -1], C["wall"], err)
    assert not st.all_generators_approach
    assert not starts_before_contact(inside, st)
    outside = initial_region(XZ, ["1/10", "1/10"], [0, 3], mode=mode)
    st = sound_step(outside, [1, -1], C["wall"], err)
    assert st.all_generators_approach and starts_before_contact(outside, st)


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_verify_pnt_wall_then_floor(mode: Mode) -> None:
    """PNT by rays: from (0, 3) along (1, −1) to the wall, then down the wall to the floor.
    R_0 = [−1/10, 1/10] x [29/10, 31/10].  The steepest trajectory leaves (−1/10, 29/10) at
    π/4 + ε below the horizontal and meets x = 2 at z = 29/10 − (21/10) tan(π/4 + ε): the floor
    is reachable first iff ε > ε* = atan(29/21) − π/4 ≈ 0.1589 (both methods, 2-D)."""
    from fmkernel.forward_proj import forward_proj_pnt, initial_paper_region, verify_forward
    from fmkernel.pnt import pnt_from_rays

    eps_star = math.atan(29 / 21) - math.pi / 4
    R0, C = xz_pnt_setup(mode)
    pnt = pnt_from_rays(XZ, C, [0, 3], [[1, -1], [0, -1]], mode=mode)
    assert pnt.new_contacts == ("wall", "floor")
    for eps, ok in ((eps_star - 1e-3, True), (eps_star + 1e-3, False)):
        err = VelocityError(half_angle=eps)
        rep = verify_pnt(R0, pnt, C, err)
        assert rep[0].ok is ok and rep[0].start_clear
        # above ε* some landings on the wall lie below the floor: R_1 crosses it
        assert rep[1].ok is ok and rep[1].start_clear is ok
        floor_chk = rep[0].contacts[0]
        assert floor_chk.label == "floor"
        assert (floor_chk.verdict is ContactVerdict.EXCLUDED) is ok
        assert all(e.ok for e in rep[0].extent) is ok          # wall z >= 0 fails with it
        assert rep[1].contacts == ()                            # nothing left to avoid
        paper = forward_proj_pnt(initial_paper_region(XZ, ["1/10", "1/10"], [0, 3], mode=mode),
                                 pnt, C, err)
        assert verify_forward(paper[0], {"floor": C["floor"]})["floor"].feasible is (not ok)


def test_sound_method_needs_a_bound_for_a_callable_error() -> None:
    R0, floor, wall, _ = threshold_setup(Mode.FLOAT)
    with pytest.raises(InputError, match="max_half_angle"):
        sound_step(R0, [0, -1], floor, VelocityError(func=lambda u: 0.3))
    st = sound_step(R0, [0, -1], floor, VelocityError(func=lambda u: 0.3, max_half_angle="0.3"))
    assert verify_step(st, [wall])[0].verdict is ContactVerdict.EXCLUDED


def test_outward_rational_bounds_against_high_precision() -> None:
    import mpmath

    from fmkernel.uncertainty import sqrt_upper, tan_upper, trig_outward

    with mpmath.workdps(60):
        for a in ("0.001", "0.1", "1/3", "0.7", "1.5"):
            q = Fr(a)
            x = mpmath.mpf(q.numerator) / q.denominator
            t = tan_upper(a)
            s, c = trig_outward(a)
            assert mpmath.mpf(t.numerator) / t.denominator >= mpmath.tan(x)
            assert mpmath.mpf(t.numerator) / t.denominator - mpmath.tan(x) < 1e-15
            assert mpmath.mpf(s.numerator) / s.denominator >= mpmath.sin(x)
            assert mpmath.mpf(c.numerator) / c.denominator <= mpmath.cos(x)
    for q in (Fr(2), Fr(1, 3), Fr(10**12 + 1, 7)):
        r = sqrt_upper(q)
        assert r * r >= q and (r - r / 2**50) ** 2 < q


SIX = Space.pose().extend([Variable("tau", "-1/100", "1/100", kind="tolerance")])
S1_6 = ([Fr(1, 10), Fr(1, 20), 1, Fr(1, 30), Fr(-1, 40), Fr(1, 50), -1], 0)
S2_6 = ([1, Fr(1, 9), Fr(1, 5), Fr(-1, 8), Fr(1, 6), Fr(1, 7), Fr(1, 2)], 3)
V0_6 = [Fr(1, 7), Fr(-1, 5), -1, Fr(1, 11), Fr(1, 13), Fr(-1, 17)]
V1_6 = [1, Fr(1, 3), 0, Fr(1, 5), Fr(1, 7), Fr(1, 9)]


def test_six_dof_chain_monte_carlo() -> None:
    """6 dofs + 1 tolerance, free space → S1 → S1 ∩ S2; sampled trajectories (start in R_0,
    direction in the ε-cone, then in the tangent ε-cone of S1) end inside R_2."""
    from fmkernel.uncertainty import tangent_velocity

    eps = 0.05
    R0 = initial_region(SIX, ["1/200"] * 6, [0, 0, 2, 0, 0, 0])
    v1 = tangent_velocity(SIX, V1_6, [S1_6[0]])
    steps = sound_chain(R0, [V0_6, v1], [S1_6, S2_6], VelocityError(half_angle=eps))
    N1 = np.array([float(q) for q in S1_6[0]])
    N2 = np.array([float(q) for q in S2_6[0]])
    v0 = np.array([float(q) for q in V0_6])
    lat0 = null_space(v0.reshape(1, 6))
    v1f = np.array(v1[:6], dtype=float)
    lat1 = null_space(np.vstack([N1[:6], v1f]))
    assert lat1.shape[1] == 4 and abs(N1[:6] @ v1f) < 1e-12
    rng = np.random.default_rng(5)
    for _ in range(40):
        x = np.append(rng.uniform(-0.005, 0.005, 6) + np.array([0.0, 0, 2, 0, 0, 0]),
                      rng.uniform(-0.01, 0.01))
        w = np.append(random_cone_direction(rng, v0, lat0, eps), 0.0)
        y = x + (0.0 - N1 @ x) / (N1 @ w) * w
        w1 = np.append(random_cone_direction(rng, v1f, lat1, eps), 0.0)
        assert abs(N1 @ w1) < 1e-12
        z = y + (3.0 - N2 @ y) / (N2 @ w1) * w1
        assert contains_point(steps[1].R_next, z)
    d = null_space(np.vstack([N1[:6], N2[:6]]))[:, 0]          # along both surfaces
    off = z + 2.0 * np.append(d, 0.0)                            # far beyond the spread
    assert abs(N1 @ off) < 1e-9 and abs(N2 @ off - 3.0) < 1e-9
    assert not contains_point(steps[1].R_next, off)


def test_six_dof_exact_witness_replays_exactly() -> None:
    from fmkernel.uncertainty import tangent_velocity

    R0 = initial_region(SIX, ["1/20"] * 6, [0, 0, 2, 0, 0, 0], mode=Mode.EXACT)
    v1 = tangent_velocity(SIX, V1_6, [S1_6[0]], Mode.EXACT)
    err = VelocityError(half_angle="0.01")
    steps = sound_chain(R0, [V0_6, v1], [S1_6, S2_6], err)
    bad = HPolytope.from_rows(SIX, eq=[({"dx": 1}, "2.9")], mode=Mode.EXACT)
    far = HPolytope.from_rows(SIX, eq=[({"dx": 1}, 5)], mode=Mode.EXACT)
    chk = {c.label: c for c in verify_step(steps[1], {"bad": bad, "far": far}, error=err)}
    assert chk["far"].verdict is ContactVerdict.EXCLUDED
    w = chk["bad"].witness
    assert chk["bad"].verdict is ContactVerdict.POSSIBLE and w is not None
    N1 = [Fr(q) for q in S1_6[0]]
    N2 = [Fr(q) for q in S2_6[0]]
    assert all(h - s == d for h, s, d in zip(w.hit, w.start, w.velocity, strict=True))
    assert sum(a * b for a, b in zip(N1, w.velocity, strict=True)) == 0     # tangent to S1
    assert w.velocity[6] == 0 and w.hit[0] == Fr(29, 10)
    assert w.start[6] == w.hit[6] == w.tolerances["tau"]
    assert sum(a * b for a, b in zip(N1, w.start, strict=True)) == 0        # start on S1
    assert contains_point(steps[0].R_next, list(w.start))                  # start in R_1
    assert sum(a * b for a, b in zip(N2, w.hit, strict=True)) <= 3          # before S2


def test_paper_misses_reports_witnesses_with_the_predicted_excess() -> None:
    """`paper_misses` on the 45° box: every witness is checked independently (start in R_0,
    unit velocity at angle exactly ε from v, hit on the floor, outside the paper's F_0, inside
    the sound F_0), edges orthogonal to v (along y) give none, and the excess per unit distance
    matches the geometry: for an edge at angle β to v, Γ_g's unit normal n makes
    cos∠(n, v) = −sin β sin ε / sqrt(sin²β + cos²β sin²ε), and the best cone direction leans
    cos(∠(n, v) − ε) across it."""
    from fmkernel.forward_proj import paper_misses

    eps = 0.3
    err = VelocityError(half_angle="0.3")
    center, half = [0, 0, 4], [0.5, 0.5, 0.5]
    paper = forward_proj(initial_paper_region(BOX3, half, center), [1, 0, -1],
                         ([0, 0, 1], 0), [4, 0, 0], err)
    sound = sound_step(initial_region(BOX3, half, center), [1, 0, -1], ([0, 0, 1], 0), err)
    misses = paper_misses(paper, err)
    assert {m.facet for m in misses} == {(-1, -1, 0), (-1, 1, 0), (0, -1, 1), (0, 1, 1)}
    Fp = forward_polytope(paper)
    vh = np.array([1.0, 0, -1]) / math.sqrt(2)
    cos_b = 1 / math.sqrt(2)                         # edges along z and along x: 45° to v
    sin_b = math.sqrt(1 - cos_b ** 2)
    cos_n = -sin_b * math.sin(eps) / math.sqrt(sin_b ** 2 + cos_b ** 2 * math.sin(eps) ** 2)
    th = math.acos(cos_n)
    for m in misses:
        assert np.all(np.abs(m.start - np.array(center)) <= 0.5 + 1e-12)
        assert np.linalg.norm(m.velocity) == pytest.approx(1.0)
        assert math.acos(m.velocity @ vh) == pytest.approx(eps, abs=1e-9)
        assert m.hit[2] == pytest.approx(0.0, abs=1e-12)
        assert not Fp.contains(list(m.hit), tol=1e-9)
        assert contains_point(sound.F, list(m.hit))
        dist = float(np.linalg.norm(m.hit - m.start))
        assert m.excess == pytest.approx(dist * math.cos(th - eps), rel=1e-9)
    # fig. 6 (every lifted edge is orthogonal to v): no misses
    space = Space((Variable("x", kind="pose"), Variable("y", kind="pose"),
                   Variable("T", "-1/10", "1/10", kind="tolerance")))
    e6 = VelocityError(half_angle="0.1")
    st6 = forward_proj(initial_paper_region(space, [1, "1/2"], [0, 3]), [1, -2],
                       ([0, 1, -1], 0), ["3/2", 0], e6)
    assert paper_misses(st6, e6) == ()


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_start_region_must_lie_before_the_new_contact(mode: Mode) -> None:
    floor = ([0, 1], 0)
    err = VelocityError(half_angle="0.1")
    clear = initial_region(XZ, [A, A], [0, "1/2"], mode=mode)          # z ∈ [0, 1]: touches
    cross = initial_region(XZ, [A, A], [0, "2/5"], mode=mode)          # z ∈ [-1/10, 9/10]
    assert starts_before_contact(clear, sound_step(clear, [0, -1], floor, err))
    assert not starts_before_contact(cross, sound_step(cross, [0, -1], floor, err))


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_exact_threshold_by_linear_fractional_program(mode: Mode) -> None:
    """One lateral dimension: tan² ε* exactly.  Square over the floor with the wall:
    tan ε* = 3/7 (see above).  Wall-then-floor step: tan(π/4 + ε*) = 29/21, so
    (1 + t)/(1 − t) = 29/21 and t = tan ε* = 4/25."""
    from fmkernel.sound_proj import critical_tan_squared

    R0, floor, wall, _ = threshold_setup(mode)
    t2 = critical_tan_squared(R0, [0, -1], floor, wall)
    R1, C = xz_pnt_setup(mode)
    s2 = critical_tan_squared(R1, [1, -1], C["wall"], C["floor"])
    never = HPolytope.from_rows(XZ, eq=[({"z": 1}, 20)], mode=mode)
    assert critical_tan_squared(R1, [1, -1], C["wall"], never) is None
    if mode is Mode.EXACT:
        assert t2 == Fr(9, 49) and s2 == Fr(16, 625)
    else:
        assert t2 == pytest.approx(9 / 49, abs=1e-12) and s2 == pytest.approx(16 / 625, abs=1e-12)
    with pytest.raises(InputError, match="lateral space has dimension 2"):
        critical_tan_squared(initial_region(BOX3, [1, 1, 1], [0, 0, 4], mode=mode), [0, 0, -1],
                             ([0, 0, 1], 0), HPolytope.from_rows(BOX3, eq=[({"x": 1}, 5)],
                                                                 mode=mode))


@pytest.mark.parametrize("eps", [0.02, 0.1])
def test_monte_carlo_10000_planar_with_tolerance(eps: float) -> None:
    """Planar mode + one tolerance variable, target floor, two side walls.  10,000 sampled
    trajectories (start and τ uniform in R_0, direction uniform in the ε-cone) on the
    linearized model: every first contact is the floor or a contact verification listed as
    possible; at ε = 0.1 the right wall is actually hit (the check is not vacuous)."""
    space = Space.pose(planar=True).extend([Variable("tau", "-1/50", "1/50", kind="tolerance")])
    R0 = initial_region(space, ["1/20", "1/20", "1/50"], [0, 1, 0])
    rows = {   # (N, D, extent on dz)
        "floor": ([0.0, 1.0, 0.5, -1.0], 0.0, None),
        "right": ([1.0, 0.0, -0.3, 1.0], 0.2, (-0.1, 2.0)),
        "left": ([-1.0, 0.0, -0.3, 0.0], 0.25, (-0.1, 2.0)),
    }
    polys = {lab: HPolytope.from_rows(space, eq=[(dict(zip(space.names, N, strict=True)), D)],
                                      ub=[({"dz": -1}, -ext[0]), ({"dz": 1}, ext[1])])
             for lab, (N, D, ext) in rows.items() if ext is not None}
    v = np.array([0.05, -1.0, 0.0])
    st = sound_step(R0, list(v), (rows["floor"][0], 0.0), VelocityError(half_angle=eps))
    possible = {c.label for c in verify_step(st, polys)
                if c.verdict is ContactVerdict.POSSIBLE}
    rng = np.random.default_rng(2026)
    n = 10_000
    x = np.column_stack([rng.uniform(-0.05, 0.05, n), rng.uniform(0.95, 1.05, n),
                         rng.uniform(-0.02, 0.02, n), rng.uniform(-0.02, 0.02, n)])
    lat = null_space(v.reshape(1, 3))
    g = rng.normal(size=(n, 2))
    u = (g / np.linalg.norm(g, axis=1, keepdims=True)) @ lat.T
    th = eps * np.sqrt(rng.uniform(0, 1, n))
    w = np.cos(th)[:, None] * (v / np.linalg.norm(v)) + np.sin(th)[:, None] * u
    W = np.column_stack([w, np.zeros(n)])
    s_first = np.full(n, np.inf)
    first = np.array(["none"] * n, dtype=object)
    for lab, (N, D, ext) in rows.items():
        Nv = np.array(N)
        nw = W @ Nv
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (D - x @ Nv) / nw
        hit = x + s[:, None] * W
        ok = (np.abs(nw) > 1e-15) & (s >= 0)
        if ext is not None:
            ok &= (hit[:, 1] >= ext[0]) & (hit[:, 1] <= ext[1])
        better = ok & (s < s_first)
        s_first[better] = s[better]
        first[better] = lab
    assert set(first) <= {"floor"} | possible, (set(first), possible)
    assert (first == "floor").sum() > n // 2
    if eps == 0.1:
        assert "right" in set(first) and "right" in possible
    else:
        assert possible == set()
