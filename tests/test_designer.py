"""Designer loop (fmkernel.designer): the tolerance-scale LP, checked against hand values and
against re-running the verification on scaled plans (tight: passes at the reported scale,
fails at 1.01 times it).

Hand derivation (the rim example, see tests/test_verify.py): with R_0's half-widths scaled by
s — dx ±0.005 s, dθ ±0.01 s, τ_w ±ε_τ s — and k = tan ε · sqrt(1.25), the lowest landing dx is
−0.45 − 0.005 s − k (0.1 + 0.01 s) and the rim ends at −0.49 + ε_τ s.  The landing stays on the
rim iff  0.04 − 0.1 k >= s (0.005 + ε_τ + 0.01 k).
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction as F
from pathlib import Path

import pytest

from fmkernel.designer import design_report, tolerance_scales
from fmkernel.numbers import Mode
from fmkernel.plan import load_plan
from fmkernel.verify import verify_plan

EX = Path(__file__).resolve().parent.parent / "examples"


def variant(plan, eps, pose_scale=1, tol_bound=None, tol_scale=1):
    u = plan.uncertainty
    u = dataclasses.replace(u, velocity_half_angle=F(eps),
                            pose_error=tuple((k, q * F(pose_scale)) for k, q in u.pose_error))
    tols = tuple(dataclasses.replace(t, bound=(F(tol_bound) if tol_bound is not None
                                               else t.bound) * F(tol_scale))
                 for t in plan.tolerances)
    return dataclasses.replace(plan, uncertainty=u, tolerances=tols)


@pytest.fixture(scope="module")
def plan():
    return load_plan(EX / "planar_peg_rim_verify.toml")


@pytest.mark.parametrize("mode", [Mode.FLOAT, Mode.EXACT])
def test_whole_box_scale_is_the_hand_value_and_tight(plan, mode) -> None:
    eps = F(3, 10)
    rep = verify_plan(variant(plan, eps), mode=mode)
    assert not rep.ok
    answers = {a.knob: a for a in design_report(rep)}
    k = math.tan(0.3) * math.sqrt(1.25)
    hand = (0.04 - 0.1 * k) / (0.005 + 0.005 + 0.01 * k)
    a = answers["all"]
    assert abs(float(a.threshold) - hand) < 1e-9
    assert a.limiting == "extent peg.V2 on slot.E6 before its end p1"
    s = F(a.passing_scale)
    assert verify_plan(variant(plan, eps, s, tol_scale=s), mode=mode).ok
    s2 = s * F(101, 100)
    assert not verify_plan(variant(plan, eps, s2, tol_scale=s2), mode=mode).ok
    # each single bound alone cannot fix this step (the others keep it failing at s = 0)
    for name in ("dx", "dz", "dtheta", "tau_w"):
        assert answers[name].threshold == 0 and answers[name].passing_scale is None


def test_single_tolerance_knob_is_the_hand_value_and_tight(plan) -> None:
    eps = F(1, 10)
    bad = variant(plan, eps, tol_bound="0.03")
    rep = verify_plan(bad)
    assert not rep.ok
    cp = rep.critical_points[0]
    a = {x.knob: x for x in tolerance_scales(cp, 0)}["tau_w"]
    k = math.tan(0.1) * math.sqrt(1.25)
    # only ε_τ scales: 0.04 − 0.005 − 0.11 k >= 0.03 s
    hand = (0.035 - 0.11 * k) / 0.03
    assert abs(float(a.threshold) - hand) < 1e-9
    s = F(a.passing_scale)
    assert verify_plan(variant(plan, eps, tol_bound="0.03", tol_scale=s)).ok
    assert not verify_plan(variant(plan, eps, tol_bound="0.03", tol_scale=s * F(101, 100))).ok


def test_passing_plan_has_no_design_answers(plan) -> None:
    rep = verify_plan(variant(plan, F(1, 20)))
    assert rep.ok and design_report(rep) == ()


def test_clearance_threshold_by_bisection(plan) -> None:
    """The wall clearance dc shortens the rim edge (the rim runs from x = 1 + dc): the landing
    stays on it iff 0.5 − dc − 0.005 − 0.455 − 0.11 k >= 0 (see tests/test_verify.py), so at
    ε = 14° it verifies iff dc <= 0.04 − 0.11 k, i.e. for scales of dc = 0.01 below
    (0.04 − 0.11 k) / 0.01."""
    from fmkernel.designer import clearance_threshold

    eps = F(math.radians(14))
    bad = variant(plan, eps)
    assert not verify_plan(bad).ok
    k = math.tan(float(eps)) * math.sqrt(1.25)
    hand = (0.04 - 0.11 * k) / 0.01
    a, b, ok_at_a = clearance_threshold(bad, 0, lo=0, hi=1, tol="1e-7")
    assert ok_at_a and a < b
    assert abs(float(a) - hand) < 1e-6 and abs(float(b) - hand) < 1e-6
