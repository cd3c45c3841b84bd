"""The path search of ``fmkernel plan`` (paper §5–6): a ``[[pnt]]`` that names only its goal
contact state gets its contact-state path, target poses and command velocities automatically.

The paper's designer (§6, §9) selects a path C_0 … C_m of the lattice, proposes target poses
dX_i in its states (the command velocities v_i follow, parallel to ``dX_{i+1} − dX_i``), and
verifies the PNT by forward projection; when an undesired contact is possible the PNT, the
clearances or the tolerances are modified.  This module automates the first two steps for
the path and leaves the third to the existing verification
(:func:`fmkernel.verify.verify_critical_point`, the sound projection):

1. **Candidate paths** (:func:`candidate_paths`).  A PNT's states only grow, one contact per
   step (C_{i+1} = C_i ∪ {H_{i+1}}, §6), so every path from the start state S to the goal G
   passes through sets S ⊂ C_1 ⊂ … ⊂ G and has exactly ``|G ∖ S|`` steps: all candidates are
   equally short.  They are enumerated in the lexicographic order of the contacts they add
   (the contact order of ``fmkernel contacts``), each intermediate set being a *contact state*
   of the lattice (``exact``: somewhere exactly these contacts are made, §5) and each step a
   lattice edge; at most ``max_paths`` are tried.
2. **Target poses** (:func:`robust_target`).  In every contact state C_i (i ≥ 1, and C_0 when
   it is not free space) the target pose is a point of the state's exact region at nominal
   tolerances that is as far as the uncertainty allows from every boundary the state must not
   cross: the largest scale s* of the R_0 box (the pose error half-widths h and the tolerance
   bounds ε) that fits, centred at the point, inside the extents of C_i's contacts and on the
   separated side of every other contact (their separation rows in the state's first exact
   LEGAL cell, :mod:`fmkernel.lattice`); then, for a unique point independent of the LP
   solver, the iterated midpoint of the poses keeping scale s*/2 (coordinate by coordinate:
   the midpoint of its range, fixed, then the next).  The pose is recorded as ``n_pose − k``
   virtual constraints on pose axes (paper §6, fig. 4b: the imaginary faces that pin the dofs
   the state's contacts leave free), each value rounded to 1e-6 and the other coordinates
   solved from the C-surfaces (:func:`pinned_target`; unrounded when rounding leaves an
   extent), so float, exact and certified runs build the same PNT.
3. **The approach pose** (:func:`approach_pose`).  When the path starts in free space (§6: "the
   initial target pose dX_0 serves as the approach position in free space"), dX_0 is the first
   contact state's target moved back along the translation part of the first contact's
   normal, to the linearized gap ``2 w`` where ``w`` is the reach of the R_0 box along that
   normal (the offset rounded to 1e-6): R_0 then clears the first contact by its own width.
   dX_0 must lie in free space (:func:`in_free_space`).  A PNT that continues the
   previous one (§8, the global transit; no own ``pose_error``) starts from the previous
   PNT's last target pose, carried to this critical point.
4. **Command velocities** ``v_i = dX_{i+1} − dX_i`` (§6, fig. 5a), tangent to C_i because both
   poses lie on C_i's C-surfaces.
5. **Verification** of each candidate in the run's mode; the first that verifies is the chosen
   path.  Every candidate tried is reported with the first failing check (its reason).

Everything here is pure; :mod:`fmkernel.pipeline` calls :func:`search_path`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .lattice import Cell, Contact, Lattice
from .lp import LPProblem, LPStatus, solve
from .numbers import Mode
from .plan import Assembly, PNTSpec, VirtualConstraintSpec, contacts_at
from .pnt import pinning_axes, target_pose
from .uncertainty import as_vector, dot, pose_indices
from .verify import (
    CriticalPointReport,
    critical_pose_shift,
    resolve_contact,
    step_failures,
    verify_critical_point,
)

__all__ = [
    "GRID",
    "Candidate",
    "PathSearch",
    "approach_pose",
    "box_reach",
    "candidate_paths",
    "in_free_space",
    "path_text",
    "pinned_target",
    "robust_target",
    "search_path",
]

#: target pose coordinates are rounded to this grid (plan length units / radians)
GRID = Fraction(1, 10**6)
#: the box scale is capped (a state whose region no uncertainty row bounds)
_SCALE_CAP = 10**6


@dataclass(frozen=True, eq=False)
class Candidate:
    """One candidate path of the search and its verdict.

    Attributes
    ----------
    states : tuple of tuple of str
        C_0 … C_m as contact ids.
    targets : tuple of ndarray of shape (n_pose,), or None
        dX_0 … dX_m (None when they could not be constructed).
    ok : bool
        The candidate's PNT verifies.
    reason : str
        The first failing check ("" when ``ok``).
    spec : PNTSpec or None
        The PNT in the virtual-constraint form of the plan file.
    report : CriticalPointReport or None
        Its verification (None when it could not be built).
    """

    states: tuple[tuple[str, ...], ...]
    targets: tuple[np.ndarray, ...] | None
    ok: bool
    reason: str
    spec: PNTSpec | None = None
    report: CriticalPointReport | None = None

    @property
    def velocities(self) -> tuple[np.ndarray, ...] | None:
        """v_i = dX_{i+1} − dX_i."""
        if self.targets is None:
            return None
        return tuple(self.targets[i + 1] - self.targets[i] for i in range(len(self.targets) - 1))


@dataclass(frozen=True, eq=False)
class PathSearch:
    """The path search of one goal-form ``[[pnt]]``.

    Attributes
    ----------
    pnt_index : int
    critical_point : str
    start, goal : tuple of str
        Contact ids of the start and goal states.
    max_paths : int
    paths : int
        How many candidate paths the lattice has (counted up to ``max_paths + 1``).
    candidates : tuple of Candidate
        Those tried, in order; the search stops at the first that verifies.
    """

    pnt_index: int
    critical_point: str
    start: tuple[str, ...]
    goal: tuple[str, ...]
    max_paths: int
    paths: int
    candidates: tuple[Candidate, ...]

    @property
    def chosen(self) -> Candidate | None:
        """The first candidate that verifies (None: none does)."""
        return next((c for c in self.candidates if c.ok), None)

    @property
    def ok(self) -> bool:
        return self.chosen is not None

    @property
    def truncated(self) -> bool:
        """More paths exist than ``max_paths`` (the search did not try them all)."""
        return self.paths > self.max_paths

    def reasons(self) -> tuple[str, ...]:
        """Why no candidate verifies (empty when one does), one line each."""
        if self.ok:
            return ()
        head = f"pnt[{self.pnt_index}] at {self.critical_point}"
        if not self.candidates:
            return (f"{head}: no path of contact states leads from {_set(self.start)} to "
                    f"{_set(self.goal)} in the lattice",)
        more = f" (only the first {self.max_paths} of more were tried: raise max_paths)" \
            if self.truncated else ""
        out = [f"{head}: none of the {len(self.candidates)} candidate paths from "
               f"{_set(self.start)} to {_set(self.goal)} verifies{more}"]
        out += [f"{head}: candidate {path_text(c.states)}: {c.reason}" for c in self.candidates]
        return tuple(out)


def _set(st: Sequence[str]) -> str:
    return "{" + ", ".join(st) + "}"


def path_text(states: Sequence[Sequence[str]]) -> str:
    """``{} -> {P2} -> {P2, P1}``."""
    return " -> ".join(_set(s) for s in states)


# ---------------------------------------------------------------------------------------------
def candidate_paths(lattice: Lattice, start: Sequence[str], goal: Sequence[str], *,
                    limit: int) -> tuple[list[tuple[tuple[str, ...], ...]], int]:
    """The monotone paths from ``start`` to ``goal`` through contact states of the lattice.

    Parameters
    ----------
    lattice : Lattice
    start, goal : sequence of str
        Contact ids; ``start ⊆ goal``.
    limit : int
        Return at most this many paths.

    Returns
    -------
    paths : list of tuple of tuple of str
        Each path C_0 = start, …, C_m = goal (``m = |goal ∖ start|``), ``C_{i+1} = C_i`` plus
        one contact (appended, so the contact order of a state is the order it was made in);
        every C_i an exact node (a contact state, §5).  Lexicographic in the lattice contact
        order of the contacts added.
    count : int
        The number of such paths, counted up to ``limit + 1``.
    """
    order = [c.id for c in lattice.contacts]
    exact = {s.key for s in lattice.states if s.valid and s.exact}
    rest = [c for c in order if c in set(goal) and c not in set(start)]
    out: list[tuple[tuple[str, ...], ...]] = []
    count = 0

    def walk(path: list[tuple[str, ...]]) -> None:
        nonlocal count
        if count > limit:
            return
        cur = path[-1]
        todo = [c for c in rest if c not in cur]
        if not todo:
            count += 1
            if len(out) < limit:
                out.append(tuple(path))
            return
        for c in todo:
            nxt = (*cur, c)
            if frozenset(nxt) in exact:
                walk([*path, nxt])

    if frozenset(start) in exact:
        walk([tuple(start)])
    return out, count


# ---------------------------------------------------------------------------------------------
def _cell_of(lattice: Lattice, state: Sequence[str]) -> Cell | None:
    node = lattice.state(state)
    if node is None or not node.exact_cells:
        return None
    return next(c for c in lattice.cells if c.id == node.exact_cells[0])


def box_reach(row: np.ndarray, widths: np.ndarray) -> Any:
    """``w(a) = Σ_j |a_j| h_j``: how far the box of half-widths h moves ``a · x`` (shape (n,))."""
    return sum((abs(a) * h for a, h in zip(row, widths, strict=True)),
               Fraction(0) if row.dtype == object else 0.0)


def robust_target(lattice: Lattice, state: Sequence[str], widths: np.ndarray, *,
                  mode: Mode, backend: str | None = None) -> np.ndarray:
    """The target pose of a contact state: the centre of its exact region at nominal tolerances
    (see the module docstring, step 2).

    With L the state's first exact LEGAL cell and ``w(a)`` :func:`box_reach`, one LP gives the
    largest box scale::

        max s   s.t.  N_j · x = D_j (j ∈ C),  τ = 0,
                      a · x + s w(a) <= b    (extent rows of C's contacts; separation rows of
                                              the other contacts in L),
                      a · x <= b             (the other rows of L),   0 <= s <= 10^6,

    then ``2 n_pose`` LPs at ``s >= s*/2`` fix the pose variables one by one at the midpoint of
    their range (a unique point, whichever optimal vertex a solver returns).

    Parameters
    ----------
    lattice : Lattice
        In ``mode`` (its contacts and LEGAL cells).
    state : sequence of str
        A contact state (an exact node).
    widths : ndarray of shape (n,)
        Half-widths of the R_0 box over the lattice space's variables (pose error bounds, then
        the tolerance bounds ε).

    Returns
    -------
    ndarray of shape (n_pose,)
        The pose (tolerance variables 0).

    Raises
    ------
    InputError
        The state has no pose at nominal tolerances strictly inside its region (the reason).
    """
    space = lattice.space
    n = space.dim
    pidx = pose_indices(space)
    exact = mode is Mode.EXACT
    zero: Any = Fraction(0) if exact else 0.0
    one: Any = Fraction(1) if exact else 1.0
    cell = _cell_of(lattice, state)
    if cell is None:
        raise InputError(f"{_set(state)} is not a contact state of the lattice")
    by_id: Mapping[str, Contact] = {c.id: c for c in lattice.contacts}
    eq: list[list[Any]] = []
    beq: list[Any] = []
    ub: list[list[Any]] = []
    bub: list[Any] = []
    for j in range(n):
        if j not in pidx:                      # nominal tolerances
            eq.append([one if k == j else zero for k in range(n + 1)])
            beq.append(zero)
    for lab in state:
        P = by_id[lab].polytope.to_mode(mode).lift(space)
        for r in range(P.A_eq.shape[0]):
            eq.append([*P.A_eq[r], zero])
            beq.append(P.b_eq[r])
        for r in range(P.A_ub.shape[0]):       # the extents: scaled
            ub.append([*P.A_ub[r], box_reach(P.A_ub[r], widths)])
            bub.append(P.b_ub[r])
    L = cell.polytope.to_mode(mode).lift(space)
    scaled = {cell.separation[c.id] for c in lattice.contacts
              if c.id not in state and c.id in cell.separation}
    for r in range(L.A_ub.shape[0]):
        w = box_reach(L.A_ub[r], widths) if r in scaled else zero
        ub.append([*L.A_ub[r], w])
        bub.append(L.b_ub[r])
    lo, hi = space.bounds(mode)
    bounds: list[Any] = [[lo[j], hi[j]] for j in range(n)] + [[zero, _SCALE_CAP]]
    names = [*space.names, "_scale"]

    def lp(c: list[Any], extra_eq: list[tuple[int, Any]], s_min: Any) -> Any:
        E = eq + [[one if k == j else zero for k in range(n + 1)] for j, _ in extra_eq]
        e = beq + [v for _, v in extra_eq]
        bd = [*bounds[:n], [s_min, _SCALE_CAP]]
        p = LPProblem.build(names, A_eq=E, b_eq=e, A_ub=ub, b_ub=bub, bounds=bd, c=c,
                            mode=mode)
        res = solve(p, backend=backend)
        if res.status is not LPStatus.OPTIMAL or res.witness is None:
            raise InputError(f"{_set(state)} has no pose at nominal tolerances inside its "
                             f"region (the target-pose LP is {res.status.value})")
        return res.witness

    e_s = [zero] * n + [-one]
    x = lp(e_s, [], zero)
    s_star = x[n]
    if (s_star <= 0) if exact else float(s_star) <= 1e-12:
        raise InputError(f"{_set(state)} has no pose at nominal tolerances strictly inside its "
                         "region (no R_0 box of positive size fits)")
    half = s_star / 2
    fixed: list[tuple[int, Any]] = []
    for j in pidx:
        c = [zero] * (n + 1)
        c[j] = one
        a = lp(c, fixed, half)[j]
        c[j] = -one
        b = lp(c, fixed, half)[j]
        fixed.append((j, (a + b) / 2))
    return as_vector([v for _, v in fixed], mode)


def approach_pose(lattice: Lattice, first: str, target: np.ndarray, widths: np.ndarray, *,
                  mode: Mode) -> np.ndarray:
    """dX_0 in free space: ``target`` (on contact ``first``) moved back along the translation
    part of the contact's normal to the linearized gap ``2 w`` (w the R_0 box's reach along
    the separated side's row; module docstring, step 3).  Shape (n_pose,)."""
    space = lattice.space
    pidx = pose_indices(space)
    c = next(c for c in lattice.contacts if c.id == first)
    sep = c.separated.to_mode(mode).lift(space)
    a = as_vector(sep.A_ub[0], mode)            # a · x <= b on the separated side
    ap = a[pidx]
    trans = [k for k, j in enumerate(pidx) if space.names[j] in ("dx", "dy", "dz")]
    u = as_vector([-ap[k] if k in trans else 0 for k in range(len(pidx))], mode)
    if not any(u != 0):
        u = -ap
    w = box_reach(a, widths)
    if (w <= 0) if mode is Mode.EXACT else float(w) <= 0:
        raise InputError(f"no approach pose: R_0 has no extent along contact {first}'s normal",
                         field="pose_error", fix="give the pose error bounds")
    lam = -2 * w / dot(ap, u)                   # a · (target + λ u) = b − 2 w
    step = u * lam
    grid = as_vector([_round(q, mode) for q in step], mode)
    if dot(a[pidx], grid) < 0:                  # the rounded offset still backs off
        step = grid
    x0 = target + step
    if not in_free_space(lattice, x0, mode):
        raise InputError(f"the approach pose {[float(q) for q in x0]} (backed off contact "
                         f"{first}) is not in free space: it makes or penetrates a contact, "
                         "or lies outside LEGAL's neighbourhood box")
    return x0


def in_free_space(lattice: Lattice, pose: np.ndarray, mode: Mode) -> bool:
    """The pose (tolerance variables 0) lies in a LEGAL cell with every contact strictly
    separated there (the exact region of ∅)."""
    space = lattice.space
    x = as_vector([0] * space.dim, mode)
    x[pose_indices(space)] = pose
    for cell in lattice.cells:
        L = cell.polytope.to_mode(mode).lift(space)
        if not L.contains(list(x)):
            continue
        if all(_lt(dot(as_vector(L.A_ub[r], mode), x), L.b_ub[r], mode)
               for r in (cell.separation[c.id] for c in lattice.contacts)):
            return True
    return False


def _lt(a: Any, b: Any, mode: Mode) -> bool:
    return bool(a < b) if mode is Mode.EXACT else float(a) < float(b) - 1e-12


def _round(x: Any, mode: Mode) -> Fraction:
    q = Fraction(x) if mode is Mode.EXACT else Fraction(float(x))
    return Fraction(round(q / GRID)) * GRID


def _axes(lattice: Lattice, state: Sequence[str], mode: Mode) -> list[int]:
    space = lattice.space
    pidx = pose_indices(space)
    by_id = {c.id: c for c in lattice.contacts}
    normals = [as_vector(by_id[c].polytope.to_mode(mode).lift(space).A_eq[0], mode)[pidx]
               for c in state]
    return pinning_axes(normals, len(pidx), mode)


def _exact(q: Any, mode: Mode) -> Fraction:
    return Fraction(q) if mode is Mode.EXACT else Fraction(float(q))


def _virtual(lattice: Lattice, state: Sequence[str], pose: np.ndarray, mode: Mode
             ) -> tuple[VirtualConstraintSpec, ...]:
    """Virtual constraints ``X_j = dX_j`` on the pose axes the state's contacts leave free
    (:func:`fmkernel.pnt.pinning_axes`), with the pose's values."""
    names = lattice.space.names
    pidx = pose_indices(lattice.space)
    return tuple(VirtualConstraintSpec(row=((names[pidx[k]], Fraction(1)),),
                                       d=_exact(pose[k], mode))
                 for k in _axes(lattice, state, mode))


def pinned_target(lattice: Lattice, state: Sequence[str], pose: np.ndarray, *,
                  mode: Mode) -> np.ndarray:
    """The target pose the plan records: ``pose`` with its free coordinates (the pinning axes)
    rounded to :data:`GRID` and the others solved from the state's C-surfaces
    (:func:`fmkernel.pnt.target_pose`); ``pose`` itself, re-solved, when the rounded pose
    leaves a contact's extent.  Shape (n_pose,)."""
    space = lattice.space
    names = space.names
    pidx = pose_indices(space)
    polys = {c.id: c.polytope.to_mode(mode) for c in lattice.contacts}
    axes = _axes(lattice, state, mode)
    try:
        virt = [({names[pidx[k]]: 1}, _round(pose[k], mode)) for k in axes]
        return target_pose(space, polys, state, virt, mode=mode)
    except InputError:
        virt = [({names[pidx[k]]: 1}, _exact(pose[k], mode)) for k in axes]
        return target_pose(space, polys, state, virt, mode=mode)


def _widths(asm: Assembly, spec: PNTSpec, lattice: Lattice, mode: Mode) -> np.ndarray:
    pl = asm.plan
    assert pl.uncertainty is not None
    pose_err = dict(pl.uncertainty.pose_error if spec.pose_error is None else spec.pose_error)
    space = lattice.space
    _, hi = space.bounds(Mode.EXACT)
    vals: list[Any] = []
    for j, v in enumerate(space.variables):
        if v.kind == "pose":
            vals.append(pose_err.get(v.name, Fraction(0)))
        else:
            vals.append(abs(hi[j]) if hi[j] is not None else Fraction(0))
    return as_vector(vals, mode)


# ---------------------------------------------------------------------------------------------
def _resolve(asm: Assembly, refs: Sequence[str], contacts: Sequence[Any], field: str
             ) -> tuple[str, ...]:
    out = []
    for k, r in enumerate(refs):
        try:
            out.append(resolve_contact(r, contacts, field=f"{field}[{k}]").id)
        except InputError as e:
            raise asm.plan.error(e.field or field, e.message, e.fix) from None
    return tuple(out)


def _start_state(asm: Assembly, spec: PNTSpec, index: int, contacts: Sequence[Any],
                 previous: CriticalPointReport | None) -> tuple[str, ...]:
    w = f"pnt[{index}]"
    if spec.start_state is not None:
        start = _resolve(asm, spec.start_state, contacts, f"{w}.start_state")
    elif previous is None:
        start = ()
    else:   # §8: the last state of the previous lattice is the first of this one
        found: list[str] = []
        for c in previous.pnt.states[-1]:
            pc = previous.contacts[c]
            hits = [q.id for q in contacts if {q.moving, q.stationary} == {pc.moving,
                                                                           pc.stationary}]
            if len(hits) != 1:
                raise asm.plan.error(f"{w}.goal", f"the previous PNT ends in contact {c} "
                                     f"({pc.moving} ~ {pc.stationary}), which is "
                                     f"{'not a contact' if not hits else 'several contacts'} "
                                     f"at critical point {spec.critical_point}",
                                     fix="give start_state = [...]")
            found.append(hits[0])
        start = tuple(found)
    return start


def _check_states(asm: Assembly, lattice: Lattice, index: int, start: Sequence[str],
                  goal: Sequence[str]) -> None:
    w = f"pnt[{index}]"
    for name, st in (("goal", goal), ("start_state", start)):
        node = lattice.state(st)
        if node is None or not node.valid:
            raise asm.plan.error(f"{w}.{name}", f"{_set(st)} is not a state of the lattice at "
                                 f"{lattice.critical_point} (these contacts cannot all be made "
                                 "at once)", fix="fmkernel states PLAN lists the states")
        if not node.exact:
            raise asm.plan.error(f"{w}.{name}", f"{_set(st)} is valid but not a contact state: "
                                 "wherever these contacts are made, another one is made too",
                                 fix="fmkernel states PLAN lists the contact states")
    if set(start) == set(goal):
        raise asm.plan.error(f"{w}.goal", f"the goal {_set(goal)} is the start state: a PNT "
                             "makes at least one contact", fix="name a goal with more contacts "
                             "than the start state")
    extra = [c for c in start if c not in goal]
    if extra:
        raise asm.plan.error(f"{w}.start_state", f"the start state has {', '.join(extra)}, "
                             "which the goal has not: a PNT's states only grow",
                             fix="give a start state contained in the goal")


def search_path(asm: Assembly, index: int, lattice: Lattice, *, mode: Mode,
                certify: bool = False, backend: str | None = None,
                previous: CriticalPointReport | None = None) -> PathSearch:
    """Search the path of the goal-form ``asm.plan.pnt[index]`` (module docstring).

    Parameters
    ----------
    asm : Assembly
    index : int
        The ``[[pnt]]`` entry; it has ``goal``.
    lattice : Lattice
        The lattice of its critical point, in ``mode`` (exact in certified mode).
    mode, certify, backend
        As for :func:`fmkernel.verify.verify_critical_point`; every candidate is verified so.
    previous : CriticalPointReport, optional
        The previous PNT's report (the chain of §8).

    Raises
    ------
    InputError
        An unknown contact reference, a goal or start that is not a contact state of the
        lattice, a start not contained in the goal (file, line, field, fix).
    """
    pl = asm.plan
    spec = pl.pnt[index]
    assert spec.goal is not None
    if pl.uncertainty is None:
        raise InputError("the plan has no [uncertainty] table", source=pl.source,
                         field="uncertainty",
                         fix="add [uncertainty] with pose_error and velocity_error_deg")
    contacts = contacts_at(asm, spec.critical_point, mode)
    goal = _resolve(asm, spec.goal, contacts, f"pnt[{index}].goal")
    start = _start_state(asm, spec, index, contacts, previous)
    _check_states(asm, lattice, index, start, goal)
    paths, count = candidate_paths(lattice, start, goal, limit=spec.max_paths)
    widths = _widths(asm, spec, lattice, mode)
    carried = previous is not None and spec.pose_error is None
    targets: dict[frozenset[str], np.ndarray | str] = {}

    def target(st: tuple[str, ...]) -> np.ndarray:
        key = frozenset(st)
        if key not in targets:
            try:
                x = robust_target(lattice, st, widths, mode=mode, backend=backend)
                targets[key] = pinned_target(lattice, st, x, mode=mode)
            except InputError as e:
                targets[key] = e.message
        t = targets[key]
        if isinstance(t, str):
            raise InputError(t)
        return t

    out: list[Candidate] = []
    for path in paths:
        try:
            poses = _poses(asm, lattice, path, widths, target, mode, carried, previous, spec)
        except InputError as e:
            out.append(Candidate(path, None, False, f"no target pose: {e.message}"))
            continue
        cand = _verify(asm, index, lattice, path, poses, mode, certify, backend, previous)
        out.append(cand)
        if cand.ok:
            break
    return PathSearch(index, spec.critical_point, tuple(start), tuple(goal), spec.max_paths,
                      count, tuple(out))


def _poses(asm: Assembly, lattice: Lattice, path: Sequence[tuple[str, ...]],
           widths: np.ndarray, target: Any, mode: Mode, carried: bool,
           previous: CriticalPointReport | None, spec: PNTSpec) -> list[np.ndarray]:
    later = [target(st) for st in path[1:]]
    if carried:
        assert previous is not None
        shift = critical_pose_shift(asm.critical_point(previous.critical_point).pose,
                                    asm.critical_point(spec.critical_point).pose,
                                    lattice.space, asm.plan.planar)
        first = previous.pnt.targets[-1] - as_vector(list(shift), mode)
    elif not path[0]:
        first = approach_pose(lattice, path[1][-1], later[0], widths, mode=mode)
    else:
        first = target(path[0])
    return [first, *later]


def _verify(asm: Assembly, index: int, lattice: Lattice, path: Sequence[tuple[str, ...]],
            poses: Sequence[np.ndarray], mode: Mode, certify: bool, backend: str | None,
            previous: CriticalPointReport | None) -> Candidate:
    pl = asm.plan
    spec = pl.pnt[index]
    virt = tuple(_virtual(lattice, st, x, mode) for st, x in zip(path, poses, strict=True))
    concrete = dataclasses.replace(spec, goal=None, start_state=None,
                                   states=tuple(tuple(s) for s in path), virtual=virt)
    pnts = list(pl.pnt)
    pnts[index] = concrete
    a2 = dataclasses.replace(asm, plan=dataclasses.replace(pl, pnt=tuple(pnts)))
    try:
        rep = verify_critical_point(a2, index, mode=mode, certify=certify, backend=backend,
                                    previous=previous)
    except InputError as e:
        return Candidate(tuple(path), tuple(poses), False,
                         f"the PNT cannot be built: {e.message}", concrete)
    fails = step_failures(rep)
    return Candidate(tuple(path), rep.pnt.targets, not fails, fails[0] if fails else "",
                     concrete, rep)
