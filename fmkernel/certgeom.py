"""Trusted re-assembly of certificate LP rows from recorded geometry blocks (issue 7).

A certificate may carry one ``"geometry"`` item: named **blocks**, each a polytope over its own
named variables with their bounds, in the JSON problem form of :mod:`fmkernel.certificate`
(the contact polytope H_i of a primitive contact — its C-surface row(s) and extent rows —,
the LEGAL cell L_j, the space with its bounds, the lifted forward projection F_i).  An
``lp-feasibility`` item with a ``derivation`` states how its LP is built from blocks:

    {"blocks": [name, ...],                                  # in row order
     "tighten": {"block": name, "rows": [k, ...], "delta": "p/q"}}   # optional

The problem is (paper §5, :func:`fmkernel.lattice.region` / ``strict_problem``; §6, the
intersection ``F_i ∩ H``):

* variables: the names of the blocks in order of first appearance;
* bounds: each variable's bounds, which every block naming it must state identically;
* ``A_eq x = b_eq``: the equality rows of the blocks in order, each lifted by name (zero
  coefficient on a variable the block does not have); ``A_ub x <= b_ub`` likewise, then the
  tightened rows ``a_k x <= b_k − δ`` of ``tighten.block`` (``δ > 0``): every other contact
  separated by δ in the cell (the ``exact`` claim of the lattice).

:func:`check_derivation` rebuilds the problem with rational arithmetic only and requires it to
equal the item's recorded problem number by number.  Every number of a block is so tied to the
recorded rows of each item using it (and :func:`unused_blocks` names blocks no item uses), so
changing any one number of a block, of a problem, or of a derivation is rejected even where the
proof (witness or Farkas vector) would still hold for the changed problem.

What is **not** re-derived here: the blocks themselves from the parts' feature geometry
(eq. (2), (3) of the paper) and the forward projection F_i from R_i and the velocity cone;
see ``docs/certificates.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from .errors import InputError
from .exactcheck import Check
from .lp import LPProblem
from .numbers import parse_exact

__all__ = ["Assembled", "assemble", "check_derivation", "check_features", "check_surface_row",
           "compare", "surface_row", "unused_blocks"]


@dataclass(frozen=True)
class Assembled:
    """An LP rebuilt from blocks (exact rationals).

    Attributes
    ----------
    variables : tuple of str, length n
    A_eq, A_ub : tuple of tuple of Fraction, shapes (m_eq, n), (m_ub, n)
    b_eq, b_ub : tuple of Fraction, lengths m_eq, m_ub
    lower, upper : tuple of (Fraction or None), length n
    origin_eq, origin_ub : tuple of str
        The block (and its row) each row came from, for messages.
    origin_bounds : tuple of str
        The blocks that state each variable's bounds.
    """

    variables: tuple[str, ...]
    A_eq: tuple[tuple[Fraction, ...], ...]
    b_eq: tuple[Fraction, ...]
    A_ub: tuple[tuple[Fraction, ...], ...]
    b_ub: tuple[Fraction, ...]
    lower: tuple[Fraction | None, ...]
    upper: tuple[Fraction | None, ...]
    origin_eq: tuple[str, ...]
    origin_ub: tuple[str, ...]
    origin_bounds: tuple[str, ...]


def _q(x: Any) -> Fraction:
    """An exact entry (a Fraction or an int of an exact problem) as a Fraction."""
    return Fraction(x)


def _lift(row: Any, names: Sequence[str], index: Mapping[str, int]
          ) -> tuple[Fraction, ...]:
    out = [Fraction(0)] * len(index)
    for name, a in zip(names, row, strict=True):
        out[index[name]] = _q(a)
    return tuple(out)


def assemble(blocks: Mapping[str, LPProblem], derivation: Mapping[str, Any]
             ) -> Assembled | str:
    """Rebuild an item's LP from named blocks (see the module docstring).

    Parameters
    ----------
    blocks : mapping of str to LPProblem
        The geometry blocks (exact mode).
    derivation : mapping
        ``{"blocks": [names], "tighten": {...}}`` (``tighten`` optional).

    Returns
    -------
    Assembled, or str
        The problem, or a one-line reason the derivation is malformed (unknown block,
        disagreeing bounds, bad row index, δ <= 0).
    """
    names = derivation.get("blocks")
    if not isinstance(names, list) or not names or not all(isinstance(b, str) for b in names):
        return "derivation.blocks must be a non-empty list of block names"
    for b in names:
        if b not in blocks:
            return f"derivation names block {b} , which the geometry does not hold"
    parts = [blocks[b].exact_view for b in names]
    variables: list[str] = []
    bound: dict[str, tuple[Fraction | None, Fraction | None]] = {}
    said: dict[str, list[str]] = {}
    for b, p in zip(names, parts, strict=True):
        for j, v in enumerate(p.variables):
            lh = (p.lower[j], p.upper[j])
            if v not in bound:
                variables.append(v)
                bound[v] = lh
                said[v] = [b]
            elif bound[v] != lh:
                return (f"block {b} bounds {v} by {_pair(lh)}, block {said[v][0]} by "
                        f"{_pair(bound[v])} ")
            else:
                said[v].append(b)
    index = {v: k for k, v in enumerate(variables)}
    A_eq, b_eq, o_eq, A_ub, b_ub, o_ub = [], [], [], [], [], []
    for b, p in zip(names, parts, strict=True):
        for i in range(p.m_eq):
            A_eq.append(_lift(p.A_eq[i], p.variables, index))
            b_eq.append(_q(p.b_eq[i]))
            o_eq.append(f"{b} eq[{i}]")
        for i in range(p.m_ub):
            A_ub.append(_lift(p.A_ub[i], p.variables, index))
            b_ub.append(_q(p.b_ub[i]))
            o_ub.append(f"{b} ub[{i}]")
    tight = derivation.get("tighten")
    if tight is not None:
        if not isinstance(tight, Mapping) or set(tight) != {"block", "rows", "delta"}:
            return 'derivation.tighten must be {"block", "rows", "delta"}'
        b, rows, delta = tight["block"], tight["rows"], tight["delta"]
        if b not in names:
            return f"derivation.tighten.block {b!r} is not one of the derivation's blocks"
        if not isinstance(delta, Fraction) or not delta > 0:
            return f"derivation.tighten.delta must be a positive exact number, got {delta}"
        p = blocks[b].exact_view
        if not isinstance(rows, list) or not all(
                isinstance(k, int) and not isinstance(k, bool) and 0 <= k < p.m_ub
                for k in rows):
            return f"derivation.tighten.rows must be row indices of block {b!r}"
        for k in rows:
            A_ub.append(_lift(p.A_ub[k], p.variables, index))
            b_ub.append(_q(p.b_ub[k]) - delta)
            o_ub.append(f"{b} ub[{k}] - {delta}")
    return Assembled(tuple(variables), tuple(A_eq), tuple(b_eq), tuple(A_ub), tuple(b_ub),
                     tuple(bound[v][0] for v in variables),
                     tuple(bound[v][1] for v in variables), tuple(o_eq), tuple(o_ub),
                     tuple(", ".join(said[v]) for v in variables))


def _pair(lh: tuple[Any, Any]) -> str:
    return f"[{lh[0]}, {lh[1]}]"


def compare(recorded: LPProblem, rebuilt: Assembled) -> Check:
    """Number-by-number equality of an item's recorded problem and its rebuilt one.

    Returns
    -------
    Check
        ``failed`` is ``"derivation: <field>"`` at the first difference (variables, row
        counts, ``A_eq[i][j]``, ``b_ub[i]``, ``lower[j]``, …), ``reason`` gives both values
        and the block row the rebuilt one came from.
    """
    e = recorded.exact_view
    if tuple(e.variables) != rebuilt.variables:
        return Check(False, "derivation: variables",
                     f"recorded {list(e.variables)}, rebuilt {list(rebuilt.variables)}")
    for name, A, b, rA, rb, org in (("eq", e.A_eq, e.b_eq, rebuilt.A_eq, rebuilt.b_eq,
                                     rebuilt.origin_eq),
                                    ("ub", e.A_ub, e.b_ub, rebuilt.A_ub, rebuilt.b_ub,
                                     rebuilt.origin_ub)):
        if len(b) != len(rb):
            return Check(False, f"derivation: A_{name}",
                         f"{len(b)} recorded rows, the geometry gives {len(rb)}")
        for i in range(len(rb)):
            for j in range(len(rebuilt.variables)):
                if _q(A[i][j]) != rA[i][j]:
                    return Check(False, f"derivation: A_{name}[{i}][{j}]",
                                 f"recorded {_q(A[i][j])}, rebuilt {rA[i][j]} from "
                                 f"{org[i]}")
            if _q(b[i]) != rb[i]:
                return Check(False, f"derivation: b_{name}[{i}]",
                             f"recorded {_q(b[i])}, rebuilt {rb[i]} from {org[i]}")
    for j, v in enumerate(rebuilt.variables):
        for side, got, want in (("lower", e.lower[j], rebuilt.lower[j]),
                                ("upper", e.upper[j], rebuilt.upper[j])):
            g = None if got is None else _q(got)
            if g != want:
                return Check(False, f"derivation: {side}[{j}]",
                             f"{v}: recorded {g}, the geometry gives {want} from block(s) "
                             f"{rebuilt.origin_bounds[j]} ")
    return Check(True)


def check_derivation(recorded: LPProblem, blocks: Mapping[str, LPProblem],
                     derivation: Mapping[str, Any]) -> Check:
    """Rebuild an item's problem from the geometry and require it to equal ``recorded``."""
    rebuilt = assemble(blocks, derivation)
    if isinstance(rebuilt, str):
        return Check(False, "derivation", rebuilt)
    return compare(recorded, rebuilt)


def unused_blocks(blocks: Mapping[str, Any], derivations: Sequence[Mapping[str, Any]]
                  ) -> list[str]:
    """The geometry blocks that no derivation names (their numbers would be unchecked)."""
    used = {b for d in derivations if isinstance(d.get("blocks"), list)
            for b in d["blocks"] if isinstance(b, str)}
    return sorted(set(blocks) - used)


# ---------------------------------------------------------------------------------------------
# the pose part of a C-surface row from the features (eq. (2), (3); docs/contacts.md)
# ---------------------------------------------------------------------------------------------
def _sub(a: Sequence[Fraction], b: Sequence[Fraction]) -> list[Fraction]:
    return [x - y for x, y in zip(a, b, strict=True)]


def _dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def _cross(a: Sequence[Fraction], b: Sequence[Fraction]) -> list[Fraction]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _planar(N: Sequence[Fraction], r: Sequence[Fraction]) -> list[Fraction]:
    """``[N_x, N_z, r_x N_z − r_z N_x]``: planar mode (x–z plane, θ counter-clockwise)."""
    return [N[0], N[2], r[0] * N[2] - r[2] * N[0]]


def surface_row(kind: str, features: Mapping[str, Any], p: Sequence[Fraction], planar: bool
                ) -> list[Fraction] | str:
    """The pose part ``[N; r × N]`` of a primitive contact's linearized C-surface, from the
    features at the critical pose (world coordinates, reference point ``p``).

    * ``vertex_face`` / planar ``vertex_edge``: ``N = n`` (the stationary face's outward
      normal), ``r`` the moving vertex — eq. (2);
    * ``face_vertex`` / planar ``edge_vertex``: ``[−n; −(q × n)]``, ``n`` the moving face's
      normal, ``q`` the stationary vertex;
    * ``edge_edge``: ``N = e1 × e2`` (edge directions ``p1 − p0``) oriented out of the
      stationary part (positive on the sum of the stationary edge's face normals, else
      negative on the moving edge's), ``r`` the point of the moving edge line closest to the
      stationary one — eq. (3).

    Parameters
    ----------
    kind : str
    features : mapping
        ``{"moving": {...}, "stationary": {...}}`` with ``position`` (vertex), ``normal``
        (face, planar edge), ``p0``, ``p1``, ``face_normals`` (edge); 3-vectors of Fractions.
    p : sequence of 3 Fraction
    planar : bool

    Returns
    -------
    list of Fraction (length 3 planar, 6 spatial), or str
        The row (up to a positive factor), or why it cannot be derived (another type).
    """
    mv, st = features["moving"], features["stationary"]
    if kind in ("vertex_face", "vertex_edge"):
        N, r = list(st["normal"]), _sub(mv["position"], p)
    elif kind in ("face_vertex", "edge_vertex"):
        N, r = [-x for x in mv["normal"]], _sub(st["position"], p)
    elif kind == "edge_edge" and not planar:
        a1, e1 = list(mv["p0"]), _sub(mv["p1"], mv["p0"])
        a2, e2 = list(st["p0"]), _sub(st["p1"], st["p0"])
        N = _cross(e1, e2)
        nn = _dot(N, N)
        if nn == 0:
            return "the edges are parallel (parallel_edge_edge is not re-derived)"
        out_s = _dot(N, [sum(c, Fraction(0)) for c in zip(*st["face_normals"], strict=True)])
        out_m = _dot(N, [sum(c, Fraction(0)) for c in zip(*mv["face_normals"], strict=True)])
        if out_s < 0 or (out_s == 0 and out_m > 0):
            N = [-x for x in N]
        # closest point of the moving line a1 + s e1 to the line a2 + t e2
        s = _dot(_cross(_sub(a2, a1), e2), _cross(e1, e2)) / nn
        r = _sub([a + s * e for a, e in zip(a1, e1, strict=True)], p)
    else:
        return f"contact type {kind!r} is not re-derived"
    if not any(N):
        return "zero normal"
    return _planar(N, r) if planar else N + _cross(r, N)


def check_surface_row(derived: Sequence[Fraction], recorded: Sequence[Fraction]) -> bool:
    """``recorded`` is a positive multiple of ``derived`` (an equality row may be scaled)."""
    k = next((i for i, x in enumerate(derived) if x != 0), None)
    if k is None or recorded[k] == 0:
        return False
    c = recorded[k] / derived[k]
    return c > 0 and all(r == c * d for r, d in zip(recorded, derived, strict=True))


def _vec(x: Any, n: int) -> list[Fraction] | None:
    if not isinstance(x, list) or len(x) != n or any(isinstance(v, float | bool | list | dict)
                                                      for v in x):
        return None
    try:
        return [parse_exact(v) for v in x]
    except InputError:
        return None


def check_features(name: str, rec: Any, block: LPProblem) -> Check:
    """Re-derive a contact block's C-surface row from its recorded features.

    Parameters
    ----------
    name : str
        The block's name (for messages).
    rec : mapping
        ``{"type", "planar", "reference_point", "pose": [pose variable names], "moving",
        "stationary"}`` (the fields :func:`surface_row` reads, exact strings).
    block : LPProblem
        The contact block; its first equality row is the C-surface row.

    Returns
    -------
    Check
        Fails (``failed = "contacts.<name>"``) if the record is malformed, the type is not
        re-derived, or the block's row on the pose variables is not a positive multiple of
        ``[N; r × N]``.
    """
    where = f"contacts.{name}"
    keys = {"type", "planar", "reference_point", "pose", "moving", "stationary"}
    if not isinstance(rec, Mapping) or set(rec) != keys or not isinstance(rec["planar"], bool) \
            or not isinstance(rec["pose"], list):
        return Check(False, where, f"block {name} : a contact record is {sorted(keys)}")
    p = _vec(rec["reference_point"], 3)
    feats: dict[str, dict[str, Any]] = {}
    for side in ("moving", "stationary"):
        f = rec[side]
        if not isinstance(f, Mapping):
            return Check(False, where, f"block {name} : {side} is not an object")
        feats[side] = {}
        for k, v in f.items():
            got = ([_vec(u, 3) for u in v] if k == "face_normals" and isinstance(v, list)
                   else _vec(v, 3))
            if got is None or (isinstance(got, list) and None in got):
                return Check(False, where, f"block {name} : {side}.{k} is not an exact 3-vector")
            feats[side][k] = got
    if p is None:
        return Check(False, where, f"block {name} : reference_point is not an exact 3-vector")
    try:
        d = surface_row(str(rec["type"]), feats, p, rec["planar"])
    except KeyError as exc:
        return Check(False, where, f"block {name} : feature field {exc} missing")
    if isinstance(d, str):
        return Check(False, where, f"block {name} : {d}")
    e = block.exact_view
    if e.m_eq == 0 or len(rec["pose"]) != len(d):
        return Check(False, where, f"block {name} : no C-surface row for {len(d)} pose variables")
    row = dict(zip(e.variables, (_q(a) for a in e.A_eq[0]), strict=True))
    got = [row.get(v, Fraction(0)) for v in rec["pose"]]
    if not check_surface_row(d, got):
        return Check(False, where, f"block {name} : its C-surface row {[str(x) for x in got]} "
                     f"is not a positive multiple of [N; r x N] = {[str(x) for x in d]} "
                     "re-derived from the features")
    return Check(True)
