"""Applied-wrench constraints (paper §7): hand derivations, sampling, LP ground truth, errors.

The expected halfspaces are derived by hand in the comments (exact rationals) or from an
independent characterization (3-D cross products); the classifier is checked against a direct
quasi-static equilibrium LP (scipy/HiGHS) that only uses the model vectors of eq. (5), computed
here again from the raw geometry.
"""

from __future__ import annotations

import random
from fractions import Fraction as Q

import numpy as np
import pytest
from scipy.optimize import linprog

from fmkernel.errors import InputError
from fmkernel.numbers import Mode
from fmkernel.wrench import (
    Sense,
    Verdict,
    WrenchContact,
    classify_wrench,
    gram_schmidt,
    mirror_planar_contacts,
    wrench_constraints_for_state,
)


def contact(point, normal, velocity, exact=True):
    conv = (lambda xs: np.array([Q(x) for x in xs], dtype=object)) if exact else \
        (lambda xs: np.array(xs, dtype=float))
    return WrenchContact(point=conv(point), normal=conv(normal), velocity=conv(velocity))


def qv(*xs):
    return [Q(x) for x in xs]


def as_q(arr):
    return [Q(x) for x in np.asarray(arr, dtype=object).tolist()]


def qdot(a, b):
    return sum((Q(x) * Q(y) for x, y in zip(a, b, strict=True)), Q(0))


def cross3(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


# --------------------------------------------------------------------------------------------
# Hand-derived cases (exact)


def test_one_point_planar_hand_derived():
    # Block on a floor z = 0: contact at r = (2, 0), floor normal on the part n = (0, 1),
    # sliding in +x: v = (1, 0), μ = 1/4.
    # A = −n + μ v = (1/4, −1);  B = x A_z − z A_x = 2·(−1) = −2;  V = (1, 0), W = 2·0 − 0·1 = 0.
    # u = (1/4, −1, −2), s = (1, 0, 0); u·s = 1/4, u·u = 81/16.
    # η = s − (u·s / u·u) u = s − (4/81) u = (80/81, 4/81, 8/81).
    # m = u − (u·s / s·s) s = (0, −1, −2).
    c = wrench_constraints_for_state([contact([2, 0], [0, 1], [1, 0])], "1/4", planar=True,
                                     mode=Mode.EXACT)
    assert as_q(c.state.A[0]) == qv("1/4", -1) and as_q(c.state.B[0]) == qv(-2)
    assert as_q(c.state.s) == qv(1, 0, 0)
    assert as_q(c.jamming.normal) == qv("80/81", "4/81", "8/81")
    assert c.jamming.sense is Sense.GE and c.jamming.offset == 0
    assert len(c.maintenance) == 1
    assert as_q(c.maintenance[0].normal) == qv(0, -1, -2)
    assert c.maintenance[0].sense is Sense.GT


def test_one_point_6dof_hand_derived():
    # r = (1, 0, 0), n = (0, 0, 1), v = (0, 1, 0), μ = 1/2.
    # A = (0, 1/2, −1);  B = r × A = (0·(−1) − 0·½, 0·0 − 1·(−1), 1·½ − 0·0) = (0, 1, 1/2)
    # V = (0, 1, 0);  W = r × v = (0, 0, 1).
    # u = (0, ½, −1, 0, 1, ½), s = (0, 1, 0, 0, 0, 1); u·s = 1, u·u = 5/2.
    # η = s − (2/5) u = (0, 4/5, 2/5, 0, −2/5, 4/5);  m = u − (1/2) s = (0, 0, −1, 0, 1, 0).
    c = wrench_constraints_for_state([contact([1, 0, 0], [0, 0, 1], [0, 1, 0])], "1/2",
                                     planar=False, mode=Mode.EXACT)
    assert as_q(c.state.B[0]) == qv(0, 1, "1/2")
    assert as_q(c.state.W) == qv(0, 0, 1)
    assert as_q(c.jamming.normal) == qv(0, "4/5", "2/5", 0, "-2/5", "4/5")
    assert as_q(c.maintenance[0].normal) == qv(0, 0, -1, 0, 1, 0)


def peg_contacts(exact=True):
    # Peg of radius 1 in a hole, origin at the peg tip centre, inserted l = 2, moving down.
    # Contact 0: peg's bottom-right corner (1, 0) on the right wall, normal on peg (−1, 0).
    # Contact 1: hole's top-left edge (−1, 2) on the peg's left side, normal on peg (1, 0).
    return [contact([1, 0], [-1, 0], [0, -1], exact), contact([-1, 2], [1, 0], [0, -1], exact)]


def test_two_point_planar_peg_hand_derived():
    # μ = 1/2.  A_0 = (1, 0) + ½(0, −1) = (1, −½);  B_0 = x A_z − z A_x = 1·(−½) − 0 = −½.
    # A_1 = (−1, 0) + ½(0, −1) = (−1, −½);  B_1 = (−1)(−½) − 2·(−1) = 5/2.
    # V = (0, −2);  W = 1·(−1) − 0 + (−1)(−1) − 2·0 = 0.
    u0, u1, s = qv(1, "-1/2", "-1/2"), qv(-1, "-1/2", "5/2"), qv(0, -2, 0)
    c = wrench_constraints_for_state(peg_contacts(), "1/2", planar=True, mode=Mode.EXACT)
    assert [as_q(x) for x in c.state.U] == [u0, u1] and as_q(c.state.s) == s
    # In R^3, S^⊥ = span(u0 × u1) = span((−3/2, −2, −1)); the residual of s is its projection
    # on that line: (s·c / c·c) c = (4 / (29/4)) c = (16/29) c.
    cc = cross3(u0, u1)
    assert cc == qv("-3/2", -2, -1)
    assert as_q(c.jamming.normal) == [Q(16, 29) * x for x in cc]
    assert as_q(c.jamming.normal) == qv("-24/29", "-32/29", "-16/29")
    # m_0 ⊥ u1, s: along u1 × s = (5, 0, 2); residual of u0 = (u0·c0 / c0·c0) c0 = (4/29) c0.
    assert as_q(c.maintenance[0].normal) == qv("20/29", 0, "8/29")
    # m_1 ⊥ u0, s: along u0 × s = (−1, 0, −2); u1·c1 = −4, c1·c1 = 5: m_1 = (4/5, 0, 8/5).
    assert as_q(c.maintenance[1].normal) == qv("4/5", 0, "8/5")


def box_contacts():
    # Part sliding in +x on a floor on three points; n = (0, 0, 1), v = (1, 0, 0).
    return [contact(p, [0, 0, 1], [1, 0, 0]) for p in ([1, 0, 0], [0, 1, 0], [-1, -1, 0])]


def test_three_point_6dof_hand_derived():
    # μ = 1/2: A_i = (1/2, 0, −1) for all i;
    # B_0 = (1,0,0) × A = (0, 1, 0); B_1 = (0,1,0) × A = (−1, 0, −1/2);
    # B_2 = (−1,−1,0) × A = (1, −1, 1/2);  V = (3, 0, 0), W = 0 + (0,0,−1) + (0,0,1) = 0.
    # S = span(p, (0;b_0), (0;b_1)) with p = (½, 0, −1; 0) = mean of the u_i (Σ b_i = 0), and
    # s ⊥ (0; b): proj_S s = (s·p / p·p) p = (3/2)/(5/4) p = (6/5) p, so
    # η = s − (6/5) p = (12/5, 0, 6/5, 0, 0, 0).
    c = wrench_constraints_for_state(box_contacts(), "1/2", planar=False, mode=Mode.EXACT)
    assert as_q(c.state.B[2]) == qv(1, -1, "1/2") and as_q(c.state.s) == qv(3, 0, 0, 0, 0, 0)
    assert as_q(c.jamming.normal) == qv("12/5", 0, "6/5", 0, 0, 0)
    # m_0 ⊥ s, u_1, u_2 inside span(u, s) = {(x, 0, z; m), m ∈ span(b_0, b_1)}:
    # F_x = 0; m = α b_0 + β b_1 with −z + m·b_1 = 0 and −z + m·b_2 = 0 → α = −5β/2, z = 5β/4;
    # β = −4: direction (0, 0, −5; 4, 10, 2), u_0·dir = 15, |dir|² = 145, m_0 = (3/29) dir.
    assert as_q(c.maintenance[0].normal) == [Q(3, 29) * x for x in qv(0, 0, -5, 4, 10, 2)]
    # Defining properties of every m_i: ⊥ other u_j and s, and m_i·u_i = |m_i|² > 0.
    U = [as_q(u) for u in c.state.U]
    for i, h in enumerate(c.maintenance):
        m = as_q(h.normal)
        assert all(qdot(m, U[j]) == 0 for j in range(3) if j != i)
        assert qdot(m, as_q(c.state.s)) == 0
        assert qdot(m, U[i]) == qdot(m, m) > 0


def test_extra_vectors_hand_derived_and_checked():
    # The 1-point 6-dof case with pure moments M_x, M_z in H: span(u, e4, e6) = span(u', e4, e6)
    # with u' = (0, ½, −1, 0, 1, 0); s with M_x, M_z removed is s' = (0, 1, 0, 0, 0, 0);
    # s'·u' = 1/2, u'·u' = 9/4: η = s' − (2/9) u' = (0, 8/9, 2/9, 0, −2/9, 0).
    cs = [contact([1, 0, 0], [0, 0, 1], [0, 1, 0])]
    e4, e6 = qv(0, 0, 0, 1, 0, 0), qv(0, 0, 0, 0, 0, 1)
    c = wrench_constraints_for_state(cs, "1/2", planar=False, extra_vectors=[e4, e6],
                                     mode=Mode.EXACT)
    assert as_q(c.jamming.normal) == qv(0, "8/9", "2/9", 0, "-2/9", 0)
    assert qdot(as_q(c.jamming.normal), e4) == 0 == qdot(as_q(c.jamming.normal), e6)
    # m ⊥ s, e4, e6 and m·u = |m|²: u' − (u'·s'')/(s''·s'') s'' with s'' = s' → (0, 0, −1, 0, 1, 0).
    assert as_q(c.maintenance[0].normal) == qv(0, 0, -1, 0, 1, 0)
    # A pure moment that wrench a decomposes onto the extras: g = (3, −2), f = δ = 0.
    cl = classify_wrench(c, qv(0, 0, 0, 3, 0, -2))
    assert cl.g == (3, -2) and cl.f == (0,) and cl.delta == 0
    # An extra vector already in S is redundant and dropped.
    u = as_q(c.state.U[0])
    c2 = wrench_constraints_for_state(cs, "1/2", planar=False, extra_vectors=[u],
                                      mode=Mode.EXACT)
    assert c2.state.extras_dropped == (0,) and c2.state.E.shape == (0, 6)
    # [V;W] itself, or s + 3u, or a pair whose span with S contains s: rejected.
    s = as_q(c.state.s)
    for bad, idx in ([[s], 0], [[[a + 3 * b for a, b in zip(s, u, strict=True)]], 0],
                     [[qv(0, 1, 0, 0, 0, 0), qv(0, 0, 0, 0, 0, 1)], 1]):
        with pytest.raises(InputError) as err:
            wrench_constraints_for_state(cs, "1/2", planar=False, extra_vectors=bad,
                                         mode=Mode.EXACT)
        assert err.value.field == f"extra_vectors[{idx}]"
        assert "sticking" in err.value.message


def test_classification_of_hand_cases():
    c = wrench_constraints_for_state(peg_contacts(), "1/2", planar=True, mode=Mode.EXACT)
    # w = 1·u0 + 1·u1 + (−1/4)·s = (0, −1, 2) + (0, 1/2, 0): both contacts loaded, δ < 0.
    cl = classify_wrench(c, qv(0, "-1/2", 2))
    assert cl.result is Verdict.JAMS and cl.f == (1, 1) and cl.delta == Q(-1, 4)
    # w = 2 u0 + (1/2) u1 + 1 s = (2 − ½, −1 − ¼ − 2, −1 + 5/4) = (3/2, −13/4, 1/4): slides.
    cl = classify_wrench(c, qv("3/2", "-13/4", "1/4"))
    assert cl.result is Verdict.SLIDES and cl.f == (2, Q(1, 2)) and cl.delta == 1
    # δ = 0 exactly (nonacceleratory sliding on H): slides.
    cl = classify_wrench(c, qv(0, -1, 2))
    assert cl.result is Verdict.SLIDES and cl.delta == 0
    # w = −u0 + 2 u1 + 3 s: contact 0 lost; f_0 = 0 exactly also counts as lost.
    w = [-a + 2 * b + 3 * d for a, b, d in zip(qv(1, "-1/2", "-1/2"), qv(-1, "-1/2", "5/2"),
                                                 qv(0, -2, 0), strict=True)]
    cl = classify_wrench(c, w)
    assert cl.result is Verdict.BREAKS and cl.contacts_lost == (0,) and cl.f == (-1, 2)
    cl = classify_wrench(c, qv(-1, "-1/2", "5/2"))
    assert cl.result is Verdict.BREAKS and cl.contacts_lost == (0,)


def test_unresolved_part_is_orthogonal_and_ignored():
    # 6-dof 1-point: w = 2u + s + t with t = (1, 0, 0, 0, 0, 0) − its projection... take
    # t = (0, 0, 0, 1, 0, 0) (M_x), which is orthogonal to u and s by inspection.
    c = wrench_constraints_for_state([contact([1, 0, 0], [0, 0, 1], [0, 1, 0])], "1/2",
                                     planar=False, mode=Mode.EXACT)
    u, s = as_q(c.state.U[0]), as_q(c.state.s)
    w = [2 * a + b for a, b in zip(u, s, strict=True)]
    w[3] += 5
    cl = classify_wrench(c, w)
    assert cl.f == (2,) and cl.delta == 1 and cl.result is Verdict.SLIDES
    assert as_q(cl.unresolved) == qv(0, 0, 0, 5, 0, 0)


def test_mirror_gives_the_other_peg_configuration():
    m = mirror_planar_contacts(peg_contacts(), [0, 0])
    assert [as_q(c.point) for c in m] == [qv(-1, 0), qv(1, 2)]
    assert [as_q(c.normal) for c in m] == [qv(1, 0), qv(-1, 0)]
    c = wrench_constraints_for_state(m, "1/2", planar=True, mode=Mode.EXACT)
    # Mirroring maps (F_x, F_z, M) to (−F_x, F_z, −M): η' = (24/29, −32/29, 16/29).
    assert as_q(c.jamming.normal) == qv("24/29", "-32/29", "16/29")


# --------------------------------------------------------------------------------------------
# Sampling: the sticking region strictly on the excluded side, S on H


def rational_rotation(rng):
    """A rational 3×3 rotation from an integer quaternion (Euler–Rodrigues)."""
    while True:
        a, b, c, d = (rng.randint(-6, 6) for _ in range(4))
        n = a * a + b * b + c * c + d * d
        if n:
            break
    return [[Q(a * a + b * b - c * c - d * d, n), Q(2 * (b * c - a * d), n),
             Q(2 * (b * d + a * c), n)],
            [Q(2 * (b * c + a * d), n), Q(a * a - b * b + c * c - d * d, n),
             Q(2 * (c * d - a * b), n)],
            [Q(2 * (b * d - a * c), n), Q(2 * (c * d + a * b), n),
             Q(a * a - b * b - c * c + d * d, n)]]


def random_exact_contacts(rng, k, planar):
    cs = []
    for _ in range(k):
        if planar:
            t = Q(rng.randint(-9, 9), rng.randint(1, 9))
            co, si = (1 - t * t) / (1 + t * t), 2 * t / (1 + t * t)
            n, v = [co, si], [-si, co] if rng.random() < 0.5 else [si, -co]
            pt = [Q(rng.randint(-20, 20), 10) for _ in range(2)]
        else:
            R = rational_rotation(rng)
            n, v = [R[i][0] for i in range(3)], [R[i][1] for i in range(3)]
            pt = [Q(rng.randint(-20, 20), 10) for _ in range(3)]
        cs.append(contact(pt, n, v))
    return cs


def exact_state(rng, k, planar, n_extra=0):
    d = 3 if planar else 6
    while True:
        cs = random_exact_contacts(rng, k, planar)
        extras = [[Q(rng.randint(-3, 3)) for _ in range(d)] for _ in range(n_extra)]
        try:
            return wrench_constraints_for_state(cs, Q(rng.randint(0, 10), 10), planar=planar,
                                                extra_vectors=extras, mode=Mode.EXACT)
        except InputError:
            continue


STATE_TYPES = [(1, True, 0), (2, True, 0), (1, False, 0), (2, False, 0), (3, False, 0),
               (3, False, 1), (5, False, 0)]


@pytest.mark.parametrize("k,planar,n_extra", STATE_TYPES)
def test_sticking_region_excluded_and_S_on_H(k, planar, n_extra):
    rng = random.Random(1000 * k + planar + 10 * n_extra)
    for _ in range(3):
        c = exact_state(rng, k, planar, n_extra)
        U, s, E = [as_q(u) for u in c.state.U], as_q(c.state.s), [as_q(e) for e in c.state.E]
        eta = as_q(c.jamming.normal)
        for _ in range(40):
            f = [Q(rng.randint(0, 50), rng.randint(1, 7)) for _ in range(k)]
            g = [Q(rng.randint(-50, 50), rng.randint(1, 7)) for _ in E]
            delta = -Q(rng.randint(1, 50), rng.randint(1, 7))
            w = [sum((fi * u[j] for fi, u in zip(f, U, strict=True)), delta * s[j])
                 + sum((gi * e[j] for gi, e in zip(g, E, strict=True)), Q(0))
                 for j in range(len(s))]
            # sticking region (f_i ≥ 0, δ < 0) strictly on the excluded side of η·w ≥ 0
            assert qdot(eta, w) < 0 and not c.jamming.contains(np.array(w, dtype=object))
            if all(fi > 0 for fi in f):
                assert classify_wrench(c, w).result is Verdict.JAMS
            # S (any real f_i) and the extras lie on H
            f_any = [Q(rng.randint(-50, 50), rng.randint(1, 7)) for _ in range(k)]
            w0 = [sum((fi * u[j] for fi, u in zip(f_any, U, strict=True)), Q(0))
                  + sum((gi * e[j] for gi, e in zip(g, E, strict=True)), Q(0))
                  for j in range(len(s))]
            assert qdot(eta, w0) == 0
            # maintenance: m_i·w has the sign of f_i; exactly 0 when f_i = 0
            for fi, h in zip(f_any, c.maintenance, strict=True):
                val = qdot(as_q(h.normal), w0)
                assert (val > 0) == (fi > 0) and (val == 0) == (fi == 0)


# --------------------------------------------------------------------------------------------
# Ground truth: a direct quasi-static equilibrium LP


def model_vectors(contacts, mu, planar):
    """u_i = [A_i; B_i], s = [V; W] of eq. (5), recomputed here from the raw geometry."""
    us, vsum, wsum = [], 0, 0
    for c in contacts:
        r, n, v = (np.asarray(x, dtype=float) for x in (c.point, c.normal, c.velocity))
        n, v = n / np.linalg.norm(n), v / np.linalg.norm(v)
        a = -n + mu * v
        if planar:
            b = np.array([r[0] * a[1] - r[1] * a[0]])
            wv = np.array([r[0] * v[1] - r[1] * v[0]])
        else:
            b, wv = np.cross(r, a), np.cross(r, v)
        us.append(np.concatenate([a, b]))
        vsum, wsum = vsum + v, wsum + wv
    return np.array(us), np.concatenate([vsum, wsum])


def equilibrium_lp(U, s, E, w, sticking):
    """Solve w = Σ f_i u_i + δ s + Σ g_j e_j + t, t ⊥ span{u, s, e}, maximizing τ with f_i ≥ τ
    (and −δ ≥ τ when ``sticking``): returns (τ*, f, δ)."""
    k, d, m = U.shape[0], U.shape[1], E.shape[0]
    N = np.vstack([U, s[None, :], E])
    nv = k + 1 + m + d + 1
    A_eq = np.zeros((d + N.shape[0], nv))
    A_eq[:d, :k] = U.T
    A_eq[:d, k] = s
    A_eq[:d, k + 1:k + 1 + m] = E.T
    A_eq[:d, k + 1 + m:k + 1 + m + d] = np.eye(d)
    A_eq[d:, k + 1 + m:k + 1 + m + d] = N
    b_eq = np.concatenate([w, np.zeros(N.shape[0])])
    rows = []
    for i in range(k):
        r = np.zeros(nv)
        r[-1], r[i] = 1.0, -1.0
        rows.append(r)
    if sticking:
        r = np.zeros(nv)
        r[-1], r[k] = 1.0, 1.0
        rows.append(r)
    c = np.zeros(nv)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.array(rows), b_ub=np.zeros(len(rows)), A_eq=A_eq, b_eq=b_eq,
                  bounds=[(None, None)] * (nv - 1) + [(None, 1.0)], method="highs")
    assert res.status == 0, res.message
    return res.x[-1], res.x[:k], res.x[k]


def random_float_contacts(rng, k, planar):
    p = 2 if planar else 3
    cs = []
    for _ in range(k):
        n = rng.normal(size=p)
        n /= np.linalg.norm(n)
        v = rng.normal(size=p)
        v -= (v @ n) * n
        cs.append(contact(rng.uniform(-1, 1, size=p), n, v, exact=False))
    return cs


@pytest.mark.parametrize("k,planar,n_extra", STATE_TYPES)
def test_classifier_agrees_with_equilibrium_lp(k, planar, n_extra):
    rng = np.random.default_rng(7 + 100 * k + 10 * n_extra + planar)
    d = 3 if planar else 6
    counts = {v: 0 for v in Verdict}
    checked = skipped = 0
    while checked + skipped < 1000:
        cs = random_float_contacts(rng, k, planar)
        mu = float(rng.uniform(0, 1))
        extras = [rng.normal(size=d) for _ in range(n_extra)]
        try:
            c = wrench_constraints_for_state(cs, mu, planar=planar, extra_vectors=extras)
        except InputError:
            continue
        U, s = model_vectors(cs, mu, planar)
        E = np.array(extras).reshape(n_extra, d)
        for _ in range(125):
            if rng.random() < 0.5:
                w = rng.normal(size=d)
            else:  # concentrate near the interesting cones
                w = (rng.uniform(-0.3, 1, size=k) @ U + rng.normal() * s
                     + (rng.normal(size=n_extra) @ E if n_extra else 0)
                     + 0.3 * rng.normal(size=d))
            tau, f_lp, delta_lp = equilibrium_lp(U, s, E, w, sticking=False)
            tau_r, _, _ = equilibrium_lp(U, s, E, w, sticking=True)
            margin = min(abs(tau), abs(delta_lp), abs(tau_r), *np.abs(f_lp))
            if margin < 1e-7:
                skipped += 1
                continue
            cl = classify_wrench(c, w)
            np.testing.assert_allclose(cl.f, f_lp, rtol=1e-7, atol=1e-8)
            assert cl.delta == pytest.approx(delta_lp, rel=1e-7, abs=1e-8)
            if tau < 0:
                truth = Verdict.BREAKS
                assert cl.contacts_lost == tuple(int(i) for i in np.flatnonzero(f_lp < 0))
            else:
                truth = Verdict.JAMS if delta_lp < 0 else Verdict.SLIDES
            assert (tau_r > 0) == (truth is Verdict.JAMS)  # w in the sticking region R°
            assert cl.result is truth
            # the halfspaces say the same as the classifier
            ok = c.jamming.contains(w) and all(h.contains(w) for h in c.maintenance)
            assert ok == (truth is Verdict.SLIDES)
            counts[truth] += 1
            checked += 1
    assert checked >= 990 and all(n > 20 for n in counts.values()), counts


@pytest.mark.parametrize("k,planar", [(2, True), (3, False)])
def test_float_and_exact_agree(k, planar):
    rng = random.Random(5 + k)
    c = exact_state(rng, k, planar)
    st = c.state
    contacts_f = [contact(np.array(r, dtype=float), np.array(n, dtype=float),
                          np.array(v, dtype=float), exact=False)
                  for r, n, v in zip(st.r, st.n, st.v, strict=True)]
    cf = wrench_constraints_for_state(contacts_f, float(st.mu), planar=planar)
    np.testing.assert_allclose(cf.jamming.normal, np.array(c.jamming.normal, dtype=float),
                               rtol=1e-9, atol=1e-12)
    d = 3 if planar else 6
    for _ in range(200):
        w = [Q(rng.randint(-100, 100), rng.randint(1, 9)) for _ in range(d)]
        ce, cfl = classify_wrench(c, w), classify_wrench(cf, [float(x) for x in w])
        if min(abs(float(x)) for x in (*ce.f, ce.delta)) > 1e-6:
            assert ce.result is cfl.result and ce.contacts_lost == cfl.contacts_lost


def test_gram_schmidt_exact_is_orthogonal_and_reports_dependence():
    vs = [np.array(qv(1, 2, 0), dtype=object), np.array(qv(2, 4, 0), dtype=object),
          np.array(qv(0, 1, 1), dtype=object)]
    orth, dep = gram_schmidt(vs)
    assert dep == [1] and len(orth) == 2
    assert qdot(as_q(orth[0]), as_q(orth[1])) == 0
    # by hand: (0,1,1) − (2/5)(1,2,0) = (−2/5, 1/5, 1)
    assert as_q(orth[1]) == qv("-2/5", "1/5", 1)


# --------------------------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_bad_states(mode):
    ok = [[1, 0, 0], [0, 0, 1], [0, 1, 0]]

    def err(contacts, mu="1/2", planar=False, **kw):
        with pytest.raises(InputError) as e:
            wrench_constraints_for_state(
                [WrenchContact(*map(np.array, c)) for c in contacts], mu, planar=planar,
                mode=mode, **kw)
        return e.value

    e = err([[[1, 0, 0], [0, 0, 0], [0, 1, 0]]])
    assert e.field == "contacts[0].normal" and "length zero" in e.message
    e = err([[[1, 0, 0], [0, 0, 1], [0, 3, 4]]])
    assert e.field == "contacts[0].velocity" and "tangent" in e.message
    e = err([[[1, 0, 0], [0, 0, 1], [0, 0, 0]]])
    assert e.field == "contacts[0].velocity" and "length zero" in e.message
    assert err([ok], mu="-1/10").field == "mu"
    assert err([]).field == "contacts"
    assert err([[[1, 0], [0, 1], [1, 0]]]).field == "contacts[0].point"
    e = err([[[1, 0], [0, 1], [1, 0]]] * 3, planar=True)
    assert e.field == "contacts" and "k ≤ 2" in e.message
    e = err([ok, ok])
    assert e.field == "contacts[1]" and "dependent" in e.message
    assert err([ok], extra_vectors=[[0, 1, 0]]).field == "extra_vectors[0]"
    assert err([ok], origin=[0, 0]).field == "origin"
    assert err([[[1, 0, 0], ["nan", 0, 1], [0, 1, 0]]]).field == "contacts[0].normal[0]"
    # squeezed at one point between two faces: u0 + u1 = (2μ, 0, 0) ∥ s = (2, 0, 0), so s ∈ S
    e = err([[[0, 0], [0, 1], [1, 0]], [[0, 0], [0, -1], [1, 0]]], planar=True)
    assert e.field == "contacts" and "sliding subspace" in e.message
    # opposite velocities whose moments cancel: V = 0, W = 0 + (1·0 − 0·(−1)) = 0
    e = err([[[0, 0], [0, 1], [1, 0]], [[1, 0], [0, -1], [-1, 0]]], planar=True)
    assert e.field == "contacts" and "[V;W] = 0" in e.message


def test_exact_irrational_normal_is_rejected_with_a_rational_suggestion():
    with pytest.raises(InputError) as e:
        wrench_constraints_for_state([contact([0, 0], [1, 1], [1, -1])], 0, planar=True,
                                     mode=Mode.EXACT)
    assert e.value.field == "contacts[0].normal" and "irrational" in e.value.message
    # float mode normalizes it and accepts
    c = wrench_constraints_for_state([contact([0, 0], [1, 1], [1, -1], exact=False)], 0,
                                     planar=True)
    assert c.state.n[0] == pytest.approx([2 ** -0.5, 2 ** -0.5])


@pytest.mark.parametrize("k,planar,n_extra", [(2, True, 0), (3, False, 0), (2, False, 1),
                                              (5, False, 0)])
def test_exact_classification_agrees_with_exact_linear_solve(k, planar, n_extra):
    # Exact ground truth by sympy Gaussian elimination (independent of the Gram–Schmidt code):
    # solve [u_1 … u_k, s, e_j, basis of span{u, s, e}^⊥] x = w in rationals.
    import sympy

    rng = random.Random(77 + k + 10 * n_extra)
    c = exact_state(rng, k, planar, n_extra)
    st = c.state
    cols = [*st.U, st.s, *st.E]
    N = sympy.Matrix([[sympy.Rational(x.numerator, x.denominator) for x in col] for col in cols])
    perp = N.nullspace()
    M = sympy.Matrix.hstack(N.T, *perp)
    d = st.dimension
    seen = set()
    for _ in range(150):
        w = [Q(rng.randint(-60, 60), rng.randint(1, 6)) for _ in range(d)]
        x = M.LUsolve(sympy.Matrix([sympy.Rational(q.numerator, q.denominator) for q in w]))
        f = [Q(int(sympy.fraction(x[i])[0]), int(sympy.fraction(x[i])[1])) for i in range(k)]
        delta = Q(int(sympy.fraction(x[k])[0]), int(sympy.fraction(x[k])[1]))
        cl = classify_wrench(c, w)
        assert list(cl.f) == f and cl.delta == delta
        lost = tuple(i for i in range(k) if f[i] <= 0)
        truth = (Verdict.BREAKS if lost else Verdict.JAMS if delta < 0 else Verdict.SLIDES)
        assert cl.result is truth and cl.contacts_lost == lost
        assert c.jamming.contains(w) == (delta >= 0)
        seen.add(truth)
    assert Verdict.BREAKS in seen
