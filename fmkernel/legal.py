"""LEGAL as a union of convex cells built from the primitive contacts (paper §4; DESIGN §5).

The paper builds the convex volumes ``L_j`` of LEGAL from above/below assignments of the moving
part's rim vertices.  The rule behind it is the separating-axis theorem: two locally convex
pieces are apart iff some plane separates them, and near a critical point the candidate planes
are the linearized C-surfaces of the primitive contacts between the two pieces.  So

    LEGAL = ∩_{groups g} ∪_{axes s ∈ g} ∩_{i ∈ s} {g_i(X) >= 0}           (near the point)

where a *group* is the set of contacts between one pair of locally convex pieces and an *axis*
is the set of its contacts that share one separating plane (the same outward normal).  The
intersection of unions is distributed into convex cells (one axis chosen per group), and every
infeasible partial choice is pruned by LP before it is extended.

Groups (:func:`contact_groups`).  A union arises where one vertex touches several faces that
meet at a *convex* edge of the other part (the paper's rim vertex: "above the rim face" or
"beside the hole wall").  Contacts sharing a moving vertex (vertex–face, vertex–edge) or a
stationary vertex (face–vertex, edge–vertex) form one group when every two of its faces are
convex to each other (some point of one face lies strictly behind the other's plane); with a
concave pair, or for any other contact, each contact is a group of its own (its halfspace is
intersected: a vertex in a concave corner must clear both faces).  Contacts with the same
outward normal in a group form one axis.  Given the posed parts, a plane is a candidate only if
the vertex's own part stays on its free side (every edge at the vertex); the other planes are
*idle*: their contacts only get separation rows.  Groups sharing a separating halfspace (a
corner on a corner, seen from both parts) are merged.

Cells then get a separation row for every contact (:class:`fmkernel.lattice.Cell` contract):
the contact's own C-surface row when the cell's axis contains it; else the cell is split into
the separated side and the penetrating side (strictly beside the plane: not on the C-surface);
and where the cell meets the C-surface past one of the contact's extent rows, a further copy
separates by the negated extent row.  Each split is pruned by LP.

The cells are local: every pose variable is bounded by a *neighbourhood* box ``|dx_j| <= r``,
``|δ_j| <= r/ℓ`` (``ℓ`` the largest moment arm of the C-surfaces).  The box reaches every
contact: ``r`` is twice the farthest C-surface over the tolerance box (:func:`reach`), at least
half the radius within which every slack extent row stays slack, at most ``THETA_MAX · ℓ`` (0.2
rad of rotation), each rounded to 1, 2 or 5 × 10^k so float and exact mode share it
(:func:`neighbourhood`); a plan's ``legal_radius`` or an explicit ``radius`` replaces it.
Extent rows that can be violated inside the box get "past the extent" cells.  Separation rows
are proved sound by comparing them with the contacts' own rows; configurations whose LEGAL is a
union the groups cannot express are refused (:func:`unbuilt_unions`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .lattice import Cell, Contact, Lattice, check_cells, contact_from_primitive, contact_lattice
from .lp import LPStatus, solve
from .numbers import Mode
from .polytope import HPolytope
from .space import Space

__all__ = [
    "THETA_MAX",
    "AxisGroup",
    "Legal",
    "Row",
    "build_legal",
    "contact_groups",
    "contact_states",
    "legal_at",
    "legal_to_json",
    "moment_arm",
    "neighbourhood",
    "reach",
    "unbuilt_unions",
]

_VERTEX_MOVING = ("vertex_face", "vertex_edge")
_VERTEX_STATIONARY = ("face_vertex", "edge_vertex")


@dataclass(frozen=True)
class Row:
    """One labeled cell row ``a·x <= b`` (``a`` over the space, float or Fraction entries)."""

    a: tuple[Any, ...]
    b: Any
    label: str

    def relabel(self, label: str) -> Row:
        """The same row with another label."""
        return Row(self.a, self.b, label)


@dataclass(frozen=True)
class AxisGroup:
    """Contacts between one pair of locally convex pieces, by separating plane.

    Attributes
    ----------
    axes : tuple of tuple of int
        Contact indices per axis: LEGAL within this group is ``∪_axes ∩_{i ∈ axis} {g_i >= 0}``.
    reason : str
        Why these contacts form a group (shared vertex, or a single contact).
    idle : tuple of int
        Contacts of the group whose plane cannot separate the pieces (the vertex's own part
        crosses it: a peg corner at a rim corner with the peg's side running down the wall
        cannot be cleared by being "above the rim"); they only get separation rows.
    """

    axes: tuple[tuple[int, ...], ...]
    reason: str
    idle: tuple[int, ...] = ()


@dataclass(frozen=True, eq=False)
class Legal:
    """The cells of LEGAL at one critical point and how they were built.

    Attributes
    ----------
    contacts : tuple of Contact
        The lattice contacts, in the order of the primitive contacts.
    cells : tuple of Cell
        The convex cells ``L_j``, every row labeled with its reason.
    groups : tuple of AxisGroup
    radius : float
        Translation radius ``r`` of the neighbourhood box.
    arm : float
        Moment arm ``ℓ``: rotations are bounded by ``r / ℓ``.
    lps : int
        Feasibility LPs solved to prune partial cells.
    pruned : int
        Partial cells found infeasible.
    unreached : tuple of str
        Contacts whose C-surface the neighbourhood box does not meet for every tolerance value
        (:func:`reach` above ``radius``): they can be "not valid" only because of the box.
    """

    contacts: tuple[Contact, ...]
    cells: tuple[Cell, ...]
    groups: tuple[AxisGroup, ...]
    radius: float
    arm: float
    lps: int
    pruned: int
    unreached: tuple[str, ...] = ()


# ---------------------------------------------------------------------------------------------
# groups
# ---------------------------------------------------------------------------------------------

def _plane_feature(pc: Any) -> Mapping[str, Any] | None:
    """The face (3-D) or edge (planar) of a vertex contact, the one carrying the plane."""
    if pc.type in _VERTEX_MOVING:
        return pc.features.get("stationary")
    if pc.type in _VERTEX_STATIONARY:
        return pc.features.get("moving")
    return None


def _feature_points(f: Mapping[str, Any]) -> np.ndarray:
    if "loops" in f:
        return np.concatenate([np.asarray(lp, float) for lp in f["loops"]], axis=0)
    if "polygon" in f:
        return np.asarray(f["polygon"], float)
    return np.array([np.asarray(f["p0"], float), np.asarray(f["p1"], float)])


def _normal(f: Mapping[str, Any]) -> np.ndarray:
    n = np.asarray(f["normal"], float)
    return n / np.linalg.norm(n)


def _behind(f1: Mapping[str, Any], f2: Mapping[str, Any], tol: float) -> bool:
    """True if some point of ``f2`` lies strictly behind the plane of ``f1`` (inside the part)."""
    n1 = _normal(f1)
    p1 = _feature_points(f1)[0]
    return bool(np.any((_feature_points(f2) - p1) @ n1 < -tol))


def _cone_on_free_side(part: Any, vertex: str, normal: np.ndarray, tol: float) -> bool:
    """True if every edge of ``part`` at ``vertex`` leaves it on the closed side ``n·e >= 0``."""
    v = part.feature(vertex)
    for name in v.edges:
        e = part.feature(name)
        other = e.p1 if np.allclose(e.p0, v.position) else e.p0
        d = np.asarray(other, float) - np.asarray(v.position, float)
        if float(d @ normal) < -tol * (1.0 + float(np.linalg.norm(d))):
            return False
    return True


def _contacts_by_vertex(primitive: Sequence[Any]) -> dict[tuple[str, str], list[int]]:
    """Indices of the vertex contacts, by the vertex that makes them: ``("moving", vertex)``
    for vertex–face contacts, ``("stationary", vertex)`` for face–vertex ones."""
    by_vertex: dict[tuple[str, str], list[int]] = {}
    for i, pc in enumerate(primitive):
        if pc.type in _VERTEX_MOVING:
            by_vertex.setdefault(("moving", pc.moving), []).append(i)
        elif pc.type in _VERTEX_STATIONARY:
            by_vertex.setdefault(("stationary", pc.stationary), []).append(i)
    return by_vertex


def contact_groups(primitive: Sequence[Any], tol: float = 1e-9,
                   parts: tuple[Any, Any] | None = None) -> list[AxisGroup]:
    """Group the primitive contacts by pair of locally convex pieces (module docstring).

    Parameters
    ----------
    primitive : sequence of fmkernel.contacts.PrimitiveContact
        With ``type``, ``moving``, ``stationary``, ``features`` (world geometry) and ``row``.
    tol : float
        Length tolerance of the convexity test.
    parts : (moving part, stationary part), optional
        Posed as at the critical point (``fmkernel.parts.Part``).  With them a plane is a
        candidate of a vertex group only if the vertex's own part stays on its free side
        (every edge at the vertex); without them every plane is a candidate.

    Returns
    -------
    list of AxisGroup
        Every contact in exactly one group.
    """
    by_vertex = _contacts_by_vertex(primitive)
    groups: list[AxisGroup] = []
    grouped: set[int] = set()
    for (side, vertex), members in by_vertex.items():
        if len(members) < 2:
            continue
        feats = [_plane_feature(primitive[i]) for i in members]
        axes: list[list[int]] = []
        normals: list[np.ndarray] = []
        ok = all(f is not None and "normal" in f for f in feats)
        for i, f in zip(members, feats, strict=True):
            if not ok or f is None:
                break
            n = _normal(f)
            k = next((k for k, m in enumerate(normals) if float(n @ m) > 1 - 1e-9), None)
            if k is None:
                normals.append(n)
                axes.append([i])
            else:
                axes[k].append(i)
        if not ok or len(axes) < 2:
            continue
        convex = True
        for a in range(len(axes)):
            for b in range(len(axes)):
                fa = _plane_feature(primitive[axes[a][0]])
                fb = _plane_feature(primitive[axes[b][0]])
                if a != b and fa is not None and fb is not None and not _behind(fa, fb, tol):
                    convex = False
        if not convex:
            continue
        valid = list(axes)
        if parts is not None:
            owner = parts[0] if side == "moving" else parts[1]
            valid = [ax for ax, n in zip(axes, normals, strict=True)
                     if _cone_on_free_side(owner, vertex, n, tol)] or list(axes)
        idle = tuple(i for ax in axes if ax not in valid for i in ax)
        groups.append(AxisGroup(tuple(tuple(ax) for ax in valid),
                                f"{side} vertex {vertex} at a convex edge", idle))
        grouped.update(members)
    groups = _merge_groups(groups, primitive)
    for i, pc in enumerate(primitive):
        if i not in grouped:
            groups.append(AxisGroup(((i,),), f"{pc.id} alone: its C-surface must separate"))
    return groups


def unbuilt_unions(primitive: Sequence[Any], parts: tuple[Any, Any] | None = None,
                   tol: float = 1e-9) -> list[str]:
    """Contacts whose local LEGAL is a union that :func:`build_legal` cannot build.

    :func:`contact_groups` intersects the halfspaces of contacts it cannot group; that is
    right where the pieces must clear every plane (a vertex in a concave corner) and too small
    — legal poses left out — in two configurations, which are reported instead:

    * a vertex touching faces of which some pairs are convex and some concave to each other
      (a peg corner on the corner of a square hole's mouth: above the rim face **or** beside
      both walls);
    * a ``parallel_edge_edge`` contact between two convex edges (needs ``parts``): the edges are
      apart beside any of their faces' planes, and the contact's row is only one of them (the
      box peg at the mouth of the square hole: its base edge on the rim edge would be kept
      above the rim, so the peg could not move down into the hole).

    Parameters
    ----------
    primitive : sequence of fmkernel.contacts.PrimitiveContact
    parts : (moving part, stationary part), optional
        Posed at the critical point (edge convexity).
    tol : float

    Returns
    -------
    list of str
        One reason per configuration found (empty: LEGAL is built).
    """
    out: list[str] = []
    by_vertex = _contacts_by_vertex(primitive)
    for (_, vertex), members in by_vertex.items():
        feats: list[Mapping[str, Any]] = []
        for i in members:
            f = _plane_feature(primitive[i])
            if f is None or "normal" not in f:
                break
            if not any(float(_normal(f) @ _normal(g)) > 1 - 1e-9 for g in feats):
                feats.append(f)
        else:
            pairs = [(a, b) for a in range(len(feats)) for b in range(a + 1, len(feats))]
            convex = [_behind(feats[a], feats[b], tol) and _behind(feats[b], feats[a], tol)
                      for a, b in pairs]
            if any(convex) and not all(convex):
                ids = ", ".join(primitive[i].id for i in members)
                out.append(f"vertex {vertex} ({ids}) touches faces both convex and concave to "
                           "each other (a corner at a hole's corner): clear above one face or "
                           "beside the others, a union")
    if parts is not None:
        from .parts import Convexity

        for pc in primitive:
            if pc.type != "parallel_edge_edge":
                continue
            try:
                em, es = parts[0].feature(pc.moving), parts[1].feature(pc.stationary)
            except (InputError, KeyError):
                continue
            if (getattr(em, "convexity", None) is Convexity.CONVEX
                    and getattr(es, "convexity", None) is Convexity.CONVEX):
                out.append(f"{pc.id}: parallel edges {pc.moving} and {pc.stationary}, both "
                           "convex, are apart beside any of their faces' planes (a union); "
                           "the contact's row is one of them")
    return out


def _halfspace_key(pc: Any) -> tuple[Any, ...]:
    """The separated halfspace ``row·X >= rhs`` of a contact, scaled to max-norm 1."""
    v = [*list(pc.row), pc.rhs]
    m = max(abs(x) for x in v)
    if isinstance(m, Fraction) or pc.mode is Mode.EXACT:
        return tuple(Fraction(x) / Fraction(m) for x in v)
    return tuple(round(float(x) / float(m), 9) + 0.0 for x in v)


def _merge_groups(groups: list[AxisGroup], primitive: Sequence[Any]) -> list[AxisGroup]:
    """Merge vertex groups that share a separating halfspace (one pair of convex pieces seen
    from both sides: a peg corner at a rim corner is "V above the rim or beside the wall" and
    "the rim corner below the peg or beside its side" — the same two planes)."""
    keys = [_halfspace_key(pc) for pc in primitive]
    parent = list(range(len(groups)))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    owner: dict[tuple[Any, ...], int] = {}
    for g, grp in enumerate(groups):
        for ax in grp.axes:
            for i in ax:
                if keys[i] in owner:
                    parent[find(g)] = find(owner[keys[i]])
                else:
                    owner[keys[i]] = g
    out: list[AxisGroup] = []
    for root in sorted({find(g) for g in range(len(groups))}):
        members = [g for g in range(len(groups)) if find(g) == root]
        by_key: dict[tuple[Any, ...], list[int]] = {}
        usable: dict[tuple[Any, ...], bool] = {}
        for g in members:
            tagged = [(ax, True) for ax in groups[g].axes]
            tagged += [((i,), False) for i in groups[g].idle]
            for ax, ok in tagged:
                for i in ax:
                    by_key.setdefault(keys[i], []).append(i)
                    usable[keys[i]] = usable.get(keys[i], True) and ok
        axes = tuple(tuple(sorted(v)) for k, v in by_key.items() if usable[k])
        idle = tuple(sorted(i for k, v in by_key.items() if not usable[k] for i in v))
        if not axes:
            axes, idle = tuple(tuple(sorted(v)) for v in by_key.values()), ()
        why = " and ".join(groups[g].reason for g in members)
        out.append(AxisGroup(axes, f"{why}: separated by any of {len(axes)} planes", idle))
    return out


# ---------------------------------------------------------------------------------------------
# neighbourhood
# ---------------------------------------------------------------------------------------------

#: Largest rotation of the neighbourhood box, rad: ``r / ℓ <= THETA_MAX``.  The second-order
#: term of the rotation of a point at lever ``ℓ`` is ``ℓ (e^θ − 1 − θ) <= 0.107 r`` there.
THETA_MAX = 0.2


def _nice_floor(r: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``r`` (> 0)."""
    k = math.floor(math.log10(r))
    for m in (5, 2, 1):
        v = m * 10.0 ** k
        if v <= r * (1 + 1e-12):
            return float(f"{v:.12g}")
    return float(f"{10.0 ** (k - 1):.12g}")


def _nice_ceil(r: float) -> float:
    """The smallest 1, 2 or 5 × 10^k not below ``r`` (> 0), up to a relative 1e-9."""
    k = math.floor(math.log10(r))
    for m in (1, 2, 5, 10):
        v = m * 10.0 ** k
        if v >= r * (1 - 1e-9):
            return float(f"{v:.12g}")
    return float(f"{10.0 ** (k + 1):.12g}")  # pragma: no cover - m = 10 always qualifies


def _pose_dims(space: Space) -> tuple[int, int]:
    planar = "dtheta" in space
    return (2, 3) if planar else (3, 6)


def moment_arm(contacts: Sequence[Contact], space: Space) -> float:
    """``ℓ``: the largest ratio ‖rotation part‖ / ‖translation part‖ of the C-surface rows
    (at least 1); rotations of the neighbourhood box are bounded by ``r / ℓ``."""
    nt, npose = _pose_dims(space)
    arm = 1.0
    for c in contacts:
        row = np.asarray(c.polytope.lift(space).to_mode(Mode.FLOAT).A_eq[0], float)
        t = float(np.linalg.norm(row[:nt]))
        if t > 0:
            arm = max(arm, float(np.linalg.norm(row[nt:npose])) / t)
    return arm


def _worst(a: np.ndarray, lo: Sequence[Any], hi: Sequence[Any], j0: int, n: int,
           sign: int) -> float:
    """``max`` (sign +1) or ``-min`` (sign −1) of ``a[j0:n]·τ`` over the tolerance box."""
    worst = 0.0
    for j in range(j0, n):
        if a[j] == 0:
            continue
        if lo[j] is None or hi[j] is None:
            return math.inf
        worst += max(sign * a[j] * lo[j], sign * a[j] * hi[j])
    return worst


def reach(contacts: Sequence[Contact], space: Space, arm: float | None = None) -> list[float]:
    """How far each contact's C-surface is from the critical pose, in the box's norm.

    Parameters
    ----------
    contacts : sequence of Contact
    space : Space
        Pose variables first, then the tolerance variables.
    arm : float, optional
        ``ℓ`` (default :func:`moment_arm`).

    Returns
    -------
    list of float
        Per contact, the largest over the tolerance box of the smallest ``r`` whose box
        ``|dx_j| <= r``, ``|δ_j| <= r/ℓ`` meets the C-surface ``N·X = D`` (eq. (2), (3)):
        ``max_τ |D − N_τ·τ| / (‖N_dx‖₁ + ‖N_δ‖₁/ℓ)``.  0 for a contact made at the critical
        pose for every tolerance value; ``inf`` for a row with no pose part.
    """
    nt, npose = _pose_dims(space)
    arm = moment_arm(contacts, space) if arm is None else arm
    lo, hi = space.bounds(Mode.FLOAT)
    out: list[float] = []
    for c in contacts:
        H = c.polytope.lift(space).to_mode(Mode.FLOAT)
        a = np.asarray(H.A_eq[0], float)
        b = float(H.b_eq[0])
        w = float(np.abs(a[:nt]).sum() + np.abs(a[nt:npose]).sum() / arm)
        far = max(b + _worst(a, lo, hi, npose, space.dim, -1),
                  -b + _worst(a, lo, hi, npose, space.dim, 1), 0.0)
        out.append(far / w if w > 0 else (0.0 if far == 0 else math.inf))
    return out


def neighbourhood(contacts: Sequence[Contact], space: Space, tol: float = 1e-9,
                  radius: float | None = None) -> tuple[float, float, list[tuple[int, int]]]:
    """Radius ``r``, moment arm ``ℓ`` and the extent rows that can be violated in the box.

    The automatic radius (DESIGN §5, docs/legal.md) is

        r = min( max(r_slack, r_reach), r_max )

    * ``r_slack``: half the largest radius within which every extent row that is slack at the
      critical point (over the whole tolerance box) stays slack, rounded down to 1, 2 or
      5 × 10^k (1 if no row is slack) — the old rule, kept as a floor;
    * ``r_reach``: twice the largest :func:`reach` of the contacts, rounded up to 1, 2 or
      5 × 10^k: the box meets every contact's C-surface for every tolerance value, with room
      past it (a contact whose C-surface lies in a clearance gap, e.g. a hole wall receding by
      ``dc``, can be made inside the box);
    * ``r_max = ⌊THETA_MAX · ℓ⌋`` (rounded down to 1, 2 or 5 × 10^k): rotations stay within
      ``THETA_MAX = 0.2`` rad, where the second-order term of the rotation of a point at lever
      ``ℓ``, ``ℓ (e^θ − 1 − θ)``, is at most 0.107 r.  A contact whose reach exceeds ``r``
      is not reached (:attr:`Legal.unreached`).

    The rounding makes float and exact mode share ``r``.

    Parameters
    ----------
    contacts : sequence of Contact
    space : Space
        Pose variables first (3 translations and 3 rotations, or ``dx dz dtheta`` planar).
    tol : float
    radius : float, optional
        Use this ``r`` instead of the automatic one.

    Returns
    -------
    r : float
        Translation radius (rotation radius ``r / ℓ``).
    arm : float
        ``ℓ`` (:func:`moment_arm`).
    tight : list of (contact index, extent row index)
        Extent rows whose slack can vanish somewhere in the box (pose within ``r``, ``r/ℓ``,
        tolerances within their bounds): the candidates for "past the extent" cells.
    """
    nt, npose = _pose_dims(space)
    lo, hi = space.bounds(Mode.FLOAT)
    arm = moment_arm(contacts, space)
    radii: list[float] = []
    rows: list[tuple[int, int, float, float]] = []
    for i, c in enumerate(contacts):
        H = c.polytope.lift(space).to_mode(Mode.FLOAT)
        for k in range(H.A_ub.shape[0]):
            a = np.asarray(H.A_ub[k], float)
            slack = float(H.b_ub[k]) - _worst(a, lo, hi, npose, space.dim, 1)
            w = float(np.abs(a[:nt]).sum() + np.abs(a[nt:npose]).sum() / arm)
            rows.append((i, k, slack, w))
            if slack > tol * (1.0 + abs(float(H.b_ub[k]))) and w > 0:
                radii.append(slack / w)
    if radius is not None:
        r = radius
    else:
        r_slack = _nice_floor(min(radii) / 2) if radii else 1.0
        far = [d for d in reach(contacts, space, arm) if math.isfinite(d)]
        r_reach = _nice_ceil(2 * max(far)) if far and max(far) > tol else 0.0
        r = min(max(r_slack, r_reach), _nice_floor(THETA_MAX * arm))
    tight = [(i, k) for i, k, slack, w in rows if slack - r * w <= tol * (1.0 + abs(slack))]
    return r, arm, tight


# ---------------------------------------------------------------------------------------------
# cells
# ---------------------------------------------------------------------------------------------

class _Builder:
    """Rows, feasibility LPs and LP counts for one construction.

    Every LP is remembered by its row set (the rows as a set of ``(a, b)``, the equations, the
    objective): a split of one cell often meets the same pruning LP as its siblings (at the box
    peg at the mouth of the square hole 12,000 queries are 3,270 distinct LPs).
    """

    def __init__(self, space: Space, mode: Mode, exact_prune: bool) -> None:
        self.space, self.mode, self.exact_prune = space, mode, exact_prune
        self.lps = 0
        self.pruned = 0
        self.memo: dict[tuple[Any, ...], bool] = {}

    @staticmethod
    def _key(kind: str, rows: Sequence[Row], eq: Sequence[Row],
             row: Row | None = None) -> tuple[Any, ...]:
        return (kind, frozenset((r.a, r.b) for r in rows), frozenset((r.a, r.b) for r in eq),
                None if row is None else (row.a, row.b))

    def poly(self, rows: Sequence[Row], eq: Sequence[Row] = ()) -> HPolytope:
        n = self.space.dim
        return HPolytope.build(
            self.space, A_ub=[list(r.a) for r in rows] or np.zeros((0, n)),
            b_ub=[r.b for r in rows], A_eq=[list(r.a) for r in eq] or np.zeros((0, n)),
            b_eq=[r.b for r in eq], mode=self.mode, labels_ub=[r.label for r in rows],
            labels_eq=[r.label for r in eq])

    def feasible(self, rows: Sequence[Row], eq: Sequence[Row] = ()) -> bool:
        key = self._key("feasible", rows, eq)
        if key not in self.memo:
            self.memo[key] = self._feasible(rows, eq)
        if not self.memo[key]:
            self.pruned += 1
        return self.memo[key]

    def _feasible(self, rows: Sequence[Row], eq: Sequence[Row]) -> bool:
        self.lps += 1
        P = self.poly(rows, eq)
        if self.exact_prune and P.mode is not Mode.EXACT:
            P = P.to_mode(Mode.EXACT)
        r = solve(P.to_lp())
        if r.status is LPStatus.ERROR:
            raise InputError(f"LP failed while building LEGAL: {r.message}",
                             fix="report this plan; try --exact")
        return r.status is not LPStatus.INFEASIBLE

    def strictly_below(self, rows: Sequence[Row], row: Row, eq: Sequence[Row] = ()) -> bool:
        """True if some point of the cell ``rows`` (and ``eq``) has ``row.a · x < row.b``."""
        key = self._key("below", rows, eq, row)
        if key not in self.memo:
            self.memo[key] = self._strictly_below(rows, row, eq)
        return self.memo[key]

    def _strictly_below(self, rows: Sequence[Row], row: Row, eq: Sequence[Row]) -> bool:
        self.lps += 1
        P = self.poly(rows, eq)
        if self.exact_prune and P.mode is not Mode.EXACT:
            P = P.to_mode(Mode.EXACT)
        c = [Fraction(v) for v in row.a] if P.mode is Mode.EXACT else [float(v) for v in row.a]
        r = solve(P.to_lp(c))
        if r.status is LPStatus.INFEASIBLE:
            return False
        if r.status is not LPStatus.OPTIMAL:
            return True
        if P.mode is Mode.EXACT:
            return bool(r.objective < Fraction(row.b))
        scale = 1.0 + abs(float(row.b))
        return float(r.objective) < float(row.b) - 1e-9 * scale


def _row(P: HPolytope, k: int, label: str, sign: int = 1) -> Row:
    a = P.A_ub[k] if sign > 0 else -P.A_ub[k]
    b = P.b_ub[k] if sign > 0 else -P.b_ub[k]
    return Row(tuple(a), b, label)


def _proportional(u: Sequence[Any], v: Sequence[Any], positive: bool) -> bool:
    """True if ``u = λ v`` for some ``λ != 0`` (``λ > 0`` with ``positive``): exactly for
    Fractions, up to a relative 1e-12 for floats."""
    k = next((j for j, x in enumerate(v) if x != 0), None)
    if k is None or u[k] == 0:
        return False
    if all(isinstance(x, Fraction | int) for x in (*u, *v)):
        lam = Fraction(u[k]) / Fraction(v[k])
        return (lam > 0 or not positive) and all(Fraction(x) == lam * Fraction(y)
                                                for x, y in zip(u, v, strict=True))
    uf, vf = np.asarray(u, float), np.asarray(v, float)
    lam = uf[k] / vf[k]
    if positive and lam <= 0:
        return False
    return bool(np.all(np.abs(uf - lam * vf) <= 1e-12 * (np.abs(uf) + 1e-300)))


def _check_separation(contacts: Sequence[Contact], cells: Sequence[Cell],
                      space: Space) -> list[str]:
    """Soundness of every separation row (the cell contract ``H_l ⊆ {a·x >= b}``).

    A row that is, up to a positive factor, the contact's own C-surface row ``N·x <= D`` or
    ``−N·x <= −D`` (``H_l`` lies on ``N·x = D``), or the negation ``−e·x <= −f`` of one of its
    extent rows ``e·x <= f``, is sound by the definition of ``H_l``: only the other rows are
    checked by LP (:func:`fmkernel.lattice.check_cells`).  By construction every row is of the
    first kind, so no LP is solved unless a contact's rows are not what they claim.
    """
    lifted = {c.id: c.polytope.lift(space) for c in contacts}
    bad: list[str] = []
    for cell in cells:
        P = cell.polytope.lift(space)
        left = []
        for c in contacts:
            k = cell.separation[c.id]
            ab = [*P.A_ub[k], P.b_ub[k]]
            H = lifted[c.id].to_mode(P.mode)
            eq = [[*H.A_eq[j], H.b_eq[j]] for j in range(H.A_eq.shape[0])]
            ext = [[*(-H.A_ub[j]), -H.b_ub[j]] for j in range(H.A_ub.shape[0])]
            if not (any(_proportional(ab, e, False) for e in eq)
                    or any(_proportional(ab, e, True) for e in ext)):
                left.append(c)
        if left:
            sub = Cell(cell.id, cell.polytope, {c.id: cell.separation[c.id] for c in left})
            bad.extend(check_cells(left, [sub]))
    return bad


def _neighbourhood_rows(space: Space, r: float, arm: float, mode: Mode) -> list[Row]:
    planar = "dtheta" in space
    names = space.names[: 3 if planar else 6]
    nt = 2 if planar else 3
    rq: Any = Fraction(str(r)) if mode is Mode.EXACT else r
    armq: Any = Fraction(arm).limit_denominator(10**6) if mode is Mode.EXACT else arm
    rows = []
    for j, name in enumerate(names):
        bound = rq if j < nt else rq / armq
        for s in (1, -1):
            a: list[Any] = [0] * space.dim
            a[j] = s
            if mode is Mode.EXACT:
                a = [Fraction(v) for v in a]
            rows.append(Row(tuple(a), bound,
                            f"neighbourhood: {'' if s > 0 else '-'}{name} <= {float(bound):.6g}"))
    return rows


def build_legal(primitive: Sequence[Any], space: Space | None = None, *,
                mode: Mode = Mode.FLOAT, exact_prune: bool = False,
                radius: float | None = None, check: bool = True,
                parts: tuple[Any, Any] | None = None, unions: bool = True) -> Legal:
    """Build the convex cells of LEGAL at one critical point (paper §4, DESIGN §5).

    Parameters
    ----------
    primitive : sequence of fmkernel.contacts.PrimitiveContact
        The primitive contacts of the critical point (all in one mode and space).
    space : Space, optional
        Default: the contacts' space.
    mode : Mode
        Number mode of the cells (the contacts are converted to it).
    exact_prune : bool
        Decide the pruning LPs in rational arithmetic (certified mode).
    radius : float, optional
        Override the neighbourhood radius ``r``.
    check : bool
        Verify every separation row with :func:`fmkernel.lattice.check_cells`.
    parts : (moving part, stationary part), optional
        Posed at the critical point; lets :func:`contact_groups` drop the planes a vertex's own
        part crosses (recommended; :func:`legal_at` passes them).
    unions : bool
        Refuse the configurations of :func:`unbuilt_unions` (default).  ``False`` builds the
        intersection anyway: a subset of LEGAL (for experiments only).

    Returns
    -------
    Legal

    Raises
    ------
    InputError
        For a configuration of :func:`unbuilt_unions`.
    """
    contacts = tuple(contact_from_primitive(pc).to_mode(mode) for pc in primitive)
    if space is None:
        if not primitive:
            raise InputError("no contacts and no space: nothing to build LEGAL in",
                             fix="pass the space of the plan")
        space = primitive[0].space
    assert space is not None
    if unions:
        why = unbuilt_unions(primitive, parts)
        if why:
            raise InputError(
                "LEGAL is not built for this contact configuration (it would leave legal poses "
                f"out): {why[0]}" + (f"; and {len(why) - 1} more" if len(why) > 1 else ""),
                fix="choose a critical pose off the corner (e.g. slightly above the rim or "
                "slightly inside the hole), or put the clearance in the geometry")
    groups = contact_groups(primitive, parts=parts)
    r, arm, tight = neighbourhood(contacts, space, radius=radius)
    bld = _Builder(space, mode, exact_prune)
    base = _neighbourhood_rows(space, r, arm, mode)
    Hs = [c.polytope.lift(space) for c in contacts]
    seps = [c.separated.lift(space) for c in contacts]
    sep_rows = [_row(S, 0, f"{c.id} separated: {S.labels_ub[0] if S.labels_ub else ''}")
                for c, S in zip(contacts, seps, strict=True)]
    pen_rows = [Row(tuple(-np.asarray(s.a, dtype=object if mode is Mode.EXACT else float)),
                    -s.b, f"{c.id} beside its C-surface (penetrating side, off the surface)")
                for c, s in zip(contacts, sep_rows, strict=True)]
    eq_rows = [Row(tuple(H.A_eq[0]), H.b_eq[0], f"{c.id} C-surface")
               for c, H in zip(contacts, Hs, strict=True)]
    # 1. distribute the intersection of unions, one axis per group, pruning as we go
    partial: list[tuple[list[Row], tuple[int, ...]]] = [(list(base), ())]
    order = sorted(range(len(groups)), key=lambda g: len(groups[g].axes))
    for g in order:
        grp = groups[g]
        nxt = []
        for rows, chosen in partial:
            for ax in grp.axes:
                new = rows + [Row(sep_rows[i].a, sep_rows[i].b,
                                  f"{sep_rows[i].label} [{grp.reason}]") for i in ax]
                if len(grp.axes) == 1 or bld.feasible(new):
                    nxt.append((new, (*chosen, *ax)))
        partial = nxt
    if partial and len(groups) and all(len(grp.axes) == 1 for grp in groups):
        if not bld.feasible(partial[0][0]):
            partial = []
    # 2. a separation row per contact: own row, else split sep / pen; past-extent copies
    tight_by: dict[int, list[int]] = {}
    for i, k in tight:
        tight_by.setdefault(i, []).append(k)
    cells: list[Cell] = []
    seen: set[tuple[Any, ...]] = set()
    found: list[tuple[tuple[Any, ...], list[Row], dict[str, int]]] = []
    for rows0, chosen in partial:
        variants: list[tuple[list[Row], dict[str, int]]] = [(rows0, {})]
        for i, c in enumerate(contacts):
            nxt2: list[tuple[list[Row], dict[str, int]]] = []
            for rows, sep in variants:
                # (extra rows, index of the separation row among rows + extra)
                opts: list[tuple[list[Row], int]] = []
                if i in chosen:
                    own = next(k for k, rw in enumerate(rows) if rw.a == sep_rows[i].a
                               and rw.b == sep_rows[i].b)
                    opts.append(([], own))
                else:
                    # split only where the cell has points strictly on both sides
                    sides = [rw for rw in (sep_rows[i], pen_rows[i])
                             if bld.strictly_below(rows, rw)]
                    opts.extend(([rw], len(rows)) for rw in (sides or [sep_rows[i]]))
                for k in tight_by.get(i, []):
                    neg = _row(Hs[i], k, f"{c.id} past its extent: "
                               f"{Hs[i].labels_ub[k] if Hs[i].labels_ub else k}", -1)
                    # only on the C-surface, where some point is strictly past the row: off
                    # the surface the cell itself separates i
                    if bld.strictly_below(rows, neg, [eq_rows[i]]):
                        on = [pen_rows[i].relabel(f"{c.id} on its C-surface (<=)"),
                              sep_rows[i].relabel(f"{c.id} on its C-surface (>=)")]
                        opts.append(([neg, *on], len(rows)))
                for extra, at in opts:
                    new = [*rows, *extra]
                    if not extra or len(opts) == 1 or bld.feasible(new):
                        nxt2.append((new, {**sep, c.id: at}))
            variants = nxt2
        for rows, sep in variants:
            key = (frozenset((rw.a, rw.b) for rw in rows),
                   frozenset((cid, rows[k].a, rows[k].b) for cid, k in sep.items()))
            if key not in seen:
                seen.add(key)
                found.append((key, rows, sep))
    # 3. merge: drop a cell whose rows include another's and that separates the same way
    #    (it is a subset of that cell, with the same separation rows)
    for n, (key, rows, sep) in enumerate(found):
        if any(m != n and k2[1] == key[1] and k2[0] <= key[0] and (k2[0] < key[0] or m < n)
               for m, (k2, _, _) in enumerate(found)):
            continue
        cells.append(Cell(f"L{len(cells) + 1}", bld.poly(rows), sep))
    if check and cells and contacts:
        bad = _check_separation(contacts, cells, space)
        if bad:
            raise InputError(f"LEGAL construction gave unsound separation rows: {bad}",
                             fix="report this plan (a contact type with an unusual extent)")
    far = reach(contacts, space, arm)
    unreached = tuple(c.id for c, d in zip(contacts, far, strict=True) if d > r * (1 + 1e-9))
    return Legal(contacts, tuple(cells), tuple(groups), r, arm, bld.lps, bld.pruned, unreached)


def contact_states(plan: Any, critical_point_id: str, mode: Mode = Mode.FLOAT,
                   certify: bool = False, *, dimensions: bool = True) -> Lattice:
    """The contact-state lattice of one critical point of a plan (paper §4–5).

    Contacts from :func:`fmkernel.plan.contacts_at` (exact rows in exact and certified mode),
    LEGAL from :func:`build_legal`, states from :func:`fmkernel.lattice.contact_lattice`.

    Parameters
    ----------
    plan : Plan or Assembly
    critical_point_id : str
    mode : Mode
        ``FLOAT`` or ``EXACT``.
    certify : bool
        Float solves, every verdict proved exactly (and the cell pruning decided exactly).
    dimensions : bool

    Returns
    -------
    Lattice
    """
    legal = legal_at(plan, critical_point_id, mode, certify)
    return contact_lattice(list(legal.contacts), list(legal.cells), mode=mode, certify=certify,
                           dimensions=dimensions, critical_point=critical_point_id)


def legal_at(plan: Any, critical_point_id: str, mode: Mode = Mode.FLOAT,
             certify: bool = False, radius: float | None = None) -> Legal:
    """LEGAL at one critical point of a plan (what :func:`contact_states` builds on).

    Contacts in rationals (and pruning LPs exact) in exact and certified mode.  The
    neighbourhood radius is ``radius`` if given, else the critical point's ``legal_radius``
    from the plan file, else the automatic one (:func:`neighbourhood`).

    Raises
    ------
    InputError
        If LEGAL is empty (the contacts cannot all be cleared within the tolerances), or not
        built for the configuration (:func:`unbuilt_unions`).
    """
    from .plan import Assembly, contacts_at, load_assembly

    asm = plan if isinstance(plan, Assembly) else load_assembly(plan)
    geo_mode = Mode.EXACT if (mode is Mode.EXACT or certify) else Mode.FLOAT
    primitive = contacts_at(asm, critical_point_id, geo_mode)
    cp = asm.critical_point(critical_point_id)
    if radius is None:
        spec = next((c for c in asm.plan.critical_points if c.id == critical_point_id), None)
        if spec is not None and spec.legal_radius is not None:
            radius = float(spec.legal_radius)
    parts = (asm.moving_at(cp.pose), asm.stationary)
    why = unbuilt_unions(primitive, parts)
    if why:
        raise InputError(
            f"LEGAL at critical point {critical_point_id!r} is not built for this contact "
            f"configuration (it would leave legal poses out): {why[0]}"
            + (f"; and {len(why) - 1} more" if len(why) > 1 else ""),
            source=str(asm.plan.source), field=f"critical_points.{critical_point_id}",
            fix="choose a critical pose off the corner (e.g. slightly above the rim or slightly "
            "inside the hole), or put the clearance in the geometry")
    legal = build_legal(primitive, asm.plan.space(), mode=geo_mode,
                        exact_prune=geo_mode is Mode.EXACT, radius=radius, parts=parts,
                        unions=False)
    if not legal.cells:
        raise InputError(f"LEGAL is empty at critical point {critical_point_id!r}: the "
                         "contacts cannot all be cleared", source=str(asm.plan.source),
                         field=f"critical_points.{critical_point_id}",
                         fix="check the clearances and tolerance bounds of the plan")
    return legal


def legal_to_json(legal: Legal) -> dict[str, Any]:
    """JSON-ready summary of the construction: neighbourhood, groups, cell and LP counts."""
    ids = [c.id for c in legal.contacts]
    return {"neighbourhood": {"translation": legal.radius,
                              "rotation": legal.radius / legal.arm, "arm": legal.arm},
            "groups": [{"axes": [[ids[i] for i in ax] for ax in g.axes],
                        "idle": [ids[i] for i in g.idle], "reason": g.reason}
                       for g in legal.groups],
            "cells": len(legal.cells), "lps": legal.lps, "pruned": legal.pruned,
            "unreached": list(legal.unreached)}
