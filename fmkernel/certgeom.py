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

from .exactcheck import Check
from .lp import LPProblem

__all__ = ["Assembled", "assemble", "check_derivation", "compare", "unused_blocks"]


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
