"""Contact states and the contact-state lattice of one critical point (paper §5; DESIGN §5).

Inputs are abstract, so this module does not depend on how contacts and LEGAL are built:

* a :class:`Contact` is a primitive contact ``P_i``: its polytope ``H_i`` (one equality row, the
  linearized C-surface ``N_i·X = D_i`` of eq. (2)/(3), plus labeled extent inequalities, §4)
  and its separated-side halfspace;
* LEGAL is a list of convex :class:`Cell` s ``L_j`` (§4).  Each cell names, for every contact
  ``l``, one of its own inequality rows ``a·x <= b`` as the **separation row** of ``l`` in that
  cell: a row whose *strict* slack ``a·x < b`` proves that ``l`` is not made.  It is ``l``'s
  C-surface as an inequality (on either side: the separated side above a face, or the far side
  of a plane the feature is beyond) or the negation of one of ``l``'s extent rows (the feature is
  past the face boundary).  Soundness of a separation row means ``H_l ⊆ {a·x >= b}``
  (:func:`check_cells` verifies it by LP).

Cell contract (what the LEGAL construction must deliver): cells are closed convex polytopes
whose union is LEGAL, and for every legal point ``x`` some cell ``L_j ∋ x`` has a strict
separation row for every contact not made at ``x``.  Cells may overlap and may repeat the same
polytope with different separation rows (a point where ``l`` is missed both "beside" and
"above" a face needs a cell for each way of being missed).  With that contract, "exactly C"
is decided by ONE LP per (C, cell):

    maximize t  subject to   x ∈ H_i  (i ∈ C),   x ∈ L_j,
                             a_l·x + ‖a_l‖_∞ t <= b_l   (l ∉ C, separation rows of L_j),
                             t <= 1                     (t free below).

As ``t`` is free below, the LP is feasible iff ``(∩_{i∈C} H_i) ∩ L_j ≠ ∅`` (C valid in
``L_j``), and its optimum ``t* > 0`` iff some point of that region keeps every other contact
strictly separated (C is *exactly* the contact set there).  C is a **contact state** (the
paper's §5 notion) iff it is exact in some cell.  (The separation rows are rows of ``L_j``,
so ``t = 0`` is feasible whenever the region is: ``t* >= 0`` for every valid C.)

Number modes
------------
* float: HiGHS through a batched path; "exact" means ``t* > FLOAT_SLACK_TOL``.  With the
  default backend this is the hot path of :mod:`fmkernel.lpbatch` (one shared model per cell,
  contacts switched by row bounds), and verdicts that follow from earlier solves in the same
  cell are inferred without an LP (:func:`_infer`: a witness that makes the contacts, an
  implicitly tight separation row read from the optimal duals, an earlier exact witness).
* exact: every LP solved in rational arithmetic (``cdd-gmp``), ``t* > 0`` decided exactly.
* certified: the float answers are proved in exact arithmetic.  On the hot path each verdict
  is first proved from its hot solve's own data (:func:`_certify_hot`: the dual ray, the
  optimum moved exactly onto its active rows and checked by
  :func:`fmkernel.fastcheck.prove_point`, a Motzkin vector recomputed exactly on the support
  of the optimal duals); verdicts the exact proof overturns keep the exact answer and are
  listed in ``LPStats.disagreements``.  Otherwise, through
  ``fmkernel.lp.solve(p, certify=True)`` on two feasibility problems per (C, cell):

  - validity: ``P = (∩ H_i) ∩ L_j`` — an exact witness, or an exact Farkas vector (invalid);
  - exactness: the *homogenized* system over ``(x̃, λ, t)``::

        A_eq x̃ − λ b_eq = 0,   A_ub x̃ − λ b_ub <= 0,   bound rows ``±x̃_j ∓ λ·bound <= 0``,
        a_l x̃ − λ b_l + t <= 0  (l ∉ C),   λ >= 0,   t >= 1.

    A feasible point with ``λ > 0`` gives ``x = x̃/λ ∈ P`` with ``a_l x < b_l`` for every
    ``l ∉ C`` (exact).  An exact Farkas vector of it is a Motzkin certificate that no point of
    ``P`` separates all the other contacts strictly (``t* <= 0``), checkable by
    ``fmkernel check-certificate`` like any Farkas vector: with multipliers ``y`` on ``P``'s rows
    and ``z >= 0, z ≠ 0`` on the separation rows, ``yA + zB = 0`` and ``y·b + z·d <= 0``.
    When ``P`` is bounded ``λ = 0`` is impossible; otherwise a ``λ = 0`` answer is inconclusive
    and the max-``t`` LP is solved exactly by ``cdd-gmp`` (certificate kind ``"exact-lp"``).
  - fast path: an invalid verdict of the batched float solve is first certified from that
    solve's own dual ray (rounded, checked exactly against :func:`batch_region_problem`); the
    region is re-solved only when that check fails.
  - a float solve that fails (ERROR) is no verdict: the certified path decides alone.

:func:`lattice_certificate` writes every claim as an item for ``fmkernel check-certificate``.

Lattice
-------
Valid sets are closed under subsets (a superset of an invalid set is invalid), so the lattice is
enumerated upward from ∅ level by level (apriori join): a candidate ``C ∪ {l}`` is formed only
when every subset of one fewer contact is valid, and is tested only in the cells where all those
subsets are valid.  ∅ and the top element ``{P_1, …, P_n}`` are always nodes (the top is a
formal element when it is not valid).  Adjacency joins valid sets that differ by one contact.
"""

from __future__ import annotations

import gc
import math
import shutil
import subprocess
import time
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import cached_property
from pathlib import Path
from typing import Any, Protocol

import flint
import numpy as np

from .dimension import RANK_RTOL, affine_hulls
from .errors import FmkernelError, InputError
from .io import write_atomic
from .lp import Farkas, LPProblem, LPResult, LPStatus, solve
from .numbers import Mode, as_exact_array, format_number, fraction_to_str
from .polytope import HPolytope
from .space import Space

__all__ = [
    "FLOAT_SLACK_TOL",
    "Cell",
    "Certificate",
    "Contact",
    "ContactState",
    "LPStats",
    "Lattice",
    "PrimitiveContactLike",
    "Verdict",
    "batch_region_problem",
    "check_cells",
    "contact_from_primitive",
    "contact_lattice",
    "decide",
    "homogenized_problem",
    "lattice_certificate",
    "lattice_to_dot",
    "lattice_to_json",
    "match_state",
    "match_states",
    "max_slack_problem",
    "region",
    "render",
    "strict_problem",
]

#: Float mode only: ``t* > FLOAT_SLACK_TOL`` counts as strictly separated.
FLOAT_SLACK_TOL = 1e-9

_T = "_t"          # the max-slack variable
_LAMBDA = "_lambda"  # homogenizing variable


# ---------------------------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------------------------

def _is_multiple(u: np.ndarray, v: np.ndarray, exact: bool) -> bool:
    """True if ``u = λ v`` for some ``λ ≠ 0`` (both 1-D, same length)."""
    k = int(np.argmax([abs(x) for x in v]))
    if v[k] == 0 or u[k] == 0:
        return False
    lam = u[k] / v[k]
    if exact:
        return all(a == lam * b for a, b in zip(u, v, strict=True))
    d = np.asarray(u, dtype=float) - float(lam) * np.asarray(v, dtype=float)
    return bool(np.all(np.abs(d) <= 1e-9 * (1.0 + float(np.abs(np.asarray(u, float)).max()))))


@dataclass(frozen=True, eq=False)
class Contact:
    """A primitive contact ``P_i`` (§4) as the lattice needs it.

    Attributes
    ----------
    id : str
        Unique name.
    polytope : HPolytope
        ``H_i``: exactly one equality row (the linearized C-surface, eq. (2)/(3)) and any number
        of labeled extent rows ``A x <= b``.
    separated : HPolytope
        The separated side of the C-surface: one inequality row ``a·x <= b`` whose boundary is
        the C-surface (``(a, b) = λ (N_i, D_i)``, ``λ ≠ 0``).
    features : tuple of str
        Key used to match contacts between critical points (:func:`match_states`), e.g.
        ``(type, moving feature, stationary feature)``; default ``(id,)``.
    """

    id: str
    polytope: HPolytope
    separated: HPolytope
    features: tuple[str, ...] = ()

    @classmethod
    def build(cls, id: str, polytope: HPolytope, separated: HPolytope,
              features: Sequence[str] = ()) -> Contact:
        """Validated constructor (:class:`InputError` naming the contact and the fix)."""
        where = f"contact {id}"
        if not isinstance(id, str) or not id:
            raise InputError("a contact needs a non-empty id", field="id")
        if polytope.A_eq.shape[0] != 1:
            raise InputError(f"H_i has {polytope.A_eq.shape[0]} equality rows", source=where,
                             field="polytope", fix="give exactly one row: the C-surface")
        if separated.A_eq.shape[0] != 0 or separated.A_ub.shape[0] != 1:
            raise InputError("the separated side must be one inequality row", source=where,
                             field="separated", fix="give a single row a·x <= b")
        if separated.mode is not polytope.mode:
            raise InputError("separated side and polytope in different number modes",
                             source=where, field="separated", fix="convert with to_mode()")
        sep = separated.lift(separated.space.join(polytope.space))
        pol = polytope.lift(sep.space)
        exact = polytope.mode is Mode.EXACT
        u = np.concatenate([sep.A_ub[0], [sep.b_ub[0]]])
        v = np.concatenate([pol.A_eq[0], [pol.b_eq[0]]])
        if not _is_multiple(u, v, exact):
            raise InputError("the separated side's boundary is not the C-surface", source=where,
                             field="separated",
                             fix="use the C-surface row (or its negation) as the halfspace")
        return cls(id, polytope, separated, tuple(features) or (id,))

    @property
    def key(self) -> tuple[str, ...]:
        return self.features or (self.id,)

    def to_mode(self, mode: Mode) -> Contact:
        return Contact(self.id, self.polytope.to_mode(mode), self.separated.to_mode(mode),
                       self.features)


class PrimitiveContactLike(Protocol):
    """What :func:`contact_from_primitive` reads (``fmkernel.contacts.PrimitiveContact``)."""

    @property
    def id(self) -> str: ...

    @property
    def type(self) -> str: ...

    @property
    def moving(self) -> str: ...

    @property
    def stationary(self) -> str: ...

    @property
    def piece(self) -> str: ...

    def polytope(self) -> HPolytope: ...

    def halfspace(self, side: str) -> HPolytope: ...


def contact_from_primitive(pc: PrimitiveContactLike) -> Contact:
    """A lattice :class:`Contact` from a primitive contact of :mod:`fmkernel.contacts`.

    ``H_i = pc.polytope()``, the separated side ``pc.halfspace("separated")`` and the features
    key ``(type, moving, stationary, piece)`` (so a split face's pieces stay distinct).
    """
    return Contact.build(pc.id, pc.polytope(), pc.halfspace("separated"),
                         (pc.type, pc.moving, pc.stationary, pc.piece))


@dataclass(frozen=True, eq=False)
class Cell:
    """A convex cell ``L_j`` of LEGAL (§4) with the separation row of every contact.

    Attributes
    ----------
    id : str
    polytope : HPolytope
        The cell's constraints; labels give each row's reason (feature pair, side).
    separation : Mapping[str, int]
        Contact id → index into ``polytope.A_ub`` of the row whose strict slack proves the
        contact is not made in this cell (see the module docstring for the contract).
    """

    id: str
    polytope: HPolytope
    separation: Mapping[str, int] = field(default_factory=dict)

    @classmethod
    def build(cls, id: str, polytope: HPolytope,
              separation: Mapping[str, int | str]) -> Cell:
        """Resolve separation rows given as indices or row labels; checks they exist."""
        out: dict[str, int] = {}
        labels = polytope.labels_ub
        m = polytope.A_ub.shape[0]
        for cid, row in separation.items():
            if isinstance(row, str):
                hits = [i for i, lab in enumerate(labels) if lab == row]
                if len(hits) != 1:
                    raise InputError(f"separation row label {row!r} matches {len(hits)} rows",
                                     source=f"cell {id}", field=f"separation.{cid}",
                                     fix="give a unique row label or the row index")
                out[cid] = hits[0]
            else:
                if not 0 <= int(row) < m:
                    raise InputError(f"separation row {row} out of range (cell has {m} rows)",
                                     source=f"cell {id}", field=f"separation.{cid}",
                                     fix=f"use an index 0..{m - 1}")
                out[cid] = int(row)
        return cls(id, polytope, out)

    def to_mode(self, mode: Mode) -> Cell:
        return Cell(self.id, self.polytope.to_mode(mode), dict(self.separation))


# ---------------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Certificate:
    """An exact proof of one claim about a (C, cell) pair (certified or exact mode).

    Attributes
    ----------
    claim : str
        ``"valid"``, ``"invalid"``, ``"exact"`` (some point separates every other contact
        strictly) or ``"not-exact"``.
    kind : str
        ``"witness"`` (a point of ``problem``), ``"farkas"`` (a Farkas vector of ``problem``) or
        ``"exact-lp"`` (the exact optimum of the max-slack LP ``problem``).
    problem : LPProblem
        The exact problem the certificate refers to (:func:`region` for valid/invalid,
        :func:`homogenized_problem` for exact/not-exact, :func:`max_slack_problem` for
        ``exact-lp``).
    result : LPResult
        The exact LP result (witness or Farkas vector, Fractions).
    """

    claim: str
    kind: str
    problem: LPProblem
    result: LPResult


class _DeferredCertificate(Certificate):
    """A :class:`Certificate` of a lemma of :func:`_certify_reused`, assembled when first read.

    A lemma decides its verdict from proofs already made, by exact arithmetic on masks and
    supports; writing the certificate out (the problem's rows and the re-embedded vector,
    object arrays of Fractions) is left to whoever reads ``problem`` or ``result`` (export,
    JSON, checks).  ``build`` runs once, on the first read; its answer is then kept."""

    _build: Callable[[], tuple[LPProblem, LPResult]] | None
    _built: tuple[LPProblem, LPResult] | None

    def __init__(self, claim: str, kind: str,
                 build: Callable[[], tuple[LPProblem, LPResult]]) -> None:
        object.__setattr__(self, "claim", claim)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "_build", build)
        object.__setattr__(self, "_built", None)

    def _get(self) -> tuple[LPProblem, LPResult]:
        got = self._built
        if got is None:
            assert self._build is not None
            got = self._build()
            object.__setattr__(self, "_built", got)
            object.__setattr__(self, "_build", None)
        return got

    @property
    def problem(self) -> LPProblem:
        return self._get()[0]

    @property
    def result(self) -> LPResult:
        return self._get()[1]


@dataclass(frozen=True, eq=False)
class Verdict:
    """The answer of the one LP for a contact set ``C`` in a cell ``L_j``.

    Attributes
    ----------
    cell : str
    valid : bool
        ``(∩_{i∈C} H_i) ∩ L_j ≠ ∅``.
    exact : bool
        Some point of that region keeps every other contact strictly separated (``t* > 0``).
    slack : float or Fraction or None
        ``t*`` (None when invalid; in certified mode None unless the max-slack LP was solved
        exactly, the proof being in ``certificates``).
    witness : ndarray of shape (n,), or None
        A point of the region (in the lattice space order); strictly separating when ``exact``.
    certificates : tuple of Certificate
    """

    cell: str
    valid: bool
    exact: bool
    slack: Any = None
    witness: np.ndarray | None = None
    certificates: tuple[Certificate, ...] = ()


@dataclass(frozen=True, eq=False)
class ContactState:
    """A node of the lattice: a set of contacts with its verdicts, witness and dimensions.

    Attributes
    ----------
    contacts : tuple of str
        Contact ids in input order.
    valid : bool
        The contacts can coexist without overlap (valid in some cell).
    exact : bool
        A contact state in the paper's sense: exactly these contacts somewhere (§5).
    cells, exact_cells : tuple of str
        Cells where the set is valid / exact.
    witness : ndarray or None
        A pose (space order), taken from the first exact cell, else the first valid cell.
    witness_cell : str or None
    rank_dimension : int or None
        ``n − rank(N_C)``, the paper's dimension (§5; ``n = t + 6``, ``t + 3`` planar).
    dimension : int or None
        True affine dimension of the state's region (max over its exact cells, or over its
        valid cells when not exact); None when not computed or invalid.
    implicit : tuple of str
        Implicit-equality rows (labels) in the cell that attains ``dimension``.
    verdicts : tuple of Verdict
        Every (C, cell) LP answer computed for this set.
    """

    contacts: tuple[str, ...]
    valid: bool
    exact: bool
    cells: tuple[str, ...] = ()
    exact_cells: tuple[str, ...] = ()
    witness: np.ndarray | None = None
    witness_cell: str | None = None
    rank_dimension: int | None = None
    dimension: int | None = None
    implicit: tuple[str, ...] = ()
    verdicts: tuple[Verdict, ...] = ()

    @property
    def key(self) -> frozenset[str]:
        return frozenset(self.contacts)

    @property
    def dimension_differs(self) -> bool:
        """True when the true affine dimension differs from the rank-based one."""
        return (self.dimension is not None and self.rank_dimension is not None
                and self.dimension != self.rank_dimension)


@dataclass
class LPStats:
    """How many LPs a lattice took (mutable counter, frozen into the Lattice at the end).

    Attributes
    ----------
    lattice_lps : int
        Max-slack LPs (one per tested (C, cell)).
    certify_lps : int
        Certified feasibility solves (certified mode).
    exact_lps : int
        Extra exact LPs of the certified ``exact-lp`` fallback.
    dimension_lps : int
        LPs of :func:`fmkernel.dimension.affine_hull`.
    batch_certified : int
        Invalid verdicts certified straight from the batched solve's dual ray (no re-solve).
    inferred : int
        Float verdicts of the hot path decided without an LP, from earlier solves in the same
        cell (a witness making the contacts, a Motzkin support, an exact witness).
    candidates : int
        Candidate sets formed by the apriori join (each tested in ≥ 1 cell, or pruned).
    pruned : int
        Candidate sets dropped without an LP (no cell where all their subsets are valid).
    batched : str
        The batch path used: ``"hot"``, ``"extra-rows"``, ``"solve_many"`` or ``"per-problem"``.
    seconds : float
    point_certified : int
        Certified mode: valid/exact verdicts proved from the hot solve's own point (moved onto
        the C-surfaces exactly, then :func:`fmkernel.fastcheck.prove_point`), no re-solve.
    motzkin_certified : int
        Certified mode: not-exact verdicts proved by a Motzkin (Farkas) vector recomputed
        exactly on the support of the hot solve's optimal duals, no re-solve.
    disagreements : list of str
        Certified mode: the ``(C, cell)`` verdicts where the float answer differed from the
        exact proof (the exact answer is the one kept: exact wins).
    reused : int
        Certified hot path: proofs taken from earlier proofs of the same cell by the lemmas of
        :func:`_certify_reused` (a proved point of a superset, the midpoint of proved exact
        witnesses, a Motzkin vector of a subset re-embedded), with no new exact work.
    discarded : int
        Hot path: verdicts of pairs decided ahead of their level (counted in ``lattice_lps``
        or ``inferred``) that are no candidates in their cell (a singleton invalid there), so
        ``lattice_lps + inferred = verdicts + discarded``.
    """

    lattice_lps: int = 0
    certify_lps: int = 0
    exact_lps: int = 0
    dimension_lps: int = 0
    batch_certified: int = 0
    inferred: int = 0
    candidates: int = 0
    pruned: int = 0
    batched: str = ""
    seconds: float = 0.0
    point_certified: int = 0
    motzkin_certified: int = 0
    disagreements: list[str] = field(default_factory=list)
    discarded: int = 0
    reused: int = 0

    @property
    def total(self) -> int:
        return self.lattice_lps + self.certify_lps + self.exact_lps + self.dimension_lps


@dataclass(frozen=True, eq=False)
class Lattice:
    """The contact-state lattice of one critical point (§5).

    Attributes
    ----------
    space : Space
        The generalized C-space (joined from every contact and cell).
    contacts : tuple of Contact
    cells : tuple of Cell
    states : tuple of ContactState
        Every valid set of contacts (closed under subsets), by size then input order, then the
        top element when it is not valid (``valid=False``, a formal node).
    edges : tuple of (int, int)
        Index pairs ``(i, j)`` into ``states``: valid sets with ``states[j] = states[i] + one
        contact``.
    mode : Mode
    certified : bool
    stats : LPStats
    critical_point : str or None
    invalid : tuple of ContactState
        The candidate sets that were tested and found invalid in every candidate cell (each
        a minimal invalid set among the candidates), with their verdicts — in certified mode
        each verdict carries its Farkas certificate.
    row_scales : fmkernel.lattice_scaling.RowScales or None
        Set when the certified lattice was built on integer-scaled rows (``scale_rows``): the
        verdicts' certificates are then proofs over the scaled rows, and
        :func:`lattice_certificate` / :func:`lattice_to_json` export them over the original
        rows (:func:`fmkernel.lattice_scaling.original_certificate`).
    """

    space: Space
    contacts: tuple[Contact, ...]
    cells: tuple[Cell, ...]
    states: tuple[ContactState, ...]
    edges: tuple[tuple[int, int], ...]
    mode: Mode
    certified: bool
    stats: LPStats
    critical_point: str | None = None
    invalid: tuple[ContactState, ...] = ()
    row_scales: Any = None

    @cached_property
    def _index(self) -> dict[frozenset[str], int]:
        """Node position by contact set (built on first use)."""
        return {s.key: k for k, s in enumerate(self.states)}

    @cached_property
    def _neighbours(self) -> list[list[int]]:
        """Per node, the other end of each of its edges, in edge order (built on first use)."""
        out: list[list[int]] = [[] for _ in self.states]
        for i, j in self.edges:
            out[i].append(j)
            out[j].append(i)
        return out

    def state(self, contacts: Iterable[str]) -> ContactState | None:
        """The node with exactly these contact ids, or None if it is not a node."""
        k = self._index.get(frozenset(contacts))
        return None if k is None else self.states[k]

    @property
    def contact_states(self) -> tuple[ContactState, ...]:
        """The nodes that are contact states in the paper's sense (``exact``)."""
        return tuple(s for s in self.states if s.exact)

    def adjacent(self, state: ContactState, *, exact_only: bool = False
                 ) -> tuple[ContactState, ...]:
        """Nodes joined to ``state`` by an edge (adding or removing one contact)."""
        idx = self._index.get(state.key)
        if idx is None:
            raise ValueError(f"{{{', '.join(state.contacts)}}} is not a node of this lattice")
        out = [self.states[k] for k in self._neighbours[idx]]
        return tuple(s for s in out if s.exact or not exact_only)


# ---------------------------------------------------------------------------------------------
# the LPs
# ---------------------------------------------------------------------------------------------

def _fresh(name: str, taken: Iterable[str]) -> str:
    used = set(taken)
    while name in used:
        name = "_" + name
    return name


def _scale(row: np.ndarray, exact: bool) -> Any:
    s = max(abs(v) for v in row)
    if s == 0:
        raise InputError("a separation row is zero", fix="give a non-zero row")
    return s if exact else float(s)


def region(contacts: Sequence[Contact], cell: Cell, space: Space | None = None) -> HPolytope:
    """``(∩_{i∈C} H_i) ∩ L_j`` as one polytope (lifted to ``space`` when given)."""
    poly = cell.polytope
    if contacts:
        poly = poly.intersect(*(c.polytope for c in contacts))
    return poly.lift(space) if space is not None else poly


def _sep_rows(others: Sequence[Contact], cell: Cell, space: Space
              ) -> tuple[np.ndarray, np.ndarray]:
    P = cell.polytope.lift(space)
    idx = [cell.separation[c.id] for c in others]
    dt: Any = object if P.mode is Mode.EXACT else float
    if not idx:
        return np.zeros((0, space.dim), dtype=dt), np.zeros(0, dtype=dt)
    return np.asarray(P.A_ub[idx], dtype=dt), np.asarray(P.b_ub[idx], dtype=dt)


def max_slack_problem(in_c: Sequence[Contact], others: Sequence[Contact], cell: Cell,
                      space: Space) -> LPProblem:
    """The max-``t`` LP of the module docstring (variables: ``space`` names, then ``_t``).

    Returns
    -------
    LPProblem
        ``minimize −t`` over ``x ∈ (∩_{i∈C} H_i) ∩ L_j``, ``a_l x + ‖a_l‖_∞ t <= b_l`` for the
        separation rows of ``others`` in ``cell``, ``t <= 1``.
    """
    P = region(in_c, cell, space)
    exact = P.mode is Mode.EXACT
    dt: Any = object if exact else float
    zero: Any = Fraction(0) if exact else 0.0
    one: Any = Fraction(1) if exact else 1.0
    B, d = _sep_rows(others, cell, space)
    s = np.array([_scale(r, exact) for r in B], dtype=dt).reshape(-1, 1)
    Aub = np.concatenate([
        np.concatenate([P.A_ub, np.full((P.A_ub.shape[0], 1), zero, dtype=dt)], axis=1),
        np.concatenate([B, s], axis=1)], axis=0)
    bub = np.concatenate([P.b_ub, d])
    Aeq = np.concatenate([P.A_eq, np.full((P.A_eq.shape[0], 1), zero, dtype=dt)], axis=1)
    lo, hi = space.bounds(P.mode)
    t = _fresh(_T, space.names)
    labels_ub = tuple(P.labels_ub) + tuple(f"sep[{c.id}]" for c in others)
    return LPProblem.build(
        [*list(space.names), t], A_eq=Aeq, b_eq=P.b_eq, A_ub=Aub, b_ub=bub,
        bounds=[*zip(lo, hi, strict=True), (None, one)], c=[zero] * space.dim + [-one],
        mode=P.mode, labels_eq=P.labels_eq, labels_ub=labels_ub)


def homogenized_problem(in_c: Sequence[Contact], others: Sequence[Contact], cell: Cell,
                        space: Space) -> LPProblem:
    """The homogenized exactness system of the module docstring (exact, no objective).

    Variables: ``space`` names (the ``x̃``), ``_lambda >= 0``, ``_t >= 1``.  It is feasible with
    ``λ > 0`` iff some ``x = x̃/λ`` of the region keeps every separation row of ``others``
    strict; a Farkas vector of it proves that none does (a Motzkin certificate).
    """
    P = region(in_c, cell, space).to_mode(Mode.EXACT)
    B, d = _sep_rows(others, cell.to_mode(Mode.EXACT), space)
    n = space.dim
    zero, one = Fraction(0), Fraction(1)
    lo, hi = space.bounds(Mode.EXACT)
    rows_ub: list[list[Any]] = []
    labels: list[str] = []
    for i in range(P.A_ub.shape[0]):
        rows_ub.append([*list(P.A_ub[i]), -P.b_ub[i], zero])
        labels.append(P.labels_ub[i] if i < len(P.labels_ub) else "")
    for j in range(n):
        e = [zero] * n
        if lo[j] is not None:
            e2 = list(e)
            e2[j] = -one
            rows_ub.append([*e2, lo[j], zero])
            labels.append(f"lower[{space.names[j]}]")
        if hi[j] is not None:
            e2 = list(e)
            e2[j] = one
            rows_ub.append([*e2, -hi[j], zero])
            labels.append(f"upper[{space.names[j]}]")
    for k, c in enumerate(others):
        rows_ub.append([*list(B[k]), -d[k], one])
        labels.append(f"sep[{c.id}]")
    rows_eq = [[*list(P.A_eq[i]), -P.b_eq[i], zero] for i in range(P.A_eq.shape[0])]
    lam = _fresh(_LAMBDA, space.names)
    t = _fresh(_T, [*space.names, lam])
    bounds: list[Any] = [None] * n + [(zero, None), (one, None)]
    return LPProblem.build(
        [*list(space.names), lam, t], A_eq=rows_eq or None, b_eq=[zero] * len(rows_eq),
        A_ub=rows_ub or None, b_ub=[zero] * len(rows_ub), bounds=bounds, mode=Mode.EXACT,
        labels_eq=P.labels_eq, labels_ub=labels)


class _Runner:
    """Solves the LPs of one lattice through the cheapest path the backend offers."""

    def __init__(self, mode: Mode, certify: bool, backend: str | None,
                 stats: LPStats) -> None:
        from .registry import get_registry

        self.mode, self.certify, self.stats = mode, certify, stats
        self.float_name = backend or "highs"
        exact_solve = mode is Mode.EXACT and not certify
        self.name = (backend or "cdd-gmp") if exact_solve else self.float_name
        self.backend = get_registry().lp_backend(self.name)
        if exact_solve and not getattr(self.backend, "exact", False):
            raise InputError(f"LP backend {self.name!r} is not exact", field="backend",
                             fix="use an exact backend such as cdd-gmp, or float/certified mode")
        from .lpbatch import available

        if self.name == "highs" and not exact_solve and available():
            stats.batched = "hot"
        elif hasattr(self.backend, "solve_with_extra_rows") and not exact_solve:
            stats.batched = "extra-rows"
        elif hasattr(self.backend, "solve_many"):
            stats.batched = "solve_many"
        else:
            stats.batched = "per-problem"

    def max_slack(self, base: LPProblem, blocks: Sequence[tuple[np.ndarray, np.ndarray]],
                  full: Callable[[int], LPProblem]) -> list[LPResult]:
        """Solve ``base`` + each block of extra rows (``full(k)`` builds problem k whole)."""
        self.stats.lattice_lps += len(blocks)
        if self.stats.batched == "extra-rows":
            return self._extra_rows(base, blocks)
        problems = [full(k) for k in range(len(blocks))]
        if self.stats.batched == "solve_many":
            return list(self.backend.solve_many(problems))
        return [self.backend.solve(p) for p in problems]

    def _extra_rows(self, base: LPProblem, blocks: Sequence[tuple[np.ndarray, np.ndarray]]
                    ) -> list[LPResult]:
        """The warm extra-rows path, restarted after an "infeasible or unbounded" answer.

        HiGHS resolves that status by reloading the model without its objective, which would
        leave the shared base model changed for the following blocks; so the batch restarts
        (reloading ``base``) after any such block.
        """
        out: list[LPResult] = []
        start = 0
        while start < len(blocks):
            got = list(self.backend.solve_with_extra_rows(base, blocks[start:]))
            for r in got:
                out.append(r)
                start += 1
                if "or unbounded" in r.native_status.lower():
                    break
        return out

    def certified(self, p: LPProblem) -> LPResult:
        self.stats.certify_lps += 1
        return solve(p, backend=self.float_name, certify=True)

    def certified_hinted(self, p: LPProblem, hint: Sequence[tuple[str, int, int]] | None
                         ) -> LPResult:
        """:meth:`certified` for a feasibility problem with a basis already at hand: the
        exact simplex (:func:`fmkernel.exact_simplex.decide_feasibility`) started from the
        ``hint`` columns, its witness or Farkas vector checked exactly
        (:mod:`fmkernel.exactcheck`); the float solve and its proof only when that gives no
        checked answer.

        The hint is the basis of the hot solve of the same contact set (its active rows and
        bounds, mapped onto ``p``): on near-degenerate data the float solve's answer rarely
        proves and the certifier ends in the same exact simplex, from the float solve's own
        basis, after a cold solve and the failed proofs.
        """
        if hint and p.c is None:
            from .exact_simplex import decide_feasibility
            from .exactcheck import check_farkas, check_witness

            out = decide_feasibility(p, hint)
            if out is not None:
                msg = f"exact simplex from the hot basis ({out.pivots} pivots), checked exactly"
                if out.witness is not None and check_witness(p, out.witness).ok:
                    self.stats.certify_lps += 1
                    return LPResult(LPStatus.FEASIBLE,
                                    witness=np.array(out.witness, dtype=object),
                                    backend="certified(exact-simplex)", exact=True,
                                    certified=True, message=msg)
                if out.farkas is not None and check_farkas(p, out.farkas).ok:
                    self.stats.certify_lps += 1
                    return LPResult(LPStatus.INFEASIBLE, farkas=out.farkas,
                                    backend="certified(exact-simplex)", exact=True,
                                    certified=True, message=msg)
        return self.certified(p)

    def exact_lp(self, p: LPProblem) -> LPResult:
        self.stats.exact_lps += 1
        return solve(p.to_mode(Mode.EXACT), backend="cdd-gmp")

    def dimension_batch(self, problems: list[LPProblem]) -> list[LPResult]:
        """One round of affine-hull LPs (exact ones by ``cdd-gmp``), through ``solve_many``."""
        from .registry import get_registry

        self.stats.dimension_lps += len(problems)
        exact = any(p.is_exact for p in problems)
        be = get_registry().lp_backend("cdd-gmp") if exact else self.backend
        many = getattr(be, "solve_many", None)
        if many is not None:
            return list(many(problems))
        return [be.solve(p) for p in problems]


def _check(r: LPResult, what: str) -> None:
    if r.status is LPStatus.ERROR or r.status is LPStatus.UNBOUNDED:
        raise FmkernelError(f"{what}: LP ended in {r.status.value} "
                            f"({r.backend}: {r.message or r.native_status})")


def _float_verdict(r: LPResult, cell: Cell, n: int, exact: bool, what: str) -> Verdict:
    _check(r, what)
    if r.status is LPStatus.INFEASIBLE:
        return Verdict(cell.id, False, False)
    assert r.witness is not None
    if exact:
        w = as_exact_array(list(r.witness))
        t = w[n]
        return Verdict(cell.id, True, bool(t > 0), t, w[:n])
    w = np.asarray(r.witness, dtype=float)
    t = float(w[n])
    return Verdict(cell.id, True, t > FLOAT_SLACK_TOL, t, w[:n])


def batch_region_problem(in_c: Sequence[Contact], cell: Cell, space: Space) -> LPProblem:
    """``(∩_{i∈C} H_i) ∩ L_j`` (exact) in the row order of the batched max-slack LP, no ``t``.

    Equality rows: the cell's.  Inequality rows: the cell's, then for each contact of C (input
    order) its C-surface twice (``N x <= D``, ``−N x <= −D``) and its extent rows.  A Farkas
    vector of the batched LP restricted to these rows proves C invalid in the cell.
    """
    blocks = [_exact_block(c, space) for c in in_c]
    return _region_from_blocks(_exact_cell(cell, space), blocks, space)


def _exact_cell(cell: Cell, space: Space) -> HPolytope:
    return cell.polytope.lift(space).to_mode(Mode.EXACT)


def _exact_block(c: Contact, space: Space) -> tuple[np.ndarray, np.ndarray, list[str]]:
    return _block(c, space, Mode.EXACT)


def _block(c: Contact, space: Space, mode: Mode) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Contact ``c``'s rows in a region, in ``mode``: C-surface ``<=``, ``>=``, extents."""
    H = c.polytope.lift(space).to_mode(mode)
    A = np.concatenate([H.A_eq, -H.A_eq, H.A_ub], axis=0)
    b = np.concatenate([H.b_eq, -H.b_eq, H.b_ub])
    labels = [f"{c.id} C-surface <=", f"{c.id} C-surface >="]
    labels += list(H.labels_ub) or [""] * H.A_ub.shape[0]
    return A, b, labels


def _region_from_blocks(L: HPolytope, blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]],
                        space: Space) -> LPProblem:
    A = np.concatenate([L.A_ub, *(bl[0] for bl in blocks)], axis=0)
    b = np.concatenate([L.b_ub, *(bl[1] for bl in blocks)])
    labels = (list(L.labels_ub) or [""] * L.A_ub.shape[0]) + [x for bl in blocks for x in bl[2]]
    for arr in (A, b):
        arr.flags.writeable = False
    lo, hi = space.bounds(Mode.EXACT)
    return LPProblem(space.names, L.A_eq, L.b_eq, A, b, tuple(lo), tuple(hi), Mode.EXACT, None,
                     L.labels_eq, tuple(labels))


def _invalid_from_batch(r: LPResult, p: LPProblem) -> Certificate | None:
    """Exact invalidity certificate from the float Farkas vector of a batched solve, or None.

    ``p`` is :func:`batch_region_problem` of the verdict.  The row multipliers are taken at
    their exact binary values (negative inequality ones and those of the slack rows dropped: a
    Farkas vector of an infeasible region never needs the slack rows), the column sum
    ``r = yA`` is computed exactly and absorbed into the bound multipliers, and
    :func:`fmkernel.exactcheck.check_farkas` (the trusted base) checks the result.
    """
    from .exactcheck import check_farkas, dyadic_integers, exact_system

    f = r.farkas
    if f is None or len(f.eq) != p.m_eq or len(f.ub) < p.m_ub:
        return None
    y = np.concatenate([np.asarray(f.eq, dtype=float).reshape(p.m_eq),
                        np.maximum(np.asarray(f.ub, dtype=float)[:p.m_ub], 0.0)])
    if y.size == 0 or not np.all(np.isfinite(y)) or not np.any(y):
        return None
    sysm = exact_system(p)
    num, scale = dyadic_integers(y)
    w = (flint.fmpz_mat(1, len(num), num) * sysm.G).entries()  # D·scale·[yA | −y·b]
    den = sysm.D * scale
    y_lo = [Fraction(0)] * p.n
    y_hi = [Fraction(0)] * p.n
    for jj in range(p.n):
        c = int(w[jj])
        if c > 0:
            if sysm.L[jj] is None:
                return None
            y_lo[jj] = Fraction(c, den)
        elif c < 0:
            if sysm.H[jj] is None:
                return None
            y_hi[jj] = Fraction(-c, den)
    zero = Fraction(0)
    ys = [Fraction(v, scale) if v else zero for v in num]
    farkas = Farkas(np.array(ys[:p.m_eq], dtype=object), np.array(ys[p.m_eq:], dtype=object),
                    np.array(y_lo, dtype=object), np.array(y_hi, dtype=object), exact=True)
    if not check_farkas(sysm, farkas).ok:
        return None
    res = LPResult(LPStatus.INFEASIBLE, farkas=farkas, backend=f"certified({r.backend})",
                   exact=True, certified=True, native_status=r.native_status,
                   message="Farkas vector from the batched solve's dual ray, checked exactly")
    return Certificate("invalid", "farkas", p, res)


def _invalid_on_support(r: LPResult, p: LPProblem) -> Certificate | None:
    """Exact invalidity certificate from the SUPPORT of a float Farkas vector, or None.

    ``p`` is a float-mode region problem whose binary values are the exact data (the pool's
    :func:`batch_region_problem`).  The rows with a float multiplier above ``1e-9`` of the
    largest are kept; the columns whose float sum ``yA`` is (relatively) zero must vanish
    exactly, the others are absorbed by the bounds (checked); the exact multipliers are the
    left null vector of those columns on the support (nearest the float ones when the null
    space is larger), and :func:`fmkernel.fastcheck.farkas_from_rows` proves the vector
    (signs, bounds, ``y·b < 0``).  For a ray whose rounding does not check exactly.
    """
    from .fastcheck import exact_rows

    f = r.farkas
    if f is None or len(f.eq) != p.m_eq or len(f.ub) < p.m_ub:
        return None
    y = np.concatenate([np.asarray(f.eq, dtype=float).reshape(p.m_eq),
                        np.maximum(np.asarray(f.ub, dtype=float)[:p.m_ub], 0.0)])
    S = _float_support(y)
    if S is None:
        return None
    A = np.concatenate([p.A_eq, p.A_ub], axis=0)
    col = y[S] @ A[S]
    scale = float((np.abs(y[S]) @ np.abs(A[S])).max(initial=0.0))
    J0 = [jj for jj in range(p.n) if abs(float(col[jj])) <= 1e-9 * max(scale, 1e-300)]
    G, _D = exact_rows(p, S)                 # integer rows D·[a | −b], one common D
    if J0:
        M = flint.fmpz_mat(len(J0), len(S), [G[t][jj] for jj in J0 for t in range(len(S))])
        X, nullity = M.nullspace()
        if nullity == 0:
            return None
        basis = [[int(X[k, c]) for k in range(len(S))] for c in range(nullity)]
    else:
        basis = [[1 if k == t else 0 for k in range(len(S))] for t in range(len(S))]
    return _farkas_on_support(
        p, basis, y, S, "invalid",
        LPResult(LPStatus.INFEASIBLE, backend=f"certified({r.backend})", exact=True,
                 certified=True, native_status=r.native_status,
                 message="Farkas vector on the support of the dual ray, recomputed exactly"))


def _float_support(y: np.ndarray) -> list[int] | None:
    """Indices of the float multipliers ``y`` above ``1e-9`` of the largest, or None when
    ``y`` is not finite or all zero."""
    if not np.all(np.isfinite(y)):
        return None
    top = float(np.abs(y).max(initial=0.0))
    if not top > 0.0:
        return None
    out: list[int] = np.flatnonzero(np.abs(y) > 1e-9 * top).tolist()
    return out


def _int_vector_floats(vec: Sequence[int]) -> tuple[np.ndarray, int]:
    """``vec`` (Python integers of any size) as floats scaled by ``2^-shift``, and ``shift``.

    Integer null vectors of rows with large rational entries overflow ``float``; the shift
    keeps the largest entry below ``2^53`` so the float copy keeps the vector's direction.
    """
    top = max((abs(c) for c in vec), default=0)
    sh = max(top.bit_length() - 53, 0)
    return np.array([float(c >> sh) if c >= 0 else -float((-c) >> sh) for c in vec]), sh


def _null_vector_near(basis: Sequence[Sequence[int]], y: np.ndarray) -> list[int] | None:
    """The integer vector of ``span(basis)`` nearest the float multipliers ``y``.

    ``basis`` holds integer null vectors over a row support, ``y`` the float multipliers on
    that support, shape (len(support),).  With one vector its sign follows ``y``; with more the
    combination nearest ``y`` (least squares on float copies, :func:`_int_vector_floats`; the
    coefficients rounded to dyadics and applied to the exact integer vectors).  None when the
    least-squares fit is degenerate.
    """
    scaled = [_int_vector_floats(b) for b in basis]
    if len(basis) == 1:
        vec = list(basis[0])
        return [-c for c in vec] if float(scaled[0][0] @ y) < 0 else vec
    Xf = np.array([f for f, _ in scaled]).T
    coef = np.linalg.lstsq(Xf, y, rcond=None)[0]
    top_c = float(np.abs(coef).max(initial=0.0))
    if not (top_c > 0.0 and np.isfinite(top_c)):
        return None
    k2 = 40 - math.frexp(top_c)[1]
    top_sh = max(sh for _, sh in scaled)
    # coefficient c_k on b_k·2^-sh_k is, up to the positive factor 2^-top_sh, c_k·2^(top-sh_k)
    ci = [int(v) << (top_sh - sh) for v, (_, sh) in zip(np.rint(coef * 2.0**k2).tolist(), scaled,
                                                          strict=True)]
    return [sum(cc * bb[k] for cc, bb in zip(ci, basis, strict=True)) for k in range(len(y))]


def _farkas_on_support(p: LPProblem, basis: Sequence[Sequence[int]], y: np.ndarray,
                       S: Sequence[int], claim: str, template: LPResult) -> Certificate | None:
    """The exact Farkas vector of ``p`` in the span of ``basis`` nearest the float multipliers.

    ``basis`` holds integer vectors over the row support ``S`` (equality rows, then ``A_ub``
    rows of ``p``) whose combination of the variable columns vanishes; with one vector its sign
    follows ``y``, with more the combination nearest ``y[S]`` (least squares, dyadic
    coefficients).  :func:`fmkernel.fastcheck.farkas_from_rows` completes it with the bound
    multipliers and proves it; the certificate is ``claim`` with ``template``'s result fields
    and the proved vector, or None when the proof fails.
    """
    from .fastcheck import farkas_from_rows

    vec = _null_vector_near(basis, y[list(S)])
    if vec is None:
        return None
    num = [0] * (p.m_eq + p.m_ub)
    for c, i in zip(vec, S, strict=True):
        num[i] = c
    got, t, chk = farkas_from_rows(p, num, 1)
    if got is None or not chk.ok:
        return None
    k_eq, k_ub = p.m_eq, p.m_ub
    zero = Fraction(0)
    vals = [Fraction(v, t) if v else zero for v in got]
    fk = Farkas(np.array(vals[:k_eq], dtype=object), np.array(vals[k_eq:k_eq + k_ub], dtype=object),
                np.array(vals[k_eq + k_ub:k_eq + k_ub + p.n], dtype=object),
                np.array(vals[k_eq + k_ub + p.n:], dtype=object), exact=True)
    return Certificate(claim, "farkas", p, replace(template, farkas=fk))


def _pivoted_qr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``|diag R|`` and the column order ``piv`` of a QR with column pivoting
    ``A[:, piv] = Q R`` (``A`` of shape (k, n); shapes (min(k, n),) and (n,)).

    LAPACK ``dgeqp3`` called directly, as ``scipy.linalg.qr(A, pivoting=True)`` calls it,
    without that wrapper's per-call cost (tens of µs on the tiny matrices of the hot path).
    Raises ValueError on a non-finite entry (as scipy does).
    """
    a = np.array(A, dtype=float, order="F")
    if a.size == 0:
        return np.zeros(0), np.arange(a.shape[1])
    if not np.isfinite(a).all():
        raise ValueError("array must not contain infs or NaNs")
    qr, jpvt, _, _, info = _lapack("geqp3")(a, overwrite_a=1)
    if info != 0:
        raise ValueError(f"dgeqp3 failed (info {info})")
    diag: np.ndarray = np.abs(np.diagonal(qr))
    return diag, jpvt - 1


def _orthonormal_columns(A: np.ndarray) -> np.ndarray:
    """The ``Q`` of the reduced QR ``A = Q R`` (``A`` of shape (n, k), ``Q`` of shape
    (n, min(n, k))), as ``numpy.linalg.qr(A)`` (LAPACK ``dgeqrf`` + ``dorgqr``, called
    directly)."""
    a = np.array(A, dtype=float, order="F")
    n, k = a.shape
    r = min(n, k)
    if r == 0:
        return np.zeros((n, 0))
    if not np.isfinite(a).all():
        raise ValueError("array must not contain infs or NaNs")
    qr, tau, _, info = _lapack("geqrf")(a, overwrite_a=1)
    if info != 0:
        raise ValueError(f"dgeqrf failed (info {info})")
    q, _, info = _lapack("orgqr")(qr[:, :r], tau[:r], overwrite_a=1)
    if info != 0:
        raise ValueError(f"dorgqr failed (info {info})")
    out: np.ndarray = q
    return out


_LAPACK: dict[str, Any] = {}


def _lapack(name: str) -> Any:
    """The double-precision LAPACK routine ``d<name>`` of scipy (looked up once)."""
    f = _LAPACK.get(name)
    if f is None:
        from scipy.linalg import lapack

        f = _LAPACK[name] = getattr(lapack, "d" + name)
    return f


def _snap_point(x: np.ndarray, A: np.ndarray, b: np.ndarray) -> tuple[list[int], int] | None:
    """The float point ``x`` moved exactly onto ``A x = b`` (float rows taken at their exact
    binary values), as ``(num, den)``.

    ``x`` is rounded to the grid ``2^-K`` (``max |x| · 2^K < 2^48``); then the ``k`` pivot
    coordinates of a float QR with column pivoting of ``A`` (shape (k, n), full row rank) are
    re-solved exactly (``flint.fmpq_mat``) with the others held.  None when ``A`` looks rank
    deficient.
    """
    top = float(np.abs(x).max(initial=0.0))
    K = min(max(48 - math.frexp(top)[1], 0), 1000) if top > 0.0 else 0
    num = [int(v) for v in np.rint(x * 2.0**K).tolist()]
    den = 1 << K
    k = A.shape[0]
    if k == 0:
        return num, den
    diag, piv = _pivoted_qr(A)
    if diag.size < k or not diag[k - 1] > 1e-10 * diag[0]:
        return None
    J = [int(j) for j in piv[:k]]
    rest = [j for j in range(len(num)) if j not in J]
    # the float rows as integers over one power of two (exact), the rest of x held fixed:
    # M z = D·b − A_rest num_rest / den, solved exactly in rationals
    from .exactcheck import dyadic_integers

    ints, D = dyadic_integers(A)
    n = A.shape[1]
    rows_i = [ints[i * n:(i + 1) * n] for i in range(k)]
    rhs = []
    for i in range(k):
        bi = Fraction(b[i])
        acc = sum(rows_i[i][j] * num[j] for j in rest)          # D·den·(A_rest x_rest)
        rhs.append(flint.fmpq(bi.numerator * D * den - acc * bi.denominator,
                              bi.denominator * den))
    M = flint.fmpz_mat(k, k, [rows_i[i][j] for i in range(k) for j in J])
    try:
        z = flint.fmpq_mat(M).solve(flint.fmpq_mat(k, 1, rhs)).entries()
    except ZeroDivisionError:
        return None
    q = math.lcm(den, *(int(c.q) for c in z))
    out = [v * (q // den) for v in num]
    for t, j in enumerate(J):
        out[j] = int(z[t].p) * (q // int(z[t].q))
    return out, q


def _active_rows(x: np.ndarray, E: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Indices of a maximal set of rows of ``A x <= b`` tight at ``x`` (float slack within
    ``1e-9`` relative) that are independent of each other and of the equality rows ``E``."""
    s = b - A @ x
    tight = np.flatnonzero(s <= 1e-9 * (1.0 + np.abs(b) + np.abs(A) @ np.abs(x)))
    if tight.size == 0:
        return tight
    T = A[tight]
    scale = float(np.abs(T).max())
    if E.shape[0]:
        Q = _orthonormal_columns(E.T)
        T = T - (T @ Q) @ Q.T
    diag, piv = _pivoted_qr(T.T)
    r = int(np.count_nonzero(diag > 1e-9 * scale))
    out: np.ndarray = tight[piv[:r]]
    return out


def _proved_point(p: LPProblem, pt: tuple[list[int], int] | None, message: str
                  ) -> tuple[LPResult | None, str | None]:
    """``pt = (num, den)`` as a certified FEASIBLE result of ``p`` if it proves exactly, else
    None and the first violated row (``"ub[i]"``, ...; None when there is no point)."""
    from .fastcheck import prove_point

    if pt is None:
        return None, None
    chk = prove_point(p, *pt)
    if not chk.ok:
        return None, chk.failed
    num, den = pt
    return LPResult(LPStatus.FEASIBLE, witness=np.array([Fraction(v, den) for v in num],
                                                        dtype=object),
                    exact=True, certified=True, backend="certified(highs-hot)",
                    message=message), None


def _proved_in_blocks(pool: _BinaryPool, pt: tuple[list[int], int], which: int, message: str
                      ) -> LPResult | None:
    """:func:`_proved_point` for a point already proved in a region of the same cell whose
    rows are those of ``p`` but the blocks of the contacts in the mask ``which``: only those
    blocks' rows are checked (:meth:`_BinaryPool.blocks_hold`)."""
    if not pool.blocks_hold(pt, which):
        return None
    num, den = pt
    return LPResult(LPStatus.FEASIBLE, witness=np.array([Fraction(v, den) for v in num],
                                                        dtype=object),
                    exact=True, certified=True, backend="certified(highs-hot)",
                    message=message)


def _is_binary(v: Any) -> bool:
    """True when the exact number ``v`` (Fraction or int) is a binary64 float."""
    d = v.denominator
    if d & (d - 1) == 0 and abs(v.numerator) < 2**53 and d <= 2**1022:
        return True                     # a 53-bit integer over a power of two
    return bool(Fraction(float(v)) == v)


class _BinaryPool:
    """Every contact's and cell's rows as floats, when the exact data ARE binary floats.

    Certified hot path: a verdict's problems are assembled from these rows as float-mode
    :class:`LPProblem` s, whose data (taken at their exact binary values, as
    :mod:`fmkernel.fastcheck` and ``fmkernel check-certificate`` read them through
    ``exact_view``) equal the exact problems.  ``ok`` is False when some exact number is not a
    binary float; the certified path then re-solves (:func:`_certify_verdict`).
    """

    def __init__(self, contacts: Sequence[Contact], cells: Sequence[Cell], space: Space,
                 binary: bool = False,
                 floats: tuple[Sequence[Contact], Sequence[Cell]] | None = None) -> None:
        self.space = space
        self.ids = [c.id for c in contacts]
        ex_cells = [_exact_cell(c, space) for c in cells]
        ex_blocks = [_exact_block(c, space) for c in contacts]
        #: :func:`_exact_cell` of every cell, :func:`_exact_block` of every contact
        self.exact_cells, self.exact_blocks = ex_cells, ex_blocks
        ex_sep = [_sep_rows(contacts, c.to_mode(Mode.EXACT), space) for c in cells]
        lo, hi = space.bounds(Mode.EXACT)
        if binary:
            self.ok = True       # the caller's data are float-mode: binary by construction
        else:
            vals: list[Any] = []
            for L in ex_cells:
                vals += [*L.A_eq.ravel(), *L.b_eq, *L.A_ub.ravel(), *L.b_ub]
            for bl in ex_blocks:
                vals += [*bl[0].ravel(), *bl[1]]
            self.ok = all(_is_binary(v) for v in vals)

        def f(a: np.ndarray) -> np.ndarray:
            return np.asarray(a, dtype=float)

        n = space.dim
        # the float rows: rounded from the exact ones, or (``floats``: the same contacts and
        # cells in float mode, rounded alike) read from those directly
        fl_cells: Sequence[HPolytope] = ex_cells
        fl_blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]] = ex_blocks
        fl_sep: Sequence[tuple[np.ndarray, np.ndarray]] = ex_sep
        if floats is not None:
            fc, fl = floats
            fl_cells = [c.polytope.lift(space).to_mode(Mode.FLOAT) for c in fl]
            fl_blocks = [_block(c, space, Mode.FLOAT) for c in fc]
            fl_sep = [_sep_rows(fc, c.to_mode(Mode.FLOAT), space) for c in fl]

            def f(a: np.ndarray) -> np.ndarray:
                return np.asarray(a, dtype=float) + 0.0      # −0.0 → 0.0, as float(Fraction)

        self.cells = [(f(L.A_eq).reshape(-1, n), f(L.b_eq), f(L.A_ub).reshape(-1, n), f(L.b_ub),
                       list(L.labels_eq), list(L.labels_ub) or [""] * L.A_ub.shape[0])
                      for L in fl_cells]
        self.blocks = [(f(A).reshape(-1, n), f(b), lab) for A, b, lab in fl_blocks]
        self.sep = [(f(B).reshape(-1, n), f(d)) for B, d in fl_sep]
        self.sep_exact = ex_sep
        # bounds stay exact (Fractions: read exactly by prove_point and by exact_view)
        self.lo, self.hi = tuple(lo), tuple(hi)
        rows, rhs = [], []
        for jj, (a, c) in enumerate(zip(lo, hi, strict=True)):
            for sign, v in ((1.0, c), (-1.0, a)):
                if v is not None:
                    r = np.zeros(n)
                    r[jj] = sign
                    rows.append(r)
                    rhs.append(v if sign > 0 else -v)
        #: the bounds as rows ``±x_j <= ±bound`` (float) with exact right-hand sides
        self.bound_A = np.array(rows, dtype=float).reshape(-1, n)
        self.bound_b = rhs
        self.bound_bf = np.array([float(v) for v in rhs], dtype=float)
        #: float point (by id, kept alive) -> its exactly moved versions that proved, each
        #: with its :meth:`on_surfaces` mask, and the cell and set (mask) of the region
        #: ``R_j(C0)`` it was proved in
        self.snapped: dict[int, tuple[Any, list[tuple[tuple[list[int], int], int, int,
                                                       int]]]] = {}
        self._surf_rows: list[list[int] | None] | None = None
        self._ints: list[list[list[int]]] | None = None
        #: the cell-independent rows of :class:`_HomRows` (built by the first cell's)
        self.hom_parts: Any = None
        self.names = space.names
        #: (float point id, set, cell) whose widened point proof failed -> the point (alive)
        self.failed: dict[tuple[int, frozenset[int], int], Any] = {}
        #: attempts and successes of the optional proof routes (:meth:`worth`)
        self.tally: dict[str, list[int]] = {}
        self._regions: dict[tuple[frozenset[int], int], LPProblem] = {}

    def worth(self, route: str, rate: float = 0.3, warmup: int = 20) -> bool:
        """True while the optional proof route ``route`` pays (performance only: every route
        ends in its own exact proof, and a skipped route leaves the verdict to the next one):
        during its first ``warmup`` attempts, then while it succeeds in >= ``rate`` of them."""
        tries, wins = self.tally.setdefault(route, [0, 0])
        return tries < warmup or wins >= rate * tries

    def note(self, route: str, ok: bool) -> None:
        """Count one attempt of ``route`` (see :meth:`worth`)."""
        t = self.tally.setdefault(route, [0, 0])
        t[0] += 1
        t[1] += int(ok)

    def region(self, C: frozenset[int], j: int, delta: float | np.ndarray = 0.0
               ) -> LPProblem:
        """:func:`batch_region_problem` of (C, cell j) (float rows, exact binary values);
        with ``delta > 0`` (powers of two: one, or one per other contact) the other contacts'
        separation rows tightened by ``delta`` are appended (the :func:`strict_problem` rows;
        the caller checks that the subtraction is exact).  The plain regions are built once
        per (C, j) (immutable problems, shared by the verdicts' certificates)."""
        plain = delta == 0.0 if isinstance(delta, float) else not np.any(delta > 0.0)
        if plain:
            got = self._regions.get((C, j))
            if got is not None:
                return got
        Ae, be, Au, bu, le, lu = self.cells[j]
        ins = sorted(C)
        A = [Au, *(self.blocks[i][0] for i in ins)]
        b = [bu, *(self.blocks[i][1] for i in ins)]
        labels = lu + [x for i in ins for x in self.blocks[i][2]]
        if not plain:
            others = [k for k in range(len(self.ids)) if k not in C]
            B, d = self.sep[j]
            dl = np.broadcast_to(np.asarray(delta, dtype=float), (len(others),))
            A.append(B[others])
            b.append(d[others] - dl)
            labels += [f"sep[{self.ids[k]}] - {v!r}" for k, v in zip(others, dl.tolist(),
                                                                     strict=True)]
        Aub, bub = np.concatenate(A, axis=0), np.concatenate(b)
        for arr in (Ae, be, Aub, bub):
            arr.flags.writeable = False
        out = LPProblem(self.names, Ae, be, Aub, bub, self.lo, self.hi, Mode.FLOAT,
                        None, tuple(le), tuple(labels))
        if plain:
            self._regions[C, j] = out
        return out

    def on_surfaces(self, pt: tuple[list[int], int]) -> int:
        """The contacts (a mask) whose C-surface ``a x = b`` the exact point ``x = num / den``
        lies on, exactly; a contact whose block does not start with the pair
        ``a x <= b``, ``−a x <= −b`` is always in the mask (nothing is ruled out for it).

        A point off the C-surface of some ``i ∈ C`` violates one of those two rows of
        ``R(C)`` (every region of C holds contact i's block), so no proof in ``R(C)`` exists.
        """
        if self._surf_rows is None:
            from .exactcheck import dyadic_integers

            self._surf_rows = []
            for A, b, _ in self.blocks:
                pair = (A.shape[0] >= 2 and np.array_equal(A[1], -A[0])
                        and float(b[1]) == -float(b[0]))
                self._surf_rows.append(dyadic_integers(np.append(A[0], -b[0]))[0] if pair
                                       else None)
        num, den = pt
        v = [*num, den]
        out = 0
        for i, g in enumerate(self._surf_rows):
            if g is None or sum(map(int.__mul__, g, v)) == 0:
                out |= 1 << i
        return out

    def _block_ints(self) -> list[list[list[int]]]:
        """Per contact, every row of its exact block (C-surface pair, extent rows) scaled
        once to integers ``[a | −b]`` (positive multiples: the signs of ``a x − b`` at a
        point over a positive denominator are the rows' own)."""
        if self._ints is None:
            self._ints = []
            for A, b, _ in self.exact_blocks:
                rows = []
                for k in range(A.shape[0]):
                    fr = [(v if type(v) is Fraction else Fraction(v)).as_integer_ratio()
                          for v in (*A[k], -b[k])]
                    den = math.lcm(*(q for _, q in fr))
                    rows.append([pn * (den // q) for pn, q in fr])
                self._ints.append(rows)
        return self._ints

    def _holds(self, v: list[int], which: int) -> int:
        """The contacts of the mask ``which`` whose whole block holds at ``v = [*num, den]``
        (``x = num / den``, ``den > 0``), exactly, as a mask."""
        ints = self._block_ints()
        mul = int.__mul__
        out = 0
        i = 0
        while which:
            if which & 1 and all(sum(map(mul, g, v)) <= 0 for g in ints[i]):
                out |= 1 << i
            which >>= 1
            i += 1
        return out

    def blocks_hold(self, pt: tuple[list[int], int], which: int) -> bool:
        """True when ``x = num / den`` satisfies, exactly, every row of the blocks of the
        contacts in the mask ``which`` (their C-surface pairs and extent rows ``a x <= b``),
        in integers (:meth:`_block_ints`)."""
        num, den = pt
        return self._holds([*num, den], which) == which

    def exact_touch(self, x: Sequence[Any] | np.ndarray) -> int:
        """The contacts (a mask) whose exact polytope ``H_l`` holds the exact point ``x``: every
        row of the exact block of ``l`` (C-surface pair, extent rows) satisfied, exactly.

        A point proved in a region ``R_j(C)`` lies in ``R_j(T)`` for every ``T`` between C and
        this mask (the cell's rows and bounds hold already), so its proof serves all those
        sets (lemma 1 of :func:`_certify_reused`).  Integer arithmetic (:meth:`_block_ints`),
        the point over one denominator.
        """
        fr = [(v if type(v) is Fraction else Fraction(v)).as_integer_ratio() for v in x]
        den = math.lcm(*(q for _, q in fr))
        return self._holds([*(pn * (den // q) for pn, q in fr), den],
                           (1 << len(self.exact_blocks)) - 1)

    def surfaces(self, C: frozenset[int], j: int) -> tuple[np.ndarray, np.ndarray]:
        """The equality rows of every point of the region: the cell's, the C-surfaces."""
        Ae, be = self.cells[j][0], self.cells[j][1]
        ins = sorted(C)
        return (np.concatenate([Ae, *(self.blocks[i][0][:1] for i in ins)], axis=0),
                np.concatenate([be, *(self.blocks[i][1][:1] for i in ins)]))


def _certify_from_point(fv: Verdict, C: frozenset[int], j: int, pool: _BinaryPool,
                        touch: frozenset[int] | None = None,
                        alt: Sequence[np.ndarray] = ()
                        ) -> tuple[Verdict, frozenset[int]] | None:
    """A float verdict of the hot path proved from its own point, with the set ``T ⊇ C``
    whose region ``R(T)`` the point is proved in, or None (not proved).

    The point is moved exactly onto the C-surfaces and a maximal independent set of the
    region rows tight at it (:func:`_active_rows`, :func:`_snap_point`), then
    :func:`fmkernel.fastcheck.prove_point` checks it exactly:

    * exact: against the region with every other separation row tightened by ``δ`` (a power
      of two at most half the smallest float slack) — the ``"exact"`` witness;
    * valid (not exact): against the region — the ``"valid"`` witness (the "not exact" proof
      is the caller's).  With ``touch ⊇ C`` (the contacts the float point makes) the point is
      moved onto all their C-surfaces and proved in ``R(touch) ⊆ R(C)``: one proof that also
      shows every subset of ``touch`` valid (reused by :func:`_certify_reused`).

    ``alt``: other float points of ``R(C)``.  When the point is a degenerate vertex whose
    tight rows are independent in float but not exactly (planes a few ulps apart), no exact
    vertex is near it; the average with the other points is then tried once (it lies in
    ``R(C)``, on fewer tight rows, and still separates strictly what the point separates).
    """
    got = _certify_point_once(fv, C, j, pool, touch)
    if got is None and alt and fv.witness is not None:
        x = np.mean([np.asarray(fv.witness, dtype=float), *alt], axis=0)
        got = _certify_point_once(replace(fv, witness=x), C, j, pool, None)
    return got


def _certify_point_once(fv: Verdict, C: frozenset[int], j: int, pool: _BinaryPool,
                        touch: frozenset[int] | None
                        ) -> tuple[Verdict, frozenset[int]] | None:
    """:func:`_certify_from_point` for one float point."""
    import math

    if not pool.ok or fv.witness is None:
        return None
    x = np.asarray(fv.witness, dtype=float)
    if touch is not None and not fv.exact and touch != C:
        key = (id(fv.witness), touch, j)
        got = None
        if pool.failed.get(key) is not fv.witness:       # not tried in vain before
            got = _certify_point_once(fv, touch, j, pool, None)
            if got is None:
                pool.failed[key] = fv.witness
        if got is not None:
            v = got[0]
            p = pool.region(C, j)
            return Verdict(fv.cell, True, False, None, v.witness,
                           (Certificate("valid", "witness", p, v.certificates[0].result),)), touch
    delta: float | np.ndarray = 0.0
    others = [k for k in range(len(pool.ids)) if k not in C]
    if fv.exact and others:
        B, d = pool.sep[j]
        tw = float((d[others] - B[others] @ x).min())
        if not tw > 0.0:
            return None
        # per row a power of two <= tw / 2 whose subtraction from the row's bound is exact
        dl = np.full(len(others), 2.0 ** (math.frexp(tw)[1] - 2))
        do = d[others]
        bad = (do - dl) + dl != do
        while bad.any():
            dl[bad] *= 0.5
            if not np.all(dl > 2.0**-900):
                return None
            bad = (do - dl) + dl != do
        delta = dl
    p = pool.region(C, j, delta)
    msg0 = "the hot solve's point, moved exactly onto its active rows"
    if isinstance(delta, np.ndarray):
        msg0 += f": every other contact separated by >= {float(delta.min())!r}"
    # the same float point moved exactly before (for another set or cell): try it as it is,
    # unless it is off a C-surface of C (then it violates a row of R(C): no proof)
    cached = pool.snapped.get(id(fv.witness))
    if cached is not None and cached[0] is fv.witness:
        c = _mask(C)
        plain = not isinstance(delta, np.ndarray)
        for pt0, on, j0, c0 in cached[1]:
            if c & ~on:
                continue
            if plain and j0 == j:
                # proved in R_j(C0) before: the rows of R_j(C) not in it are the blocks of
                # C ∖ C0 (on their C-surfaces already, by the mask); only those are checked
                r0 = _proved_in_blocks(pool, pt0, c & ~c0, msg0)
            else:
                r0, _ = _proved_point(p, pt0, msg0)
            if r0 is not None:
                claim0 = "exact" if isinstance(delta, np.ndarray) else "valid"
                return Verdict(fv.cell, True, fv.exact, None, r0.witness,
                               (Certificate(claim0, "witness", p, r0),)), C
    E, e = pool.surfaces(C, j)
    if E.shape[0] > 1:
        # an independent subset of the equalities (C-surfaces of parallel or dependent
        # contacts): met exactly, it meets the rest when they depend on it exactly; if they
        # do not, prove_point below says so
        diag, piv = _pivoted_qr(E.T)
        keep = np.sort(piv[:int(np.count_nonzero(diag > 1e-9 * diag[0]))])
        E, e = E[keep], e[keep]
    A_all = np.concatenate([p.A_ub, pool.bound_A])
    b_all = np.concatenate([p.b_ub, pool.bound_bf])
    m = p.m_ub
    Ex, ex = E, [Fraction(float(v)) for v in e]
    r = None
    for _ in range(3):
        # a tight row left out as dependent may be violated by an ulp at the moved point:
        # then it joins the equalities and the point is moved again
        pick = _active_rows(x, Ex, A_all, b_all)
        b_exact = [Fraction(float(b_all[i])) if i < m else Fraction(pool.bound_b[i - m])
                   for i in pick.tolist()]
        pt = _snap_point(x, np.concatenate([Ex, A_all[pick]]),
                         np.array([*ex, *b_exact], dtype=object))
        if pt is None:
            return None
        r, failed = _proved_point(p, pt, msg0)
        if r is not None:
            if fv.witness is not None:
                seen = pool.snapped.setdefault(id(fv.witness), (fv.witness, []))
                if seen[0] is fv.witness and len(seen[1]) < 4:
                    seen[1].append((pt, pool.on_surfaces(pt), j, _mask(C)))
            break
        if failed is None or not failed.startswith("ub["):
            return None
        i = int(failed[3:-1])
        if not float(b_all[i] - A_all[i] @ x) <= 1e-9 * (1.0 + abs(float(b_all[i]))
                                                        + float(np.abs(A_all[i]) @ np.abs(x))):
            return None                                       # not a tight row: give up
        Ex = np.concatenate([Ex, A_all[i:i + 1]])
        ex = [*ex, Fraction(float(b_all[i]))]
    if r is None:
        return None
    claim = "exact" if isinstance(delta, np.ndarray) else "valid"
    return Verdict(fv.cell, True, fv.exact, None, r.witness,
                   (Certificate(claim, "witness", p, r),)), C


def _basis_system(model: Any, vr: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                  pool: _BinaryPool) -> list[tuple[list[int], Any]] | None:
    """The ``n + 1`` equations of a hot solve's optimal basis over ``(x, t)``, exactly.

    ``vr`` is :meth:`fmkernel.lpbatch.HotCellModel.vertex_rows` read right after the solve:
    the nonbasic rows and columns, each at one of its bounds.  The rows (binary floats: exact
    data when ``pool.ok``) are scaled to integers over one power of two
    (:func:`fmkernel.exactcheck.dyadic_integers`), the column bounds taken exactly
    (``pool.lo``, ``pool.hi``; ``t <= 1``).  Each equation is ``(integers, fmpq rhs)``.
    """
    from .exactcheck import dyadic_integers

    rows, values, cols, upper = vr
    n = pool.space.dim
    k = n + 1
    if rows.size + cols.size != k:
        return None
    out: list[tuple[list[int], Any]] = []
    if rows.size:
        ints, D = dyadic_integers(model.rows_A[rows])
        for i, v in enumerate(values.tolist()):
            pn, qd = v.as_integer_ratio()
            out.append((ints[i * k:(i + 1) * k], flint.fmpq(pn * D, qd)))
    for c, up in zip(cols.tolist(), upper.tolist(), strict=True):
        e = [0] * k
        e[c] = 1
        b: Any = (Fraction(1) if up else None) if c == n else (pool.hi[c] if up else pool.lo[c])
        if b is None:
            return None
        pn, qd = b.as_integer_ratio()
        out.append((e, flint.fmpq(pn, qd)))
    return out


def _region_hint(model: Any, vr: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                 C: frozenset[int]) -> list[tuple[str, int, int]]:
    """The active rows and bounds of a hot solve's basis (``vr``,
    :meth:`~fmkernel.lpbatch.HotCellModel.vertex_rows`) as columns of the exact simplex
    (:data:`fmkernel.exact_simplex.ColumnKey`) over :func:`batch_region_problem` of ``C``:
    the cell's rows as they are, a C-surface as its two rows, the extent rows of the
    contacts of C; the slack rows and ``t`` have no counterpart there."""
    rows, _, cols, upper = vr
    q, m = model.q, model.m
    offs, _ = _block_offsets(model, C)
    keys: list[tuple[str, int, int]] = []
    for r in rows.tolist():
        if r < q:
            keys += [("eq", r, 1), ("eq", r, -1)]
        elif r < q + m:
            keys.append(("ub", r - q, 1))
        elif r < model.i_ext:
            o = offs.get(r - model.i_surf)
            if o is not None:
                keys += [("ub", o, 1), ("ub", o + 1, 1)]
        elif r < model.i_slack:
            i = int(model.ext_owner[r - model.i_ext])
            o = offs.get(i)
            if o is not None:
                keys.append(("ub", o + 2 + r - int(model.ext_rows[i][0]), 1))
    for jj, up in zip(cols.tolist(), upper.tolist(), strict=True):
        if jj < model.n:
            keys.append(("upper" if up else "lower", jj, 1))
    return keys


def _block_offsets(model: Any, C: frozenset[int]) -> tuple[dict[int, int], int]:
    """Where each contact's block starts among the inequality rows of
    :func:`batch_region_problem` of ``C`` (after the cell's ``m`` rows; contact order; two
    C-surface rows and the extent rows each), and where the blocks end."""
    offs: dict[int, int] = {}
    k = model.m
    for i in sorted(C):
        offs[i] = k
        k += 2 + len(model.ext_rows[i])
    return offs, k


def _hom_hint(model: Any, vr: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
              C: frozenset[int], pool: _BinaryPool) -> list[tuple[str, int, int]]:
    """:func:`_region_hint` over the homogenized problem of ``C`` (:meth:`_HomRows.problem`):
    the region's rows as there, then a slack row as the separation row of its contact and a
    bound as its homogenized bound row, and ``t = 1`` (the hot ``t`` has no bound there)."""
    keys = [k for k in _region_hint(model, vr, C) if k[0] not in ("lower", "upper")]
    rows, _, cols, upper = vr
    _, base = _block_offsets(model, C)
    bound_row: dict[tuple[int, bool], int] = {}
    for jj, (lo, hi) in enumerate(zip(pool.lo, pool.hi, strict=True)):
        if lo is not None:
            bound_row[jj, False] = len(bound_row)
        if hi is not None:
            bound_row[jj, True] = len(bound_row)
    out_pos = {k: t for t, k in enumerate(k for k in range(model.N) if k not in C)}
    sep0 = base + len(bound_row)
    for r in rows.tolist():
        if r >= model.i_slack:
            t = out_pos.get(r - model.i_slack)
            if t is not None:
                keys.append(("ub", sep0 + t, 1))
    for jj, up in zip(cols.tolist(), upper.tolist(), strict=True):
        b = bound_row.get((jj, bool(up))) if jj < model.n else None
        if b is not None:
            keys.append(("ub", base + b, 1))
    keys.append(("lower", model.n + 1, 1))
    return keys


def _solve_square(eqs: Sequence[tuple[list[int], Any]]) -> tuple[list[int], int] | None:
    """The solution of ``k`` exact equations in ``k`` unknowns as ``(num, den)`` (rationals,
    ``flint.fmpq_mat``), or None when they are singular."""
    k = len(eqs)
    try:
        z = flint.fmpq_mat(k, k, [v for r, _ in eqs for v in r]).solve(
            flint.fmpq_mat(k, 1, [b for _, b in eqs])).entries()
    except ZeroDivisionError:
        return None
    den = math.lcm(*(int(v.q) for v in z))
    return [int(v.p) * (den // int(v.q)) for v in z], den


def _basis_vertex(model: Any, vr: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                  pool: _BinaryPool) -> tuple[list[int], int] | None:
    """The exact vertex ``(x, t)`` of a hot solve's optimal basis (:func:`_basis_system`,
    solved in rationals), as ``(num, den)``; None when singular.  Nothing is claimed about
    the point: the callers prove what they use of it."""
    eqs = _basis_system(model, vr, pool)
    return None if eqs is None else _solve_square(eqs)


def _row_equation(p: LPProblem, failed: str, k: int) -> tuple[list[int], Any] | None:
    """Row ``failed`` (``"ub[i]"``, ``"eq[i]"``, ``"lower[j]"``, ``"upper[j]"``) of the float
    region problem ``p`` as an exact equation over ``(x, t)`` (``t`` coefficient 0)."""
    from .exactcheck import dyadic_integers

    kind, _, rest = failed.partition("[")
    i = int(rest[:-1])
    if kind in ("ub", "eq"):
        a, b = (p.A_ub[i], p.b_ub[i]) if kind == "ub" else (p.A_eq[i], p.b_eq[i])
        ints, D = dyadic_integers(np.asarray(a, dtype=float))
        f = Fraction(float(b))
        return [*ints, 0], flint.fmpq(f.numerator * D, f.denominator)
    bound = p.lower[i] if kind == "lower" else p.upper[i]
    if bound is None:
        return None
    e = [0] * k
    e[i] = 1
    fb = Fraction(bound)
    return e, flint.fmpq(fb.numerator, fb.denominator)


_Eq = tuple[list[int], Any]          # one exact equation over (x, t): integers, fmpq rhs


def _valid_at(C: frozenset[int], j: int, fv: Verdict, pt: tuple[list[int], int],
              pool: _BinaryPool) -> tuple[Verdict | None, _Eq | None]:
    """:func:`_valid_from_vertex` with, on failure, the violated row as an equation over
    ``(x, t)`` (:func:`_row_equation`; None when there is none to swap in)."""
    num, den = pt
    n = pool.space.dim
    p = pool.region(C, j)
    r, failed = _proved_point(p, (num[:n], den), "the exact vertex of the hot solve's basis")
    if r is not None:
        return Verdict(fv.cell, True, False, None, r.witness,
                       (Certificate("valid", "witness", p, r),)), None
    return None, None if failed is None else _row_equation(p, failed, n + 1)


def _valid_from_vertex(C: frozenset[int], j: int, fv: Verdict, pt: tuple[list[int], int],
                       pool: _BinaryPool) -> Verdict | None:
    """A "valid" witness of (C, cell j) from the exact basis vertex ``pt`` (its ``x`` part),
    proved by :func:`fmkernel.fastcheck.prove_point` against the region; else None."""
    return _valid_at(C, j, fv, pt, pool)[0]


def _exact_at(C: frozenset[int], fv: Verdict, pt: tuple[list[int], int], rows: _HomRows,
              model: Any = None) -> tuple[Verdict | None, _Eq | None]:
    """:func:`_exact_from_vertex` with, on failure, the violated row as an equation over
    ``(x, t)``: a region row ``a x = b``, or (with the hot ``model``) the violated
    separation row's slack row ``a_l x + ‖a_l‖∞ t = b_l``."""
    num, den = pt
    n = rows.n
    if num[n] <= 0:
        return None, None                 # t <= 0 at the vertex: no strict separation here
    x = num[:n]
    G = rows.int_rows(C)
    q = len(rows.i_eq)
    out = [k for k in range(rows.N) if k not in C]
    m_reg = len(G) - len(out)

    def region_eq(i: int) -> _Eq:
        g = G[i][0]
        return [*g[:n], 0], flint.fmpq(-g[n])

    # every row's value at (x, λ, t) = (x, 1, 0) over den, u_i = den·g_i·(x, 1, 0) (integers);
    # the separation rows' first: the slack of l is −u_l / (s_l·den), compared as integers
    xv = [*x, den, 0]
    u_sep: list[int] = []
    best_n, best_d = 0, 0                                             # slack_min = n / d
    for kk, (g, s) in zip(out, G[m_reg:], strict=True):
        val = sum(map(int.__mul__, g, xv))                            # s·den·(a_l x − b_l)
        if not val < 0:
            if model is None:
                return None, None
            from .exactcheck import dyadic_integers

            ints, D = dyadic_integers(model.rows_A[model.i_slack + kk])
            f = Fraction(float(model.sep_b[kk]))
            return None, (ints, flint.fmpq(f.numerator * D, f.denominator))
        u_sep.append(val)
        if not best_d or -val * best_d < best_n * (s * den):
            best_n, best_d = -val, s * den
    if not best_d:
        return None, None
    slack_min = Fraction(best_n, best_d)
    P, Q = slack_min.denominator, slack_min.numerator                 # λ = 1/m = P/Q
    W = [P * v for v in x] + [P * den, Q * den]                       # over Q·den
    # the whole proof: g_i·W = P·u_i + g_i[t]·Q·den for every row (W = P·xv + Q·den·e_t)
    QD = Q * den
    for i, (g, _) in enumerate(G):
        u = sum(map(int.__mul__, g, xv)) if i < m_reg else u_sep[i - m_reg]
        val = P * u + g[n + 1] * QD
        if (val != 0) if i < q else (val > 0):
            return None, region_eq(i) if i < m_reg else None
    D = Q * den
    wit = np.array([Fraction(v, D) for v in W], dtype=object)
    res = LPResult(LPStatus.FEASIBLE, witness=wit, exact=True, certified=True,
                   backend="certified(highs-hot)",
                   message="the exact vertex of the hot solve's basis, every other contact "
                           f"separated by >= {fraction_to_str(slack_min)}")
    xw = np.array([Fraction(v, den) for v in x], dtype=object)
    return Verdict(fv.cell, True, True, None, xw,
                   (Certificate("exact", "witness", rows.problem(C), res),)), None


def _exact_from_vertex(C: frozenset[int], fv: Verdict, pt: tuple[list[int], int],
                       rows: _HomRows) -> Verdict | None:
    """An "exactly C" witness from the exact basis vertex ``pt = (x, t)`` when ``t > 0``.

    With ``m = min_l (b_l − a_l x) > 0`` over the separation rows of ``l ∉ C``, the point
    ``(x̃, λ, t) = (x/m, 1/m, 1)`` of :func:`_hom_from_blocks` (C) is checked exactly on
    every row (:meth:`_HomRows.int_rows`, Python integers): region rows ``<= 0`` (equalities
    ``= 0``) and ``a_l x̃ − λ b_l + 1 <= 0``; with ``λ > 0`` it shows ``x ∈ R(C)`` with every
    other contact strictly separated.  None when any check fails.
    """
    return _exact_at(C, fv, pt, rows)[0]


def _from_basis(eqs: Sequence[_Eq],
                check: Callable[[tuple[list[int], int]], tuple[Verdict | None, _Eq | None]],
                tries: int = 1) -> tuple[Verdict, tuple[list[int], int]] | None:
    """A verdict proved at the exact vertex of ``eqs`` (:func:`_basis_system`), repaired at a
    degenerate vertex.

    ``check(pt)`` proves the claim at the vertex ``pt = (x, t)`` or returns the violated row
    as an equation.  Planes a few ulps apart meet a float vertex but not the exact one: the
    violated row is then swapped in for each basis equation in turn and the new vertex
    checked (an exact pivot tried by proof), up to ``tries`` rounds.  Returns the verdict and
    the vertex it was proved at, or None.  Every accepted verdict is ``check``'s proof.
    """
    pt = _solve_square(eqs)
    if pt is None:
        return None
    v, row = check(pt)
    if v is not None:
        return v, pt
    if tries <= 0 or row is None:
        return None
    if tries == 1:
        # the last round: the swapped vertices by rank-one updates of one exact inverse
        for pt1 in _swapped_vertices(eqs, row):
            if pt1 is not None:
                v1, _ = check(pt1)
                if v1 is not None:
                    return v1, pt1
        return None
    for i in range(len(eqs)):
        got = _from_basis([*eqs[:i], row, *eqs[i + 1:]], check, tries - 1)
        if got is not None:
            return got
    return None


def _swapped_vertices(eqs: Sequence[_Eq], row: _Eq) -> Iterator[tuple[list[int], int] | None]:
    """For ``i = 0, 1, …``: :func:`_solve_square` of ``eqs`` with equation ``i`` replaced by
    ``row`` (None when singular), from one exact inverse of the nonsingular ``eqs``.

    With ``B x = β`` (rows of ``eqs``), ``d_i = B⁻¹ e_i`` and the new row ``r x = β_r``: the
    swapped matrix has ``det = det(B)·(r·d_i)`` (singular iff ``r·d_i = 0``), and its solution
    is ``x + θ d_i`` with ``θ = (β_r − r·x) / (r·d_i)`` (the other rows keep ``b_t·d_i = 0``).
    Exact ``flint.fmpq`` arithmetic; each solution normalized as :func:`_solve_square` does.
    """
    k = len(eqs)
    try:
        inv = flint.fmpq_mat(k, k, [v for r, _ in eqs for v in r]).inv()
    except ZeroDivisionError:
        return
    x = inv * flint.fmpq_mat(k, 1, [b for _, b in eqs])
    R = flint.fmpq_mat(1, k, row[0])
    w = (R * inv).entries()                             # w_i = r·d_i
    rho = row[1] - (R * x)[0, 0]                        # β_r − r·x
    xs = x.entries()
    for i in range(k):
        if w[i] == 0:
            yield None
            continue
        th = rho / w[i]
        z = [xs[t] + th * inv[t, i] for t in range(k)]
        den = math.lcm(*(int(v.q) for v in z))
        yield [int(v.p) * (den // int(v.q)) for v in z], den


def _valid_from_basis(C: frozenset[int], j: int, fv: Verdict, eqs: Sequence[_Eq],
                      pool: _BinaryPool, tries: int = 1
                      ) -> tuple[Verdict, tuple[list[int], int]] | None:
    """A "valid" witness from the exact basis vertex (:func:`_from_basis`, :func:`_valid_at`)."""
    return _from_basis(eqs, lambda pt: _valid_at(C, j, fv, pt, pool), tries)


def _exact_from_basis(C: frozenset[int], fv: Verdict, eqs: Sequence[_Eq], rows: _HomRows,
                      model: Any, tries: int = 1) -> Verdict | None:
    """An "exactly C" witness from the exact basis vertex (:func:`_from_basis`,
    :func:`_exact_at`)."""
    got = _from_basis(eqs, lambda pt: _exact_at(C, fv, pt, rows, model), tries)
    return None if got is None else got[0]


def _hom_bound_rows(pool: _BinaryPool) -> tuple[list[list[Any]], list[str]]:
    """The finite space bounds as homogenized rows ``(∓e_j, ±v, 0)·(x̃, λ, t) <= 0``
    (``−x̃_j + lo_j λ <= 0``, ``x̃_j − hi_j λ <= 0``) and their labels."""
    n = pool.space.dim
    zero, one = Fraction(0), Fraction(1)
    rows: list[list[Any]] = []
    labels: list[str] = []
    for jj, (lo, hi) in enumerate(zip(pool.lo, pool.hi, strict=True)):
        for sign, v, name in ((-one, lo, "lower"), (one, hi, "upper")):
            if v is not None:
                e = [zero] * n
                e[jj] = sign
                rows.append([*e, v if sign < 0 else -v, zero])
                labels.append(f"{name}[{pool.space.names[jj]}]")
    return rows, labels


def _hom_from_blocks(C: frozenset[int], j: int, pool: _BinaryPool,
                     exact_cells: Sequence[HPolytope],
                     exact_blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]]
                     ) -> LPProblem:
    """:func:`homogenized_problem` of (C, cell j) in the row order of the batched LP.

    Variables ``(x̃, λ >= 0, t >= 1)``.  Equality rows: the cell's ``[A_eq | −b_eq | 0]``.
    Inequality rows ``[a | −b | 0] <= 0``: the cell's, each contact of C's block (C-surface
    ``<=``, ``>=``, extents), the bound rows (lower, upper per variable), then
    ``[a_l | −b_l | 1] <= 0`` for the separation rows of the other contacts.
    """
    space = pool.space
    n = space.dim
    zero, one = Fraction(0), Fraction(1)
    L = exact_cells[j]
    ins = sorted(C)
    A = np.concatenate([L.A_ub, *(exact_blocks[i][0] for i in ins)], axis=0).reshape(-1, n)
    b = np.concatenate([L.b_ub, *(exact_blocks[i][1] for i in ins)])
    labels = (list(L.labels_ub) or [""] * L.A_ub.shape[0]) + [
        x for i in ins for x in exact_blocks[i][2]]
    rows: list[list[Any]] = [[*A[i], -b[i], zero] for i in range(A.shape[0])]
    brows, blabels = _hom_bound_rows(pool)
    rows += brows
    labels += blabels
    B, d = pool.sep_exact[j]
    for k in range(len(pool.ids)):
        if k not in C:
            rows.append([*B[k], -d[k], one])
            labels.append(f"sep[{pool.ids[k]}]")
    Ae = np.array([[*L.A_eq[i], -L.b_eq[i], zero] for i in range(L.A_eq.shape[0])],
                  dtype=object).reshape(-1, n + 2)
    Au = np.array(rows, dtype=object).reshape(-1, n + 2)
    be, bu = np.full(Ae.shape[0], zero, dtype=object), np.full(Au.shape[0], zero, dtype=object)
    for arr in (Ae, be, Au, bu):
        arr.flags.writeable = False
    lam = _fresh(_LAMBDA, space.names)
    t = _fresh(_T, [*space.names, lam])
    return LPProblem((*space.names, lam, t), Ae, be, Au, bu, (None,) * n + (zero, one),
                     (None,) * (n + 2), Mode.EXACT, None, tuple(L.labels_eq), tuple(labels))


def _motzkin_from_duals(C: frozenset[int], j: int, model: Any, row_dual: np.ndarray,
                        col_dual: np.ndarray, pool: _BinaryPool,
                        exact_cells: Sequence[HPolytope],
                        exact_blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]],
                        rows: _HomRows | None = None) -> Certificate | None:
    """A "not exact" Motzkin certificate from the optimal duals of a hot solve with ``t* = 0``.

    With HiGHS' duals ``c = Aᵀy + z`` of ``minimize −t`` the multipliers ``u = −y`` (rows)
    and ``z`` (bounds) satisfy ``u A_x = z_x``, ``u·b = t* = 0`` and put weight 1 on the
    slack rows' ``t`` column: mapped onto the rows of :func:`_hom_from_blocks` (C-surface
    multiplier split by sign, ``z_x`` onto the lower/upper bound rows) they are a float Farkas
    vector of the homogenized system.  Its support ``S`` is kept and the multipliers are
    recomputed exactly as the (one-dimensional) left null space of the ``x̃`` columns on
    ``S``; :func:`fmkernel.fastcheck.farkas_from_rows` then proves it (signs, the ``λ`` and
    ``t`` columns, ``y·b < 0``).  None when any step fails.
    """

    n = pool.space.dim
    q, m = model.q, model.m
    u = -row_dual
    z = col_dual[:n]
    ins = sorted(C)
    parts = [u[q:q + m]]
    for i in ins:
        us = float(u[model.i_surf + i])
        parts.append(np.array([max(us, 0.0), max(-us, 0.0)]))
        parts.append(u[model.ext_rows[i]])
    bnd = []
    for jj, (lo, hi) in enumerate(zip(pool.lo, pool.hi, strict=True)):
        if lo is not None:
            bnd.append(max(float(z[jj]), 0.0))
        if hi is not None:
            bnd.append(max(-float(z[jj]), 0.0))
    parts.append(np.array(bnd, dtype=float))
    parts.append(np.array([u[model.i_slack + k] for k in range(len(pool.ids)) if k not in C],
                          dtype=float))
    y = np.concatenate([u[:q], *parts])
    S = _float_support(y)
    if S is None:
        return None
    if rows is not None:
        return _motzkin_on_support(C, y, S, rows)
    hom = _hom_from_blocks(C, j, pool, exact_cells, exact_blocks)
    G = np.concatenate([hom.A_eq, hom.A_ub], axis=0)
    # rows of Mᵀ: the x̃ columns over the support, each scaled to integers
    cols: list[int] = []
    for jj in range(n):
        col = [Fraction(G[i, jj]) for i in S]
        den = 1
        for v in col:
            den = den * v.denominator // math.gcd(den, v.denominator)
        cols.extend(int(v * den) for v in col)
    X, nullity = flint.fmpz_mat(n, len(S), cols).nullspace()
    if nullity == 0:
        return None
    basis = [[int(X[k, c]) for k in range(len(S))] for c in range(nullity)]
    return _farkas_on_support(
        hom, basis, y, S, "not-exact",
        LPResult(LPStatus.INFEASIBLE, backend="certified(highs-hot)", exact=True, certified=True,
                 message="Motzkin vector on the support of the hot solve's optimal duals, "
                 "recomputed and checked exactly"))


def _motzkin_on_support(C: frozenset[int], y: np.ndarray, S: Sequence[int], rows: _HomRows
                        ) -> Certificate | None:
    """:func:`_motzkin_from_duals` on the cell's integer rows (:class:`_HomRows`): the left
    null vector ``v`` of the ``x̃`` columns of the support rows (integers ``g_i = s_i·G_i``)
    gives the multipliers ``y_i = v_i s_i``; the ``λ`` and ``t`` column sums
    ``w = Σ v_i g_i`` go to the bound multipliers (``λ >= 0``, ``t >= 1``), and the vector
    proves "not exactly C" iff the inequality multipliers are >= 0, ``w_λ >= 0`` and
    ``w_t > 0`` (then ``y·b − lower·lo = −w_t < 0``).  All in Python integers."""
    n = rows.n
    G = rows.int_rows(C)
    q = len(rows.i_eq)
    M = flint.fmpz_mat(n, len(S), [G[i][0][jj] for jj in range(n) for i in S])
    X, nullity = M.nullspace()
    if nullity == 0:
        return None
    basis = [[int(X[k, c]) for k in range(len(S))] for c in range(nullity)]
    vec = _null_vector_near(basis, y[list(S)])
    if vec is None:
        return None
    yy = [0] * len(G)
    w_lam = w_t = 0
    for c, i in zip(vec, S, strict=True):
        if c == 0:
            continue
        g, s = G[i]
        if i >= q and c < 0:
            return None                     # an inequality multiplier must be >= 0
        yy[i] = c * s
        w_lam += c * g[n]
        w_t += c * g[n + 1]
    if w_lam < 0 or w_t <= 0:
        return None
    tot = w_t
    zero = Fraction(0)
    vals = [Fraction(v, tot) if v else zero for v in yy]        # mostly zeros: one object
    lower = [Fraction(0)] * n + [Fraction(w_lam, tot), Fraction(1)]
    f = Farkas(np.array(vals[:q], dtype=object), np.array(vals[q:], dtype=object),
               np.array(lower, dtype=object), np.array([Fraction(0)] * (n + 2), dtype=object),
               exact=True)
    res = LPResult(LPStatus.INFEASIBLE, farkas=f, backend="certified(highs-hot)", exact=True,
                   certified=True, message="Motzkin vector on the support of the hot solve's "
                   "optimal duals, recomputed exactly in integers")
    return Certificate("not-exact", "farkas", rows.problem(C), res)


def _verdict_text(v: Verdict) -> str:
    return "exact" if v.exact else ("valid, not exact" if v.valid else "invalid")


def _note_disagreement(stats: LPStats, fv: Verdict, v: Verdict, what: str) -> None:
    """Record a float verdict that the exact proof overturned (exact wins)."""
    if (fv.valid, fv.exact) != (v.valid, v.exact):
        stats.disagreements.append(f"{what}: float says {_verdict_text(fv)}, exact proves "
                                   f"{_verdict_text(v)} (exact kept)")


def _certify_hot(fv: Verdict, C: frozenset[int], j: int, ray: LPResult | None,
                 hot_duals: tuple[Any, np.ndarray, np.ndarray] | None, pool: _BinaryPool,
                 cts_exact: Sequence[Contact], cell_exact: Cell, exact_cells: Sequence[HPolytope],
                 exact_blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]], run: _Runner,
                 stats: LPStats, touch: frozenset[int] | None = None,
                 proved: list[tuple[frozenset[int], Any]] | None = None,
                 reuse_mz: Callable[[frozenset[int]], Certificate | None] | None = None,
                 alt: Sequence[np.ndarray] = (), hom_rows: _HomRows | None = None,
                 vertex: Callable[[], list[tuple[list[int], Any]] | None] | None = None,
                 vertex_first: bool = False,
                 region_hint: Callable[[], list[tuple[str, int, int]] | None] | None = None,
                 hom_hint: Callable[[], list[tuple[str, int, int]] | None] | None = None
                 ) -> Verdict:
    """Prove one hot-path float verdict exactly, re-solving only what its own data cannot prove.

    ``touch`` (the contacts the float point makes) widens the point proof of a valid, not
    exact verdict to ``R(touch)``; the set the point is proved in and the point are appended
    to ``proved``.
    ``reuse_mz(C)`` offers a Motzkin certificate re-embedded from a proved subset (lemma 4 of
    :func:`_certify_reused`) before the hot duals are tried.
    ``vertex()`` gives the exact equations of the hot solve's basis (:func:`_basis_system`):
    their vertex ``(x, t)`` is tried as the validity witness when the moved float point does
    not prove (repaired at a degenerate vertex, :func:`_valid_from_basis`), and as an
    "exactly C" witness when ``t > 0`` exactly and no Motzkin vector proves "not exact"
    (:func:`_exact_from_vertex`) — before any certified re-solve.  With ``vertex_first`` (the
    basis was read with the solve) the vertex is tried before the moved float point.

    invalid: the hot solve's dual ray (:func:`_invalid_from_batch`); exact: the hot point
    (:func:`_certify_from_point`); valid, not exact: the hot point as the validity witness and
    one certified solve of :func:`homogenized_problem` (its Farkas vector, or a witness with
    ``λ > 0`` that overturns the float answer).  Anything not proved so goes through
    :func:`_certify_verdict`, which decides alone.
    """
    space = pool.space
    what = f"cell {fv.cell}, contacts {{{', '.join(pool.ids[i] for i in sorted(C))}}}"
    in_q = [cts_exact[i] for i in sorted(C)]
    others = [c for k, c in enumerate(cts_exact) if k not in C]
    v: Verdict | None = None
    pv: Verdict | None = None

    def motzkin() -> tuple[Certificate | None, bool]:
        """A "not exactly C" certificate: re-embedded from a proved subset (True), else from
        the hot duals (False), else None."""
        mz = None if reuse_mz is None else reuse_mz(C)
        if mz is not None:
            stats.reused += 1
            return mz, True
        if hot_duals is None:
            return None, False
        return _motzkin_from_duals(C, j, *hot_duals, pool, exact_cells, exact_blocks,
                                   hom_rows), False

    if not fv.valid:
        if ray is not None:
            quick = _invalid_from_batch(ray, _region_from_blocks(
                exact_cells[j], [exact_blocks[i] for i in sorted(C)], space))
            if quick is None and pool.ok:
                quick = _invalid_on_support(ray, pool.region(C, j))
            if quick is not None:
                stats.batch_certified += 1
                v = Verdict(fv.cell, False, False, certificates=(quick,))
    elif fv.witness is not None:
        vert: tuple[list[int], int] | None = None
        repaired = False                 # vert is a repaired vertex (not the basis's own)
        got: tuple[Verdict, frozenset[int]] | None = None
        if vertex_first and vertex is not None and not fv.exact and pool.worth("vertex"):
            # the exact vertex of the solve's basis, proved in R(touch) (it then serves every
            # subset of touch) or else in R(C): no QR, no snapping
            eqs0 = vertex()
            vert = None if eqs0 is None else _solve_square(eqs0)
            if vert is not None:
                for T in ((touch, C) if touch is not None and touch != C else (C,)):
                    pT, _ = _valid_at(T, j, fv, vert, pool)
                    if pT is not None:
                        cert = pT.certificates[0]
                        if T != C:           # R(T) ⊆ R(C): the same point proves C valid
                            cert = Certificate("valid", "witness", pool.region(C, j),
                                               cert.result)
                        got = (Verdict(fv.cell, True, False, None, pT.witness, (cert,)), T)
                        break
            pool.note("vertex", got is not None)
        if got is None:
            got = _certify_from_point(fv, C, j, pool, touch, alt)
        pv = None if got is None else got[0]
        eqs = None if got is not None or vertex is None else vertex()
        if got is None and eqs is not None:
            vg = _valid_from_basis(C, j, fv, eqs, pool, 1)
            if vg is not None:
                pv, vert = vg
                repaired = True
                got = (pv, C)
        if got is not None and proved is not None:
            proved.append((got[1], got[0].witness))
        if pv is not None and (pv.exact or not others):
            stats.point_certified += 1
            v = replace(pv, exact=True)
        elif pv is not None:
            stats.point_certified += 1
            mz, reused = motzkin()
            if mz is not None and not reused:
                stats.motzkin_certified += 1
            if mz is not None:
                v = Verdict(fv.cell, True, False, None, pv.witness, (*pv.certificates, mz))
        if pv is None and not fv.exact and others and (hot_duals is not None
                                                       or reuse_mz is not None):
            # the point proof failed: a Motzkin vector (re-embedded from a proved subset, or
            # from the hot duals) still spares the homogenized solve
            mz, _ = motzkin()
            if mz is not None:
                preg = _region_from_blocks(exact_cells[j], [exact_blocks[i] for i in sorted(C)],
                                           space)
                rp = run.certified_hinted(preg, None if region_hint is None
                                          else region_hint())
                _check(rp, what)
                if rp.status is LPStatus.INFEASIBLE:
                    v = Verdict(fv.cell, False, False, None, None,
                                (Certificate("invalid", "farkas", preg, rp),))
                elif rp.witness is not None:
                    stats.motzkin_certified += 1
                    v = Verdict(fv.cell, True, False, None, as_exact_array(list(rp.witness)),
                                (Certificate("valid", "witness", preg, rp), mz))
        if v is None and pv is not None and not pv.exact and others and hom_rows is not None:
            # no Motzkin vector: the float t* = 0 may be a few-ulp boundary case, exact at the
            # basis vertex (the repaired one when validity needed it)
            if vert is not None and repaired:
                v = _exact_from_vertex(C, fv, vert, hom_rows)
            if v is None:
                eqs = None if vertex is None else vertex()
                if eqs is not None:
                    v = _exact_from_basis(C, fv, eqs, hom_rows,
                                          None if hot_duals is None else hot_duals[0],
                                          1 if pool.worth("repair-exact") else 0)
                    pool.note("repair-exact", v is not None)
            if v is not None:
                stats.point_certified += 1
        if v is None and pv is not None and not pv.exact and others:
            # the homogenized system: stacked from the cell's stored rows when there are
            # (the same system as homogenized_problem, C-surfaces as row pairs), else built
            hom = (hom_rows.problem(C) if hom_rows is not None
                   else homogenized_problem(in_q, others, cell_exact, space))
            r = run.certified_hinted(hom, None if hom_rows is None or hom_hint is None
                                     else hom_hint())
            _check(r, what)
            if r.status is LPStatus.INFEASIBLE:
                v = Verdict(fv.cell, True, False, None, pv.witness,
                            (*pv.certificates, Certificate("not-exact", "farkas", hom, r)))
            elif r.witness is not None:
                w = as_exact_array(list(r.witness))
                lam = w[space.dim]
                if lam > 0:
                    v = Verdict(fv.cell, True, True, None,
                                np.array([u / lam for u in w[:space.dim]], dtype=object),
                                (Certificate("exact", "witness", hom, r),))
    if v is None:
        v = _certify_verdict(fv, in_q, others, cell_exact, space, run, what)
    _note_disagreement(stats, fv, v, what)
    return v


def _certify_verdict(fv: Verdict, in_c: Sequence[Contact], others: Sequence[Contact],
                     cell: Cell, space: Space, run: _Runner, what: str) -> Verdict:
    """Prove (or correct) a float verdict in exact arithmetic; see the module docstring."""
    n = space.dim
    certs: list[Certificate] = []
    hom = homogenized_problem(in_c, others, cell, space)

    def try_hom() -> tuple[bool | None, np.ndarray | None]:
        r = run.certified(hom)
        _check(r, what)
        if r.status is LPStatus.INFEASIBLE:
            certs.append(Certificate("not-exact", "farkas", hom, r))
            return False, None
        assert r.witness is not None
        w = as_exact_array(list(r.witness))
        lam = w[n]
        if lam > 0:
            certs.append(Certificate("exact", "witness", hom, r))
            return True, np.array([v / lam for v in w[:n]], dtype=object)
        return None, None

    if fv.exact and others:
        ok, x = try_hom()
        if ok:
            return Verdict(cell.id, True, True, None, x, tuple(certs))
        certs.clear()
    preg = region(in_c, cell, space).to_mode(Mode.EXACT).to_lp()
    rp = run.certified(preg)
    _check(rp, what)
    if rp.status is LPStatus.INFEASIBLE:
        return Verdict(cell.id, False, False, None, None,
                       (Certificate("invalid", "farkas", preg, rp),))
    certs.append(Certificate("valid", "witness", preg, rp))
    assert rp.witness is not None
    xw = as_exact_array(list(rp.witness))
    if not others:  # nothing else to keep separated: exactly C wherever C is valid
        return Verdict(cell.id, True, True, None, xw, tuple(certs))
    ok, x = try_hom()
    if ok is True:
        return Verdict(cell.id, True, True, None, x, tuple(certs))
    if ok is False:
        return Verdict(cell.id, True, False, None, xw, tuple(certs))
    # λ = 0: unbounded region, inconclusive — solve the max-slack LP exactly.
    ms = max_slack_problem(in_c, others, cell.to_mode(Mode.EXACT), space).to_mode(Mode.EXACT)
    re = run.exact_lp(ms)
    v = _float_verdict(re, cell, n, True, what)
    certs.append(Certificate("exact" if v.exact else "not-exact", "exact-lp", ms, re))
    return Verdict(cell.id, True, v.exact, v.slack, v.witness, tuple(certs))


def decide(in_c: Sequence[Contact], others: Sequence[Contact], cell: Cell, space: Space, *,
           mode: Mode = Mode.FLOAT, certify: bool = False, backend: str | None = None
           ) -> Verdict:
    """One (C, cell) verdict: valid? exactly C? (ONE max-slack LP; certified: see module doc)."""
    stats = LPStats()
    run = _Runner(mode, certify, backend, stats)
    m = Mode.EXACT if mode is Mode.EXACT and not certify else Mode.FLOAT
    p = max_slack_problem([c.to_mode(m) for c in in_c], [c.to_mode(m) for c in others],
                          cell.to_mode(m), space)
    r = solve(p, backend=run.name)
    fv = _float_verdict(r, cell, space.dim, m is Mode.EXACT, f"cell {cell.id}")
    if certify:
        return _certify_verdict(fv, in_c, others, cell, space, run, f"cell {cell.id}")
    return fv


# ---------------------------------------------------------------------------------------------
# the lattice
# ---------------------------------------------------------------------------------------------

def _check_inputs(contacts: Sequence[Contact], cells: Sequence[Cell]) -> Space:
    ids = [c.id for c in contacts]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise InputError(f"contact ids repeat: {', '.join(dup)}", field="contacts",
                         fix="give every contact a unique id")
    cids = [c.id for c in cells]
    if len(set(cids)) != len(cids):
        raise InputError("cell ids repeat", field="cells", fix="give every cell a unique id")
    if not cells:
        raise InputError("LEGAL has no cells", field="cells",
                         fix="give at least one convex cell of LEGAL")
    space = cells[0].polytope.space
    for c in contacts:
        space = space.join(c.polytope.space).join(c.separated.space)
    for cell in cells:
        space = space.join(cell.polytope.space)
        missing = [i for i in ids if i not in cell.separation]
        if missing:
            raise InputError(f"cell {cell.id} has no separation row for {', '.join(missing)}",
                             field=f"cells.{cell.id}.separation",
                             fix="name, for every contact, the cell row that keeps it unmade")
        extra = [i for i in cell.separation if i not in ids]
        if extra:
            raise InputError(f"cell {cell.id} names unknown contacts {', '.join(extra)}",
                             field=f"cells.{cell.id}.separation",
                             fix=f"use contact ids: {', '.join(ids)}")
    return space


class _FloatRows:
    """Float rows of every contact and every cell's separation rows, lifted once (batch path)."""

    def __init__(self, contacts: Sequence[Contact], cells: Sequence[Cell], space: Space) -> None:
        n = space.dim
        self.n = n
        self.lifted = [c.polytope.lift(space).to_mode(Mode.FLOAT) for c in contacts]
        self._contact_rows: list[tuple[np.ndarray, np.ndarray]] | None = None
        lo, hi = space.bounds(Mode.FLOAT)
        self.lo = np.array([-np.inf if v is None else float(v) for v in lo])
        self.hi = np.array([np.inf if v is None else float(v) for v in hi])
        self.sep: list[tuple[np.ndarray, np.ndarray]] = []
        for cell in cells:
            P = cell.polytope.lift(space).to_mode(Mode.FLOAT)
            idx = [cell.separation[c.id] for c in contacts]
            B = np.asarray(P.A_ub[idx], dtype=float).reshape(len(idx), n)
            scale = np.abs(B).max(axis=1, initial=0.0)
            if np.any(scale == 0):
                raise InputError(f"cell {cell.id}: a separation row is zero",
                                 field=f"cells.{cell.id}.separation", fix="give a non-zero row")
            self.sep.append((np.concatenate([B, scale[:, None]], axis=1),
                             np.asarray(P.b_ub[idx], dtype=float).reshape(len(idx))))

    @property
    def contact_rows(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per contact ``(A, b)`` over ``space + t``: ``±`` its C-surface and its extents."""
        if self._contact_rows is None:
            self._contact_rows = []
            for H in self.lifted:
                A = np.concatenate([H.A_eq, -H.A_eq, H.A_ub], axis=0).astype(float)
                b = np.concatenate([H.b_eq, -H.b_eq, H.b_ub]).astype(float)
                self._contact_rows.append(
                    (np.concatenate([A, np.zeros((A.shape[0], 1))], axis=1), b))
        return self._contact_rows

    def hot_model(self, contacts: Sequence[Contact], cell: Cell, j: int, space: Space) -> Any:
        """The :class:`fmkernel.lpbatch.HotCellModel` of cell ``j`` (every contact's rows)."""
        from .lpbatch import HotCellModel

        P = cell.polytope.lift(space).to_mode(Mode.FLOAT)
        n = self.n
        surf = [(np.asarray(H.A_eq[0], float), float(H.b_eq[0])) for H in self.lifted]
        ext = [(np.asarray(H.A_ub, float).reshape(-1, n), np.asarray(H.b_ub, float))
               for H in self.lifted]
        return HotCellModel(np.asarray(P.A_eq, float).reshape(-1, n), np.asarray(P.b_eq, float),
                            np.asarray(P.A_ub, float).reshape(-1, n), np.asarray(P.b_ub, float),
                            self.lo, self.hi, surf, ext, self.sep[j])

    def block(self, C: frozenset[int], j: int) -> tuple[np.ndarray, np.ndarray]:
        """Extra rows over ``space + t`` for C in cell j: ``±`` C-surfaces, extents, slacks."""
        inside = sorted(C)
        others = [k for k in range(len(self.lifted)) if k not in C]
        B, d = self.sep[j]
        rows = [self.contact_rows[i][0] for i in inside] + [B[others]]
        rhs = [self.contact_rows[i][1] for i in inside] + [d[others]]
        return np.concatenate(rows, axis=0), np.concatenate(rhs)


@dataclass(eq=False)
class _CellFacts:
    """What the hot solves of one cell have shown, as contact bitmasks (bit ``k`` = contact k).

    * points: every optimum ``x`` of a solve in the cell, with ``T(x)`` (contacts made at
      ``x``), ``S(x)`` (contacts whose normalized separation slack exceeds
      ``FLOAT_SLACK_TOL``) and the slacks themselves;
    * supports: ``(C, Z)`` for every solve with ``t* = 0`` whose optimal duals put weight on
      the separation rows ``Z`` (implicit equalities of ``R(C)``, see :class:`_Known`);
    * exact: sets proved exact by one point (``T(x) ∪ S(x)`` = every contact).

    The inference lemmas (each an exact consequence of what the points and duals show; the
    float tolerance enters only through ``T`` and ``S``):

    1. *validity*: a point with ``C ⊆ T(x)`` lies in ``R(C)``, so C is valid.
    2. *union (midpoint) lemma*: if points ``x_1 … x_k`` with ``C ⊆ T(x_i)`` have
       ``∪ S(x_i) ⊇ [N] ∖ C``, their average lies in ``R(C)`` (convex) and keeps every
       ``l ∉ C`` strictly separated (strict at some ``x_i``, ``<=`` at the others, as every
       separation row is a row of the cell): C is exact.  With two exact witnesses of C and D
       this is "the exact sets of one cell are closed under intersection".
    3. *support lemma*: a support ``(C', Z')`` with ``C' ⊆ C`` and ``Z' ⊄ C``: some
       ``l ∈ Z' ∖ C`` has ``a_l x = b_l`` on ``R(C') ⊇ R(C)``, so no point of ``R(C)``
       separates it strictly: C is not exact.
    """

    N: int
    T: list[int] = field(default_factory=list)
    S: list[int] = field(default_factory=list)
    xs: list[np.ndarray] = field(default_factory=list)
    slacks: list[np.ndarray] = field(default_factory=list)
    zC: list[int] = field(default_factory=list)
    zZ: list[int] = field(default_factory=list)
    exact: dict[int, tuple[np.ndarray, float]] = field(default_factory=dict)
    _buf: dict[str, tuple[np.ndarray, int]] = field(default_factory=dict)

    def _array(self, name: str, values: list[int]) -> np.ndarray:
        """The mask list ``values`` as a numpy array (grown in place as the list grows)."""
        a, filled = self._buf.get(name, (None, 0))
        k = len(values)
        if a is None or k > a.shape[0]:
            b = np.zeros(max(64, 2 * k), dtype=np.int64 if self.N <= 62 else object)
            if a is not None:
                b[:filled] = a[:filled]
            a = b
        if filled < k:
            a[filled:k] = values[filled:k]
        self._buf[name] = (a, k)
        return a[:k]

    def add_point(self, x: np.ndarray, Tm: int, slack: np.ndarray, Sm: int | None = None
                  ) -> int:
        """Record the point ``x`` with ``T(x) = Tm`` and the slacks of every separation row
        (``Sm``: the strict ones, computed when not given); returns ``Sm``."""
        if Sm is None:
            Sm = _mask(k for k, s in enumerate(slack.tolist()) if s > FLOAT_SLACK_TOL)
        self.T.append(Tm)
        self.S.append(Sm)
        self.xs.append(x)
        self.slacks.append(slack)
        full = (1 << self.N) - 1
        if (Tm | Sm) == full and Tm not in self.exact:
            rest = slack[[k for k in range(self.N) if not Tm >> k & 1]]
            self.exact[Tm] = (x, min(float(rest.min()), 1.0) if rest.size else 1.0)
        return Sm

    def add_support(self, Cm: int, Zm: int) -> None:
        self.zC.append(Cm)
        self.zZ.append(Zm)

    def covering(self, c: int) -> list[int]:
        """Indices of the points with ``C ⊆ T(x)`` (lemma 1)."""
        k = len(self.T)
        if k < _SMALL:
            return [i for i, t in enumerate(self.T) if t & c == c]
        T = self._array("T", self.T)
        out: list[int] = np.flatnonzero((T & c) == c).tolist()
        return out

    def not_exact(self, c: int) -> bool:
        """Lemma 3: some support ``(C', Z')`` with ``C' ⊆ C``, ``Z' ⊄ C``."""
        k = len(self.zC)
        if k < _SMALL:
            return any(zc & c == zc and zz & ~c for zc, zz in zip(self.zC, self.zZ,
                                                                    strict=True))
        zc, zz = self._array("zC", self.zC), self._array("zZ", self.zZ)
        return bool(np.any(((zc & c) == zc) & ((zz & ~c) != 0)))

    def union_witness(self, c: int, idx: list[int]) -> tuple[np.ndarray, float] | None:
        """Lemma 2 over the points ``idx`` (all with ``C ⊆ T``): the average of one point per
        contact ``l ∉ C`` (the one with the largest slack), and its smallest normalized slack
        over ``l ∉ C``; None when the points do not cover every ``l ∉ C``."""
        full = (1 << self.N) - 1
        cover = c
        for i in idx:
            cover |= self.S[i]
            if cover == full:
                break
        if cover != full or c == full:
            return None
        rest = [k for k in range(self.N) if not c >> k & 1]
        sl = np.array([self.slacks[i][rest] for i in idx])
        pick = sorted({idx[k] for k in np.argmax(sl, axis=0).tolist()})
        x = np.mean([self.xs[i] for i in pick], axis=0)
        s = np.mean([self.slacks[i][rest] for i in pick], axis=0)
        return x, float(s.min())


class _SharedPoints:
    """Every optimum found in one cell, offered to the later cells it lies in (float).

    (Later: the cells are enumerated in order, so a point helps the cells whose pairs are
    still to be decided; offering it to the earlier cells too saved no LP on the benchmarks.)

    A point ``x`` of cell ``L_j`` with ``C ⊆ T(x)`` that also satisfies every row of ``L_k``
    (to the same relative ``1e-9`` as ``T``) lies in ``R_k(C)`` as well; which contacts are
    made at ``x`` does not depend on the cell, the strict separations ``S_k(x)`` are read off
    ``L_k``'s own separation rows.  So the lemmas of :class:`_CellFacts` use it in ``L_k``
    too (the supports of lemma 3 belong to their cell and are not shared).
    """

    def __init__(self, rows: _FloatRows, cells: Sequence[Cell], space: Space,
                 facts: Sequence[_CellFacts], ids: Sequence[str]) -> None:
        n = space.dim
        pos = {c: k for k, c in enumerate(ids)}
        self._order = pos.__getitem__
        A, b, owner = [], [], []
        for k, cell in enumerate(cells):
            P = cell.polytope.lift(space).to_mode(Mode.FLOAT)
            A.append(np.asarray(P.A_ub, float).reshape(-1, n))
            b.append(np.asarray(P.b_ub, float))
            owner += [k] * A[-1].shape[0]
            if P.A_eq.shape[0]:
                Ae = np.asarray(P.A_eq, float).reshape(-1, n)
                be = np.asarray(P.b_eq, float)
                A += [Ae, -Ae]
                b += [be, -be]
                owner += [k] * (2 * Ae.shape[0])
        self.A = np.concatenate(A) if A else np.zeros((0, n))
        self.b = np.concatenate(b) if b else np.zeros(0)
        self.owner = np.array(owner, dtype=np.int64)
        self.b_abs = np.abs(self.b) + 1.0
        self.row_max = np.abs(self.A).max(axis=1, initial=0.0)
        self.K = len(cells)
        # rows by value, for sharing dual supports: every cell's equality / inequality rows
        # and, per contact, its separation row
        self.eq_keys: list[list[bytes]] = []
        self.ub_keys: list[list[bytes]] = []
        self.sep_keys: list[list[bytes]] = []
        for cell in cells:
            P = cell.polytope.lift(space).to_mode(Mode.FLOAT)
            Ae = np.asarray(P.A_eq, float).reshape(-1, n)
            Au = np.asarray(P.A_ub, float).reshape(-1, n)
            ek = [np.append(Ae[i], float(P.b_eq[i])).tobytes() for i in range(Ae.shape[0])]
            uk = [np.append(Au[i], float(P.b_ub[i])).tobytes() for i in range(Au.shape[0])]
            self.eq_keys.append(ek)
            self.ub_keys.append(uk)
            self.sep_keys.append([uk[i] for i in (cell.separation[c] for c in
                                                  sorted(cell.separation, key=self._order))])
        self.eq_sets = [set(k) for k in self.eq_keys]
        self.ub_sets = [set(k) for k in self.ub_keys]
        self.N = len(rows.sep[0][1]) if rows.sep else 0
        # every cell's separation rows stacked (K·N rows), for the slacks S_k(x) at once
        self.sep_A = np.concatenate([B[:, :n] for B, _ in rows.sep]) if rows.sep else None
        self.sep_s = np.concatenate([B[:, n] for B, _ in rows.sep]) if rows.sep else None
        self.sep_d = np.concatenate([d for _, d in rows.sep]) if rows.sep else None
        self.bits = [1 << i for i in range(self.N)]
        self.facts = facts

    def spread_support(self, c: int, zm: int, row_dual: np.ndarray, model: Any,
                       home: int) -> None:
        """Offer the support ``Z`` (mask ``zm``) of a ``t* = 0`` solve of C in cell ``home``
        to the later cells that hold every row its duals use.

        The optimal duals ``y`` of C's LP in ``L_home`` (``c = Aᵀy + z``) are dual feasible
        for C's LP in ``L_k`` when each row with ``y_i ≠ 0`` is a row of ``L_k``'s LP with the
        same data and sense (the cell's rows; the slack rows of the contacts in Z must be
        their separation rows in ``L_k`` too; the contacts' rows and the bounds are the same
        everywhere), with dual objective ``t* = 0``.  When C is valid in ``L_k`` (lemma 1,
        checked by :func:`_infer`), ``t*_k >= 0`` and weak duality make ``y`` optimal there,
        so by complementary slackness the rows of Z are tight on all of ``R_k(C)``: lemma 3
        holds in ``L_k`` with the same support."""
        u = np.abs(row_dual)
        lim = 1e-9 * max(float(u.max(initial=0.0)), 1e-300)
        q, m = model.q, model.m
        eq = [self.eq_keys[home][i] for i in np.flatnonzero(u[:q] > lim).tolist()]
        ub = [self.ub_keys[home][i] for i in np.flatnonzero(u[q:q + m] > lim).tolist()]
        sl = np.flatnonzero(u[model.i_slack:model.i_slack + model.N] > lim).tolist()
        for k in range(home + 1, self.K):
            if not (self.eq_sets[k].issuperset(eq) and self.ub_sets[k].issuperset(ub)):
                continue
            if all(self.sep_keys[k][s] == self.sep_keys[home][s] for s in sl):
                self.facts[k].add_support(c, zm)

    def spread(self, x: np.ndarray, Tm: int, home: int) -> None:
        """Offer the point ``x`` (contacts ``Tm`` made) of cell ``home`` to the later cells."""
        if self.K < 2 or self.sep_A is None:
            return
        scale = 1.0 + float(np.abs(x).max(initial=0.0))
        bad = (self.A @ x - self.b) > 1e-9 * (self.b_abs + scale * self.row_max)
        out = np.bincount(self.owner[bad], minlength=self.K).tolist()
        inside = [k for k in range(home + 1, self.K) if not out[k]]
        if not inside:
            return
        N = self.N
        slack = ((self.sep_d - self.sep_A @ x) / self.sep_s).reshape(self.K, N)
        strict = (slack > FLOAT_SLACK_TOL).tolist()
        bits = self.bits
        for k in inside:
            sk = strict[k]
            Sm = 0
            for i in range(N):
                if sk[i]:
                    Sm |= bits[i]
            self.facts[k].add_point(x, Tm, slack[k], Sm)


#: Below this many points (supports) a cell's lemma checks loop in Python, above in numpy.
_SMALL = 48


def _mask(items: Iterable[int]) -> int:
    m = 0
    for i in items:
        m |= 1 << i
    return m


def _infer(c: int, cell: Cell, facts: _CellFacts, not_exact: bool = True) -> Verdict | None:
    """A float verdict for (C, cell) without an LP, from earlier solves in the cell, or None.

    ``c`` is C's bitmask.  In order (lemmas of :class:`_CellFacts`):

    * exact: one earlier optimum made exactly the contacts C and kept every other one
      strictly separated;
    * no point with ``C ⊆ T(x)`` is known: None (validity needs the LP);
    * valid and not exact (lemma 3; skipped when ``not_exact`` is False: certified mode, where
      a solve gives the duals whose Motzkin vector proves the verdict);
    * exact by the union lemma (lemma 2), when the averaged point's smallest normalized slack
      exceeds ``FLOAT_SLACK_TOL`` (so ``t* >`` that too).
    """
    hit = facts.exact.get(c)
    if hit is not None:
        return Verdict(cell.id, True, True, hit[1], hit[0])
    idx = facts.covering(c)
    if not idx:
        return None
    if not_exact and facts.not_exact(c):
        return Verdict(cell.id, True, False, 0.0, facts.xs[idx[0]])
    u = facts.union_witness(c, idx)
    if u is not None and u[1] > FLOAT_SLACK_TOL:
        return Verdict(cell.id, True, True, min(u[1], 1.0), u[0])
    return None


def _hot_verdicts(model: Any, sets: Sequence[frozenset[int]], cell: Cell, facts: _CellFacts,
                  stats: LPStats, n: int,
                  fallback: Callable[[frozenset[int]], LPResult],
                  rays: dict[frozenset[int], LPResult] | None = None,
                  duals: dict[frozenset[int], tuple[np.ndarray, np.ndarray]] | None = None,
                  spread: Callable[[np.ndarray, int], None] | None = None,
                  share: Callable[[int, int, np.ndarray], None] | None = None,
                  vertices: dict[frozenset[int], Any] | None = None
                  ) -> list[Verdict]:
    """Float verdicts of one level in one cell: inferred (:func:`_infer`) or one hot solve each.

    Every optimum ``x`` is recorded in ``facts`` (its ``T(x)``, ``S(x)``, and at ``t* = 0``
    the support of the slack rows' duals) for the later verdicts of the cell, and offered to
    the other cells through ``spread(x, T)`` (:class:`_SharedPoints`).
    """
    out: list[Verdict] = []
    for C in sets:
        c = _mask(C)
        v = _infer(c, cell, facts)
        if v is not None:
            stats.inferred += 1
            out.append(v)
            continue
        stats.lattice_lps += 1
        r = model.solve(C)
        if r.status is LPStatus.INFEASIBLE:
            if rays is not None:   # certified mode: the dual ray, read while it is current
                rays[C] = _hot_farkas(model, C, _hot_result(r))
            out.append(Verdict(cell.id, False, False))
            continue
        if r.status is not LPStatus.OPTIMAL:
            # the hot model failed twice (near-degenerate data): one cold solve of the LP
            fr = fallback(C)
            _check(fr, f"cell {cell.id}, contacts {sorted(C)}")
            if fr.status is LPStatus.INFEASIBLE:
                out.append(Verdict(cell.id, False, False))
                continue
            assert fr.witness is not None
            w = np.asarray(fr.witness, dtype=float)
            r = replace(r, status=LPStatus.OPTIMAL, x=w[:n], t=float(w[n]), slack_duals=None)
        x, t = r.x, r.t
        tm, slack = model.touching_mask(x)
        facts.add_point(x, tm | c, slack)
        if spread is not None:
            spread(x, tm | c)
        exact = t > FLOAT_SLACK_TOL
        # a support only at a clean t* = 0: complementary slackness makes each positive-dual
        # row an implicit equality of R(C) when the optima are R(C) × {0}; a tiny positive t*
        # would only bound the smallest of those slacks
        if not exact and r.slack_duals is not None and t <= 1e-3 * FLOAT_SLACK_TOL:
            dz = [abs(v) for v in r.slack_duals.tolist()]
            lim = 1e-9 * max(max(dz, default=0.0), 1e-300)
            zm = _mask(k for k, v in enumerate(dz) if v > lim) & ~c
            if zm:
                facts.add_support(c, zm)
                if share is not None:
                    share(c, zm, model.duals()[0])
        if duals is not None and not exact and r.slack_duals is not None:
            duals[C] = model.duals()      # certified mode: read while they are current
        if vertices is not None and (exact or (duals is not None and C in duals)):
            vertices[C] = model.vertex_rows()
        out.append(Verdict(cell.id, True, exact, t, x))
    return out


class _MaskList(list[int]):
    """A list of contact masks with a numpy copy grown in place (for :func:`_masks_where`)."""

    def array(self) -> np.ndarray:
        a: np.ndarray | None = getattr(self, "_a", None)
        filled: int = getattr(self, "_filled", 0)
        k = len(self)
        wide = any(v.bit_length() >= 63 for v in self[filled:k])
        if a is None or k > a.shape[0] or (wide and a.dtype != object):
            b = np.zeros(max(64, 2 * k), dtype=object if wide or (a is not None and
                                                                  a.dtype == object)
                         else np.int64)
            if a is not None:
                b[:filled] = a[:filled]
            a = b
        if filled < k:
            a[filled:k] = self[filled:k]
        self._a, self._filled = a, k
        return a[:k]

    def put(self, i: int, v: int) -> None:
        """``self[i] = v``, in the numpy copy too."""
        self[i] = v
        a: np.ndarray | None = getattr(self, "_a", None)
        if a is not None and i < getattr(self, "_filled", 0):
            if a.dtype != object and v.bit_length() >= 63:
                del self._a, self._filled                # rebuilt wide on the next array()
            else:
                a[i] = v


@dataclass(eq=False)
class _CellProofs:
    """Certified hot path: the exact proofs found so far in one cell, for reuse (lemmas of
    :func:`_certify_reused`)."""

    #: proved points: the point ``points[i]`` lies in ``R(T)`` exactly, ``T = point_masks[i]``
    point_masks: _MaskList = field(default_factory=_MaskList)
    points: list[Any] = field(default_factory=list)
    #: id of a proved point -> (the point, kept alive; its index in ``points``)
    recorded: dict[int, tuple[Any, int]] = field(default_factory=dict)
    #: proved exact witnesses (every ``l ∉ C`` strictly separated), C as a mask
    exact_masks: list[int] = field(default_factory=list)
    exact_points: list[list[Any]] = field(default_factory=list)
    #: proved Motzkin vectors of :func:`_hom_from_blocks` (C): C, supp z (mask), (C, Farkas)
    mz_masks: list[int] = field(default_factory=_MaskList)
    mz_support: list[int] = field(default_factory=list)
    motzkin: list[tuple[frozenset[int], Farkas]] = field(default_factory=list)
    _rows: Any = None

    def hom_rows(self, j: int, ctx: _CertContext) -> _HomRows:
        if self._rows is None:
            self._rows = _HomRows(j, ctx.pool, ctx.exact_cells, ctx.exact_blocks)
        rows: _HomRows = self._rows
        return rows


@dataclass(frozen=True, eq=False)
class _CertContext:
    """What the certified hot path of one cell needs (exact data, runner, proofs so far)."""

    pool: _BinaryPool
    cts_exact: Sequence[Contact]
    cell_exact: Cell
    exact_cells: Sequence[HPolytope]
    exact_blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]]
    run: _Runner
    proofs: _CellProofs
    #: per contact, the index of its separation row among the cell's inequality rows
    sep_row: Sequence[int] = ()


#: the cell-independent rows of :class:`_HomRows`: contact blocks, their labels, bound rows,
#: their labels, and both as (integers, s) rows
_HomParts = tuple[list[np.ndarray], list[list[str]], np.ndarray, list[str],
                  list[list[tuple[list[int], int]]], list[tuple[list[int], int]]]


class _HomRows:
    """The rows of :func:`_hom_from_blocks` of one cell, built once (exact, object arrays), so
    that the homogenized problem of any C is assembled by stacking (same rows, same order)."""

    def __init__(self, j: int, pool: _BinaryPool, exact_cells: Sequence[HPolytope],
                 exact_blocks: Sequence[tuple[np.ndarray, np.ndarray, list[str]]]) -> None:
        space = pool.space
        n = space.dim
        self.n = n
        zero, one = Fraction(0), Fraction(1)
        L = exact_cells[j]

        def hom(A: np.ndarray, b: np.ndarray, t: Fraction) -> np.ndarray:
            rows = [[*A[i], -b[i], t] for i in range(A.shape[0])]
            out = np.array(rows, dtype=object).reshape(-1, n + 2)
            return out

        def ints(M: np.ndarray) -> list[tuple[list[int], int]]:
            out = []
            for row in M.tolist():              # exact entries: Fractions or ints
                r = [v.as_integer_ratio() for v in row]
                s = math.lcm(*(q for _, q in r)) if row else 1
                out.append(([p * (s // q) for p, q in r], s))
            return out

        self.Ae = hom(np.asarray(L.A_eq).reshape(-1, n), L.b_eq, zero)
        self.labels_eq = tuple(L.labels_eq)
        self.cell = hom(np.asarray(L.A_ub).reshape(-1, n), L.b_ub, zero)
        self.cell_labels = list(L.labels_ub) or [""] * L.A_ub.shape[0]
        # the contacts' blocks and the bound rows do not depend on the cell: built once per
        # pool (read-only from here on)
        own = exact_blocks is pool.exact_blocks
        parts: _HomParts | None = pool.hom_parts if own else None
        if parts is None:
            blocks = [hom(np.asarray(A).reshape(-1, n), b, zero) for A, b, _ in exact_blocks]
            block_labels = [lab for _, _, lab in exact_blocks]
            brows, bound_labels = _hom_bound_rows(pool)
            bounds = np.array(brows, dtype=object).reshape(-1, n + 2)
            parts = (blocks, block_labels, bounds, bound_labels, [ints(b) for b in blocks],
                     ints(bounds))
            if own:
                pool.hom_parts = parts
        (self.blocks, self.block_labels, self.bounds, self.bound_labels, self.i_blocks,
         self.i_bounds) = parts
        B, d = pool.sep_exact[j]
        self.sep = hom(np.asarray(B).reshape(-1, n), d, one)
        self.sep_labels = [f"sep[{i}]" for i in pool.ids]
        lam = _fresh(_LAMBDA, space.names)
        self.variables = (*space.names, lam, _fresh(_T, [*space.names, lam]))
        self.lower = (None,) * n + (zero, one)
        self.upper = (None,) * (n + 2)
        self.be = np.full(self.Ae.shape[0], zero, dtype=object)
        for arr in (self.Ae, self.be):
            arr.flags.writeable = False
        self.N = len(pool.ids)
        #: every row as (integers, s): the row is ``integers / s`` (s > 0)
        self.i_eq = ints(self.Ae)
        self.i_cell = ints(self.cell)
        self.i_sep = ints(self.sep)

    def int_rows(self, C: frozenset[int]) -> list[tuple[list[int], int]]:
        """The rows of :meth:`problem` (C) as integers, equality rows first."""
        out = [*self.i_eq, *self.i_cell]
        for i in sorted(C):
            out += self.i_blocks[i]
        out += self.i_bounds
        out += [self.i_sep[k] for k in range(self.N) if k not in C]
        return out

    def problem(self, C: frozenset[int]) -> LPProblem:
        """:func:`_hom_from_blocks` of C (the same LPProblem, stacked from the stored rows)."""
        ins = sorted(C)
        out = [k for k in range(self.N) if k not in C]
        Au = np.concatenate([self.cell, *(self.blocks[i] for i in ins), self.bounds,
                             self.sep[out]], axis=0)
        labels = (self.cell_labels + [x for i in ins for x in self.block_labels[i]]
                  + self.bound_labels + [self.sep_labels[k] for k in out])
        bu = np.full(Au.shape[0], Fraction(0), dtype=object)
        for arr in (Au, bu):
            arr.flags.writeable = False
        return LPProblem(self.variables, self.Ae, self.be, Au, bu, self.lower, self.upper,
                         Mode.EXACT, None, self.labels_eq, tuple(labels))

    def embed(self, C: frozenset[int], f: Farkas, D: frozenset[int], sep_row: Sequence[int]
              ) -> Farkas | None:
        """Lemma 4 of :func:`_certify_reused`: the Motzkin vector ``f`` of C re-embedded in
        the rows of D ⊇ C, or None when no weight is left on a contact outside D."""
        m, nb = self.cell.shape[0], self.bounds.shape[0]
        ub = list(f.ub)
        cell = ub[:m]
        pos = m
        block: dict[int, list[Any]] = {}
        for i in sorted(C):
            k = self.blocks[i].shape[0]
            block[i] = ub[pos:pos + k]
            pos += k
        bnd = ub[pos:pos + nb]
        z = dict(zip([k for k in range(self.N) if k not in C], ub[pos + nb:], strict=True))
        zero = Fraction(0)
        for k, zk in z.items():
            if k in D and zk:
                cell[sep_row[k]] += zk          # the separation row is a row of the cell
        rest = [z[k] for k in range(self.N) if k not in D]
        zt = sum((v for v in rest if v), zero)      # (adding the zeros costs Fraction gcds)
        if not zt > 0:
            return None
        new_ub: list[Any] = list(cell)
        for i in sorted(D):
            new_ub += block[i] if i in block else [zero] * self.blocks[i].shape[0]
        new_ub += bnd + rest
        lower = list(f.lower)
        lower[self.n + 1] = zt                  # the t column: the weight left on l ∉ D
        return Farkas(np.array(f.eq, dtype=object), np.array(new_ub, dtype=object),
                      np.array(lower, dtype=object), np.array(list(f.upper), dtype=object),
                      exact=True)


def _masks_where(values: list[int], c: int, superset: bool) -> list[int]:
    """Indices ``i`` with ``values[i] ⊇ c`` (``superset``) or ``values[i] ⊆ c``."""
    if len(values) < _SMALL:
        if superset:
            return [i for i, v in enumerate(values) if v & c == c]
        return [i for i, v in enumerate(values) if v & c == v]
    a = (values.array() if isinstance(values, _MaskList) else
         np.array(values, dtype=np.int64 if max(values).bit_length() < 63 else object))
    hit = (a & c) == c if superset else (a & c) == a
    out: list[int] = np.flatnonzero(hit).tolist()
    return out


def _certify_reused(fv: Verdict, C: frozenset[int], j: int, ctx: _CertContext,
                    reuse_mz: Callable[[frozenset[int]], Certificate | None] | None = None
                    ) -> Verdict | None:
    """A verdict proved from earlier proofs of the same cell by one of these lemmas (exact
    consequences of exact proofs; no new exact work beyond assembling the certificate), or
    None.

    1. *validity*: a point proved in ``R(T)`` lies in ``R(C)`` for every ``C ⊆ T`` (the rows
       of ``R(C)`` are rows of ``R(T)``): the same witness is C's ``"valid"`` certificate.
    2. *midpoint*: if ``x_D`` is an exact witness of D (in ``R(D)``, every ``l ∉ D`` strictly
       separated) for every D of a family whose intersection is C, their average lies in
       ``R(C)`` (convexity: ``R(D) ⊆ R(C)``) and separates every ``l ∉ C`` strictly (``l``
       is outside some D, strict there, and ``<=`` at the others since every separation row
       is a row of the cell): an exact witness of C.  Its smallest slack δ is computed
       exactly and the certificate is the strict problem's witness, as for a solved verdict.
    3. *exact top*: when C holds every contact, a validity witness proves "exactly C".
    4. *Motzkin reuse*: a Motzkin certificate ``(y, z)`` of "C' not exact" (``y`` on the rows
       of ``R(C')``, ``z >= 0`` on the separation rows of ``l ∉ C'``, ``yA + zB = 0``,
       ``y·b + z·d <= 0``, ``Σz > 0``) is one of "D not exact" for every ``D ⊇ C'`` with
       ``supp z ⊄ D``: the rows of ``R(C')`` are rows of ``R(D)``; the weight ``z_l`` of an
       ``l ∈ D ∖ C'`` moves onto the same row as a row of the cell (same ``x̃`` and ``λ``
       coefficients, so ``yA + zB`` and ``y·b + z·d`` do not change), and what is left on
       ``l ∉ D`` is still positive — the ``t`` column, ``Σ_{l∉D} z_l > 0``.

    ``reuse_mz(C)``, when given, is lemma 4 (:func:`_reuse_motzkin`) memoized by the caller.
    """
    pr, pool = ctx.proofs, ctx.pool
    if not fv.valid:
        return None
    N = len(pool.ids)
    c = _mask(C)
    full = (1 << N) - 1
    if fv.exact and c != full and not pool.ok:
        return None             # the midpoint's strict problem is built from binary rows
    if fv.exact and c != full:
        ds = _masks_where(pr.exact_masks, c, True)
        inter, use = full, []
        for i in ds:
            dm = pr.exact_masks[i]
            if dm == c or inter & dm == inter:
                continue
            inter &= dm
            use.append(i)
            if inter == c:
                break
        if inter != c:
            return None
        ws = [pr.exact_points[i] for i in use]
        # their average x = xn / xd in integers (each witness over its common denominator)
        ratios = [[v.as_integer_ratio() for v in wk] for wk in ws]
        dens = [math.lcm(*(q for _, q in r)) for r in ratios]
        lc = math.lcm(*dens)
        xn = [0] * len(ratios[0])
        for r in ratios:
            for t, (pn, qd) in enumerate(r):
                xn[t] += pn * (lc // qd)
        xd = lc * len(ws)
        x = [Fraction(v, xd) for v in xn]
        others = [k for k in range(N) if k not in C]
        # the smallest separation slack, exactly (rows s_k·[B_k | d_k] integer): per other
        # contact −(g·xn + g_n·xd) / (s_k·xd), the least compared as integer pairs
        rows = pr.hom_rows(j, ctx)
        nx = len(xn)
        best_n, best_d = 0, 0
        for k in others:
            g, sk = rows.i_sep[k]
            num_k = -sum(map(int.__mul__, g[:nx], xn)) - g[nx] * xd
            den_k = sk * xd
            if not best_d or num_k * best_d < best_n * den_k:
                best_n, best_d = num_k, den_k
        if not best_d:
            return None
        delta = Fraction(best_n, best_d)
        if not delta > 0:
            return None                    # cannot happen (lemma 2); decided elsewhere
        e = delta.numerator.bit_length() - delta.denominator.bit_length() - 1
        df = math.ldexp(1.0, e)            # a power of two < δ
        p = pool.region(C, j, df)
        if not df > 0.0 or not np.array_equal(p.b_ub[-len(others):] + df,
                                               pool.sep[j][1][others]):
            return None
        w = np.array(x, dtype=object)
        res = LPResult(LPStatus.FEASIBLE, witness=w, exact=True, certified=True,
                       backend="certified(lemma)",
                       message="midpoint of proved exact witnesses of supersets: every other "
                       f"contact separated by >= {df!r}")
        return Verdict(fv.cell, True, True, None, w, (Certificate("exact", "witness", p, res),))
    hit = _masks_where(pr.point_masks, c, True)
    if not hit:
        return None
    w = pr.points[hit[0]]

    def valid_cert() -> tuple[LPProblem, LPResult]:
        # the region over the binary rows, else the exact one (the certified solves' own)
        region_C = (pool.region(C, j) if pool.ok else _region_from_blocks(
            ctx.exact_cells[j], [ctx.exact_blocks[i] for i in sorted(C)], pool.space))
        return region_C, LPResult(
            LPStatus.FEASIBLE, witness=w, exact=True, certified=True,
            backend="certified(lemma)", message="a proved point of a superset's region")

    valid = _DeferredCertificate("valid", "witness", valid_cert)
    if c == full:
        return Verdict(fv.cell, True, True, None, w, (valid,))
    if fv.exact:
        return None
    mz = _reuse_motzkin(C, j, ctx) if reuse_mz is None else reuse_mz(C)
    if mz is None:
        return None
    return Verdict(fv.cell, True, False, None, w, (valid, mz))


def _reuse_motzkin(C: frozenset[int], j: int, ctx: _CertContext) -> Certificate | None:
    """Lemma 4 of :func:`_certify_reused` from the proved Motzkin vectors of the cell."""
    pr = ctx.proofs
    if not pr.mz_masks:
        return None
    c = _mask(C)
    sep_row, ids = ctx.sep_row, ctx.pool.ids
    for i in _masks_where(pr.mz_masks, c, False):
        # mz_support: the contacts with POSITIVE weight z_l, so some l ∉ C keeps z_l > 0 and
        # the re-embedded vector's t-column weight Σ_{l∉C} z_l is positive (lemma 4)
        if not pr.mz_support[i] & ~c:
            continue
        src, f = pr.motzkin[i]
        rows = pr.hom_rows(j, ctx)

        def build(src: frozenset[int] = src, f: Farkas = f, rows: _HomRows = rows
                  ) -> tuple[LPProblem, LPResult]:
            g = rows.embed(src, f, C, sep_row)
            if g is None:       # excluded by the support test above
                raise RuntimeError("lemma 4: no positive weight left outside the contact set")
            return rows.problem(C), LPResult(
                LPStatus.INFEASIBLE, farkas=g, backend="certified(lemma)", exact=True,
                certified=True, message="Motzkin vector of the proved subset {"
                + ", ".join(ids[k] for k in sorted(src))
                + "} re-embedded (weight on contacts of C moved onto the cell rows)")

        return _DeferredCertificate("not-exact", "farkas", build)
    return None


def _record_proofs(v: Verdict, C: frozenset[int], j: int, ctx: _CertContext,
                   proved: Sequence[tuple[frozenset[int], Any]]) -> None:
    """Keep what the certified verdict of (C, cell j) proved, for :func:`_certify_reused`."""
    pr = ctx.proofs
    if not v.valid or v.witness is None:
        return
    N = len(ctx.pool.ids)
    c = _mask(C)
    T = c
    for t, w in proved:
        if w is v.witness:
            T = _mask(t)
    prev = pr.recorded.get(id(v.witness))
    if prev is not None and prev[0] is v.witness:
        # the same point proved before (lemma 1 hands on the witness): it lies in both
        # regions, so in R(T ∪ T_prev); nothing new when T adds no contact
        k = prev[1]
        if T & ~pr.point_masks[k]:
            pr.point_masks.put(k, T | pr.point_masks[k])
    else:
        if not ctx.pool.ok and not (v.exact and c != (1 << N) - 1):
            # exact (decimal, rational) geometry: a proved vertex often makes more contacts
            # exactly (faces that meet there exactly); every set between C and those serves
            T |= ctx.pool.exact_touch(v.witness)
        pr.recorded[id(v.witness)] = (v.witness, len(pr.points))
        pr.point_masks.append(T)
        pr.points.append(v.witness)
    if v.exact and c != (1 << N) - 1:
        pr.exact_masks.append(c)
        pr.exact_points.append(list(v.witness))
    for cert in v.certificates:
        # a re-embedded vector (lemma 4) is not kept: every D it would serve, its source
        # (a subset of C with the same positive weights outside D) serves too
        if (cert.claim == "not-exact" and cert.kind == "farkas"
                and not isinstance(cert, _DeferredCertificate)
                and cert.result.farkas is not None
                and cert.result.backend == "certified(highs-hot)"):
            f = cert.result.farkas
            out = [k for k in range(N) if k not in C]
            zs = f.ub[len(f.ub) - len(out):]
            sup = _mask(k for k, zk in zip(out, zs, strict=True) if zk > 0)
            pr.mz_masks.append(c)
            pr.mz_support.append(sup)
            pr.motzkin.append((C, f))


class _HotCell:
    """One cell on the hot path: its model, its facts, and the verdicts decided so far."""

    def __init__(self, model: Any, cell: Cell, j: int, facts: _CellFacts, stats: LPStats, n: int,
                 fallback: Callable[[frozenset[int]], LPResult],
                 cert: _CertContext | None, shared: _SharedPoints | None = None) -> None:
        self.model, self.cell, self.j, self.facts = model, cell, j, facts
        self.stats, self.n, self.fallback, self.cert = stats, n, fallback, cert
        self.ahead: dict[frozenset[int], Verdict] = {}
        self.spread: Callable[[np.ndarray, int], None] | None = (
            None if shared is None else lambda x, t: shared.spread(x, t, j))
        self.share: Callable[[int, int, np.ndarray], None] | None = (
            None if shared is None or shared.K < 2 else
            lambda c, z, u: shared.spread_support(c, z, u, model, j))

    def infer_invalid(self, C: frozenset[int]) -> None:
        """C is invalid by the current dual ray (it uses no row of a contact outside C):
        the verdict with no LP (certified: that ray, mapped onto C's region rows)."""
        self.stats.inferred += 1
        v = Verdict(self.cell.id, False, False)
        ctx = self.cert
        if ctx is not None:
            ray = _hot_farkas(self.model, C, LPResult(LPStatus.INFEASIBLE, backend="highs-hot"))
            v = _certify_hot(v, C, self.j, ray, None, ctx.pool, ctx.cts_exact, ctx.cell_exact,
                             ctx.exact_cells, ctx.exact_blocks, ctx.run, self.stats)
        self.ahead[C] = v

    def decide(self, sets: Sequence[frozenset[int]]) -> None:
        """Float verdicts of ``sets`` (in order), each proved at once in certified mode."""
        if not sets:
            return
        ctx = self.cert
        rays: dict[frozenset[int], LPResult] | None = None if ctx is None else {}
        dus: dict[frozenset[int], tuple[np.ndarray, np.ndarray]] | None = (
            None if ctx is None else {})
        verts: dict[frozenset[int], Any] | None = None if ctx is None else {}
        hv = _hot_verdicts(self.model, sets, self.cell, self.facts, self.stats, self.n,
                           self.fallback, rays, dus, self.spread, self.share, verts)
        for C, v in zip(sets, hv, strict=True):
            if ctx is not None:
                assert rays is not None and dus is not None and verts is not None
                v = self._certify(C, v, rays.get(C), dus.get(C), ctx, verts.get(C))
            self.ahead[C] = v

    def _certify(self, C: frozenset[int], fv: Verdict, ray: LPResult | None,
                 hd: tuple[np.ndarray, np.ndarray] | None, ctx: _CertContext,
                 vr: Any = None) -> Verdict:
        """Prove one float verdict: by reuse (:func:`_certify_reused`), else from the hot
        solve's data (:func:`_certify_hot`; an inferred "not exact" whose Motzkin vector
        cannot be reused is solved once on the hot model for its duals).  ``vr``: the
        solve's :meth:`~fmkernel.lpbatch.HotCellModel.vertex_rows` (with ``hd``)."""
        # lemma 4 per set at most once per verdict (asked by the reuse lemmas, the inferred
        # "not exact" check and the Motzkin step; the cell's proofs do not change meanwhile)
        mz_memo: dict[frozenset[int], Certificate | None] = {}

        def reuse(D: frozenset[int]) -> Certificate | None:
            if D not in mz_memo:
                mz_memo[D] = _reuse_motzkin(D, self.j, ctx)
            return mz_memo[D]

        v = _certify_reused(fv, C, self.j, ctx, reuse)
        if v is not None:
            self.stats.reused += 1
            _record_proofs(v, C, self.j, ctx, ())
            return v
        if (fv.exact and vr is not None and ctx.pool.ok and len(C) < self.facts.N
                and fv.witness is not None):
            # a float "exactly C" with t* > 0: the exact vertex of its basis (no QR, no
            # snapping), proved on the homogenized rows in integers
            eqs = _basis_system(self.model, vr, ctx.pool)
            vx = None if eqs is None else _exact_from_basis(
                C, fv, eqs, ctx.proofs.hom_rows(self.j, ctx), self.model, 0)
            if vx is not None:
                self.stats.point_certified += 1
                _record_proofs(vx, C, self.j, ctx, ())
                return vx
        touch: frozenset[int] | None = None
        if fv.valid and not fv.exact and fv.witness is not None:
            tm, _ = self.model.touching_mask(np.asarray(fv.witness, dtype=float))
            tm |= _mask(C)
            touch = frozenset(k for k in range(self.facts.N) if tm >> k & 1)

        if fv.valid and not fv.exact and hd is None and fv.slack == 0.0:
            # inferred "not exact": its duals, unless a proved subset's Motzkin vector serves
            if reuse(C) is None:
                self.stats.certify_lps += 1
                r = self.model.solve(C)
                if (r.status is LPStatus.OPTIMAL and r.t is not None
                        and r.t <= 1e-3 * FLOAT_SLACK_TOL):
                    hd = self.model.duals()
                    vr = self.model.vertex_rows()
        proved: list[tuple[frozenset[int], Any]] = []
        alt: list[np.ndarray] = []
        if fv.valid and fv.witness is not None:
            # other float points of R(C) in this cell (for a degenerate vertex)
            alt = [self.facts.xs[i] for i in self.facts.covering(_mask(C))[:8]]
        vertex: Callable[[], list[tuple[list[int], Any]] | None] | None = None
        if fv.valid and ctx.pool.ok:
            memo: list[list[tuple[list[int], Any]] | None] = []

            def vertex() -> list[tuple[list[int], Any]] | None:
                # the basis read with the duals, else (a verdict inferred or solved without
                # them) one hot solve of C now, counted in certify_lps
                if not memo:
                    rows = vr
                    if rows is None:
                        self.stats.certify_lps += 1
                        r = self.model.solve(C)
                        rows = self.model.vertex_rows() if r.status is LPStatus.OPTIMAL else None
                    basis.append(rows)
                    memo.append(None if rows is None else _basis_system(self.model, rows,
                                                                        ctx.pool))
                return memo[0]

        basis: list[Any] = []

        def hot_basis() -> Any:
            # the basis read with the solve, else the one vertex() read (no solve of its own:
            # none when vertex() was not asked)
            return vr if vr is not None else (basis[0] if basis else None)

        def region_hint() -> list[tuple[str, int, int]] | None:
            rows = hot_basis()
            return None if rows is None else _region_hint(self.model, rows, C)

        def hom_hint() -> list[tuple[str, int, int]] | None:
            rows = hot_basis()
            return None if rows is None else _hom_hint(self.model, rows, C, ctx.pool)

        v = _certify_hot(fv, C, self.j, ray, None if hd is None else (self.model, *hd),
                         ctx.pool, ctx.cts_exact, ctx.cell_exact, ctx.exact_cells,
                         ctx.exact_blocks, ctx.run, self.stats, touch, proved, reuse, alt,
                         ctx.proofs.hom_rows(self.j, ctx) if ctx.pool.ok else None, vertex,
                         vr is not None, region_hint, hom_hint)
        _record_proofs(v, C, self.j, ctx, proved)
        return v


#: Placeholder verdict: "not shown invalid" (a singleton not decided yet).
_VALID = Verdict("", True, False)


def _pairs_ahead(hc: _HotCell) -> None:
    """Decide the pairs of one cell before its singletons and ∅ (into ``hc.ahead``).

    A valid pair's witness makes both its contacts, so the singletons are valid with no LP
    (lemma 1 of :class:`_CellFacts`), and with the union lemma (lemma 2) an exact singleton
    (∅) usually follows from two exact pairs (singletons) that contain it: the singletons and
    ∅ are decided after the pairs, mostly without an LP.  A pair found invalid has its
    singletons decided at once (unless a point already shows them valid); a singleton invalid
    in the cell removes its other pairs here (they are no candidates: a superset of an invalid
    set is not tested), and a pair decided ahead that is no candidate after all is dropped
    (``LPStats.discarded``).
    """
    N = hc.facts.N
    dead: set[int] = set()

    def decide(C: frozenset[int]) -> Verdict:
        hc.decide([C])
        return hc.ahead[C]

    for a in range(N):
        for b in range(a + 1, N):
            if a in dead or b in dead:
                continue
            if decide(frozenset((a, b))).valid:
                continue
            # the pair's dual ray: if it uses the rows of one contact only (or none), that
            # singleton (or ∅) is infeasible by the same ray, with no LP
            used = hc.model.ray_contacts()
            if used is not None and not used:
                for s in range(N):
                    if frozenset((s,)) not in hc.ahead:
                        hc.infer_invalid(frozenset((s,)))
                hc.infer_invalid(frozenset())
                return
            for s in (a, b):
                S1 = frozenset((s,))
                if S1 in hc.ahead or hc.facts.covering(1 << s):
                    continue
                if used is not None and used <= S1:
                    hc.infer_invalid(S1)
                elif decide(S1).valid:
                    continue
                dead.add(s)
            seen = 0
            for t in hc.facts.T:
                seen |= t
            if len(dead) > seen.bit_count():
                # a sparse cell (more contacts shown invalid than valid): the remaining
                # singletons first, so that no pair of an invalid contact costs an LP
                hc.decide([frozenset((s,)) for s in range(N)
                           if frozenset((s,)) not in hc.ahead and not hc.facts.covering(1 << s)])
                dead |= {s for s in range(N) if not hc.ahead.get(frozenset((s,)), _VALID).valid}
    hc.decide([frozenset((s,)) for s in range(N) if frozenset((s,)) not in hc.ahead])
    hc.decide([frozenset()])


def _hot_farkas(model: Any, C: frozenset[int], r: LPResult) -> LPResult:
    """``r`` with the float Farkas vector of the hot model's dual ray, in the row order of
    :func:`batch_region_problem` (slack rows dropped; the C-surface multiplier split into its
    ``<=`` and ``>=`` halves), or ``r`` unchanged when HiGHS has no ray."""
    ray = model.dual_ray()
    if ray is None:
        return r
    y = -ray
    q, m = model.q, model.m
    ub = [np.maximum(y[q:q + m], 0.0)]
    for i in sorted(C):
        ys = y[model.i_surf + i]
        ub.append(np.array([max(ys, 0.0), max(-ys, 0.0)]))
        ub.append(np.maximum(y[model.ext_rows[i]], 0.0))
    f = Farkas(y[:q].copy(), np.concatenate(ub), np.zeros(model.n), np.zeros(model.n))
    return LPResult(LPStatus.INFEASIBLE, farkas=f, backend=r.backend,
                    native_status=r.native_status, message=r.message)


def _hot_result(r: Any) -> LPResult:
    """A :class:`fmkernel.lpbatch.HotResult` as the LPResult of the max-slack LP."""
    if r.status is LPStatus.OPTIMAL:
        return LPResult(LPStatus.OPTIMAL, witness=np.append(r.x, r.t), objective=-r.t,
                        backend="highs-hot", native_status=r.message)
    return LPResult(r.status, backend="highs-hot", native_status=r.message, message=r.message)


def _cold(run: _Runner, cts: Sequence[Contact], cell: Cell, space: Space
          ) -> Callable[[frozenset[int]], LPResult]:
    """One cold solve of the max-slack LP of (C, cell) (the hot model's last resort)."""
    def cold(C: frozenset[int]) -> LPResult:
        return run.backend.solve(max_slack_problem(
            [cts[i] for i in sorted(C)], [c for k, c in enumerate(cts) if k not in C], cell,
            space))
    return cold


def _cell_base(cell: Cell, space: Space) -> LPProblem:
    return max_slack_problem([], [], cell, space)


@contextmanager
def _cyclic_gc_paused() -> Iterator[None]:
    """Hold the cyclic garbage collector while a lattice is built (restored on exit).

    Enumeration allocates tens of thousands of long-lived objects (verdicts, witnesses,
    certificates) and no garbage cycles of note; each time the heap grows by a quarter the
    collector would traverse the WHOLE process heap (every module's objects: about 60 ms for
    a certified 16-contact lattice, 10-20% of its time).  Reference counting still frees
    everything; cycles, if any, wait for the next collection after the lattice is built."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def contact_lattice(
    contacts: Sequence[Contact],
    cells: Sequence[Cell],
    *,
    mode: Mode = Mode.FLOAT,
    certify: bool = False,
    backend: str | None = None,
    dimensions: bool = True,
    critical_point: str | None = None,
    scale_rows: bool = True,
) -> Lattice:
    """Enumerate the contact-state lattice of one critical point (§5).

    Parameters
    ----------
    contacts : sequence of Contact
        The primitive contacts ``P_1 … P_n``.
    cells : sequence of Cell
        The convex cells of LEGAL, with separation rows for every contact.
    mode : Mode
        ``FLOAT`` (HiGHS, batched) or ``EXACT`` (every LP in rationals, ``cdd-gmp``).
    certify : bool
        Float solves, every verdict proved exactly (certificates attached to the verdicts).
    backend : str, optional
        LP backend (default ``"highs"``; ``"cdd-gmp"`` for exact mode).
    dimensions : bool
        Compute true affine dimensions (:func:`fmkernel.dimension.affine_hull`).
    critical_point : str, optional
        Name stored in the lattice.
    scale_rows : bool
        Certified mode on exact inputs with numbers that are not binary floats (decimal
        geometry): build the lattice on the rows scaled to integers
        (:func:`fmkernel.lattice_scaling.integer_scaled`; the same polytopes, so the same
        lattice, proved from the float data) and export its certificates over the original
        rows (``Lattice.row_scales``).  False decides every verdict on the original rows (the
        slow re-solving path; a reference for the tests).

    Returns
    -------
    Lattice
    """
    with _cyclic_gc_paused():
        return _contact_lattice(contacts, cells, mode, certify, backend, dimensions,
                                critical_point, scale_rows)


def _contact_lattice(contacts: Sequence[Contact], cells: Sequence[Cell], mode: Mode,
                     certify: bool, backend: str | None, dimensions: bool,
                     critical_point: str | None, scale_rows: bool) -> Lattice:
    """:func:`contact_lattice` (its body, run with the cyclic collector held)."""
    if certify and mode is not Mode.EXACT and scale_rows:
        from .lattice_scaling import integer_scaled, needs_scaling

        if needs_scaling(contacts, cells):
            scaled = integer_scaled(contacts, cells, _check_inputs(contacts, cells))
            if scaled is not None:
                lat = _contact_lattice(scaled[0], scaled[1], mode, True, backend,
                                       dimensions, critical_point, False)
                return replace(lat, contacts=tuple(contacts), cells=tuple(cells),
                               row_scales=scaled[2])
    t0 = time.perf_counter()
    space = _check_inputs(contacts, cells)
    work = Mode.EXACT if mode is Mode.EXACT and not certify else Mode.FLOAT
    out_mode = Mode.EXACT if (mode is Mode.EXACT or certify) else Mode.FLOAT
    cts = [c.to_mode(work) for c in contacts]
    cls_ = [c.to_mode(work) for c in cells]
    cts_exact = [c.to_mode(Mode.EXACT) for c in contacts] if certify else cts
    cls_exact = [c.to_mode(Mode.EXACT) for c in cells] if certify else cls_
    stats = LPStats()
    run = _Runner(mode, certify, backend, stats)
    n = space.dim
    bases: dict[str, LPProblem] = {}
    rows = _FloatRows(cts, cls_, space)
    if certify:
        # float-mode inputs: their exact values are binary floats (no per-number test)
        binary = (all(c.polytope.mode is Mode.FLOAT and c.separated.mode is Mode.FLOAT
                      for c in contacts)
                  and all(c.polytope.mode is Mode.FLOAT for c in cells))
        pool = _BinaryPool(cts_exact, cls_exact, space, binary, (cts, cls_))
        exact_cells, exact_blocks = pool.exact_cells, pool.exact_blocks

    hot: dict[int, _HotCell] = {}
    shared: _SharedPoints | None = None
    cell_index = {c.id: k for k, c in enumerate(cls_)}
    verdicts: dict[frozenset[int], list[Verdict]] = {}
    valid_cells: dict[frozenset[int], set[int]] = {}
    level: dict[frozenset[int], set[int]] = {frozenset(): set(range(len(cls_)))}
    stats.candidates = 1
    while level:
        # one batch per cell: every candidate of this level that is to be tested in it
        per_cell: dict[int, list[frozenset[int]]] = {}
        for C, cand in level.items():
            for j in sorted(cand):
                per_cell.setdefault(j, []).append(C)
        got: dict[frozenset[int], list[Verdict]] = {C: [] for C in level}
        for j, sets in sorted(per_cell.items()):
            cell = cls_[j]
            if stats.batched == "hot":
                if j not in hot:
                    ctx = None if not certify else _CertContext(
                        pool, cts_exact, cls_exact[j], exact_cells, exact_blocks, run,
                        _CellProofs(), [cls_exact[j].separation[c.id] for c in cts_exact])
                    if shared is None:
                        all_facts = [_CellFacts(len(cts)) for _ in cls_]
                        shared = _SharedPoints(rows, cls_, space, all_facts,
                                               [c.id for c in cts])
                    hot[j] = _HotCell(rows.hot_model(cts, cell, j, space), cell, j,
                                      shared.facts[j], stats, n,
                                      _cold(run, cts, cell, space), ctx, shared)
                    if len(cts) >= 2:
                        _pairs_ahead(hot[j])
                hc = hot[j]
                hc.decide([C for C in sets if C not in hc.ahead])
                for C in sets:
                    got[C].append(hc.ahead.pop(C))
                continue
            members = [([cts[i] for i in sorted(C)], [c for k, c in enumerate(cts) if k not in C])
                       for C in sets]
            blocks = [rows.block(C, j) for C in sets]

            def full(k: int, m: list[Any] = members, ce: Cell = cell) -> LPProblem:
                return max_slack_problem(m[k][0], m[k][1], ce, space)

            if cell.id not in bases:
                bases[cell.id] = _cell_base(cell, space)
            results = run.max_slack(bases[cell.id], blocks, full)
            for C, (a, _b), r in zip(sets, members, results, strict=True):
                what = f"cell {cell.id}, contacts {{{', '.join(c.id for c in a)}}}"
                if certify and r.status in (LPStatus.ERROR, LPStatus.UNBOUNDED):
                    # a failed float solve is no verdict: the certified path decides alone
                    v = Verdict(cell.id, True, False)
                else:
                    v = _float_verdict(r, cell, n, work is Mode.EXACT, what)
                if certify:
                    ce = cls_exact[j]
                    in_q = [cts_exact[i] for i in sorted(C)]
                    quick = None
                    fv = v
                    if not v.valid and stats.batched == "extra-rows":
                        quick = _invalid_from_batch(r, _region_from_blocks(
                            exact_cells[j], [exact_blocks[i] for i in sorted(C)], space))
                    if quick is not None:
                        stats.batch_certified += 1
                        v = Verdict(ce.id, False, False, certificates=(quick,))
                    else:
                        v = _certify_verdict(v, in_q,
                                             [c for k, c in enumerate(cts_exact) if k not in C],
                                             ce, space, run, what)
                    _note_disagreement(stats, fv, v, what)
                got[C].append(v)
        valid_level: list[frozenset[int]] = []
        for C, vs in got.items():
            verdicts[C] = vs
            cells_ok = {cell_index[v.cell] for v in vs if v.valid}
            if cells_ok:
                valid_cells[C] = cells_ok
                valid_level.append(C)
        # apriori join: C ∪ {l}, l after max(C), every (size-1)-subset valid
        nxt: dict[frozenset[int], set[int]] = {}
        for C in valid_level:
            top = max(C) if C else -1
            for ell in range(top + 1, len(cts)):
                D = C | {ell}
                cand = set(valid_cells[C])
                for k in D:
                    sub = D - {k}
                    if sub not in valid_cells:
                        cand = set()
                        break
                    cand &= valid_cells[sub]
                    if not cand:
                        break
                stats.candidates += 1
                if not cand:
                    stats.pruned += 1
                    continue
                nxt[D] = cand
        level = nxt

    # the pairs solved ahead that were no candidates in their cell
    stats.discarded = sum(len(h.ahead) for h in hot.values())
    keys = sorted(valid_cells, key=lambda C: (len(C), sorted(C)))
    dim_cts = cts_exact if certify else cts
    dim_cells = {c.id: c for c in (cls_exact if certify else cls_)}
    normals = np.array([c.polytope.lift(space).A_eq[0] for c in dim_cts],
                       dtype=object if dim_cts and dim_cts[0].polytope.mode is Mode.EXACT
                       else float).reshape(len(dim_cts), n)
    ranks = _ranks(normals, keys)
    states = [_make_state(C, verdicts[C], cts, ranks[k], space, out_mode)
              for k, C in enumerate(keys)]
    if dimensions:
        states = _with_dimensions(states, keys, dim_cts, dim_cells, space, out_mode, run)
    invalid = tuple(
        ContactState(tuple(cts[i].id for i in sorted(C)), False, False, verdicts=tuple(vs))
        for C, vs in sorted(verdicts.items(), key=lambda kv: (len(kv[0]), sorted(kv[0])))
        if C not in valid_cells)
    top_set = frozenset(range(len(cts)))
    if top_set not in valid_cells:
        states.append(ContactState(tuple(c.id for c in cts), False, False,
                                   verdicts=tuple(verdicts.get(top_set, ()))))
    index = {s.key: k for k, s in enumerate(states)}
    edges: list[tuple[int, int]] = []
    for k, s in enumerate(states):
        if not s.valid:
            continue
        for cid in s.contacts:
            below = index.get(s.key - {cid})
            if below is not None and states[below].valid:
                edges.append((below, k))
    edges.sort()
    stats.seconds = time.perf_counter() - t0
    return Lattice(space, tuple(contacts), tuple(cells), tuple(states), tuple(edges),
                   out_mode, certify, stats, critical_point, invalid)


def _ranks(normals: np.ndarray, keys: Sequence[frozenset[int]]) -> list[int]:
    """``rank(N_C)`` for every set (``normals`` of shape (N, n), the C-surface rows).

    Exact rows: the rational rank per set (rows scaled to integers once, ``flint.fmpz_mat``
    rank, as :func:`fmkernel.dimension.matrix_rank`).  Float rows: the same rule
    (rows scaled to unit max-norm, singular values above ``RANK_RTOL`` times the largest),
    with one stacked SVD per set size instead of one per set.
    """
    if normals.dtype == object:
        # each row scaled to integers once; the rank of integer rows is the rational rank
        ints = []
        for row in normals:
            fr = [(v if isinstance(v, Fraction) else Fraction(v)).as_integer_ratio() for v in row]
            den = math.lcm(*(q for _, q in fr))
            ints.append([p * (den // q) for p, q in fr])
        ncol = normals.shape[1]
        return [int(flint.fmpz_mat(len(C), ncol, [v for i in sorted(C) for v in ints[i]]).rank())
                if C else 0 for C in keys]
    out = [0] * len(keys)
    by_size: dict[int, list[int]] = {}
    for k, C in enumerate(keys):
        by_size.setdefault(len(C), []).append(k)
    scaled = normals / np.abs(normals).max(axis=1, keepdims=True)
    for size, ks in by_size.items():
        if size == 0:
            continue
        if size == 1:       # one non-zero row (a C-surface): rank 1
            for k in ks:
                out[k] = 1
            continue
        idx = np.array([sorted(keys[k]) for k in ks], dtype=np.int64)
        sv = np.linalg.svd(scaled[idx], compute_uv=False)
        r = np.sum(sv > RANK_RTOL * sv[:, :1], axis=1)
        for k, v in zip(ks, r.tolist(), strict=True):
            out[k] = int(v)
    return out


def _make_state(C: frozenset[int], vs: Sequence[Verdict], cts: Sequence[Contact],
                rank: int, space: Space, out_mode: Mode) -> ContactState:
    """The node of a valid set with ``rank = rank(N_C)``."""
    ids = tuple(cts[i].id for i in sorted(C))
    valid = [v for v in vs if v.valid]
    exact = [v for v in valid if v.exact]
    pick = exact[0] if exact else valid[0]
    witness = pick.witness
    if witness is not None and out_mode is Mode.EXACT:
        witness = as_exact_array(list(witness))
    rank_dim = space.dim - rank
    return ContactState(ids, True, bool(exact), tuple(v.cell for v in valid),
                        tuple(v.cell for v in exact), witness, pick.cell, rank_dim,
                        verdicts=tuple(vs))


def _with_dimensions(states: Sequence[ContactState], keys: Sequence[frozenset[int]],
                     dim_cts: Sequence[Contact], cells: Mapping[str, Cell], space: Space,
                     out_mode: Mode, run: _Runner) -> list[ContactState]:
    """True affine dimensions: every (state, cell) region in one lockstep LP batch."""
    jobs: list[tuple[int, HPolytope]] = []
    for k, (s, C) in enumerate(zip(states, keys, strict=True)):
        for cid in (s.exact_cells or s.cells):
            P = region([dim_cts[i] for i in sorted(C)], cells[cid], space)
            jobs.append((k, P.to_mode(Mode.EXACT) if out_mode is Mode.EXACT else P))
    if run.certify and out_mode is Mode.EXACT:      # float rounds, each answer proved exactly
        from .dimension import certified_affine_hulls

        hulls = certified_affine_hulls([P for _, P in jobs], backend=run.float_name)
        run.stats.dimension_lps += sum(h.lp_count for h in hulls)
    else:
        hulls = affine_hulls([P for _, P in jobs], solve_many_fn=run.dimension_batch)
    best: dict[int, tuple[int, tuple[str, ...]]] = {}
    for (k, _), h in zip(jobs, hulls, strict=True):
        if k not in best or h.dimension > best[k][0]:
            best[k] = (h.dimension, h.implicit)
    return [replace(s, dimension=best[k][0], implicit=best[k][1]) if k in best else s
            for k, s in enumerate(states)]


def check_cells(contacts: Sequence[Contact], cells: Sequence[Cell], *,
                backend: str | None = None) -> list[str]:
    """Soundness of every separation row: ``min over H_l of a·x >= b`` (one LP per pair).

    Returns
    -------
    list of str
        One message per unsound separation row (empty when all are sound).  A row is sound when
        its strict slack really proves that the contact is not made (``H_l ⊆ {a·x >= b}``).
    """
    space = _check_inputs(contacts, cells)
    bad: list[str] = []
    for cell in cells:
        P = cell.polytope.lift(space)
        for c in contacts:
            i = cell.separation[c.id]
            H = c.polytope.lift(space).to_mode(P.mode)
            r = solve(H.to_lp(list(P.A_ub[i])), backend=backend)
            if r.status is LPStatus.INFEASIBLE:
                continue
            if r.status is not LPStatus.OPTIMAL:
                bad.append(f"cell {cell.id}, contact {c.id}: a·x is unbounded below on H_l")
                continue
            val, b = r.objective, P.b_ub[i]
            ok = val >= b if P.mode is Mode.EXACT else float(val) >= float(b) - 1e-9
            if not ok:
                bad.append(f"cell {cell.id}, contact {c.id}: row {i} "
                           f"({P.labels_ub[i] if i < len(P.labels_ub) else ''}) has slack "
                           f"on H_l (min a·x = {val} < {b})")
    return bad


def strict_problem(in_c: Sequence[Contact], others: Sequence[Contact], cell: Cell, space: Space,
                   delta: Fraction) -> LPProblem:
    """The region with every other contact's separation row tightened by ``delta > 0``.

    ``(∩_{i∈C} H_i) ∩ L_j ∩ {a_l x <= b_l − δ, l ∉ C}`` (exact, no objective): a point of it is
    a self-evident proof that C is exactly the contact set somewhere in ``L_j``.
    """
    if not delta > 0:
        raise InputError("the tightening must be positive", field="delta")
    P = region(in_c, cell, space).to_mode(Mode.EXACT)
    B, d = _sep_rows(others, cell.to_mode(Mode.EXACT), space)
    A = np.concatenate([P.A_ub, B], axis=0) if B.shape[0] else P.A_ub
    b = np.concatenate([P.b_ub, [v - delta for v in d]]) if B.shape[0] else P.b_ub
    labels = (list(P.labels_ub) or [""] * P.A_ub.shape[0]) + [
        f"sep[{c.id}] - {fraction_to_str(delta)}" for c in others]
    lo, hi = space.bounds(Mode.EXACT)
    return LPProblem.build(space.names, A_eq=P.A_eq, b_eq=P.b_eq, A_ub=A, b_ub=b,
                           bounds=list(zip(lo, hi, strict=True)), mode=Mode.EXACT,
                           labels_eq=P.labels_eq, labels_ub=labels)


def lattice_certificate(lattice: Lattice, states: Collection[frozenset[str]] | None = None
                        ) -> dict[str, Any]:
    """A ``fmkernel-certificate`` object with one exact item per verdict claim.

    ``states`` (contact-id sets) limits the items to those states' verdicts (the plan
    certificate needs only the states of its paths).

    Items (kind ``"lp-feasibility"``, checked by ``fmkernel check-certificate``), with ids
    ``"{c1,c3} in L: exact"`` and so on:

    * ``valid`` — a witness of :func:`region`; ``invalid`` — a Farkas vector of the region
      (:func:`region` or :func:`batch_region_problem`);
    * ``exact`` — a witness of :func:`strict_problem` with ``δ`` the smallest slack of the
      verdict's exact witness (so its rows show ``δ > 0`` by themselves);
    * ``not-exact`` — a Farkas vector of :func:`homogenized_problem` (a Motzkin certificate).

    A ``not-exact`` verdict decided by the exact max-slack LP (unbounded space) has no such
    item; it is listed under ``"unsupported"``.

    Raises
    ------
    InputError
        If the lattice was not built in certified mode.
    """
    from .certificate import build_certificate, lp_item

    if not lattice.certified:
        raise InputError("only a certified lattice has certificates",
                         fix="build it with certify=True (fmkernel states --certify)")
    space = lattice.space
    cts = {c.id: c.to_mode(Mode.EXACT) for c in lattice.contacts}
    cells = {c.id: c.to_mode(Mode.EXACT) for c in lattice.cells}
    items: list[dict[str, Any]] = []
    unsupported: list[str] = []
    for st in (*lattice.states, *lattice.invalid):
        if states is not None and st.key not in states:
            continue
        in_c = [cts[i] for i in st.contacts]
        others = [c for i, c in cts.items() if i not in st.contacts]
        for v in st.verdicts:
            for c in _exported_certificates(lattice, v, problem=True):
                ident = f"{{{','.join(st.contacts)}}} in {v.cell}: {c.claim}"
                if c.claim == "exact":
                    if not others:
                        continue
                    assert v.witness is not None
                    x = as_exact_array(list(v.witness))
                    B, d = _sep_rows(others, cells[v.cell], space)
                    delta = min(d[k] - sum((a * xi for a, xi in zip(B[k], x, strict=True)),
                                           Fraction(0)) for k in range(B.shape[0]))
                    p = strict_problem(in_c, others, cells[v.cell], space, delta)
                    res = LPResult(LPStatus.FEASIBLE, witness=x, exact=True, certified=True,
                                   message=f"exactly C: every other contact separated by "
                                           f">= {fraction_to_str(delta)}")
                    items.append(lp_item(p, res, ident))
                elif c.kind in ("witness", "farkas"):
                    items.append(lp_item(c.problem.exact_view, c.result, ident))
                else:
                    unsupported.append(ident)
    cert = build_certificate(items)
    if unsupported:
        cert["unsupported"] = unsupported
    return cert


# ---------------------------------------------------------------------------------------------
# global transit (§8)
# ---------------------------------------------------------------------------------------------

def _exported_certificates(lattice: Lattice, v: Verdict, problem: bool
                           ) -> tuple[Certificate, ...]:
    """``v``'s certificates over the lattice's own (original) rows (``Lattice.row_scales``);
    ``problem=False`` maps only the vectors (the JSON output prints no problem rows)."""
    if lattice.row_scales is None:
        return v.certificates
    from .lattice_scaling import original_certificate

    return tuple(original_certificate(c, lattice.row_scales, problem=problem)
                 for c in v.certificates)


def _state_keys(lat: Lattice, s: ContactState) -> frozenset[tuple[str, ...]]:
    by_id = {c.id: c for c in lat.contacts}
    return frozenset(by_id[i].key for i in s.contacts)


def match_state(state: ContactState, lattice_a: Lattice, lattice_b: Lattice
                ) -> ContactState | None:
    """The contact state of ``lattice_b`` with the same contact feature pairs as ``state``.

    ``state`` belongs to ``lattice_a``; contacts are compared by :attr:`Contact.key` (feature
    pairs), not by id.  Returns None if ``lattice_b`` has no such contact state (``exact``).
    """
    key = _state_keys(lattice_a, state)
    for s in lattice_b.contact_states:
        if _state_keys(lattice_b, s) == key:
            return s
    return None


def match_states(lattice_a: Lattice, lattice_b: Lattice
                 ) -> list[tuple[ContactState, ContactState]]:
    """Every pair of contact states shared by two successive critical points (§8 global transit).

    Returns
    -------
    list of (ContactState, ContactState)
        ``(state in a, state in b)`` with equal sets of contact feature pairs, in ``a``'s order.
    """
    out = []
    for s in lattice_a.contact_states:
        t = match_state(s, lattice_a, lattice_b)
        if t is not None:
            out.append((s, t))
    return out


# ---------------------------------------------------------------------------------------------
# outputs
# ---------------------------------------------------------------------------------------------

def _state_id(k: int) -> str:
    return f"s{k}"


def _vec_json(x: Any) -> list[str] | None:
    return None if x is None else [format_number(v) for v in x]


def _cert_json(c: Certificate) -> dict[str, Any]:
    r = c.result
    out: dict[str, Any] = {"claim": c.claim, "kind": c.kind, "variables": list(c.problem.variables),
                           "backend": r.backend, "message": r.message}
    if r.witness is not None:
        out["witness"] = _vec_json(r.witness)
    if r.farkas is not None:
        f = r.farkas
        out["farkas"] = {"eq": _vec_json(f.eq), "ub": _vec_json(f.ub),
                         "lower": _vec_json(f.lower), "upper": _vec_json(f.upper)}
    return out


def lattice_to_json(lattice: Lattice) -> dict[str, Any]:
    """The lattice as a JSON-ready dict (numbers as ``"p/q"`` strings in exact mode).

    Keys: ``critical_point``, ``mode``, ``certified``, ``space`` (variable names), ``contacts``
    (id, features), ``cells`` (id, separation rows by label), ``states`` (id, contacts, valid,
    exact, cells, exact_cells, witness {name: value}, witness_cell, rank_dimension, dimension,
    dimension_differs, implicit_equalities, adjacent state ids, verdicts with certificates),
    ``invalid_sets`` (tested candidates found invalid, with their certificates), ``edges``
    (pairs of state ids) and ``lp_stats``.
    """
    names = lattice.space.names
    adj: dict[int, list[str]] = {k: [] for k in range(len(lattice.states))}
    for i, j in lattice.edges:
        adj[i].append(_state_id(j))
        adj[j].append(_state_id(i))
    states = []
    for k, s in enumerate(lattice.states):
        states.append({
            "id": _state_id(k),
            "contacts": list(s.contacts),
            "valid": s.valid,
            "exact": s.exact,
            "cells": list(s.cells),
            "exact_cells": list(s.exact_cells),
            "witness": None if s.witness is None else {
                nm: format_number(v) for nm, v in zip(names, s.witness, strict=True)},
            "witness_cell": s.witness_cell,
            "rank_dimension": s.rank_dimension,
            "dimension": s.dimension,
            "dimension_differs": s.dimension_differs,
            "implicit_equalities": list(s.implicit),
            "adjacent": sorted(adj[k], key=lambda x: int(x[1:])),
            "verdicts": [{
                "cell": v.cell, "valid": v.valid, "exact": v.exact,
                "slack": None if v.slack is None else format_number(v.slack),
                "certificates": [_cert_json(c) for c in
                                 _exported_certificates(lattice, v, problem=False)],
            } for v in s.verdicts],
        })
    st = lattice.stats
    return {
        "critical_point": lattice.critical_point,
        "mode": lattice.mode.value,
        "certified": lattice.certified,
        "space": list(names),
        "contacts": [{"id": c.id, "features": list(c.key)} for c in lattice.contacts],
        "cells": [{"id": c.id, "separation": {
            cid: (c.polytope.labels_ub[i] if i < len(c.polytope.labels_ub)
                  and c.polytope.labels_ub[i] else f"ub[{i}]")
            for cid, i in c.separation.items()}} for c in lattice.cells],
        "states": states,
        "invalid_sets": [{
            "contacts": list(s.contacts),
            "verdicts": [{"cell": v.cell, "certificates": [
                _cert_json(c) for c in _exported_certificates(lattice, v, problem=False)]}
                         for v in s.verdicts],
        } for s in lattice.invalid],
        "edges": [[_state_id(i), _state_id(j)] for i, j in lattice.edges],
        "lp_stats": {"lattice_lps": st.lattice_lps, "certify_lps": st.certify_lps,
                     "exact_lps": st.exact_lps, "dimension_lps": st.dimension_lps,
                     "batch_certified": st.batch_certified,
                     "point_certified": st.point_certified,
                     "motzkin_certified": st.motzkin_certified,
                     "disagreements": list(st.disagreements),
                     "total": st.total, "candidates": st.candidates, "pruned": st.pruned,
                     "batched": st.batched, "seconds": st.seconds},
    }


def _dot_escape(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def lattice_to_dot(lattice: Lattice) -> str:
    """Graphviz DOT text of the lattice (bottom ∅, top ``{P_1 … P_n}``).

    Each node is labeled by its contacts and dimension (``dim d``, with ``rank d'`` when the
    rank-based dimension differs).  Contact states (exact) are solid boxes; valid sets that
    always come with more contacts are dashed grey; an invalid top is dotted, joined by dotted
    edges to the maximal valid sets.
    """
    lines = ["digraph lattice {", "  rankdir=BT;", '  node [shape=box, fontname="Helvetica"];']
    if lattice.critical_point:
        lines.append(f'  label="critical point {_dot_escape(lattice.critical_point)}";')
    by_size: dict[int, list[int]] = {}
    for k, s in enumerate(lattice.states):
        by_size.setdefault(len(s.contacts), []).append(k)
        label = "{" + ", ".join(s.contacts) + "}" if s.contacts else "∅"
        if s.valid:
            d = s.dimension if s.dimension is not None else s.rank_dimension
            label += f"\\ndim {d}"
            if s.dimension_differs:
                label += f" (rank {s.rank_dimension})"
        else:
            label += "\\n(not valid)"
        style = ('style=solid' if s.exact else
                 'style=dashed, color=grey40, fontcolor=grey40' if s.valid else
                 'style=dotted, color=grey60, fontcolor=grey60')
        lines.append(f'  {_state_id(k)} [label="{_dot_escape(label)}", {style}];'
                     .replace("\\\\n", "\\n"))
    for _size, ks in sorted(by_size.items()):
        lines.append("  { rank=same; " + " ".join(_state_id(k) for k in ks) + "; }")
    for i, j in lattice.edges:
        lines.append(f"  {_state_id(i)} -> {_state_id(j)} [arrowhead=none];")
    top = next((k for k, s in enumerate(lattice.states) if not s.valid), None)
    if top is not None:
        has_super = {i for i, _ in lattice.edges}
        for k, s in enumerate(lattice.states):
            if s.valid and k not in has_super:
                lines.append(f"  {_state_id(k)} -> {_state_id(top)} "
                             "[arrowhead=none, style=dotted, color=grey60];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(dot: str, path: str | Path) -> None:
    """Write ``dot`` to ``path``: as is for ``.dot``/``.gv``, else through graphviz ``dot``.

    Raises
    ------
    InputError
        Unknown suffix, or the ``dot`` program is not installed (with how to install it).
    """
    p = Path(path)
    fmt = p.suffix.lower().lstrip(".")
    if fmt in ("dot", "gv"):
        write_atomic(p, dot)
        return
    if fmt not in ("svg", "png", "pdf"):
        raise InputError(f"cannot draw a lattice as .{fmt}", source=str(p),
                         fix="use a .dot, .svg, .png or .pdf file name")
    exe = shutil.which("dot")
    if exe is None:
        raise InputError("the graphviz 'dot' program is not installed", source=str(p),
                         fix="install graphviz (apt-get install graphviz, brew install "
                             "graphviz or conda install graphviz), or write a .dot file")
    proc = subprocess.run([exe, f"-T{fmt}"], input=dot.encode(), capture_output=True,
                          check=False)
    if proc.returncode != 0:
        raise FmkernelError(f"graphviz dot failed: {proc.stderr.decode(errors='replace')}")
    write_atomic(p, proc.stdout)
