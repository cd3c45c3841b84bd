"""The verification stage (paper §6–7): plan file → per critical point, per PNT step, a verdict.

For each ``[[pnt]]`` entry of a plan (one per critical point, chained: the last contact state of
one critical point's lattice is the first of the next) this module

1. enumerates the primitive contacts H_j at the critical point (:func:`fmkernel.plan.contacts_at`)
   and resolves the PNT's contact references (:func:`resolve_contact`);
2. builds the PNT (:mod:`fmkernel.pnt`): target poses from virtual constraints, or dX_0 plus
   command velocities by ray shooting;
3. builds R_0 (:func:`fmkernel.uncertainty.initial_region`, centred on dX_0, on the C-surfaces of
   C_0) and the velocity error ε_v (:func:`velocity_error`);
4. runs the sound forward projection (:func:`fmkernel.sound_proj.verify_pnt`: every undesired
   contact of every step excluded with an LP infeasibility proof — a Farkas vector in certified
   mode — or listed with a witness trajectory; landing within the new contact's extent; R_i
   clear of the new contact) and/or the paper's Forward-Proj
   (:func:`fmkernel.forward_proj.forward_proj_pnt`, its LP test and the reachable poses it
   leaves out, :func:`fmkernel.forward_proj.paper_misses`);
5. reports the applied-wrench constraints (paper §7, :func:`fmkernel.wrench.
   wrench_constraints_for_state`) of every traversed contact state;
6. optionally (``legal=True``) the LEGAL cells each possible contact's hit poses meet.

A possible contact's witness is taken, when one exists, from the same projection with an inner
cone (:func:`inner_cone`), so that its velocity is admissible; see ``docs/verify.md``.

Everything here is pure (no printing); :mod:`fmkernel.cli.verify_cmd` prints.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .forward_proj import (
    ForwardProjStep,
    PaperMiss,
    forward_proj_pnt,
    initial_paper_region,
    paper_misses,
    verify_forward,
)
from .lp import LPProblem, LPResult
from .numbers import Mode, format_number
from .plan import Assembly, Plan, PNTSpec, Pose, contacts_at, load_assembly
from .pnt import PNT, pnt_from_rays, pnt_from_virtual_constraints, surface_row
from .polytope import HPolytope
from .sound_proj import (
    ContactCheck,
    ContactVerdict,
    LiftedRegion,
    StepReport,
    sound_step,
    verify_pnt,
    verify_step,
)
from .space import Space
from .uncertainty import (
    VelocityCone,
    VelocityError,
    as_vector,
    initial_region,
    pose_indices,
    sqrt_upper,
    tangent_velocity,
)

__all__ = [
    "CriticalPointReport",
    "Method",
    "PaperStepReport",
    "StateWrench",
    "VerifyReport",
    "carried_region",
    "certificate_items",
    "contact_polytopes",
    "critical_pose_shift",
    "inner_cone",
    "legal_cells_met",
    "num",
    "require_uncertainty",
    "resolve_contact",
    "step_failures",
    "uncertainty_region",
    "velocity_error",
    "verdict_of",
    "verify_critical_point",
    "verify_plan",
]


class Method(enum.Enum):
    """Which forward projection decides the verdict."""

    PAPER = "paper"   #: the paper's Forward-Proj (can miss reachable poses, DESIGN §6)
    SOUND = "sound"   #: the lifted-LP projection that contains every trajectory
    BOTH = "both"     #: both; the plan verifies only if both say so


@dataclass(frozen=True, eq=False)
class PaperStepReport:
    """The paper's Forward-Proj for one step: FORWARD_i, the LP test F_i ∩ H_j per undesired
    contact (``possible[label]`` True when feasible) and the reachable poses F_i leaves out."""

    step: ForwardProjStep
    results: Mapping[str, LPResult]
    misses: tuple[PaperMiss, ...]

    @property
    def possible(self) -> dict[str, bool]:
        return {lab: r.feasible for lab, r in self.results.items()}

    @property
    def ok(self) -> bool:
        return not any(self.possible.values())


@dataclass(frozen=True, eq=False)
class StateWrench:
    """Applied-wrench constraints (paper §7) of one traversed contact state, or why there are
    none (``reason``)."""

    state: tuple[str, ...]
    constraints: Any
    reason: str


@dataclass(frozen=True, eq=False)
class CriticalPointReport:
    """Verification of the PNT through one critical point.

    ``paper`` is None when the paper's method was not asked for; ``paper_error`` says why it
    could not be applied (e.g. a PNT that starts in contact) when it was asked for with
    ``both``.  ``R0`` is the start region: the PNT's own pose-error box (an HPolytope), or, when
    ``carried_from`` is the index of the previous PNT, the region R_m that PNT ended in,
    expressed about this critical point (a :class:`~fmkernel.sound_proj.LiftedRegion`,
    :func:`carried_region`).
    """

    critical_point: str
    contacts: Mapping[str, Any]
    pnt: PNT
    R0: HPolytope | LiftedRegion
    error: VelocityError
    sound: tuple[StepReport, ...] | None
    paper: tuple[PaperStepReport, ...] | None
    paper_error: str
    wrench: tuple[StateWrench, ...]
    legal: Mapping[tuple[int, str], tuple[str, ...]] | None = None
    carried_from: int | None = None

    def undesired(self, i: int) -> dict[str, HPolytope]:
        """The undesired contact polytopes of step i (every contact not in C_{i+1})."""
        keep = self.pnt.states[i + 1]
        return {lab: pc.polytope() for lab, pc in self.contacts.items() if lab not in keep}


@dataclass(frozen=True, eq=False)
class VerifyReport:
    """The verification of a plan (every ``[[pnt]]``)."""

    plan: Plan
    mode: Mode
    method: Method
    certify: bool
    critical_points: tuple[CriticalPointReport, ...]

    @property
    def ok(self) -> bool:
        for cp in self.critical_points:
            if cp.sound is not None and not all(s.ok for s in cp.sound):
                return False
            if cp.paper is not None and not all(s.ok for s in cp.paper):
                return False
        return True


# ---------------------------------------------------------------------------------------------
def _field(i: int, rest: str) -> str:
    return f"pnt[{i}].{rest}"


def resolve_contact(ref: str, contacts: Sequence[Any], *, field: str = "pnt") -> Any:
    """The primitive contact a plan refers to.

    ``ref`` is a contact id as ``fmkernel contacts`` prints it (``"P2"``, a piece ``"P3.1"``), or
    a feature pair ``"A ~ B"`` of full feature names (``"peg.V2 ~ slot.E6"``, either order),
    optionally with a piece suffix ``"#1"``.  A pair that names several pieces is ambiguous.
    """
    by_id = {pc.id: pc for pc in contacts}
    if ref in by_id:
        return by_id[ref]
    if "~" not in ref:
        raise InputError(f"no contact {ref!r} at this critical point", field=field,
                         fix=f"use an id ({', '.join(by_id)}) or a feature pair 'A ~ B'")
    piece: str | None = None
    text = ref
    if "#" in ref:
        text, piece = ref.split("#", 1)
    a, b = (s.strip() for s in text.split("~", 1))
    hits = [pc for pc in contacts if {pc.moving, pc.stationary} == {a, b}]
    if piece is not None:
        hits = [pc for pc in hits if pc.piece == piece.strip() or
                pc.id.endswith("." + piece.strip())]
    if not hits:
        pairs = ", ".join(f"{pc.moving} ~ {pc.stationary}" for pc in contacts)
        raise InputError(f"no contact between {a} and {b} at this critical point", field=field,
                         fix=f"the contacts are: {pairs}")
    if len(hits) > 1:
        raise InputError(f"{ref!r} names {len(hits)} contacts ({', '.join(p.id for p in hits)})",
                         field=field, fix="use the contact id or add a piece suffix '#1'")
    return hits[0]


def contact_polytopes(contacts: Sequence[Any]) -> dict[str, HPolytope]:
    """H_j by contact id."""
    return {pc.id: pc.polytope() for pc in contacts}


def _pose_vec(space: Space, pairs: Sequence[tuple[str, Fraction]], mode: Mode) -> np.ndarray:
    pidx = pose_indices(space)
    names = [space.names[c] for c in pidx]
    vals: list[Any] = [Fraction(0)] * len(pidx)
    for k, q in pairs:
        vals[names.index(k)] = q
    return as_vector(vals, mode)


def velocity_error(plan: Plan, space: Space) -> VelocityError:
    """ε_v from ``[uncertainty]``: a constant half-angle, or a direction table.

    A table ``[(d_1, ε_1), ...]`` is read as the function ε_v(u) = ε_j of the entry whose
    direction is closest to ±u (largest ``|cos|``), with ``max_half_angle = max ε_j`` for the
    sound method.
    """
    u = plan.uncertainty
    if u is None:
        raise InputError("the plan has no [uncertainty] table", source=plan.source,
                         field="uncertainty",
                         fix="add [uncertainty] with pose_error and velocity_error_deg")
    if u.velocity_half_angle is not None:
        return VelocityError(half_angle=u.velocity_half_angle)
    dirs = [(np.array([float(x) for x in _pose_vec(space, e.direction, Mode.FLOAT)]),
             float(e.angle_rad)) for e in u.velocity_table]
    dirs = [(d / np.linalg.norm(d), a) for d, a in dirs]

    def eps(uvec: np.ndarray) -> float:
        un = uvec / max(float(np.linalg.norm(uvec)), 1e-300)
        return max(dirs, key=lambda da: abs(float(da[0] @ un)))[1]

    return VelocityError(func=eps, max_half_angle=max(e.angle_rad for e in u.velocity_table))


def uncertainty_region(plan: Plan, space: Space, pnt: PNT, contacts: Mapping[str, HPolytope],
                       mode: Mode, pose_error: Sequence[tuple[str, Fraction]] | None = None
                       ) -> HPolytope:
    """R_0: the pose-error box about dX_0 with the tolerance bounds (paper §6), on the
    C-surfaces (and extents) of the initial contact state C_0.  ``pose_error``: the PNT's own
    half-widths (default ``[uncertainty] pose_error``)."""
    u = plan.uncertainty
    assert u is not None
    h = _pose_vec(space, u.pose_error if pose_error is None else pose_error, mode)
    R0 = initial_region(space, h, pnt.targets[0], mode)
    if pnt.states[0]:
        R0 = R0.intersect(*[contacts[c].to_mode(mode) for c in pnt.states[0]])
    return R0


def _build_pnt(spec: PNTSpec, i: int, space: Space, contacts: Sequence[Any],
               polys: Mapping[str, HPolytope], mode: Mode) -> PNT:
    def ids(st: Sequence[str], j: int) -> tuple[str, ...]:
        return tuple(resolve_contact(r, contacts, field=_field(i, f"states[{j}][{k}]")).id
                     for k, r in enumerate(st))

    if spec.goal is not None:
        raise InputError(f"pnt[{i}] names only its goal state: its path is searched by "
                         "fmkernel plan, not by the verification stage",
                         field=_field(i, "goal"),
                         fix="run fmkernel plan, or give states with virtual constraints or "
                             "start + velocities")
    states = [ids(st, j) for j, st in enumerate(spec.states)]
    try:
        if spec.start is not None:
            pnt = pnt_from_rays(space, polys, _pose_vec(space, spec.start, mode),
                                [_pose_vec(space, v, mode) for v in spec.velocities],
                                initial_state=states[0] if states else (), mode=mode)
            if len(states) > 1 and [set(s) for s in states] != [set(s) for s in pnt.states]:
                raise InputError(f"the velocities make the contact states {list(pnt.states)}, "
                                 f"not the {states} given", field="states",
                                 fix="correct states or the velocities (or give only C_0)")
            return pnt
        virtual = []
        for j, lst in enumerate(spec.virtual):
            rows: list[tuple[Any, Any]] = []
            for k, vc in enumerate(lst):
                if vc.contact is not None:
                    pc = resolve_contact(vc.contact, contacts,
                                         field=_field(i, f"virtual[{j}][{k}].contact"))
                    N, D = surface_row(polys[pc.id], pc.id, mode)
                    pidx = pose_indices(space)
                    rows.append((N[pidx], D + as_vector([vc.offset], mode)[0]))
                else:
                    rows.append((dict(vc.row), as_vector([vc.d], mode)[0]))
            virtual.append(rows)
        return pnt_from_virtual_constraints(space, polys, states, virtual, mode=mode)
    except InputError as e:
        if e.field is not None and e.field.startswith("pnt["):
            raise
        raise e.with_context(field_prefix=f"pnt[{i}]") from None


def _contact_point(pc: Any) -> np.ndarray:
    f = pc.features
    for side in ("moving", "stationary"):
        if f[side].get("kind") == "vertex":
            return np.array([float(x) for x in f[side]["position"]])
    # edge–edge: the point of the stationary edge closest to the moving edge's line
    a0, a1 = (np.array([float(x) for x in f["moving"][k]]) for k in ("p0", "p1"))
    b0, b1 = (np.array([float(x) for x in f["stationary"][k]]) for k in ("p0", "p1"))
    da, db, w = a1 - a0, b1 - b0, b0 - a0
    M = np.array([[da @ da, -(da @ db)], [da @ db, -(db @ db)]])
    try:
        _, t = np.linalg.solve(M, np.array([da @ w, db @ w]))
    except np.linalg.LinAlgError:
        t = 0.5
    return np.asarray(b0 + min(max(t, 0.0), 1.0) * db)


def _state_wrench(plan: Plan, space: Space, contacts: Mapping[str, Any],
                  state: tuple[str, ...], v: np.ndarray | None) -> StateWrench:
    from .wrench import WrenchContact, wrench_constraints_for_state

    mu = plan.uncertainty.mu if plan.uncertainty is not None else None
    if not state:
        return StateWrench(state, None, "free space: no contact to maintain or jam")
    if mu is None:
        return StateWrench(state, None, "no friction coefficient: add mu to [uncertainty]")
    if v is None:
        return StateWrench(state, None, "no sliding velocity in this state")
    pidx = pose_indices(space)
    normals = [np.array([float(x) for x in contacts[c].row]) for c in state]
    vt = tangent_velocity(space, np.array([float(x) for x in v]), normals, Mode.FLOAT)[pidx]
    if float(np.linalg.norm(vt)) < 1e-12:
        return StateWrench(state, None, "the command velocity does not slide in this state")
    ref = np.array([float(x) for x in next(iter(contacts.values())).reference_point])
    wcs = []
    for c in state:
        pc = contacts[c]
        N = np.array([float(x) for x in pc.row])[pidx]
        pt = _contact_point(pc)
        r = pt - ref
        if plan.planar:
            n = N[:2]
            vel = np.array([vt[0] - vt[2] * r[2], vt[1] + vt[2] * r[0]])
            wcs.append(WrenchContact(point=[pt[0], pt[2]], normal=list(n), velocity=list(vel)))
        else:
            n = N[:3]
            vel = vt[:3] + np.cross(vt[3:6], r)
            wcs.append(WrenchContact(point=list(pt), normal=list(n), velocity=list(vel)))
        # the linearized motion keeps the gap: remove float noise along the normal
        vel -= n * (vel @ n) / (n @ n)
        if float(np.linalg.norm(vel)) <= 1e-9 * float(np.linalg.norm(vt)):
            return StateWrench(state, None, f"contact {c} pivots (no sliding velocity at the "
                               "contact point): the sliding analysis of §7 does not apply")
        wcs[-1] = WrenchContact(point=wcs[-1].point, normal=list(n), velocity=list(vel))
    origin = [ref[0], ref[2]] if plan.planar else list(ref)
    try:
        cons = wrench_constraints_for_state(wcs, mu, planar=plan.planar, origin=origin,
                                            mode=Mode.FLOAT)
    except InputError as e:
        return StateWrench(state, None, f"no wrench constraints: {e.message}")
    return StateWrench(state, cons, "")


def legal_cells_met(asm: Assembly, cp_id: str, sound: Sequence[StepReport],
                    polys: Mapping[str, HPolytope], undesired: Sequence[Sequence[str]], *,
                    mode: Mode, backend: str | None = None
                    ) -> dict[tuple[int, str], tuple[str, ...]]:
    """For every possible undesired contact (step i, label): the LEGAL cells
    (:func:`fmkernel.legal.legal_at`) that ``F_i ∩ H_j`` meets, one LP per cell.

    Empty means every reachable hit pose lies outside LEGAL — inside an overlap of the parts
    (another contact would be made first) or outside LEGAL's neighbourhood box, where the cells
    say nothing.  The verdict is not changed (reported only).
    """
    from .legal import legal_at
    from .lp import solve

    cells = legal_at(asm, cp_id, mode).cells
    out: dict[tuple[int, str], tuple[str, ...]] = {}
    for i, rep in enumerate(sound):
        F = rep.step.F.lifted
        for c in rep.contacts:
            if c.verdict is not ContactVerdict.POSSIBLE or c.label not in undesired[i]:
                continue
            met = []
            for cell in cells:
                P = F.intersect(polys[c.label].to_mode(mode), cell.polytope.to_mode(mode))
                if solve(P.to_lp(), backend=backend).feasible:
                    met.append(cell.id)
            out[(i, c.label)] = tuple(met)
    return out


def verify_critical_point(plan: Plan | Assembly, index: int, *, mode: Mode = Mode.FLOAT,
                          method: Method = Method.SOUND, certify: bool = False,
                          backend: str | None = None, legal: bool = False,
                          error: VelocityError | None = None,
                          previous: CriticalPointReport | None = None) -> CriticalPointReport:
    """Verify ``plan.pnt[index]`` (paper §6) — see the module docstring for the steps.

    ``previous``: the report of ``plan.pnt[index − 1]``.  The PNT must start in the contact
    state that one ended in, and it starts from the region that one ended in
    (:func:`carried_region`) unless it has its own ``pose_error``.

    ``error``: a velocity error ε_v to use instead of the plan's (the Python form: any
    ``VelocityError``, e.g. ``VelocityError(func=…, max_half_angle=…)``).

    ``legal``: also report, for each possible undesired contact, the LEGAL cells its hit poses
    meet (:func:`legal_cells_met`)."""
    asm = plan if isinstance(plan, Assembly) else load_assembly(plan)
    pl = asm.plan
    spec = pl.pnt[index]
    contacts = contacts_at(asm, spec.critical_point, mode)
    if not contacts:
        raise InputError(f"no primitive contacts at critical point {spec.critical_point!r}",
                         source=pl.source, field=_field(index, "critical_point"),
                         fix="choose a critical point where the parts touch")
    space = contacts[0].space
    polys = contact_polytopes(contacts)
    by_id = {pc.id: pc for pc in contacts}
    R0: HPolytope | LiftedRegion
    carried = previous is not None and spec.pose_error is None
    try:
        pnt = _build_pnt(spec, index, space, contacts, polys, mode)
        err = error if error is not None else velocity_error(pl, space)
        if previous is not None:
            last = _pairs(previous.contacts, previous.pnt.states[-1])
            if last != _pairs(by_id, pnt.states[0]):
                show = sorted(" ~ ".join(sorted(p)) for p in last)
                raise InputError(f"the chain breaks: PNT {index} starts in a state other than "
                                 f"the last state of PNT {index - 1} ({show})",
                                 field=_field(index, "states[0]"),
                                 fix="start each PNT in the last contact state of the previous "
                                     "one")
        if carried:
            assert previous is not None
            shift = critical_pose_shift(asm.critical_point(previous.critical_point).pose,
                                        asm.critical_point(spec.critical_point).pose, space,
                                        pl.planar, field=_field(index, "critical_point"))
            R0 = carried_region(previous, shift, space,
                                [polys[c] for c in pnt.states[0]], index=index, mode=mode,
                                backend=backend)
        else:
            R0 = uncertainty_region(pl, space, pnt, polys, mode, spec.pose_error)
    except InputError as e:
        raise e if e.source else InputError(e.message, source=pl.source, field=e.field,
                                            fix=e.fix) from None
    sound = None
    if method in (Method.SOUND, Method.BOTH):
        sound = _true_cone_witnesses(
            verify_pnt(R0, pnt, polys, err, certify=certify, backend=backend), R0, pnt, polys,
            err, backend)
    paper = None
    paper_error = ""
    if method in (Method.PAPER, Method.BOTH):
        try:
            if carried:
                raise InputError(f"PNT {index} starts from the region PNT {index - 1} ended in, "
                                 "not from the paper's free-space hyperrectangle R_0")
            h = _pose_vec(space, pl.uncertainty.pose_error if pl.uncertainty else (), mode)
            R0p = initial_paper_region(space, list(h), list(pnt.targets[0]), mode)
            steps = forward_proj_pnt(R0p, pnt, polys, err)
            reps = []
            for i, fst in enumerate(steps):
                und = {lab: H for lab, H in polys.items() if lab not in pnt.states[i + 1]}
                reps.append(PaperStepReport(fst, verify_forward(fst, und, certify=certify,
                                                                backend=backend),
                                            paper_misses(fst, err)))
            paper = tuple(reps)
        except InputError as e:
            if method is Method.PAPER:
                raise InputError(f"the paper's Forward-Proj does not apply: {e.message}",
                                 source=pl.source, field=_field(index, "states"),
                                 fix="use --method sound") from None
            paper_error = e.message
    wr = []
    for j, st in enumerate(pnt.states):
        v = pnt.velocities[j] if j < len(pnt.velocities) else pnt.velocities[-1]
        wr.append(_state_wrench(pl, space, by_id, st, v))
    cells = None
    if legal and sound is not None:
        und_ids = [[lab for lab in polys if lab not in pnt.states[i + 1]]
                   for i in range(len(pnt.velocities))]
        cells = legal_cells_met(asm, spec.critical_point, sound, polys, und_ids, mode=mode,
                                backend=backend)
    return CriticalPointReport(spec.critical_point, by_id, pnt, R0, err, sound, paper,
                               paper_error, tuple(wr), cells,
                               index - 1 if carried else None)


def inner_cone(K: VelocityCone) -> VelocityCone:
    """The cone generated by ``v ± (ρ_j / sqrt(n)) b_j``: a cross-polytope whose vertices lie
    within the true circular cone (``|ρ_j b_j| / sqrt(n) <= |v| tan ε``; exact mode divides by a
    rational upper bound of sqrt(n)), so every velocity of it is admissible."""
    m = K.generators.shape[0]
    n = m // 2
    if n <= 1:
        return K
    if K.mode is Mode.EXACT:
        f: Any = 1 / sqrt_upper(Fraction(n))
    else:
        f = 1 / math.sqrt(n) * (1 - 1e-12)
    G = np.array([K.v + (g - K.v) * f for g in K.generators], dtype=K.generators.dtype)
    return VelocityCone(G, K.v, K.tan_bound, K.mode, "inner cross-polytope (admissible)")


def _true_cone_witnesses(reports: tuple[StepReport, ...], R0: HPolytope | LiftedRegion, pnt: PNT,
                         polys: Mapping[str, HPolytope], err: VelocityError,
                         backend: str | None) -> tuple[StepReport, ...]:
    """Replace each possible contact's witness by one whose velocity lies in the true ε-cone
    when one exists: the same projection chained with :func:`inner_cone` (an inner
    approximation).  A contact reachable only through the outer cone keeps its witness, with
    ``in_velocity_cone`` False (possibly a false alarm of the outer approximation)."""
    if not any(c.verdict is ContactVerdict.POSSIBLE for r in reports for c in r.contacts):
        return reports
    region: Any = R0
    normals = [surface_row(polys[c], c, R0.mode)[0] for c in pnt.states[0]]
    out = []
    for i, rep in enumerate(reports):
        st = sound_step(region, pnt.velocities[i], polys[pnt.new_contacts[i]], err,
                        normals=normals, index=i, cone=inner_cone(rep.step.cone))
        region, normals = st.R_next, [*normals, st.target[0]]
        checks = []
        for c in rep.contacts:
            if c.verdict is ContactVerdict.POSSIBLE:
                inner = verify_step(st, {c.label: polys[c.label]}, backend=backend,
                                    error=err)[0]
                if inner.witness is not None:
                    c = ContactCheck(c.label, c.verdict, inner.witness, c.lp)
            checks.append(c)
        out.append(dataclasses.replace(rep, contacts=tuple(checks)))
    return tuple(out)


def _pairs(contacts: Mapping[str, Any], state: Sequence[str]) -> set[frozenset[str]]:
    return {frozenset((contacts[c].moving, contacts[c].stationary)) for c in state}


def critical_pose_shift(old: Pose, new: Pose, space: Space, planar: bool, *,
                        field: str = "pnt") -> np.ndarray:
    """ΔP over the pose variables: the twist about ``new`` of a pose is its twist about ``old``
    minus ΔP (paper §8: the last state of one lattice is the first of the next).

    A twist ``dX = [dx; δx]`` moves the reference point by dx and rotates about it by δx.  When
    both critical poses have the same orientation, the same pose of the moving part has
    ``dx' = dx − (t' − t)`` and ``δx' = δx``: ΔP is the translation between the critical poses
    on the translation variables (``dx dy dz``, planar ``dx dz``) and 0 on the rotation ones.

    Raises
    ------
    InputError
        The critical poses differ in orientation (the twist would have to be transported through
        the rotation: not supported), or, in planar mode, in y.
    """
    if old.rotation != new.rotation:
        raise InputError("carrying an uncertainty region between critical points whose "
                         "orientations differ is not supported (only pure translation between "
                         "critical points)", field=field,
                         fix="give this PNT its own pose_error, or place the critical points at "
                             "the same orientation")
    d = [Fraction(b) - Fraction(a) for a, b in zip(old.translation, new.translation,
                                                   strict=True)]
    if planar:
        if d[1] != 0:
            raise InputError(f"the critical points differ in y by {float(d[1])} in planar mode",
                             field=field, fix="give this PNT its own pose_error")
        trans = {"dx": d[0], "dz": d[2]}
    else:
        trans = {"dx": d[0], "dy": d[1], "dz": d[2]}
    mode = Mode.EXACT
    return as_vector([trans.get(space.names[c], Fraction(0)) for c in pose_indices(space)],
                     mode)


def carried_region(previous: CriticalPointReport, shift: np.ndarray, space: Space,
                   state: Sequence[HPolytope], *, index: int, mode: Mode,
                   backend: str | None = None) -> LiftedRegion:
    """The start region of a chained PNT: R_m of the previous PNT about the new critical pose.

    ``{y − ΔP : y ∈ R_m}`` (``shift`` = ΔP over the pose variables, :func:`critical_pose_shift`),
    intersected with the contact polytopes ``state`` of C_0 linearized at the new critical
    point (the state is the one R_m lies in; each linearization is first order).  R_m is the
    sound method's last ``R_next``, a lifted region; its auxiliary variables are renamed
    ``pnt<k>.<name>`` (k = index − 1) so that they do not clash with this PNT's.  Rows
    ``A_y y + A_a a <= b`` become ``A_y y' + A_a a <= b − A_y ΔP``.

    Raises
    ------
    InputError
        The previous PNT has no sound projection, the generalized spaces differ, or the carried
        region misses C_0's polytopes at the new critical point.
    """
    if previous.sound is None or not previous.sound:
        raise InputError(f"PNT {index} starts from the region PNT {index - 1} ended in, which "
                         "only the sound method computes", field=_field(index, "pose_error"),
                         fix="use --method sound or both, or give this PNT its own pose_error")
    Rm = previous.sound[-1].step.R_next
    if Rm.space.variables != space.variables:
        raise InputError(f"PNT {index - 1} and PNT {index} live in different generalized spaces "
                         f"({Rm.space.names} vs {space.names})",
                         field=_field(index, "pose_error"),
                         fix="give this PNT its own pose_error")
    P = Rm.lifted.to_mode(mode)
    n = space.dim
    aux = [dataclasses.replace(v, name=f"pnt{index - 1}.{v.name}")
           for v in P.space.variables[n:]]
    lifted_space = space.extend(aux)
    d = as_vector([0] * P.space.dim, mode)
    d[pose_indices(space)] = as_vector(list(shift), mode)

    def shifted(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        return b - (A @ d if A.shape[0] else np.zeros(0, dtype=b.dtype))

    rows_eq, rhs_eq = list(P.A_eq), list(shifted(P.A_eq, P.b_eq))
    rows_ub, rhs_ub = list(P.A_ub), list(shifted(P.A_ub, P.b_ub))
    lab_eq = [f"pnt{index - 1}: {x}" for x in (P.labels_eq or [""] * len(rows_eq))]
    lab_ub = [f"pnt{index - 1}: {x}" for x in (P.labels_ub or [""] * len(rows_ub))]
    pad = [_zero_like(mode)] * (lifted_space.dim - n)
    dt = object if mode is Mode.EXACT else float
    surfaces = []
    for H in state:                       # C_0's extents at the new critical point
        Hm = H.to_mode(mode)
        rows_ub += [np.array([*r, *pad], dtype=dt) for r in Hm.A_ub]
        rhs_ub += list(Hm.b_ub)
        lab_ub += list(Hm.labels_ub or [""] * Hm.A_ub.shape[0])
        surfaces += [(np.array([*r, *pad], dtype=dt), q, lab)
                     for r, q, lab in zip(Hm.A_eq, Hm.b_eq, Hm.labels_eq or [""] * len(Hm.b_eq),
                                          strict=True)]
    Q = HPolytope.build(lifted_space, A_eq=rows_eq, b_eq=rhs_eq, A_ub=rows_ub, b_ub=rhs_ub,
                        mode=mode, labels_eq=lab_eq, labels_ub=lab_ub)
    from .lp import LPStatus, solve

    if not solve(Q.to_lp(), backend=backend).feasible:
        raise InputError(f"the region PNT {index - 1} ended in lies outside the extent of the "
                         f"contact state C_0 of PNT {index} at its critical point",
                         field=_field(index, "states[0]"),
                         fix="give this PNT its own pose_error")
    # it must lie on C_0's C-surfaces as linearized at the new critical point
    for N, D, lab in surfaces:
        for sgn in (1, -1):
            res = solve(Q.to_lp(list(N * sgn)), backend=backend)
            gap = (res.objective - sgn * D) if res.status is LPStatus.OPTIMAL else None
            tol = 0 if mode is Mode.EXACT else 1e-9 * max(1.0, float(abs(D)))
            if gap is None or abs(gap) > tol:
                raise InputError(f"the region PNT {index - 1} ended in does not lie on the "
                                 f"C-surface {lab!r} of PNT {index}'s first state at its "
                                 "critical point (off by "
                                 f"{'unbounded' if gap is None else float(gap)}): the two "
                                 "linearizations differ (e.g. a contact whose rotation "
                                 "coefficients change with the translation)",
                                 field=_field(index, "states[0]"),
                                 fix="give this PNT its own pose_error")
    return LiftedRegion(space, Q)


def _zero_like(mode: Mode) -> Any:
    return Fraction(0) if mode is Mode.EXACT else 0.0


def require_uncertainty(plan: Plan) -> None:
    """Raise the plan's input error when it has no ``[uncertainty]`` table (R_0 and ε_v)."""
    if plan.uncertainty is None:
        raise InputError("the plan has no [uncertainty] table", source=plan.source,
                         field="uncertainty",
                         fix="add [uncertainty] with pose_error and velocity_error_deg")


def verify_plan(plan: Plan, *, mode: Mode = Mode.FLOAT, method: Method = Method.SOUND,
                certify: bool = False, backend: str | None = None,
                legal: bool = False, error: VelocityError | None = None) -> VerifyReport:
    """Verify every ``[[pnt]]`` of a plan, chained over the critical points.

    Raises
    ------
    InputError
        No ``[[pnt]]`` or ``[uncertainty]``; a contact reference that resolves to nothing; a
        chain whose last state (as feature pairs) is not the first state of the next PNT; any
        PNT construction error (wrong number of virtual constraints, a ray that reaches
        nothing, ...).
    """
    if not plan.pnt:
        raise InputError("the plan has no [[pnt]]", source=plan.source, field="pnt",
                         fix="add [[pnt]] tables (docs/plan-format.md)")
    require_uncertainty(plan)
    if certify:
        mode = Mode.EXACT
    asm = load_assembly(plan)
    reps: list[CriticalPointReport] = []
    for i in range(len(plan.pnt)):
        reps.append(verify_critical_point(asm, i, mode=mode, method=method, certify=certify,
                                          backend=backend, legal=legal, error=error,
                                          previous=reps[-1] if reps else None))
    return VerifyReport(plan, mode, method, certify, tuple(reps))


def certificate_items(report: VerifyReport) -> list[dict[str, Any]]:
    """``lp-feasibility`` certificate items (:func:`fmkernel.certificate.lp_item`) for every
    sound verdict of a certified report: the Farkas vector of each excluded contact and the
    witness point of each possible one, checkable by ``fmkernel check-certificate``."""
    from .certificate import lp_item

    if not report.certify:
        raise InputError("certificate items need certified mode", fix="run with --certify")
    items = []
    for k, cp in enumerate(report.critical_points):
        if cp.sound is None:
            continue
        for i, st in enumerate(cp.sound):
            und = cp.undesired(i)
            for chk in st.contacts:
                P = st.step.F.lifted.intersect(und[chk.label].to_mode(st.step.F.mode))
                prob: LPProblem = P.to_lp()
                items.append(lp_item(prob, chk.lp,
                                     f"pnt{k}/{cp.critical_point}/step{i}/{chk.label}"))
    return items


def num(x: Any, mode: Mode) -> str:
    """A number as a JSON string (``"p/q"`` in exact mode)."""
    if mode is Mode.EXACT and not isinstance(x, float):
        return format_number(Fraction(x))
    return repr(float(x) + 0.0)


def step_failures(cp: CriticalPointReport) -> tuple[str, ...]:
    """One line per reason the sound verification of ``cp`` fails, step by step, in check
    order (undesired contacts, landing extent, R_i clear of the new contact, approach)."""
    out = []
    for i, s in enumerate(cp.sound or ()):
        new = cp.pnt.new_contacts[i]
        for chk in s.contacts:
            if verdict_of(chk) == "possible":
                out.append(f"step {i}: undesired contact {chk.label} is possible")
        for e in s.extent:
            if not e.ok:
                out.append(f"step {i}: the landing on {new} can leave its extent ({e.label})")
        if not s.start_clear:
            out.append(f"step {i}: R_{i} is not clear of contact {new}")
        if not s.step.all_generators_approach:
            out.append(f"step {i}: some admissible velocity does not approach {new}")
    return tuple(out)


def verdict_of(chk: Any) -> str:
    """``"possible"`` / ``"excluded"`` of a sound contact check."""
    return "possible" if chk.verdict is ContactVerdict.POSSIBLE else "excluded"
