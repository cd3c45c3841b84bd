"""Verification stage (fmkernel.verify): plan → PNT → sound / paper projection → verdicts.

Every expected value is derived by hand from the geometry of the planar rim example
(examples/planar_peg_rim_verify.toml), written out below, or replayed on the linearized model.

Geometry (planar, x–z, reference point = middle of the peg's bottom edge, at (0.5, 0) at the
critical point "rim"):

* P1 = peg.V2 ~ slot.E6: the peg's bottom-right corner (r = (1, 0)) on the rim top, C-surface
  ``dz + dθ = 0``; its extent on the rim edge (which ends at the right wall, moved by the
  clearance 0.01 and by τ_w) is ``dx >= −0.49 − τ_w`` and ``dx <= 1.5``.
* P2 = peg.E1 ~ slot.V5: the slot's mouth corner (r = (0.5, 0)) on the peg's bottom edge,
  C-surface ``dz + dθ/2 = 0``.

The PNT starts in {P2} at dX_0 = (−0.45, −0.05, 0.1) and rotates about the corner with
v = (0, 0.05, −0.1) until dθ = 0 (P1).  R_0: |dx + 0.45| <= 0.005, |dz + 0.05| <= 0.01,
|dθ − 0.1| <= 0.01, |τ_w| <= 0.005, on the P2 surface.  In {P2} the tangent space is spanned by
v and b = (1, 0, 0) (the lateral direction).  A trajectory from dθ_s travels λ = dθ_s / 0.1 in
units of v, so its dx drifts by at most λ |v| tan ε = dθ_s sqrt(1.25) tan ε.  Worst case: dx_s =
−0.455, dθ_s = 0.11, τ_w = −0.005 (rim end at −0.485): the landing stays on the rim iff
0.03 >= 0.11 sqrt(1.25) tan ε, i.e. tan² ε* = 0.03² / (1.25 · 0.11²) = 36/605.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction as F
from pathlib import Path

import numpy as np
import pytest

from fmkernel.designer import velocity_threshold, velocity_threshold_exact
from fmkernel.errors import InputError
from fmkernel.numbers import Mode
from fmkernel.plan import load_plan, loads_plan
from fmkernel.sound_proj import ContactVerdict, contains_point
from fmkernel.verify import Method, resolve_contact, verify_plan

ROOT = Path(__file__).resolve().parent.parent
EX = ROOT / "examples"
TAN2_STAR = F(36, 605)
EXTENT_ROW = "peg.V2 on slot.E6 before its end p1"


def with_eps(plan, rad):
    u = dataclasses.replace(plan.uncertainty, velocity_half_angle=F(rad))
    return dataclasses.replace(plan, uncertainty=u)


@pytest.fixture(scope="module")
def rim_plan():
    return load_plan(EX / "planar_peg_rim_verify.toml")


def test_pnt_targets_from_virtual_constraints(rim_plan) -> None:
    rep = verify_plan(rim_plan, mode=Mode.EXACT)
    cp = rep.critical_points[0]
    assert cp.pnt.states == (("P2",), ("P2", "P1"))
    # by hand: in {P2} dx = -0.45, dθ = 0.1 and dz = -dθ/2; in {P2, P1} dθ = dz = 0
    assert list(cp.pnt.targets[0]) == [F(-45, 100), F(-5, 100), F(1, 10)]
    assert list(cp.pnt.targets[1]) == [F(-45, 100), 0, 0]


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_small_eps_verifies_large_eps_fails(rim_plan, mode) -> None:
    eps_star = math.atan(math.sqrt(36 / 605))
    ok = verify_plan(with_eps(rim_plan, F(eps_star * 0.9)), mode=mode)
    assert ok.ok
    bad = verify_plan(with_eps(rim_plan, F(eps_star * 1.1)), mode=mode)
    assert not bad.ok
    step = bad.critical_points[0].sound[0]
    failing = [e for e in step.extent if not e.ok]
    assert [e.label for e in failing] == [EXTENT_ROW]
    # replay the landing witness on the linearized model: on both C-surfaces, off the rim
    dx, dz, dth, tau = (float(q) for q in failing[0].witness)
    assert abs(dz + dth) < 1e-9 and abs(dz + dth / 2) < 1e-9
    assert dx < -0.49 - tau - 1e-9


def test_threshold_angle_matches_hand_value(rim_plan) -> None:
    eps_hand = math.atan(math.sqrt(36 / 605))
    rep = verify_plan(with_eps(rim_plan, F(1, 10)), mode=Mode.EXACT)
    cp = rep.critical_points[0]
    # exact: tan² ε* as a rational, from the kernel's one-LP linear-fractional program
    assert velocity_threshold_exact(cp, f"extent {EXTENT_ROW}") == TAN2_STAR
    # bisection of exact LPs: a passes, b fails, both within 1e-9 of the hand angle
    a, b = velocity_threshold(cp, 0, lo="0.2", hi="0.3", tol="1e-11")
    assert a < b and b - a <= F(1, 10**11)
    assert abs(float(a) - eps_hand) < 1e-9 and abs(float(b) - eps_hand) < 1e-9
    # float mode agrees away from the boundary
    repf = verify_plan(with_eps(rim_plan, F(1, 10)), mode=Mode.FLOAT)
    t2 = velocity_threshold_exact(repf.critical_points[0], f"extent {EXTENT_ROW}")
    assert abs(t2 - 36 / 605) < 1e-12


def test_chained_pnts_and_both_methods() -> None:
    plan = load_plan(EX / "planar_peg_rim_chain.toml")
    rep = verify_plan(plan, method=Method.BOTH)
    assert rep.ok
    first, second = rep.critical_points
    assert first.pnt.states[-1] == second.pnt.states[0] == ("P2",)
    # the free-space step: both methods exclude P1 (and so agree)
    s, p = first.sound[0], first.paper[0]
    assert [c.verdict for c in s.contacts] == [ContactVerdict.EXCLUDED]
    assert p.possible == {"P1": False}
    # the paper's F_0 leaves out reachable poses here (3 pose dofs: facets not orthogonal to
    # v); each one it misses is kept by the sound F_0
    assert p.misses
    from fmkernel.forward_proj import forward_polytope
    paperF = forward_polytope(p.step)
    for m in p.misses:
        assert contains_point(s.step.F, list(m.hit))
        assert not paperF.contains(list(m.hit), tol=1e-12)
        # reachable: the velocity is at angle <= ε to v (computed here) from a start in R_0
        v = np.array([-0.05, -0.1, 0.0])
        ang = math.acos(float(m.velocity[:3] @ v) / (np.linalg.norm(m.velocity[:3])
                                                     * np.linalg.norm(v)))
        assert ang <= math.radians(5) + 1e-9
        off = np.abs(m.start[:3] - [-0.40, 0.05, 0.1])
        assert np.all(off <= np.array([0.005, 0.01, 0.01]) + 1e-12)
    # the second PNT starts in contact: the paper's R_0 does not apply, and says so
    assert second.paper is None and "free space" in second.paper_error


def test_chain_must_start_in_the_last_state(tmp_path) -> None:
    text = (EX / "planar_peg_rim_chain.toml").read_text()
    # the first PNT now ends in {P1}; the second still starts in {P2}
    text = text.replace('states = [[], ["peg.E1 ~ slot.V5"]]', 'states = [[], ["P1"]]')
    with pytest.raises(InputError) as exc:
        verify_plan(loads_plan(text, source="c.toml"))
    assert exc.value.field == "pnt[1].states[0]" and "chain" in exc.value.message


def test_wrench_constraints_of_traversed_states() -> None:
    rep = verify_plan(load_plan(EX / "planar_peg_rim_chain.toml"))
    w = rep.critical_points[0].wrench
    assert w[0].state == () and w[0].constraints is None
    # {P2} while sliding: the slot corner (1, 0) on the peg's bottom edge, normal +z on the
    # peg, the peg sliding left (v_x < 0 at the contact), μ = 1/4.  By hand (eq. (5), planar,
    # moments about the reference point (0.5, 0)): A = −n + μ v = (−1/4, −1), r = (1/2, 0),
    # B = r_x A_z − r_z A_x = −1/2; the jamming hyperplane H contains S = span{[A; B]}; the
    # maintenance halfspace keeps f > 0.  Check that [A; B] lies on H.
    cons = w[1].constraints
    assert cons is not None
    A_B = np.array([-0.25, -1.0, -0.5])
    assert abs(float(np.dot(np.asarray(cons.jamming.normal, float), A_B))) < 1e-9
    # the rotation about the corner is a pivot: no sliding analysis
    piv = rep.critical_points[1].wrench[0]
    assert piv.constraints is None and "pivot" in piv.reason


def test_resolve_contact_forms(rim_plan) -> None:
    from fmkernel.plan import contacts_at

    cs = contacts_at(rim_plan, "rim")
    assert resolve_contact("P1", cs).id == "P1"
    assert resolve_contact("slot.E6 ~ peg.V2", cs).id == "P1"
    with pytest.raises(InputError, match="no contact between"):
        resolve_contact("peg.V0 ~ slot.E6", cs)
    with pytest.raises(InputError, match="no contact 'Q9'"):
        resolve_contact("Q9", cs)


# ---------------------------------------------------------------------------------------------
# Monte-Carlo on the linearized model
# ---------------------------------------------------------------------------------------------
def _simulate(rng, n, eps, h, c0, v, tau_bound, contacts, state):
    """Straight trajectories on the linearized model: start uniform in R_0 (on the state's
    C-surfaces), velocity uniform in the ε-cone of the tangent space, τ uniform.  Returns the
    first contact made by each trajectory and its landing point."""
    rows = {c.id: (np.asarray(c.row, float), float(c.rhs)) for c in contacts}
    N_act = [rows[c][0][:3] for c in state]
    # tangent space and its lateral directions (pose only)
    vt = np.linalg.svd(np.array(N_act))[2] if N_act else np.eye(3)
    T = vt[len(N_act):] if N_act else np.eye(3)
    vv = T.T @ (T @ v)
    lat = [t - (t @ vv) / (vv @ vv) * vv for t in T]
    lat = [q / np.linalg.norm(q) for q in lat if np.linalg.norm(q) > 1e-12]
    out = []
    for _ in range(n):
        tau = rng.uniform(-tau_bound, tau_bound)
        while True:                       # start in the box, projected onto the state
            x = c0 + rng.uniform(-1, 1, 3) * h
            if N_act:
                A = np.array(N_act)
                b = np.array([rows[c][1] - rows[c][0][3] * tau for c in state])
                x = x - A.T @ np.linalg.solve(A @ A.T, A @ x - b)
            if np.all(np.abs(x - c0) <= h + 1e-12):
                break
        d = rng.normal(size=len(lat))
        d = d / np.linalg.norm(d) if len(lat) > 1 else np.sign(d)
        w = vv + math.tan(eps) * rng.uniform(0, 1) ** (1 / len(lat)) * np.linalg.norm(vv) * (
            sum(di * li for di, li in zip(d, lat, strict=True)))
        best, lab = math.inf, None
        for cid, (N, D) in rows.items():
            if cid in state:
                continue
            gap0 = N[:3] @ x + N[3] * tau - D
            rate = N[:3] @ w
            if gap0 >= -1e-12 and rate < 0:
                t = -gap0 / rate
                if t < best:
                    best, lab = t, cid
        out.append((lab, np.array([*(x + best * w), tau]) if lab else None))
    return out


@pytest.mark.parametrize("eps", [0.1, 0.4])
def test_monte_carlo_first_contacts(rim_plan, eps) -> None:
    """10,000 trajectories of the rim example: every first contact is the target P1 (nothing
    else exists in this lattice), and a landing off the rim happens only where verification
    listed the extent row as violated; at ε = 0.1 it is never violated."""
    from fmkernel.plan import contacts_at

    cs = contacts_at(rim_plan, "rim")
    rep = verify_plan(with_eps(rim_plan, F(eps)))
    listed = {e.label for e in rep.critical_points[0].sound[0].extent if not e.ok}
    rng = np.random.default_rng(5)
    sims = _simulate(rng, 10_000, eps, np.array([0.005, 0.01, 0.01]),
                     np.array([-0.45, -0.05, 0.1]), np.array([0, 0.05, -0.1]), 0.005, cs,
                     ("P2",))
    off = 0
    for lab, y in sims:
        assert lab == "P1"
        if y[0] < -0.49 - y[3] - 1e-12:
            off += 1
    if eps == 0.1:
        assert off == 0 and not listed
    else:
        assert off > 0 and listed == {EXTENT_ROW}


def test_monte_carlo_free_space_descent() -> None:
    """10,000 free-space trajectories of the chain's first PNT at a large ε: each first contact
    is P2 (allowed) or P1, and P1 only when verification listed it as possible."""
    from fmkernel.plan import contacts_at

    plan = load_plan(EX / "planar_peg_rim_chain.toml")
    cs = contacts_at(plan, "rim")
    for eps in (0.05, 1.2):
        p = dataclasses.replace(plan, pnt=plan.pnt[:1])
        rep = verify_plan(with_eps(p, F(eps)))
        possible = {c.label for c in rep.critical_points[0].sound[0].contacts
                    if c.verdict is ContactVerdict.POSSIBLE}
        sims = _simulate(np.random.default_rng(7), 10_000 if eps > 1 else 2_000, eps,
                         np.array([0.005, 0.01, 0.01]), np.array([-0.40, 0.05, 0.1]),
                         np.array([-0.05, -0.1, 0.0]), 0.005, cs, ())
        firsts = {lab for lab, _ in sims}
        if None in firsts:            # a velocity that never reaches a contact: reported too
            assert not rep.critical_points[0].sound[0].step.all_generators_approach
            firsts.discard(None)
        assert firsts <= {"P2"} | possible
        if eps > 1:
            assert "P1" in firsts and "P1" in possible
        else:
            assert firsts == {"P2"} and not possible


# ---------------------------------------------------------------------------------------------
# 3-D: box peg descending onto the rim of the square hole (examples/box_peg_rim_verify.toml)
# ---------------------------------------------------------------------------------------------
BOX = EX / "box_peg_rim_verify.toml"


def _widened(bound: str):
    text = BOX.read_text().replace("bound = 0.02", f"bound = {bound}")
    return loads_plan(text, source="wide.toml")


def test_box_peg_rim_verifies_with_the_nominal_hole_tolerance() -> None:
    rep = verify_plan(load_plan(BOX))
    assert rep.ok
    st = rep.critical_points[0].sound[0]
    assert {c.label: c.verdict for c in st.contacts} == {
        lab: ContactVerdict.EXCLUDED for lab in ("P1", "P3", "P4", "P5")}


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_box_peg_rim_wider_tolerance_makes_the_edge_contact_possible(mode) -> None:
    """With |τ| <= 0.05 the base edge peg.E4 can meet the rim edge block.E18 (P5) before the
    vertex peg.V4 reaches the rim (P2).  The witness is replayed on the linearized model: the
    rows are read from the contacts, the angle is computed here."""
    from fmkernel.plan import contacts_at

    plan = _widened("0.05")
    rep = verify_plan(plan, mode=mode)
    assert not rep.ok
    st = rep.critical_points[0].sound[0]
    possible = [c for c in st.contacts if c.verdict is ContactVerdict.POSSIBLE]
    assert [c.label for c in possible] == ["P5"]
    w = possible[0].witness
    cs = {c.id: c for c in contacts_at(plan, "rim", Mode.EXACT)}
    start = np.array([float(q) for q in w.start])
    vel = np.array([float(q) for q in w.velocity])
    hit = np.array([float(q) for q in w.hit])
    # the start lies in R_0: the pose box about dX_0 and the (widened) tolerance bounds
    x0 = np.array([0, -3.10, 0.155, 0.01, 0.001, 0])
    h = np.array([0.005, 0.005, 0.01, 0.002, 0.002, 0.0001])
    assert np.all(np.abs(start[:6] - x0) <= h + 1e-12)
    assert np.all(np.abs(start[6:]) <= 0.05 + 1e-12)
    assert np.allclose(start + vel, hit, atol=1e-12) and np.all(vel[6:] == 0)
    # on P5's C-surface, inside its extent; P2 not yet reached (gap >= 0)
    row = lambda c: np.array([float(q) for q in cs[c].row])      # noqa: E731
    assert abs(row("P5") @ hit - float(cs["P5"].rhs)) < 1e-9
    for a, b in zip(cs["P5"].extent_A, cs["P5"].extent_b, strict=True):
        assert np.array([float(q) for q in a]) @ hit <= float(b) + 1e-9
    assert row("P2") @ hit - float(cs["P2"].rhs) >= -1e-9
    # an admissible velocity: within ε = 0.5° of the command velocity (straight down)
    v = np.array([0, 0, -1.0, 0, 0, 0])
    ang = math.degrees(math.acos(float(vel[:6] @ v) / np.linalg.norm(vel[:6])))
    assert ang <= 0.5 + 1e-9 and w.in_velocity_cone
    # and the hole was indeed widened there (the rim edge longer than with τ_y >= -0.02)
    assert float(w.tolerances["tau_y"]) < -0.02


def _first_contacts_3d(plan, n, seed):
    """Straight trajectories on the linearized model of the 3-D rim example: start uniform in
    R_0, τ uniform within the plan's bounds, velocity uniform in the 0.5° cone about straight
    down.  The first contact is the first C-surface crossing that lies within its extent."""
    from fmkernel.plan import contacts_at

    cs = contacts_at(plan, "rim")
    rows = [(c.id, np.asarray(c.row, float), float(c.rhs), np.asarray(c.extent_A, float),
             np.asarray(c.extent_b, float)) for c in cs]
    bound = float(plan.tolerances[0].bound)
    rng = np.random.default_rng(seed)
    x0 = np.array([0, -3.10, 0.155, 0.01, 0.001, 0])
    h = np.array([0.005, 0.005, 0.01, 0.002, 0.002, 0.0001])
    v = np.array([0, 0, -1.0, 0, 0, 0])
    lat = np.eye(6)[[0, 1, 3, 4, 5]]
    tan_e = math.tan(math.radians(0.5))
    out = []
    for _ in range(n):
        x = np.concatenate([x0 + rng.uniform(-1, 1, 6) * h, rng.uniform(-bound, bound, 2)])
        d = rng.normal(size=5)
        d /= np.linalg.norm(d)
        w6 = v + tan_e * rng.uniform() ** (1 / 5) * (d @ lat)
        w = np.concatenate([w6, [0, 0]])
        events = []
        for cid, N, D, A, b in rows:
            gap0, rate = N @ x - D, N @ w
            if gap0 >= 0 and rate < 0:
                t = -gap0 / rate
                y = x + t * w
                if np.all(A @ y <= b + 1e-12):
                    events.append((t, cid))
        out.append(min(events)[1] if events else None)
    return out


@pytest.mark.parametrize("bound", ["0.02", "0.05"])
def test_monte_carlo_box_peg_rim(bound) -> None:
    """10,000 trajectories of the 3-D example: every first contact is the target P2 or one that
    verification listed as possible; with |τ| <= 0.05 the listed P5 is really hit."""
    plan = _widened(bound)
    rep = verify_plan(plan)
    listed = {c.label for c in rep.critical_points[0].sound[0].contacts
              if c.verdict is ContactVerdict.POSSIBLE}
    firsts = _first_contacts_3d(plan, 10_000, 11)
    seen = set(firsts)
    assert None not in seen
    assert seen <= {"P2"} | listed
    if bound == "0.02":
        assert not listed and seen == {"P2"}
    else:
        assert listed == {"P5"} and "P5" in seen


# ---------------------------------------------------------------------------------------------
# plan-file forms
# ---------------------------------------------------------------------------------------------
def test_ray_form_gives_the_same_pnt_and_verdict(rim_plan) -> None:
    text = (EX / "planar_peg_rim_verify.toml").read_text()
    head, _ = text.split("[[pnt]]", 1)
    ray = head + '''[[pnt]]
critical_point = "rim"
states = [["P2"]]
start = [-0.45, -0.05, 0.1]
velocities = [{dz = 0.05, dtheta = -0.1}]
'''
    plan = loads_plan(ray, source="ray.toml")
    rep = verify_plan(plan, mode=Mode.EXACT)
    cp = rep.critical_points[0]
    # ray shooting from dX_0 along v: P1 (dz + dθ = 0) at s = 1, by hand
    assert cp.pnt.states == (("P2",), ("P2", "P1"))
    assert list(cp.pnt.targets[1]) == [F(-45, 100), 0, 0]
    assert rep.ok
    assert velocity_threshold_exact(cp, f"extent {EXTENT_ROW}") == TAN2_STAR


def test_velocity_error_direction_table() -> None:
    text = (EX / "planar_peg_rim_verify.toml").read_text()
    table = ('velocity_error = [{direction = {dx = 1}, angle_deg = 5}, '
             '{direction = {dz = 1, dtheta = -2}, angle_deg = %s}]')
    plans = {a: loads_plan(text.replace("velocity_error_deg = 5", table % a), source="t.toml")
             for a in ("5", "30")}
    from fmkernel.plan import contacts_at
    from fmkernel.verify import velocity_error

    space = contacts_at(plans["30"], "rim")[0].space
    err = velocity_error(plans["30"], space)
    # ε_v(u) is the angle of the entry closest to ±u; the sound method uses the largest
    assert abs(err.epsilon(np.array([-1.0, 0, 0])) - math.radians(5)) < 1e-12
    assert abs(err.epsilon(np.array([0, 0.45, -0.9])) - math.radians(30)) < 1e-12
    assert abs(float(err.bound()) - math.radians(30)) < 1e-12
    assert verify_plan(plans["5"]).ok                 # same as the constant 5°
    assert not verify_plan(plans["30"]).ok            # the bound 30° > ε* = 13.7°


def test_new_sections_round_trip() -> None:
    from fmkernel.plan import dumps_plan

    for name in ("planar_peg_rim_verify.toml", "planar_peg_rim_chain.toml",
                 "box_peg_rim_verify.toml"):
        plan = load_plan(EX / name)
        again = loads_plan(dumps_plan(plan), source=plan.source)
        assert again.pnt == plan.pnt and again.uncertainty == plan.uncertainty
        assert again == plan


@pytest.mark.parametrize("snippet, field, words", [
    ('[[pnt]]\ncritical_point = "nope"\nstates = [[], ["P1"]]\nvirtual = [[], []]\n',
     "pnt[0].critical_point", "no critical point"),
    ('[[pnt]]\ncritical_point = "rim"\nstates = [[], ["P1"]]\n', "pnt[0]", "virtual"),
    ('[[pnt]]\ncritical_point = "rim"\nstart = [0, 0, 1]\nvelocities = [{dz = -1}]\n'
     'virtual = [[]]\n', "pnt[0]", "not both"),
    ('[[pnt]]\ncritical_point = "rim"\nstart = [0, 0, 1]\nvelocities = [{dq = -1}]\n',
     "pnt[0].velocities[0].dq", "unknown pose variable"),
])
def test_pnt_section_errors(snippet, field, words) -> None:
    text = (EX / "planar_peg_rim_verify.toml").read_text().split("# C_0 = {P2}")[0] + snippet
    with pytest.raises(InputError) as exc:
        loads_plan(text, source="bad.toml")
    assert exc.value.field == field and words in exc.value.message
    assert exc.value.source.startswith("bad.toml:")


def test_uncertainty_section_errors() -> None:
    base = (EX / "planar_peg_rim_verify.toml").read_text()
    cases = [("pose_error = {dx = 0.005, dz = 0.01, dtheta = 0.01}",
              "pose_error = {dx = -0.005}", "uncertainty.pose_error.dx"),
             ("velocity_error_deg = 5", "velocity_error_deg = 5\nvelocity_error_rad = 0.1",
              "uncertainty"),
             ("velocity_error_deg = 5", "velocity_error = [{direction = {dx = 0}, angle_deg = 1}]",
              "uncertainty.velocity_error[0].direction")]
    for old, new, field in cases:
        with pytest.raises(InputError) as exc:
            loads_plan(base.replace(old, new), source="u.toml")
        assert exc.value.field == field, (new, exc.value)


def test_legal_cells_met_by_possible_contacts() -> None:
    """LEGAL at the rim has one cell inside the neighbourhood box |dx|, |dz| <= 0.2 (rotations
    <= 0.2 / 1).  Near the critical pose the possible P1 hits lie in it; the chain example's
    hits (dx ≈ -0.4) lie outside the box, where the cell says nothing."""
    text = (EX / "planar_peg_rim_chain.toml").read_text()
    text = text[:text.rindex("[[pnt]]")].replace("velocity_error_deg = 5",
                                                 "velocity_error_deg = 60")
    far = loads_plan(text, source="far.toml")
    near = loads_plan(text.replace("d = -0.40}", "d = 0}").replace("d = -0.45}", "d = 0}")
                      .replace("d = 0.1}", "d = 0.02}"), source="near.toml")
    for plan, expect in ((far, False), (near, True)):
        rep = verify_plan(plan, legal=True)
        cp = rep.critical_points[0]
        assert cp.sound[0].contacts[0].verdict is ContactVerdict.POSSIBLE
        assert bool(cp.legal[(0, "P1")]) is expect


def test_velocity_error_as_a_python_function(rim_plan) -> None:
    """ε_v(u) as a callable (below and above ε* = 0.2393 of the hand derivation); the sound
    method uses the declared upper bound of the function."""
    from fmkernel.uncertainty import VelocityError

    small = VelocityError(func=lambda u: 0.1 if abs(u[0]) > 0.9 else 0.05, max_half_angle="0.1")
    assert verify_plan(rim_plan, error=small).ok
    big = VelocityError(func=lambda u: 0.4, max_half_angle="0.4")
    assert not verify_plan(rim_plan, error=big).ok
    with pytest.raises(InputError, match="upper bound"):
        verify_plan(rim_plan, error=VelocityError(func=lambda u: 0.1))


def test_box_peg_wrench_constraints_of_the_sliding_states() -> None:
    """The second PNT slides V4 along +x on the rim (twist (0.5, 0, −0.05, −0.01, 0, 0)).  By
    hand, at V4 (r = (5, −5, 0) from the reference point): velocity dx + δ × r = (0.5, 0, 0),
    normal on the peg n = +z, μ = 0.2, so A = −n + μ v̂ = (0.2, 0, −1) and
    B = r × A = (5, 5, 1) (eq. (5)); the jamming hyperplane contains [A; B]."""
    rep = verify_plan(load_plan(BOX))
    assert rep.ok
    one, two = rep.critical_points[1].wrench
    assert one.state == ("P2",) and two.state == ("P2", "P3")
    AB = np.array([0.2, 0, -1, 5, 5, 1])
    eta = np.asarray(one.constraints.jamming.normal, float)
    assert abs(eta @ AB) < 1e-9 * np.linalg.norm(eta) * np.linalg.norm(AB)
    assert len(one.constraints.maintenance) == 1 and len(two.constraints.maintenance) == 2


@pytest.mark.parametrize(("bound", "possible"), [("0.02", set()), ("0.05", {"P5"})])
def test_box_peg_rim_paper_and_sound_agree_on_the_axis_aligned_descent(bound, possible) -> None:
    """The free-space descent is along −dz from an axis-aligned pose box: every exterior edge
    fixes dz (the edges containing v are not exterior), so every Γ_g is orthogonal to v and the
    paper's construction is sound.  Both methods run (``--method both``) and give the same
    verdict for every undesired contact: none possible at 0.02, only P5 at 0.05 (the contact
    the Monte-Carlo run below really hits); the paper's F_0 misses no reachable pose."""
    rep = verify_plan(_widened(bound), method=Method.BOTH)
    cp = rep.critical_points[0]
    assert cp.paper_error == "" and cp.paper is not None
    p, s = cp.paper[0], cp.sound[0]
    sound = {c.label: c.verdict is ContactVerdict.POSSIBLE for c in s.contacts}
    assert set(p.possible) == set(sound) == {"P1", "P3", "P4", "P5"}
    assert p.possible == sound == {lab: lab in possible for lab in sound}
    assert p.misses == ()
    # 10 exterior edges: the top edges (dz at its upper bound) × the 5 other pose coordinates
    assert len(p.step.exterior_facets) == 10
    assert all(g[2] == 1 for g in p.step.exterior_facets)
    assert rep.ok is (not possible)


def test_cli_method_both_runs_the_paper_method_on_the_box_example() -> None:
    from click.testing import CliRunner

    from fmkernel.cli import main

    res = CliRunner().invoke(main, ["verify", str(BOX), "--method", "both"])
    assert res.exit_code == 0, res.output
    first = res.output.split("critical point rim")[1]
    assert "paper: ok" in first and "not applicable" not in first


# ---------------------------------------------------------------------------------------------
# chaining across critical points (paper §8): examples/planar_peg_rim_slide_chain.toml
# ---------------------------------------------------------------------------------------------
SLIDE = EX / "planar_peg_rim_slide_chain.toml"


def _bounds(region, mode):
    """min / max of every generalized variable over a lifted region (LPs)."""
    from fmkernel.lp import solve

    Q = region.lifted
    out = {}
    for j, name in enumerate(region.space.names):
        c = [0] * Q.space.dim
        c[j] = 1
        lo = solve(Q.to_lp(c)).objective
        c[j] = -1
        hi = -solve(Q.to_lp(c)).objective
        out[name] = (lo, hi)
    return out


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_chain_across_critical_points_carries_the_last_region(mode) -> None:
    """Hand derivation (ε = 0, so the projection is exact).  PNT 0 at "rim": R_0 is
    |dx| <= 0.005, |dz − 0.15| <= 0.01, |dθ + 0.1| <= 0.01, |τ_w| <= 0.005; it moves along −dz
    onto P1 (dz + dθ = 0), so R_1 = {|dx| <= 0.005, dθ ∈ [−0.11, −0.09], dz = −dθ, |τ_w| <=
    0.005} (P1's extent on the rim top does not cut it).  "rim_left" is "rim" translated by
    (−0.1, 0): the twist about it is dX' = dX − (−0.1, 0, 0), so PNT 1 starts in
    dx' ∈ [0.095, 0.105], dz' ∈ [0.09, 0.11], dθ' ∈ [−0.11, −0.09], |τ_w| <= 0.005 — not in
    its own box (|dx' − 0.1| <= 0.005 would agree in dx, but dz' is pinned to −dθ' by the
    carried surface and dθ' is the carried interval)."""
    from fmkernel.uncertainty import VelocityError

    rep = verify_plan(load_plan(SLIDE), mode=mode, error=VelocityError(half_angle=0))
    assert rep.ok
    first, second = rep.critical_points
    assert first.carried_from is None and second.carried_from == 0
    q = F if mode is Mode.EXACT else float
    want = {"dx": (q(F(95, 1000)), q(F(105, 1000))), "dz": (q(F(9, 100)), q(F(11, 100))),
            "dtheta": (q(F(-11, 100)), q(F(-9, 100))), "tau_w": (q(F(-5, 1000)), q(F(5, 1000)))}
    got = _bounds(second.R0, mode)
    if mode is Mode.EXACT:
        assert got == want
    else:
        for k, (lo, hi) in want.items():
            assert got[k] == pytest.approx((lo, hi), abs=1e-12)
    # the nominal end of PNT 0, (0, 0.1, −0.1) about "rim", is PNT 1's dX_0 (0.1, 0.1, −0.1)
    assert contains_point(second.R0, [F(1, 10), F(1, 10), F(-1, 10), 0])
    assert not contains_point(second.R0, [F(1, 10), F(1, 10), F(-1, 10) + F(2, 100), 0])


def test_chain_with_velocity_error_widens_the_carried_region() -> None:
    """At ε = 0.5° the carried region is R_1 (which the cone widens beyond the ε = 0 one)
    shifted by +0.1 in dx: its dx interval is R_1's plus 0.1, the other intervals are R_1's."""
    rep = verify_plan(load_plan(SLIDE))
    first, second = rep.critical_points
    old = _bounds(first.sound[-1].step.R_next, Mode.FLOAT)
    new = _bounds(second.R0, Mode.FLOAT)
    assert new["dx"] == pytest.approx((old["dx"][0] + 0.1, old["dx"][1] + 0.1), abs=1e-12)
    for k in ("dz", "dtheta", "tau_w"):
        assert new[k] == pytest.approx(old[k], abs=1e-12)
    assert old["dx"][1] > 0.005 + 1e-6          # wider than the ε = 0 region


def test_chain_explicit_pose_error_starts_from_its_own_box() -> None:
    text = SLIDE.read_text().replace(
        'critical_point = "rim_left"\n',
        'critical_point = "rim_left"\npose_error = {dx = 0.001, dz = 0.001, dtheta = 0.001}\n')
    plan = loads_plan(text, source="own.toml")
    assert plan.pnt[1].pose_error is not None
    rep = verify_plan(plan)
    second = rep.critical_points[1]
    assert second.carried_from is None
    from fmkernel.sound_proj import lifted_region

    got = _bounds(lifted_region(second.R0), Mode.FLOAT)
    assert got["dx"] == pytest.approx((0.099, 0.101), abs=1e-12)
    assert got["dtheta"] == pytest.approx((-0.101, -0.099), abs=1e-12)
    # the round trip keeps the field
    from fmkernel.plan import dumps_plan

    back = loads_plan(dumps_plan(plan), source="rt.toml")
    assert back.pnt[1].pose_error == plan.pnt[1].pose_error


def test_chain_rejects_critical_points_of_different_orientation() -> None:
    from fmkernel.plan import Pose
    from fmkernel.space import Space
    from fmkernel.verify import critical_pose_shift

    sp = Space.pose(planar=True)
    rot = ((F(0), F(0), F(1)), (F(0), F(1), F(0)), (F(-1), F(0), F(0)))
    with pytest.raises(InputError, match="orientations differ"):
        critical_pose_shift(Pose(), Pose(rotation=rot), sp, True)
    d = critical_pose_shift(Pose(translation=(F(1, 2), F(0), F(0))),
                            Pose(translation=(F(2, 5), F(0), F(3))), sp, True)
    assert list(d) == [F(-1, 10), F(3), 0]


def test_cli_failing_carried_chain_reports_without_designer(tmp_path) -> None:
    """The chain example without the second PNT's own pose_error: that PNT starts from the wider
    region the first ended in, the corner can land off the rim (exit 1), and the designer,
    which scales a PNT's own R_0, reports only the PNTs that have one."""
    from click.testing import CliRunner

    from fmkernel.cli import main

    text = (EX / "planar_peg_rim_chain.toml").read_text()
    own = 'states = [["P2"], ["P2", "P1"]]\npose_error = {dx = 0.005, dz = 0.01, dtheta = 0.01}\n'
    assert own in text
    text = text.replace(own, 'states = [["P2"], ["P2", "P1"]]\n')
    f = tmp_path / "carried.toml"
    f.write_text(text)
    res = CliRunner().invoke(main, ["verify", str(f)])
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.output
    rep = verify_plan(load_plan(f))
    assert rep.critical_points[1].carried_from == 0
    assert not rep.critical_points[1].sound[0].ok
