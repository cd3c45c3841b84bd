"""Sound forward projection and step verification (DESIGN §6, paper §6).

The paper's Forward-Proj (:mod:`fmkernel.forward_proj`) bounds the swept volume F_i by planes
Γ_g through facets g of R_i along one tilted velocity w_g; that plane supports the sweep only
when g ⊥ v, otherwise it cuts off reachable poses.  This module computes a forward projection
that provably contains every trajectory::

    F_i     = (R_i ⊕ K_i) ∩ {σ (N_{k+1} · y − D_{k+1}) <= 0}        (before the new contact)
    R_{i+1} = F_i ∩ {N_{k+1} · y = D_{k+1}}

with K_i a polyhedral cone containing every admissible velocity
(:func:`fmkernel.uncertainty.velocity_cone`).  Nothing is enumerated: F_i is kept *lifted*, as a
polytope over the generalized variables y (the names of the :class:`~fmkernel.space.Space`)
together with the start pose ``s<i>.<pose>`` and the cone multipliers ``lam<i>_<j> >= 0``::

    y_pose = s_pose + Σ_j lam_j k_j,pose,     y_tolerance = x_tolerance (shared variables),
    s ∈ R_i (its own lifted rows, with its pose columns renamed to s).

Chaining over steps just keeps adding variables.  Every question (does F_i meet H_j? does every
landing point lie inside the target's extent?) is one LP, exact in rationals in exact mode,
with a Farkas certificate in certified mode.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .lp import LPProblem, LPResult, LPStatus, solve
from .numbers import Mode, parse_exact
from .pnt import PNT, surface_row
from .polytope import HPolytope
from .space import Space, Variable
from .uncertainty import (
    VelocityCone,
    VelocityError,
    as_vector,
    dot,
    pose_indices,
    to_float,
    velocity_cone,
)

__all__ = [
    "ContactCheck",
    "ContactVerdict",
    "ExtentCheck",
    "LiftedRegion",
    "SoundStep",
    "StepReport",
    "Witness",
    "contains_point",
    "critical_half_angle",
    "critical_tan_squared",
    "lands_within_extent",
    "lifted_region",
    "sound_chain",
    "sound_step",
    "starts_before_contact",
    "verify_pnt",
    "verify_step",
]


@dataclass(frozen=True, eq=False)
class LiftedRegion:
    """The projection onto ``space`` of a polytope over ``space`` plus auxiliary variables.

    Attributes
    ----------
    space : Space
        The generalized space (pose then tolerance variables).
    lifted : HPolytope
        Over a space whose first ``space.dim`` variables are exactly ``space``'s.
    """

    space: Space
    lifted: HPolytope

    @property
    def mode(self) -> Mode:
        return self.lifted.mode

    @property
    def aux_names(self) -> tuple[str, ...]:
        return self.lifted.space.names[self.space.dim:]


def lifted_region(P: HPolytope) -> LiftedRegion:
    """An :class:`HPolytope` as a (trivially) lifted region."""
    return LiftedRegion(P.space, P)


@dataclass(frozen=True, eq=False)
class SoundStep:
    """One sound forward-projection step i (R_i → F_i → R_{i+1}).

    Attributes
    ----------
    index : int
    F : LiftedRegion
        Every point of every trajectory from R_i until it reaches the new C-surface.
    R_next : LiftedRegion
        F_i ∩ {N_{k+1} · y = D_{k+1}}: every landing point.
    cone : VelocityCone
    target : tuple (N, D)
        The new contact's C-surface row, oriented so that ``N · y <= D`` is "before the
        contact": for a contact polytope its separated side (the gap convention, fixed by the
        contact), for a bare plane ``(N, D)`` the side with ``N · w > 0`` for the command
        velocity.
    start_names, lambda_names : tuple of str
        Lifted variable names of the start pose and of the cone multipliers.
    all_generators_approach : bool
        True iff every generator of K_i moves toward the new C-surface (``N · k_j > 0``), so
        that every trajectory reaches it; False means some admissible velocity may slide
        parallel to or away from it (reported, F_i is still a sound superset).
    """

    index: int
    F: LiftedRegion
    R_next: LiftedRegion
    cone: VelocityCone
    target: tuple[np.ndarray, Any]
    start_names: tuple[str, ...]
    lambda_names: tuple[str, ...]
    all_generators_approach: bool


class ContactVerdict(enum.Enum):
    """Whether an undesired contact can occur during a step."""

    POSSIBLE = "possible"    #: F_i meets H_j: a witness trajectory is given
    EXCLUDED = "excluded"    #: F_i ∩ H_j is empty: the LP's infeasibility is the proof


@dataclass(frozen=True, eq=False)
class Witness:
    """A trajectory (start pose, velocity, hit pose, tolerance values) reaching a contact.

    ``velocity`` is ``Σ lam_j k_j`` ∈ K_i, scaled as the displacement: ``hit = start +
    velocity`` exactly (generalized coordinates; its tolerance part is 0).  ``angle`` is its
    float angle to the command velocity; ``in_velocity_cone`` tells whether ``angle <= ε``
    (False: the pose is reached only through the outer approximation of the cone; None: no
    velocity error was given to :func:`verify_step`).
    """

    start: np.ndarray
    velocity: np.ndarray
    hit: np.ndarray
    tolerances: dict[str, Any]
    angle: float
    in_velocity_cone: bool | None


@dataclass(frozen=True, eq=False)
class ContactCheck:
    """Verdict of one undesired contact in one step."""

    label: str
    verdict: ContactVerdict
    witness: Witness | None
    lp: LPResult


@dataclass(frozen=True, eq=False)
class ExtentCheck:
    """Whether every landing point satisfies one extent inequality ``a · y <= b`` of the target.

    ``maximum`` is max a·y over R_{i+1} (None when unbounded); ``witness`` a landing point
    violating the row when ``ok`` is False.
    """

    label: str
    ok: bool
    maximum: Any
    bound: Any
    witness: np.ndarray | None


# ---------------------------------------------------------------------------------------------
def _zero(mode: Mode) -> Any:
    return 0.0 if mode is Mode.FLOAT else Fraction(0)


def _descriptor(target: tuple[Any, Any] | HPolytope, space: Space,
                mode: Mode) -> tuple[np.ndarray, Any]:
    if isinstance(target, HPolytope):
        P = target.lift(space) if target.space != space else target
        if P.A_eq.shape[0] != 1:
            raise InputError(f"a contact polytope has {P.A_eq.shape[0]} equality rows",
                             fix="give the C-surface as one row (N, D)")
        P = P.to_mode(mode)
        return as_vector(P.A_eq[0], mode), P.b_eq[0]
    N, D = target
    Nv = as_vector(N, mode)
    if Nv.shape != (space.dim,):
        raise InputError(f"C-surface row has {Nv.shape[0]} entries for {space.dim} variables",
                         field="N", fix=f"give one coefficient per variable of {space.names}")
    Dv = as_vector([D], mode)[0]
    return Nv, Dv


def sound_step(R: LiftedRegion | HPolytope, v: Any, target: tuple[Any, Any] | HPolytope,
               error: VelocityError, *, normals: Sequence[Any] = (), index: int = 0,
               cone: VelocityCone | None = None) -> SoundStep:
    """One sound forward-projection step (DESIGN §6).

    Parameters
    ----------
    R : LiftedRegion or HPolytope
        R_i in the generalized space (its C-surface equalities included).
    v : array of shape (n_pose,) or (n,)
        The command velocity v_i (projected onto the tangent space of the active contacts).
    target : (N, D) or HPolytope
        The new primitive contact's C-surface ``N · X = D`` (an HPolytope: its equality row).
    error : VelocityError
    normals : sequence of arrays of shape (n,)
        N_1..N_k of the active contacts (the velocities stay tangent to them).
    index : int
        Step number i (names the lifted variables).
    cone : VelocityCone, optional
        A precomputed cone (default :func:`~fmkernel.uncertainty.velocity_cone`).

    Returns
    -------
    SoundStep
    """
    Rl = lifted_region(R) if isinstance(R, HPolytope) else R
    space, mode = Rl.space, Rl.mode
    K = cone if cone is not None else velocity_cone(space, v, error, normals, mode)
    N, D = _descriptor(target, space, mode)
    nv = dot(N, K.v)
    if nv == 0 or (mode is Mode.FLOAT and abs(nv) < 1e-14):
        raise InputError(f"step {index}: the command velocity is parallel to the new "
                         "C-surface and never reaches it", field=f"velocities[{index}]",
                         fix="choose a velocity with a component along the contact normal")
    if isinstance(target, HPolytope):
        # a contact polytope keeps the gap convention (row · X >= rhs is the separated side,
        # docs/contacts.md): the free side is fixed by the contact, not by the motion, so a
        # velocity that opens the gap does not approach, and an R_i on the penetrating side
        # does not start clear (it is not flipped into a "free side" of its own)
        N, D = -N, -D
    elif nv < 0:
        N, D = -N, -D
    approach = all(dot(N, k) > 0 for k in K.generators)
    pidx = pose_indices(space)
    old = Rl.lifted
    start_vars = tuple(Variable(f"s{index}.{space.names[c]}", kind="aux") for c in pidx)
    lam_vars = tuple(Variable(f"lam{index}_{j}", 0, None, kind="aux")
                     for j in range(K.generators.shape[0]))
    new_space = old.space.extend(start_vars + lam_vars)
    n_old, m = old.space.dim, new_space.dim
    n_p, n_l = len(pidx), len(lam_vars)
    dt = object if mode is Mode.EXACT else float
    z = _zero(mode)

    def widen(A: np.ndarray) -> np.ndarray:
        out = np.empty((A.shape[0], m), dtype=dt)
        out[:] = z
        if A.shape[0]:
            out[:, :n_old] = A
            # the start point carries R_i's pose constraints
            out[:, n_old:n_old + n_p] = A[:, pidx]
            out[:, pidx] = z
        return out

    Aeq_old, Aub_old = widen(old.A_eq), widen(old.A_ub)
    # y_pose - s_pose - Σ lam_j k_j,pose = 0
    motion = np.empty((n_p, m), dtype=dt)
    motion[:] = z
    for r, c in enumerate(pidx):
        motion[r, c] = z + 1
        motion[r, n_old + r] = z - 1
        for j in range(n_l):
            motion[r, n_old + n_p + j] = -K.generators[j, c]
    before = np.empty((1, m), dtype=dt)
    before[:] = z
    before[0, :space.dim] = N
    # the start pose variables must respect the space's pose bounds too
    lo, hi = space.bounds(mode)
    b_rows, b_rhs, b_lab = [], [], []
    for r, c in enumerate(pidx):
        for sgn, val, tag in ((1, hi[c], "+"), (-1, lo[c], "-")):
            if val is not None:
                row = np.empty(m, dtype=dt)
                row[:] = z
                row[n_old + r] = z + sgn
                b_rows.append(row)
                b_rhs.append(sgn * val)
                b_lab.append(f"s{index}.{space.names[c]}{tag}")
    A_eq = np.concatenate([Aeq_old, motion]) if Aeq_old.shape[0] else motion
    b_eq = list(old.b_eq) + [z] * n_p
    lab_eq = list(old.labels_eq or ("",) * old.A_eq.shape[0]) + [
        f"step{index}: motion {space.names[c]}" for c in pidx]
    A_ub = np.concatenate([Aub_old, before, *[r.reshape(1, m) for r in b_rows]])
    b_ub = [*old.b_ub, D, *b_rhs]
    lab_ub = [*(old.labels_ub or ("",) * old.A_ub.shape[0]),
              f"step{index}: before new contact", *b_lab]
    F = HPolytope.build(new_space, A_eq=A_eq, b_eq=b_eq, A_ub=A_ub, b_ub=b_ub, mode=mode,
                        labels_eq=lab_eq, labels_ub=lab_ub)
    surf = np.concatenate([A_eq, before])
    R_next = HPolytope.build(new_space, A_eq=surf, b_eq=[*b_eq, D], A_ub=A_ub, b_ub=b_ub,
                             mode=mode, labels_eq=[*lab_eq, f"step{index}: on new contact"],
                             labels_ub=lab_ub)
    return SoundStep(index, LiftedRegion(space, F), LiftedRegion(space, R_next), K, (N, D),
                     tuple(v.name for v in start_vars), tuple(v.name for v in lam_vars),
                     approach)


def sound_chain(R0: HPolytope | LiftedRegion, velocities: Sequence[Any],
                targets: Sequence[tuple[Any, Any] | HPolytope], error: VelocityError,
                *, initial_normals: Sequence[Any] = ()) -> tuple[SoundStep, ...]:
    """Chain sound steps: R_{i+1} of step i is the start region of step i + 1.

    Step i moves with ``velocities[i]`` tangent to ``initial_normals`` and to the C-surfaces of
    ``targets[:i]`` (the contacts established so far) until it reaches ``targets[i]``.
    """
    if len(velocities) != len(targets):
        raise InputError(f"{len(velocities)} velocities for {len(targets)} new contacts",
                         field="velocities", fix="give one command velocity per new contact")
    steps: list[SoundStep] = []
    region: LiftedRegion = lifted_region(R0) if isinstance(R0, HPolytope) else R0
    normals = [as_vector(n, R0.mode) for n in initial_normals]
    for i, (v, tgt) in enumerate(zip(velocities, targets, strict=True)):
        st = sound_step(region, v, tgt, error, normals=normals, index=i)
        steps.append(st)
        normals = [*normals, st.target[0]]
        region = st.R_next
    return tuple(steps)


# ---------------------------------------------------------------------------------------------
def _solve(P: HPolytope, objective: Any = None, *, certify: bool = False,
           backend: str | None = None) -> LPResult:
    return solve(P.to_lp(objective), backend=backend, certify=certify)


def _values(P: HPolytope, x: np.ndarray, names: Sequence[str]) -> np.ndarray:
    return np.array([x[P.space.index(n)] for n in names],
                    dtype=object if P.mode is Mode.EXACT else float)


def _witness(step: SoundStep, P: HPolytope, x: np.ndarray, error: VelocityError | None) -> Witness:
    space, mode = step.F.space, step.F.mode
    pidx = pose_indices(space)
    hit = _values(P, x, space.names)
    start = hit.copy()
    start[pidx] = _values(P, x, step.start_names)
    lam = _values(P, x, step.lambda_names)
    vel = np.empty(space.dim, dtype=hit.dtype)
    vel[:] = _zero(mode)
    for j, lj in enumerate(lam):
        vel = vel + step.cone.generators[j] * lj
    vf, cf = to_float(vel), to_float(step.cone.v)
    nv = float(np.linalg.norm(vf))
    angle = 0.0 if nv == 0 else math.acos(max(-1.0, min(1.0, float(vf @ cf) / (
        nv * float(np.linalg.norm(cf))))))
    inside = None if error is None else angle <= float(error.bound()) + 1e-12
    tol = {space.names[c]: hit[c] for c in range(space.dim) if c not in pidx}
    return Witness(start, vel, hit, tol, angle, inside)


def verify_step(step: SoundStep, undesired: Mapping[str, HPolytope] | Sequence[HPolytope],
                *, certify: bool = False, backend: str | None = None,
                error: VelocityError | None = None) -> tuple[ContactCheck, ...]:
    """Test F_i against every undesired primitive contact polytope H_j (paper §6).

    Parameters
    ----------
    step : SoundStep
    undesired : mapping label → HPolytope, or sequence (labelled by position)
        Polytopes over (a subset of) the generalized space.
    certify : bool
        Certified mode: every verdict checked in exact arithmetic, with a Farkas vector
        for each emptiness proof (:func:`fmkernel.lp.solve`).
    backend : str, optional
        LP backend (default ``highs`` in float mode, ``cdd-gmp`` in exact mode).
    error : VelocityError, optional
        Used only to report whether a witness velocity lies inside the true ε-cone.

    Returns
    -------
    tuple of ContactCheck
        POSSIBLE with a :class:`Witness` (start pose, velocity, hit pose, tolerance values), or
        EXCLUDED with the infeasible LP result as the proof.
    """
    items = undesired.items() if isinstance(undesired, Mapping) else (
        (f"H{j}", H) for j, H in enumerate(undesired))
    out = []
    F = step.F.lifted
    for label, H in items:
        if H.mode is not F.mode:
            H = H.to_mode(F.mode)
        P = F.intersect(H)
        res = _solve(P, certify=certify, backend=backend)
        if res.status in (LPStatus.FEASIBLE, LPStatus.OPTIMAL, LPStatus.UNBOUNDED):
            if res.witness is None:
                raise InputError(f"the LP backend gave no witness point for {label}")
            out.append(ContactCheck(label, ContactVerdict.POSSIBLE,
                                    _witness(step, P, np.asarray(res.witness), error), res))
        elif res.status is LPStatus.INFEASIBLE:
            out.append(ContactCheck(label, ContactVerdict.EXCLUDED, None, res))
        else:
            raise InputError(f"LP backend failed on contact {label}: {res.message}",
                             fix="try backend='cdd-gmp' or certified mode")
    return tuple(out)


def lands_within_extent(step: SoundStep, target: HPolytope, *, certify: bool = False,
                        backend: str | None = None) -> tuple[ExtentCheck, ...]:
    """Does every trajectory that reaches the target C-surface land inside its extent?

    For each inequality row ``a · y <= b`` of ``target`` (the contact's extent), maximize
    ``a · y`` over R_{i+1} by LP; the row holds for every landing point iff the maximum is
    ``<= b`` (exactly, in exact mode).
    """
    R = step.R_next.lifted
    H = target.to_mode(R.mode).lift(step.F.space) if target.space != step.F.space else \
        target.to_mode(R.mode)
    out = []
    for r in range(H.A_ub.shape[0]):
        a, b = H.A_ub[r], H.b_ub[r]
        c = np.empty(R.space.dim, dtype=object if R.mode is Mode.EXACT else float)
        c[:] = _zero(R.mode)
        c[:step.F.space.dim] = -a
        res = _solve(R, list(c), certify=certify, backend=backend)
        label = (H.labels_ub[r] if H.labels_ub else "") or f"extent row {r}"
        if res.status is LPStatus.UNBOUNDED:
            out.append(ExtentCheck(label, False, None, b, None))
        elif res.status is LPStatus.OPTIMAL and res.witness is not None:
            x = np.asarray(res.witness)
            y = _values(R, x, step.F.space.names)
            val = dot(as_vector(a, R.mode), y)
            ok = val <= b if R.mode is Mode.EXACT and not isinstance(val, float) else (
                float(val) <= float(b) + 1e-9)
            out.append(ExtentCheck(label, bool(ok), val, b, None if ok else y))
        elif res.status is LPStatus.INFEASIBLE:
            out.append(ExtentCheck(label, True, None, b, None))   # nothing lands at all
        else:
            raise InputError(f"LP backend failed on extent row {label}: {res.message}")
    return tuple(out)


def contains_point(region: LiftedRegion, point: Sequence[Any], *,
                   backend: str | None = None) -> bool:
    """Is ``point`` (generalized coordinates) in the projection of a lifted region? (one LP)"""
    P = region.lifted
    mode = P.mode
    x = as_vector(point, mode)
    if x.shape != (region.space.dim,):
        raise InputError(f"point has {x.shape[0]} coordinates for {region.space.dim}")
    eq = []
    for c in range(region.space.dim):
        row: list[Any] = [_zero(mode)] * P.space.dim
        row[c] = _zero(mode) + 1
        eq.append((row, x[c]))
    fix = HPolytope.build(P.space, A_eq=[r for r, _ in eq], b_eq=[b for _, b in eq], mode=mode)
    res = _solve(P.intersect(fix), backend=backend)
    if res.status is LPStatus.ERROR:
        raise InputError(f"LP backend failed: {res.message}")
    return res.feasible


def critical_half_angle(R0: HPolytope, v: Any, target: tuple[Any, Any] | HPolytope,
                        undesired: HPolytope, *, lo: Any = 0, hi: Any = "1.5",
                        tol: Any = "1e-12", normals: Sequence[Any] = ()) -> Fraction:
    """The smallest constant half-angle ε at which ``undesired`` becomes reachable (bisection).

    Reachability is monotone in ε (a wider cone sweeps a larger F_i).  Each probe is one sound
    step plus one LP in the mode of ``R0`` (exact mode: rational cone, cdd-gmp).  Returns the
    upper end of the final bracket ``[a, b]`` with ``b − a <= tol``: at b the contact is
    possible, at a it is excluded.

    Raises
    ------
    InputError
        If the contact is already reachable at ``lo`` or still unreachable at ``hi``.
    """
    a, b, t = parse_exact(lo), parse_exact(hi), parse_exact(tol)

    def possible(eps: Fraction) -> bool:
        st = sound_step(R0, v, target, VelocityError(half_angle=eps), normals=normals)
        return verify_step(st, {"u": undesired})[0].verdict is ContactVerdict.POSSIBLE

    if possible(a):
        raise InputError(f"the contact is already reachable at ε = {float(a)}", field="lo")
    if not possible(b):
        raise InputError(f"the contact is not reachable at ε = {float(b)}", field="hi")
    while b - a > t:
        mid = (a + b) / 2
        if possible(mid):
            b = mid
        else:
            a = mid
    return b


def starts_before_contact(R: LiftedRegion | HPolytope, step: SoundStep, *,
                          certify: bool = False, backend: str | None = None) -> bool:
    """True iff all of R_i lies on the free side ``N · y <= D`` of the step's new C-surface
    (max of ``N · y`` over R_i by LP, exact in exact mode)."""
    P = R.lifted if isinstance(R, LiftedRegion) else R
    N, D = step.target
    c = np.empty(P.space.dim, dtype=object if P.mode is Mode.EXACT else float)
    c[:] = _zero(P.mode)
    c[:step.F.space.dim] = -N
    res = _solve(P, list(c), certify=certify, backend=backend)
    if res.status is LPStatus.INFEASIBLE:
        return True
    if res.status is not LPStatus.OPTIMAL or res.witness is None:
        return False
    y = _values(P, np.asarray(res.witness), step.F.space.names)
    val = dot(N, y)
    return bool(val <= D) if P.mode is Mode.EXACT else float(val) <= float(D) + 1e-9


@dataclass(frozen=True, eq=False)
class StepReport:
    """Verification of one PNT step by the sound method.

    ``ok`` iff every undesired contact is excluded, every landing point lies within the new
    contact's extent, every generator of K_i approaches the new C-surface, and R_i lies
    entirely before it (``start_clear``).
    """

    step: SoundStep
    contacts: tuple[ContactCheck, ...]
    extent: tuple[ExtentCheck, ...]
    start_clear: bool

    @property
    def ok(self) -> bool:
        return (all(c.verdict is ContactVerdict.EXCLUDED for c in self.contacts)
                and all(e.ok for e in self.extent) and self.step.all_generators_approach
                and self.start_clear)


def verify_pnt(R0: HPolytope | LiftedRegion, pnt: PNT, contacts: Mapping[str, HPolytope],
               error: VelocityError, *, certify: bool = False,
               backend: str | None = None) -> tuple[StepReport, ...]:
    """Verify a PNT (paper §6) with the sound forward projection, chained over its steps.

    Step i starts in R_i (R_0 given, in the state ``pnt.states[0]``; a lifted R_0 is the region
    a previous PNT ended in, see :func:`fmkernel.verify.carried_region`), moves with
    ``pnt.velocities[i]`` until the C-surface of ``pnt.new_contacts[i]``; the undesired contacts
    are all those of ``contacts`` not in ``pnt.states[i + 1]``.
    """
    mode = R0.mode
    init = [surface_row(contacts[c], c, mode)[0] for c in pnt.states[0]]
    steps = sound_chain(R0, list(pnt.velocities), [contacts[c] for c in pnt.new_contacts],
                        error, initial_normals=init)
    out = []
    start: LiftedRegion = lifted_region(R0) if isinstance(R0, HPolytope) else R0
    for i, st in enumerate(steps):
        clear = starts_before_contact(start, st, certify=certify, backend=backend)
        start = st.R_next
        undesired = {lab: H for lab, H in contacts.items() if lab not in pnt.states[i + 1]}
        checks = verify_step(st, undesired, certify=certify, backend=backend, error=error)
        ext = lands_within_extent(st, contacts[pnt.new_contacts[i]], certify=certify,
                                  backend=backend)
        out.append(StepReport(st, checks, ext, clear))
    return tuple(out)


def critical_tan_squared(R: LiftedRegion | HPolytope, v: Any,
                         target: tuple[Any, Any] | HPolytope, undesired: HPolytope, *,
                         normals: Sequence[Any] = (), backend: str | None = None) -> Any:
    """tan² ε* of the least half-angle ε* at which ``undesired`` becomes reachable — exactly.

    Only for one lateral dimension (the tangent space of the state is 2-D: e.g. 2 pose dofs in
    free space, or planar mode with one contact), where the polyhedral cone is the circular cone
    itself.  With ``w = σ v + ℓ b`` (b spanning the lateral space) a trajectory needs
    ``tan ε >= |ℓ| |b| / (σ |v|)``: minimizing the ratio over ``x ∈ R_i``, ``σ >= 0`` and a hit
    ``Y = x + w ∈ H ∩ {before the target}`` is a linear-fractional program, solved as one LP by
    the Charnes–Cooper substitution ``α = 1/σ, x' = α x, Y' = α Y, y' = ℓ/σ``::

        min u  s.t.  R_i(x') scaled by α,  Y' = x' + v + y' b (pose),  Y'_τ = x'_τ,
                     N · Y' <= α D,  H(Y') scaled by α,  |y'| <= u,  α >= 0,

    and ``tan² ε* = u*² |b|² / |v|²`` (a rational in exact mode).

    Returns
    -------
    Fraction, float or None
        None when no half-angle below π/2 reaches the contact.

    Raises
    ------
    InputError
        More than one lateral dimension (use :func:`critical_half_angle`).
    """
    from .uncertainty import nullspace, tangent_basis, tangent_velocity

    Rl = lifted_region(R) if isinstance(R, HPolytope) else R
    space, mode = Rl.space, Rl.mode
    P = Rl.lifted
    n = space.dim
    vt = tangent_velocity(space, v, normals, mode)
    T = tangent_basis(space, normals, mode)
    lateral = nullspace([vt, *list(nullspace(list(T), n, mode))], n, mode)
    if lateral.shape[0] != 1:
        raise InputError(f"the lateral space has dimension {lateral.shape[0]}: the exact "
                         "threshold needs exactly one", fix="use critical_half_angle")
    b = lateral[0]
    N, D = _descriptor(target, space, mode)
    if isinstance(target, HPolytope) or dot(N, vt) < 0:   # as in sound_step
        N, D = -N, -D
    H = undesired.to_mode(mode)
    H = H.lift(space) if H.space != space else H
    pidx = pose_indices(space)
    nz = P.space.dim
    ia, iy, iu = nz, nz + 1, nz + 2
    iY = nz + 3
    ncol = nz + 3 + n
    z = _zero(mode)
    rows_eq: list[list[Any]] = []
    rhs_eq: list[Any] = []
    rows_ub: list[list[Any]] = []
    rhs_ub: list[Any] = []

    def row() -> list[Any]:
        return [z] * ncol

    for A, bb, rows, rhs in ((P.A_eq, P.b_eq, rows_eq, rhs_eq), (P.A_ub, P.b_ub, rows_ub, rhs_ub)):
        for r in range(A.shape[0]):
            rr = row()
            rr[:nz] = list(A[r])
            rr[ia] = -bb[r]
            rows.append(rr)
            rhs.append(z)
    lo, hi = P.space.bounds(mode)
    for k in range(nz):
        for sgn, val in ((1, hi[k]), (-1, lo[k])):
            if val is not None:
                rr = row()
                rr[k] = z + sgn
                rr[ia] = -sgn * val
                rows_ub.append(rr)
                rhs_ub.append(z)
    for c in range(n):                      # Y' = x' + v + y' b (pose);  Y'_τ = x'_τ
        rr = row()
        rr[iY + c] = z + 1
        rr[c] = z - 1
        if c in pidx:
            rr[iy] = -b[c]
            rows_eq.append(rr)
            rhs_eq.append(vt[c])
        else:
            rows_eq.append(rr)
            rhs_eq.append(z)
    rr = row()
    rr[iY:iY + n] = list(N)
    rr[ia] = -D
    rows_ub.append(rr)
    rhs_ub.append(z)
    for A, bb, rows, rhs in ((H.A_eq, H.b_eq, rows_eq, rhs_eq), (H.A_ub, H.b_ub, rows_ub, rhs_ub)):
        for r in range(A.shape[0]):
            rr = row()
            rr[iY:iY + n] = list(A[r])
            rr[ia] = -bb[r]
            rows.append(rr)
            rhs.append(z)
    hlo, hhi = H.space.bounds(mode)
    for k in range(n):
        for sgn, val in ((1, hhi[k]), (-1, hlo[k])):
            if val is not None:
                rr = row()
                rr[iY + k] = z + sgn
                rr[ia] = -sgn * val
                rows_ub.append(rr)
                rhs_ub.append(z)
    for sgn in (1, -1):                     # |y'| <= u
        rr = row()
        rr[iy] = z + sgn
        rr[iu] = z - 1
        rows_ub.append(rr)
        rhs_ub.append(z)
    names = [*(f"x.{nm}" for nm in P.space.names), "alpha", "ylat", "u",
             *(f"Y.{nm}" for nm in space.names)]
    bounds: list[list[Any] | None] = [None] * ncol
    bounds[ia] = [0, None]
    bounds[iu] = [0, None]
    cost = row()
    cost[iu] = z + 1
    lp = LPProblem.build(names, A_eq=rows_eq, b_eq=rhs_eq, A_ub=rows_ub, b_ub=rhs_ub,
                         bounds=bounds, c=cost, mode=mode)
    res = solve(lp, backend=backend)
    if res.status is LPStatus.INFEASIBLE:
        return None
    if res.status is not LPStatus.OPTIMAL or res.witness is None:
        raise InputError(f"threshold LP failed: {res.status.value} {res.message}")
    w = res.witness
    if (w[ia] <= 0) if mode is Mode.EXACT else float(w[ia]) <= 1e-12:
        raise InputError("the threshold is approached only by infinitely long motions",
                         fix="bound the undesired contact polytope")
    u = w[iu]
    return u * u * dot(b, b) / dot(vt, vt)
