"""The designer loop (paper §6: "the PNT, the clearances or the tolerances must be modified").

For a step that fails verification, how far must the uncertainty shrink for it to pass?

**Tolerance scale (one LP per check).**  Scale the half-widths of R_0 — the pose error bounds
``h`` and/or the tolerance bounds ``ε_k`` chosen by a *knob* — by ``s``:
``R_0(s) = {|X_pose − dX_0| <= s h, |τ_k| <= s ε_k}``.  The sound forward projection of every
step is an H-polytope over lifted variables whose only dependence on ``s`` is the right-hand
side of R_0's rows, ``b_r(s) = b_r − h_r + s h_r`` (:mod:`fmkernel.sound_proj`; the cone K_i
does not depend on R_0).  So for each failing check the least scale at which it fails is one LP
in the lifted variables and ``s``:

* undesired contact H_j:  ``min s  s.t.  y ∈ F_i(s) ∩ H_j, s >= 0``;
* landing extent row ``a · y <= b``:  ``min s  s.t.  y ∈ R_{i+1}(s), a · y >= b``;
* start clear of the new C-surface:  ``min s  s.t.  y ∈ R_i(s), N · y >= D``.

The feasible sets grow with s (the boxes nest), so each check passes for every ``s < s*`` and
fails at ``s*`` (contacts; extent and start rows touch there, reported conservatively as the
end).  The step passes for ``s < min s*``: :attr:`ScaleAnswer.threshold` is that exact minimum
(a rational in exact mode), :attr:`ScaleAnswer.passing_scale` a scale just below it
(``threshold · (1 − 2⁻²⁰)``) at which the step verifies.

**Velocity error (bisection of LPs).**  K_i depends non-linearly on ε, so
:func:`velocity_threshold` bisects ε with exact rational endpoints (each probe re-runs the
sound chain up to the step); :func:`velocity_threshold_exact` gives tan² ε* exactly for a first
step with a one-dimensional lateral space (:func:`fmkernel.sound_proj.critical_tan_squared`).

**Clearances (bisection of verifications).**  A clearance moves the C-surfaces themselves
(their right-hand sides ``D_j`` and the extents, through the contact construction), which the
tolerance-scale LP does not parametrize: :func:`clearance_threshold` bisects the scale of one
``[[clearances]]`` entry with exact rational endpoints, re-building the contacts and
re-verifying the plan at each probe.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .lp import LPProblem, LPStatus, solve
from .numbers import Mode, parse_exact
from .polytope import HPolytope
from .sound_proj import LiftedRegion, StepReport, critical_tan_squared, sound_chain
from .uncertainty import VelocityError, pose_indices
from .verify import CriticalPointReport, VerifyReport

__all__ = [
    "ScaleAnswer",
    "clearance_threshold",
    "design_report",
    "knobs",
    "scale_threshold",
    "tolerance_scales",
    "velocity_threshold",
    "velocity_threshold_exact",
]

_SHRINK = Fraction(2**20 - 1, 2**20)


@dataclass(frozen=True, eq=False)
class ScaleAnswer:
    """How far one knob must be scaled for step ``step`` of ``critical_point`` to pass.

    ``threshold`` is the least scale at which the step fails (None: no scale of this knob
    makes it fail — the knob does not limit the step; 0: no positive scale makes it pass);
    ``limiting`` the check that fails first; ``passing_scale`` a scale just below the threshold
    at which the step passes (None when the threshold is 0 or None).  ``fixable`` is False when
    the step also fails for a reason no scale changes (a cone generator that never approaches
    the new contact).
    """

    critical_point: str
    step: int
    knob: str
    variables: tuple[str, ...]
    threshold: Any
    limiting: str
    passing_scale: Any
    fixable: bool


def knobs(cp: CriticalPointReport) -> dict[str, tuple[str, ...]]:
    """The knobs: ``"all"`` (the whole box), each pose error bound with a non-zero half-width,
    and each tolerance bound (by variable name)."""
    space = cp.R0.space
    pidx = pose_indices(space)
    out: dict[str, tuple[str, ...]] = {}
    rows = _row_widths(cp)
    names = [n for n in space.names if n in {v for v, _ in rows.values()}]
    out["all"] = tuple(names)
    for n in names:
        if space.index(n) in pidx or space.variables[space.index(n)].kind == "tolerance":
            out[n] = (n,)
    return out


def _own_R0(cp: CriticalPointReport) -> HPolytope:
    """The PNT's own R_0 box (a PNT chained from the previous one has none to scale)."""
    if not isinstance(cp.R0, HPolytope):
        raise InputError(f"the designer knobs scale a PNT's own R_0; this PNT starts from the "
                         f"region PNT {cp.carried_from} ended in (not built: scaling through "
                         "the chain)", fix="give the PNT its own pose_error to design it alone")
    return cp.R0


def _row_widths(cp: CriticalPointReport) -> dict[str, tuple[str, Any]]:
    """R_0's labelled rows → (variable, half-width h_r) for rows with h_r != 0."""
    R0 = _own_R0(cp)
    mode = R0.mode
    out: dict[str, tuple[str, Any]] = {}
    space = R0.space
    pidx = pose_indices(space)
    center = {space.names[c]: cp.pnt.targets[0][j] for j, c in enumerate(pidx)}
    for r, lab in enumerate(R0.labels_ub or ()):
        if not lab or lab[-1] not in "+-" or lab[:-1] not in space.names:
            continue
        var = lab[:-1]
        c = space.index(var)
        b = R0.b_ub[r]
        if c in pidx:
            h = b - center[var] if lab[-1] == "+" else b + center[var]
        else:
            h = b
        if (h != 0) if mode is Mode.EXACT else abs(float(h)) > 0:
            out[lab] = (var, h)
    return out


def _scaled_lp(P: HPolytope, widths: dict[str, tuple[str, Any]], scope: Sequence[str],
               tol_names: Sequence[str]) -> LPProblem:
    """``min s`` over P with R_0's rows of the knob's variables scaled by s (the tolerance
    variables' own bounds dropped: R_0's rows carry them)."""
    lp = P.to_lp()
    mode = lp.mode
    z: Any = Fraction(0) if mode is Mode.EXACT else 0.0
    n = len(lp.variables)
    col = np.empty((lp.A_ub.shape[0], 1), dtype=lp.A_ub.dtype)
    col[:] = z
    b = lp.b_ub.copy()
    labels = lp.labels_ub or ("",) * lp.A_ub.shape[0]
    for r, lab in enumerate(labels):
        if lab in widths and widths[lab][0] in scope:
            h = widths[lab][1]
            col[r, 0] = -h
            b[r] = b[r] - h
    A_ub = np.concatenate([lp.A_ub, col], axis=1) if lp.A_ub.shape[0] else \
        np.zeros((0, n + 1), dtype=lp.A_ub.dtype)
    ecol = np.empty((lp.A_eq.shape[0], 1), dtype=lp.A_eq.dtype)
    ecol[:] = z
    A_eq = np.concatenate([lp.A_eq, ecol], axis=1) if lp.A_eq.shape[0] else \
        np.zeros((0, n + 1), dtype=lp.A_eq.dtype)
    bounds: list[list[Any] | None] = []
    for j, name in enumerate(lp.variables):
        if name in tol_names and name in scope:
            bounds.append(None)
        else:
            bounds.append([lp.lower[j], lp.upper[j]])
    bounds.append([0, None])
    c = [z] * n + [z + 1]
    return LPProblem.build([*lp.variables, "scale"], A_eq=A_eq, b_eq=list(lp.b_eq), A_ub=A_ub,
                           b_ub=list(b), bounds=bounds, c=c, mode=mode,
                           labels_eq=lp.labels_eq, labels_ub=lp.labels_ub)


def scale_threshold(P: HPolytope, cp: CriticalPointReport, scope: Sequence[str], *,
                    backend: str | None = None) -> Any:
    """The least scale s >= 0 of the knob ``scope`` at which the lifted polytope P (a check's
    violation set, built on R_0) is non-empty; None if it is empty at every scale."""
    widths = _row_widths(cp)
    space = cp.R0.space
    tol_names = [v.name for v in space.variables if v.kind == "tolerance"]
    lp = _scaled_lp(P, widths, scope, tol_names)
    res = solve(lp, backend=backend)
    if res.status is LPStatus.INFEASIBLE:
        return None
    if res.status is not LPStatus.OPTIMAL or res.witness is None:
        raise InputError(f"the tolerance-scale LP failed: {res.status.value} {res.message}",
                         fix="try exact mode (--exact)")
    s = res.witness[-1]
    return parse_exact(s) if lp.mode is Mode.EXACT else max(0.0, float(s))


def _violations(cp: CriticalPointReport, i: int) -> list[tuple[str, HPolytope]]:
    """The violation sets of step i as lifted polytopes: every undesired contact, every landing
    extent row reversed, the new C-surface reached at the start."""
    assert cp.sound is not None
    rep = cp.sound[i]
    st = rep.step
    mode = st.F.mode
    space = st.F.space
    out: list[tuple[str, HPolytope]] = []
    und = cp.undesired(i)
    for lab, H in und.items():
        out.append((f"contact {lab}", st.F.lifted.intersect(H.to_mode(mode))))
    Rn = st.R_next.lifted
    target = cp.contacts[cp.pnt.new_contacts[i]].polytope().to_mode(mode)
    z: Any = Fraction(0) if mode is Mode.EXACT else 0.0
    for r in range(target.A_ub.shape[0]):
        row = [z] * Rn.space.dim
        row[:space.dim] = [-q for q in target.A_ub[r]]
        rev = HPolytope.build(Rn.space, A_ub=[row], b_ub=[-target.b_ub[r]], mode=mode)
        lab = (target.labels_ub[r] if target.labels_ub else "") or f"extent row {r}"
        out.append((f"extent {lab}", Rn.intersect(rev)))
    start: HPolytope = _own_R0(cp) if i == 0 else cp.sound[i - 1].step.R_next.lifted
    N, D = st.target
    row = [z] * start.space.dim
    row[:space.dim] = [-q for q in N]
    out.append(("start clear of the new contact",
                start.intersect(HPolytope.build(start.space, A_ub=[row], b_ub=[-D], mode=mode))))
    return out


def tolerance_scales(cp: CriticalPointReport, i: int, *, backend: str | None = None
                     ) -> tuple[ScaleAnswer, ...]:
    """One :class:`ScaleAnswer` per knob for step i of a critical point's sound report."""
    if cp.sound is None:
        raise InputError("the designer loop needs the sound method", fix="use --method sound")
    _own_R0(cp)
    rep: StepReport = cp.sound[i]
    viol = _violations(cp, i)
    out = []
    for name, scope in knobs(cp).items():
        best: Any = None
        limiting = ""
        for lab, P in viol:
            s = scale_threshold(P, cp, scope, backend=backend)
            if s is not None and (best is None or s < best):
                best, limiting = s, lab
        passing = None if best is None or best == 0 else best * (
            _SHRINK if cp.R0.mode is Mode.EXACT else float(_SHRINK))
        out.append(ScaleAnswer(cp.critical_point, i, name, scope, best, limiting, passing,
                               rep.step.all_generators_approach))
    return tuple(out)


def design_report(report: VerifyReport, *, backend: str | None = None
                  ) -> tuple[ScaleAnswer, ...]:
    """:func:`tolerance_scales` of every failing step of a verification report (sound)."""
    out: list[ScaleAnswer] = []
    for cp in report.critical_points:
        if cp.sound is None:
            continue
        if cp.carried_from is not None:
            continue        # tolerance_scales: not built through a chain (see docs/verify.md)
        for i, st in enumerate(cp.sound):
            if not st.ok:
                out.extend(tolerance_scales(cp, i, backend=backend))
    return tuple(out)


def _step_ok(cp: CriticalPointReport, i: int, eps: Fraction, backend: str | None) -> bool:
    from .pnt import surface_row
    from .sound_proj import lands_within_extent, starts_before_contact, verify_step

    mode = cp.R0.mode
    pnt = cp.pnt
    err = VelocityError(half_angle=eps)
    init = [surface_row(cp.contacts[c].polytope(), c, mode)[0] for c in pnt.states[0]]
    steps = sound_chain(cp.R0, list(pnt.velocities[:i + 1]),
                        [cp.contacts[c].polytope() for c in pnt.new_contacts[:i + 1]], err,
                        initial_normals=init)
    st = steps[i]
    start: LiftedRegion | HPolytope = cp.R0 if i == 0 else steps[i - 1].R_next
    if not st.all_generators_approach or not starts_before_contact(start, st, backend=backend):
        return False
    und = cp.undesired(i)
    if any(c.verdict.value == "possible" for c in verify_step(st, und, backend=backend)):
        return False
    target = cp.contacts[pnt.new_contacts[i]].polytope()
    return all(e.ok for e in lands_within_extent(st, target, backend=backend))


def velocity_threshold(cp: CriticalPointReport, i: int, *, lo: Any = 0, hi: Any = "1.5",
                       tol: Any = "1e-12", backend: str | None = None
                       ) -> tuple[Fraction, Fraction]:
    """Bracket ``(a, b)``, ``b − a <= tol``, of the half-angle ε* (radians) at which step i
    starts to fail: the step (re-projected from R_0 with ε) passes at a and fails at b.

    Raises
    ------
    InputError
        The step already fails at ``lo`` or still passes at ``hi``.
    """
    a, b, t = parse_exact(lo), parse_exact(hi), parse_exact(tol)
    if not _step_ok(cp, i, a, backend):
        raise InputError(f"step {i} fails even at ε = {float(a)}", field="lo",
                         fix="shrink the pose or tolerance bounds (tolerance_scales)")
    if _step_ok(cp, i, b, backend):
        raise InputError(f"step {i} passes at ε = {float(b)}", field="hi")
    while b - a > t:
        mid = (a + b) / 2
        if _step_ok(cp, i, mid, backend):
            a = mid
        else:
            b = mid
    return a, b


def velocity_threshold_exact(cp: CriticalPointReport, check: str, *,
                             backend: str | None = None) -> Any:
    """tan² ε* of the first step (i = 0) for one check, exactly (a rational in exact mode).

    ``check`` is ``"contact <id>"`` (an undesired contact) or ``"extent <label>"`` (a landing
    extent row of the new contact).  Needs a one-dimensional lateral space (planar mode with one
    active contact, or 2 pose dofs in free space); see
    :func:`fmkernel.sound_proj.critical_tan_squared`.
    """
    from .pnt import surface_row

    mode = cp.R0.mode
    pnt = cp.pnt
    space = cp.R0.space
    normals = [surface_row(cp.contacts[c].polytope(), c, mode)[0] for c in pnt.states[0]]
    target = cp.contacts[pnt.new_contacts[0]].polytope().to_mode(mode)
    kind, _, name = check.partition(" ")
    if kind == "contact":
        H = cp.contacts[name].polytope().to_mode(mode)
    elif kind == "extent":
        labels = list(target.labels_ub or ())
        if name not in labels:
            raise InputError(f"no extent row {name!r}", fix=f"one of {labels}")
        r = labels.index(name)
        H = HPolytope.build(space, A_eq=[list(target.A_eq[0])], b_eq=[target.b_eq[0]],
                            A_ub=[[-q for q in target.A_ub[r]]], b_ub=[-target.b_ub[r]],
                            mode=mode)
    else:
        raise InputError(f"unknown check {check!r}",
                         fix="give 'contact <id>' or 'extent <label>'")
    return critical_tan_squared(cp.R0, pnt.velocities[0], target, H, normals=normals,
                                backend=backend)


def clearance_threshold(plan: Any, index: int, *, lo: Any = 0, hi: Any = 4,
                        tol: Any = "1e-9", mode: Mode = Mode.FLOAT
                        ) -> tuple[Fraction, Fraction, bool]:
    """Bracket ``(a, b, ok_at_a)`` of the scale of ``plan.clearances[index].dc`` at which the
    plan's verdict changes (``b − a <= tol``): the sound verification at ``dc · a`` gives
    ``ok_at_a``, at ``dc · b`` the opposite.

    Assumes the verdict changes once in ``[lo, hi]`` (checked at both ends).

    Raises
    ------
    InputError
        No such clearance entry, or the same verdict at ``lo`` and ``hi``.
    """
    import dataclasses

    from .verify import verify_plan

    if not 0 <= index < len(plan.clearances):
        raise InputError(f"no clearance entry {index}", field="clearances",
                         fix=f"give 0 .. {len(plan.clearances) - 1}")
    base = plan.clearances[index]

    def ok(scale: Fraction) -> bool:
        cl = list(plan.clearances)
        cl[index] = dataclasses.replace(base, dc=base.dc * scale)
        return verify_plan(dataclasses.replace(plan, clearances=tuple(cl)), mode=mode).ok

    a, b, t = parse_exact(lo), parse_exact(hi), parse_exact(tol)
    at_a, at_b = ok(a), ok(b)
    if at_a == at_b:
        raise InputError(f"the plan {'verifies' if at_a else 'fails'} at both clearance "
                         f"scales {float(a)} and {float(b)}", field=f"clearances[{index}]",
                         fix="widen the bracket [lo, hi]")
    while b - a > t:
        mid = (a + b) / 2
        if ok(mid) == at_a:
            a = mid
        else:
            b = mid
    return a, b, at_a
