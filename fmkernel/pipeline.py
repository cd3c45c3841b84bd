"""The whole pipeline (paper §1, §4–7): plan file → per critical point a verified fine-motion
strategy, and the certificate of the verdict.

For every ``[[pnt]]`` of a plan, :func:`run_pipeline`

1. enumerates the primitive contacts and builds LEGAL and the contact-state lattice of its
   critical point (:func:`fmkernel.legal.legal_at`, :func:`fmkernel.lattice.contact_lattice`,
   paper §4–5; one lattice per critical point, shared by the PNTs there);
2. verifies the PNT (:func:`fmkernel.verify.verify_plan`: target poses, command velocities,
   sound forward projection of §6, wrench constraints of §7);
3. validates the PNT's contact-state path against the lattice: every state on it is a valid
   node, consecutive states are joined by a lattice edge (one contact added);
4. assembles the fine-motion strategy of §1: the initial target pose dX_0, the command
   velocities v_i each with the contact H_{i+1} it waits for, and the applied-wrench
   constraints of every traversed state.

:func:`certificate_items` turns a certified report into ``fmkernel-certificate`` items: the
validity witness of every traversed state (from the certified lattice), every
forward-projection emptiness proof (Farkas vectors of the certified projection) and the wrench
halfspaces of every sliding state (item kind ``"wrench-halfspaces"``, registered when this
module is imported — the CLI imports it: its checker ties each recorded normal and contact
point to the recorded C-surface row ``[N; r × N]`` and re-derives η and m_i of eq. (5)–(16)
from the recorded points, normals, velocities and μ with rationals).

Everything here is pure; :mod:`fmkernel.cli.plan_cmd` prints.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .lattice import ContactState, Lattice, contact_lattice
from .legal import Legal, legal_at
from .numbers import Mode
from .path_search import PathSearch, search_path
from .plan import Assembly, Plan, load_assembly
from .plan_certificate import KIND_WRENCH, certificate_items, derive_wrench_halfspaces, wrench_item
from .verify import (
    CriticalPointReport,
    Method,
    StateWrench,
    VerifyReport,
    require_uncertainty,
    step_failures,
    verify_critical_point,
    verify_plan,
)

__all__ = [
    "KIND_WRENCH",
    "CriticalPointPipeline",
    "PathCheck",
    "PipelineReport",
    "Strategy",
    "StrategyStep",
    "certificate_items",
    "check_path",
    "derive_wrench_halfspaces",
    "failure_reasons",
    "run_pipeline",
    "strategy_of",
    "wrench_item",
]


@dataclass(frozen=True, eq=False)
class PathCheck:
    """The PNT's contact-state path checked against the lattice (§5).

    Attributes
    ----------
    nodes : tuple of (ContactState or None)
        The lattice node of each state of the path (None: not a node).
    ok : bool
        Every state is a valid node and consecutive ones are joined by an edge.
    reasons : tuple of str
        What is wrong, one line each.
    """

    nodes: tuple[ContactState | None, ...]
    ok: bool
    reasons: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class StrategyStep:
    """One motion of the strategy: command velocity ``v_i`` until contact ``H_{i+1}`` is made.

    Attributes
    ----------
    index : int
    state : tuple of str
        The contact state C_i the motion starts in.
    velocity : ndarray, shape (n_pose,)
        The command velocity v_i (pose variables only: the model errors do not move).
    waits_for : str
        The contact whose making ends the motion (C_{i+1} = C_i ∪ {waits_for}).
    target : ndarray, shape (n,)
        The target pose dX_{i+1} of C_{i+1} (paper §6) as a generalized point (model-error
        variables 0).
    """

    index: int
    state: tuple[str, ...]
    velocity: np.ndarray
    waits_for: str
    target: np.ndarray


@dataclass(frozen=True, eq=False)
class Strategy:
    """The fine-motion strategy of paper §1 for one PNT.

    Attributes
    ----------
    initial_target : ndarray, shape (n,)
        dX_0: the pose the controller is sent to first (model-error variables 0).
    steps : tuple of StrategyStep
    wrench : tuple of StateWrench
        Applied-wrench constraints (§7) of every traversed state, in path order.
    """

    initial_target: np.ndarray
    steps: tuple[StrategyStep, ...]
    wrench: tuple[StateWrench, ...]


@dataclass(frozen=True, eq=False)
class CriticalPointPipeline:
    """The pipeline's result for one ``[[pnt]]`` (at critical point ``critical_point``).

    ``legal`` and ``lattice`` are shared by the PNTs of one critical point.  ``search`` is the
    path search (:mod:`fmkernel.path_search`) when the ``[[pnt]]`` names only its goal state;
    ``verify`` is then the chosen candidate's verification.
    """

    pnt_index: int
    critical_point: str
    legal: Legal
    lattice: Lattice
    path: PathCheck
    verify: CriticalPointReport
    strategy: Strategy
    search: PathSearch | None = None

    @property
    def ok(self) -> bool:
        return self.path.ok and (self.verify.sound is None
                                 or all(s.ok for s in self.verify.sound))


@dataclass(frozen=True, eq=False)
class PipelineReport:
    """The whole pipeline over every ``[[pnt]]`` of a plan.

    ``searches`` holds the path search of every goal-form ``[[pnt]]`` run, in order.  When
    one finds no path that verifies, the pipeline stops there: ``critical_points`` then holds
    only the PNTs before it (``verify.plan`` is the plan with each searched ``[[pnt]]``
    replaced by its chosen path's virtual-constraint form).
    """

    plan: Plan
    mode: Mode
    certify: bool
    verify: VerifyReport
    critical_points: tuple[CriticalPointPipeline, ...]
    searches: tuple[PathSearch, ...] = ()

    @property
    def ok(self) -> bool:
        return (self.verify.ok and all(c.path.ok for c in self.critical_points)
                and all(s.ok for s in self.searches)
                and len(self.critical_points) == len(self.plan.pnt))

    @property
    def reasons(self) -> tuple[str, ...]:
        """Why the plan does not verify (empty when it does)."""
        out = [r for c in self.critical_points for r in failure_reasons(c)]
        for s in self.searches:
            out.extend(s.reasons())
        for k in range(len(self.critical_points) + 1, len(self.plan.pnt)):
            spec = self.plan.pnt[k]
            out.append(f"pnt[{k}] at {spec.critical_point}: not run (pnt[{k - 1}] has no "
                       "verified path to start from)")
        return tuple(out)


# ---------------------------------------------------------------------------------------------
def check_path(lattice: Lattice, states: Sequence[Sequence[str]]) -> PathCheck:
    """Validate a contact-state path against the lattice (§5).

    Parameters
    ----------
    lattice : Lattice
    states : sequence of sequence of str
        C_0, C_1, … as contact ids of the lattice.

    Returns
    -------
    PathCheck
        ``ok`` iff every C_i is a valid node and every (C_i, C_{i+1}) is a lattice edge.
    """
    index = {s.key: k for k, s in enumerate(lattice.states)}
    edges = {frozenset(e) for e in lattice.edges}
    nodes: list[ContactState | None] = []
    reasons: list[str] = []
    for i, st in enumerate(states):
        k = index.get(frozenset(st))
        node = None if k is None else lattice.states[k]
        nodes.append(node)
        if node is None or not node.valid:
            reasons.append(f"state C_{i} = {_set(st)} is not a valid contact state of the "
                           "lattice")
    for i in range(len(states) - 1):
        a, b = index.get(frozenset(states[i])), index.get(frozenset(states[i + 1]))
        if a is not None and b is not None and frozenset((a, b)) not in edges:
            reasons.append(f"C_{i} = {_set(states[i])} and C_{i + 1} = {_set(states[i + 1])} "
                           "are not adjacent in the lattice")
    return PathCheck(tuple(nodes), not reasons, tuple(reasons))


def _set(st: Sequence[str]) -> str:
    return "{" + ", ".join(st) + "}"


def strategy_of(cp: CriticalPointReport) -> Strategy:
    """The fine-motion strategy (§1) of one verified PNT: dX_0, then (v_i, H_{i+1}) per step,
    and the wrench constraints of every traversed state."""
    pnt = cp.pnt
    targets = pnt.target_points()
    steps = tuple(StrategyStep(i, tuple(pnt.states[i]), pnt.velocities[i],
                               pnt.new_contacts[i], targets[i + 1])
                  for i in range(len(pnt.velocities)))
    return Strategy(targets[0], steps, cp.wrench)


def failure_reasons(c: CriticalPointPipeline) -> tuple[str, ...]:
    """One line per reason the PNT ``c`` fails (path, undesired contacts, extent, …)."""
    head = f"pnt[{c.pnt_index}] at {c.critical_point}"
    out = [f"{head}: {r}" for r in c.path.reasons]
    out += [f"{head} {r}" for r in step_failures(c.verify)]
    return tuple(out)


def run_pipeline(plan: Plan, *, mode: Mode = Mode.FLOAT, certify: bool = False,
                 backend: str | None = None) -> PipelineReport:
    """Run contacts → LEGAL → lattice → PNT → verification → wrench → strategy over a plan.

    Parameters
    ----------
    plan : Plan
        With ``[[pnt]]`` and ``[uncertainty]`` (see :func:`fmkernel.verify.verify_plan`).
    mode : Mode
        FLOAT or EXACT.
    certify : bool
        Float solves with every verdict proved exactly (implies exact geometry).

    Raises
    ------
    InputError
        Everything :func:`fmkernel.verify.verify_plan` and :func:`fmkernel.legal.legal_at`
        raise (no ``[[pnt]]``, a contact reference that resolves to nothing, LEGAL empty, …),
        and, for a ``[[pnt]]`` that names only its goal, what
        :func:`fmkernel.path_search.search_path` raises (a goal that is not a contact state
        of the lattice, …).

    Notes
    -----
    A ``[[pnt]]`` that names only its goal state gets its path searched
    (:func:`fmkernel.path_search.search_path`): the first candidate path that verifies is the
    chosen one, and the PNT then continues as if the plan had given that path with its target
    poses as virtual constraints.
    """
    if any(s.goal is not None for s in plan.pnt):
        return _run_searched(plan, mode=mode, certify=certify, backend=backend)
    rep = verify_plan(plan, mode=mode, certify=certify, backend=backend)
    asm = load_assembly(plan)
    lat_mode = Mode.EXACT if certify else mode
    cache: dict[str, tuple[Legal, Lattice]] = {}
    out = []
    for k, cp in enumerate(rep.critical_points):
        if cp.critical_point not in cache:
            legal = legal_at(asm, cp.critical_point, lat_mode, certify)
            lat = contact_lattice(list(legal.contacts), list(legal.cells), mode=lat_mode,
                                  certify=certify, dimensions=False,
                                  critical_point=cp.critical_point)
            cache[cp.critical_point] = (legal, lat)
        legal, lat = cache[cp.critical_point]
        path = check_path(lat, cp.pnt.states)
        out.append(CriticalPointPipeline(k, cp.critical_point, legal, lat, path, cp,
                                         strategy_of(cp)))
    return PipelineReport(plan, rep.mode, certify, rep, tuple(out))


def _lattice(asm: Assembly, cp_id: str, mode: Mode, certify: bool,
             cache: dict[str, tuple[Legal, Lattice]]) -> tuple[Legal, Lattice]:
    if cp_id not in cache:
        legal = legal_at(asm, cp_id, mode, certify)
        lat = contact_lattice(list(legal.contacts), list(legal.cells), mode=mode,
                              certify=certify, dimensions=False, critical_point=cp_id)
        cache[cp_id] = (legal, lat)
    return cache[cp_id]


def _run_searched(plan: Plan, *, mode: Mode, certify: bool, backend: str | None
                  ) -> PipelineReport:
    """:func:`run_pipeline` for a plan with goal-form ``[[pnt]]`` entries: PNT by PNT, each
    goal-form one replaced by the chosen path of its search (§8: each PNT starts where the
    previous one ended)."""
    require_uncertainty(plan)
    if certify:
        mode = Mode.EXACT
    asm = load_assembly(plan)
    cache: dict[str, tuple[Legal, Lattice]] = {}
    specs = list(plan.pnt)
    reports: list[CriticalPointReport] = []
    searches: list[PathSearch] = []
    out: list[CriticalPointPipeline] = []
    for k, spec in enumerate(plan.pnt):
        legal, lat = _lattice(asm, spec.critical_point, mode, certify, cache)
        previous = reports[-1] if reports else None
        search = None
        if spec.goal is not None:
            cur = dataclasses.replace(asm, plan=dataclasses.replace(plan, pnt=tuple(specs)))
            search = search_path(cur, k, lat, mode=mode, certify=certify, backend=backend,
                                 previous=previous)
            searches.append(search)
            chosen = search.chosen
            if chosen is None:
                break
            assert chosen.spec is not None and chosen.report is not None
            specs[k] = chosen.spec
            cp = chosen.report
        else:
            cur = dataclasses.replace(asm, plan=dataclasses.replace(plan, pnt=tuple(specs)))
            cp = verify_critical_point(cur, k, mode=mode, certify=certify, backend=backend,
                                       previous=previous)
        reports.append(cp)
        out.append(CriticalPointPipeline(k, spec.critical_point, legal, lat,
                                         check_path(lat, cp.pnt.states), cp, strategy_of(cp),
                                         search))
    concrete = dataclasses.replace(plan, pnt=tuple(specs))
    vrep = VerifyReport(concrete, mode, Method.SOUND, certify, tuple(reports))
    return PipelineReport(plan, mode, certify, vrep, tuple(out), tuple(searches))
