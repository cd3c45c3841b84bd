"""Trusted re-derivation of certificate blocks and LP rows from recorded geometry (issue 7).

A certificate may carry one ``"geometry"`` item: named **blocks**, each a polytope over its own
named variables with their bounds, in the JSON problem form of :mod:`fmkernel.certificate`
(the contact polytope H_i of a primitive contact, a LEGAL cell L_j, the space with its bounds,
the start region R_0, the lifted forward projection F_i), and per block the **record** it is
re-derived from (sections :data:`SECTIONS`):

* ``contacts`` — the features of a primitive contact; :func:`derive_contact_block` rebuilds
  the whole block: the C-surface row and its right-hand side (eq. (2) vertex–face, eq. (3)
  edge–edge, the face–vertex and planar variants), the tolerance columns from the face
  offsets (the minimum-norm model of :func:`fmkernel.parts.face_offset_displacements`) and
  the extent rows (the barrier planes of the face piece; the segment parameter bounds), by
  exact first-order evaluation of each gap and extent function (dual numbers);
* ``cells`` — the origin of every row of a LEGAL cell (:func:`derive_cell`);
* ``regions`` — R_0's pose box and initial contacts (:func:`derive_region`);
* ``projections`` — F_i from R_i and a velocity cone proved to contain every admissible
  velocity (:func:`derive_projection`, :func:`derive_cone`).

:func:`check_geometry` requires every re-derived block to equal the recorded one number by
number and lists what it takes as recorded.  An ``lp-feasibility`` item with a ``derivation``
states how its LP is built from blocks::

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
equal the item's recorded problem number by number.  So records → blocks → problems → proofs
are each tied to the next, and changing any one number is rejected even where the proof
(witness or Farkas vector) would still hold for the changed problem.  Nothing here calls the
kernel code it checks (no solver, no float, no sympy); see ``docs/certificates.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from .errors import InputError
from .exactcheck import Check
from .lp import LPProblem
from .numbers import parse_exact

__all__ = [
    "CLAIMS",
    "SECTIONS",
    "Assembled",
    "BoundClaim",
    "ContactBlock",
    "Poly",
    "assemble",
    "atan_lower",
    "check_derivation",
    "check_features",
    "check_geometry",
    "compare",
    "derive_cell",
    "derive_cone",
    "derive_contact_block",
    "derive_projection",
    "derive_region",
    "derive_step_claim",
    "poly_difference",
    "poly_of",
    "poly_problem",
    "referenced_blocks",
    "unused_blocks",
]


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
# contact blocks re-derived from their features (eq. (1)–(3), the §4 extents, §2 model errors)
# ---------------------------------------------------------------------------------------------
#: The symbol that carries the constant clearance offsets (δ = M τ + c·κ, evaluated at κ = 0).
_KAPPA = "\x00clearance"


class _D:
    """A first-order exact quantity ``v + Σ_k g[k]·k`` (a dual number over named symbols).

    Products and quotients keep the first-order terms only, so evaluating a gap function on
    ``_D`` values gives its linearization at the critical pose exactly (forward-mode
    differentiation in rationals; independent of the kernel's sympy Jacobian).
    """

    __slots__ = ("g", "v")

    def __init__(self, v: Any, g: Mapping[str, Fraction] | None = None) -> None:
        self.v = Fraction(v)
        self.g: dict[str, Fraction] = dict(g) if g else {}

    def __add__(self, o: Any) -> _D:
        o = _dual(o)
        g = dict(self.g)
        for k, x in o.g.items():
            g[k] = g.get(k, Fraction(0)) + x
        return _D(self.v + o.v, g)

    __radd__ = __add__

    def __neg__(self) -> _D:
        return _D(-self.v, {k: -x for k, x in self.g.items()})

    def __sub__(self, o: Any) -> _D:
        return self + (-_dual(o))

    def __rsub__(self, o: Any) -> _D:
        return _dual(o) - self

    def __mul__(self, o: Any) -> _D:
        o = _dual(o)
        g = {k: x * o.v for k, x in self.g.items()}
        for k, x in o.g.items():
            g[k] = g.get(k, Fraction(0)) + self.v * x
        return _D(self.v * o.v, g)

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> _D:
        o = _dual(o)
        q = self.v / o.v
        g = {k: x / o.v for k, x in self.g.items()}
        for k, x in o.g.items():
            g[k] = g.get(k, Fraction(0)) - q * x / o.v
        return _D(q, g)


def _dual(x: Any) -> _D:
    return x if isinstance(x, _D) else _D(x)


def _sub(a: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    return [x - y for x, y in zip(a, b, strict=True)]


def _add(a: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    return [x + y for x, y in zip(a, b, strict=True)]


def _scale(k: Any, a: Sequence[Any]) -> list[Any]:
    return [k * x for x in a]


def _dot(a: Sequence[Any], b: Sequence[Any]) -> Any:
    out: Any = Fraction(0)
    for x, y in zip(a, b, strict=True):
        out = out + x * y
    return out


def _cross(a: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


class _Bad(Exception):
    """A contact record that is malformed or does not re-derive (the message says why)."""


class _Kinematics:
    """The twist of eq. (1) to first order: a moving point at ``p + x`` goes to
    ``p + dx + x + δx × x`` (planar, x–z plane, θ counter-clockwise: ``(x − θ z, z + θ x)``)."""

    def __init__(self, pose: Sequence[str], planar: bool) -> None:
        self.planar = planar
        s = [_D(0, {n: Fraction(1)}) for n in pose]
        self.d, self.w = (s[:2], s[2:]) if planar else (s[:3], s[3:])

    def rotate(self, v: Sequence[Any]) -> list[Any]:
        if self.planar:
            th = self.w[0]
            return [v[0] - th * v[1], v[1] + th * v[0]]
        return _add(v, _cross(self.w, v))

    def move(self, x: Sequence[Any]) -> list[Any]:
        return _add(self.d, self.rotate(x))


def _num(x: Any, what: str) -> Fraction:
    if isinstance(x, float | bool | list | dict) or x is None:
        raise _Bad(f"{what} is not an exact number")
    try:
        return parse_exact(x)
    except InputError:
        raise _Bad(f"{what} is not an exact number") from None


def _nums(x: Any, n: int, what: str) -> list[Fraction]:
    if not isinstance(x, list) or len(x) != n:
        raise _Bad(f"{what} is not a list of {n} exact numbers")
    return [_num(v, f"{what}[{i}]") for i, v in enumerate(x)]


def _unit(x: Any, n: int, what: str) -> list[Fraction]:
    """A recorded normal: the kernel uses rational *unit* normals, so a rescaled one is an
    error (``n·n = 1`` exactly)."""
    v = _nums(x, n, what)
    if _dot(v, v) != 1:
        raise _Bad(f"{what} = {[str(c) for c in v]} is not a unit vector (n·n = {_dot(v, v)})")
    return v


def _keys(obj: Any, keys: set[str], what: str) -> Mapping[str, Any]:
    if not isinstance(obj, Mapping) or set(obj) != keys:
        raise _Bad(f"{what} must have exactly the fields {sorted(keys)}")
    return obj


def _name(x: Any, what: str, optional: bool = False) -> str | None:
    if x is None and optional:
        return None
    if not isinstance(x, str) or not x:
        raise _Bad(f"{what} must be a feature name")
    return x


#: (moving, stationary) feature kinds of each re-derived contact type.
_KINDS = {"vertex_face": ("vertex", "face"), "face_vertex": ("face", "vertex"),
          "edge_edge": ("edge", "edge"), "vertex_edge": ("vertex", "edge2"),
          "edge_vertex": ("edge2", "vertex")}
_FIELDS = {"vertex": {"name", "position"}, "face": {"name", "normal", "plane", "sides"},
           "edge": {"name", "p0", "p1", "face_normals", "vertices"},
           "edge2": {"name", "p0", "p1", "normal", "vertices"}}
_RECORD = {"type", "planar", "reference_point", "pose", "tolerances", "moving", "stationary",
           "faces", "displaced"}


def _feature(obj: Any, kind: str, d: int, what: str) -> dict[str, Any]:
    f = _keys(obj, _FIELDS[kind], what)
    out: dict[str, Any] = {"name": _name(f["name"], f"{what}.name")}
    if kind == "vertex":
        out["position"] = _nums(f["position"], d, f"{what}.position")
    elif kind == "face":
        n = _unit(f["normal"], 3, f"{what}.normal")
        out["normal"], out["plane"] = n, _num(f["plane"], f"{what}.plane")
        if not isinstance(f["sides"], list) or not f["sides"]:
            raise _Bad(f"{what}.sides must be a non-empty list of polygon sides")
        sides = []
        for i, sd in enumerate(f["sides"]):
            w = f"{what}.sides[{i}]"
            sd = _keys(sd, {"kind", "m", "plane", "moves_with"}, w)
            m = _nums(sd["m"], 3, f"{w}.m")
            if max(abs(c) for c in m) != 1:
                raise _Bad(f"{w}.m is not scaled to max-norm 1")
            if sd["kind"] == "real" and _dot(m, n) != 0:
                raise _Bad(f"{w}: a polygon side's barrier normal m must lie in the face (m·n = "
                           f"{_dot(m, n)})")
            if sd["kind"] == "cut" and sum(1 for c in m if c != 0) != 1:
                raise _Bad(f"{w}: an artificial cut is a coordinate plane (m = ±e_axis)")
            if sd["kind"] not in ("real", "cut"):
                raise _Bad(f"{w}.kind must be real or cut")
            sides.append({"m": m, "plane": _num(sd["plane"], f"{w}.plane"),
                          "moves_with": _name(sd["moves_with"], f"{w}.moves_with", True)})
        out["sides"] = sides
    else:
        p0, p1 = _nums(f["p0"], d, f"{what}.p0"), _nums(f["p1"], d, f"{what}.p1")
        e = _sub(p1, p0)
        if not any(e):
            raise _Bad(f"{what}: zero-length edge")
        vs = f["vertices"]
        if not isinstance(vs, list) or len(vs) != 2:
            raise _Bad(f"{what}.vertices must be [name or null, name or null]")
        out.update(p0=p0, p1=p1, vertices=[_name(v, f"{what}.vertices", True) for v in vs])
        if kind == "edge":
            fn = f["face_normals"]
            if not isinstance(fn, list) or len(fn) != 2:
                raise _Bad(f"{what}.face_normals must be the two faces' unit normals")
            # (not required to be exactly perpendicular to the edge: an irrational normal is
            # modelled by a rational unit vector near it, DESIGN §8)
            out["face_normals"] = [_unit(v, 3, f"{what}.face_normals[{i}]")
                                   for i, v in enumerate(fn)]
        else:
            out["normal"] = _unit(f["normal"], 2, f"{what}.normal")
    return out


def _solve(G: list[list[Fraction]], B: list[list[Fraction]]) -> list[list[Fraction]]:
    """``G X = B`` by exact Gauss–Jordan elimination (G square, invertible)."""
    n = len(G)
    A = [list(G[i]) + list(B[i]) for i in range(n)]
    for c in range(n):
        piv = next((r for r in range(c, n) if A[r][c] != 0), None)
        if piv is None:
            raise _Bad("the incident faces' normals are dependent (rank-deficient vertex)")
        A[c], A[piv] = A[piv], A[c]
        inv = 1 / A[c][c]
        A[c] = [x * inv for x in A[c]]
        for r in range(n):
            if r != c and A[r][c] != 0:
                f = A[r][c]
                A[r] = [x - f * y for x, y in zip(A[r], A[c], strict=True)]
    return [row[n:] for row in A]


def _min_norm(N: list[list[Fraction]], R: list[list[Fraction]]) -> list[list[Fraction]]:
    """``pinv(N) R`` exactly (:func:`fmkernel.parts.face_offset_displacements`: the
    minimum-norm displacement of a vertex or edge line meeting every incident face's offset
    ``n_i · dr = m_i · τ``): ``Nᵀ (N Nᵀ)⁻¹ R`` for at most d faces, else ``(Nᵀ N)⁻¹ Nᵀ R``."""
    k, d = len(N), len(N[0])
    Nt = [[N[i][j] for i in range(k)] for j in range(d)]

    def mul(A: list[list[Fraction]], B: list[list[Fraction]]) -> list[list[Fraction]]:
        return [[_dot(a, [B[r][c] for r in range(len(B))]) for c in range(len(B[0]))]
                for a in A]

    if k <= d:
        return mul(Nt, _solve(mul(N, Nt), R))
    return _solve(mul(Nt, N), mul(Nt, R))


class _Errors:
    """The model errors δ = M τ + c of each feature (§2; ``docs/contacts.md``).

    A face (planar: an edge) is offset by ``m·τ + c`` along its unit normal; a displaced vertex
    or edge line moves by the minimum-norm displacement meeting its incident faces' offsets."""

    def __init__(self, rec: Mapping[str, Any], d: int, t: int,
                 ones: frozenset[tuple[str, int]] = frozenset()) -> None:
        self.d, self.t, self.planar = d, t, d == 2
        self.recorded: list[str] = []
        faces = rec["faces"]
        if not isinstance(faces, Mapping):
            raise _Bad("faces must be an object")
        self.faces: dict[str, tuple[list[Fraction], list[Fraction], Fraction]] = {}
        for name, f in faces.items():
            w = f"faces.{name}"
            f = _keys(f, {"normal", "offset", "clearance"}, w)
            vals = f["offset"] if isinstance(f["offset"], list) else None
            if vals is None or len(vals) != t:
                raise _Bad(f"{w}.offset is not a list of {t} exact numbers or nulls")
            # null: a value the block does not depend on (derive_contact_block proves it)
            off = [Fraction(int((name, j) in ones)) if v is None else _num(v, f"{w}.offset[{j}]")
                   for j, v in enumerate(vals)]
            cl = (Fraction(int((name, t) in ones)) if f["clearance"] is None
                  else _num(f["clearance"], f"{w}.clearance"))
            self.faces[name] = (_unit(f["normal"], d, f"{w}.normal"), off, cl)
        disp = rec["displaced"]
        if not isinstance(disp, Mapping):
            raise _Bad("displaced must be an object")
        self.vectors: dict[str, tuple[list[list[Fraction]], list[Fraction]]] = {}
        for name, src in disp.items():
            w = f"displaced.{name}"
            if isinstance(src, list):
                if not src or any(not isinstance(s, str) or s not in self.faces for s in src) \
                        or len(set(src)) != len(src):
                    raise _Bad(f"{w} must list distinct faces of the faces table")
                N = [self.faces[s][0] for s in src]
                R = [[*self.faces[s][1], self.faces[s][2]] for s in src]
                X = _min_norm(N, R)
                self.vectors[name] = ([row[:t] for row in X], [row[t] for row in X])
            else:
                src = _keys(src, {"matrix", "clearance"}, w)
                M = src["matrix"]
                if not isinstance(M, list) or len(M) != d:
                    raise _Bad(f"{w}.matrix must have {d} rows")
                self.vectors[name] = ([_nums(r, t, f"{w}.matrix[{i}]") for i, r in enumerate(M)],
                                      _nums(src["clearance"], d, f"{w}.clearance"))
                self.recorded.append(f"the displacement matrix of {name} (not re-derived from "
                                     "face offsets)")
        self.used: set[str] = set()

    def delta(self, feature: str | None, size: int, normal: Sequence[Fraction] | None,
              tol: Sequence[str]) -> list[_D]:
        """δ of one error group (size 1: an offset along ``normal``; else a vector), as first
        order quantities in τ (and κ for the clearance)."""
        if feature is None:
            return [_D(0)] * size
        if feature in self.faces:
            n, m, c = self.faces[feature]
            if self.planar:   # a planar edge is a face: its displacement is n ⊗ m
                M, cv = [[ni * mj for mj in m] for ni in n], [ni * c for ni in n]
            else:
                M, cv = [list(m)], [c]
        elif feature in self.vectors:
            M, cv = self.vectors[feature]
        else:
            return [_D(0)] * size
        self.used.add(feature)
        if size == 1 and len(M) != 1:
            if normal is None:
                raise _Bad(f"{feature}: a vector displacement where a face offset is needed")
            M = [[_dot(normal, [row[j] for row in M]) for j in range(self.t)]]
            cv = [_dot(normal, cv)]
        elif size != 1 and len(M) == 1:
            if normal is None:
                raise _Bad(f"{feature}: a face offset where a displacement vector is needed")
            M, cv = [[ni * mj for mj in M[0]] for ni in normal], [ni * cv[0] for ni in normal]
        return [_D(0, {**{tol[j]: M[i][j] for j in range(self.t)}, _KAPPA: cv[i]})
                for i in range(size)]


@dataclass(frozen=True)
class ContactBlock:
    """A contact block H_i re-derived from its features (paper §4).

    Attributes
    ----------
    variables : tuple of str
        Pose variables, then the tolerance variables.
    row : tuple of Fraction
        The C-surface row N_i (``row · X = rhs``; eq. (2), (3) generalized to τ).
    rhs : Fraction
        D_i.
    extent_A : tuple of tuple of Fraction
    extent_b : tuple of Fraction
        The extent rows ``extent_A X <= extent_b``.
    recorded : tuple of str
        What was taken as recorded rather than re-derived (explicit displacement matrices).
    """

    variables: tuple[str, ...]
    row: tuple[Fraction, ...]
    rhs: Fraction
    extent_A: tuple[tuple[Fraction, ...], ...]
    extent_b: tuple[Fraction, ...]
    recorded: tuple[str, ...] = ()


def _form(h: _D, variables: Sequence[str]) -> tuple[tuple[Fraction, ...], Fraction]:
    """A linearized function ``h ≈ coef · X + const`` (the clearance folded into const)."""
    extra = set(h.g) - set(variables) - {_KAPPA}
    if extra:
        raise _Bad(f"internal: symbols {sorted(extra)} left over")
    return (tuple(h.g.get(v, Fraction(0)) for v in variables),
            h.v + h.g.get(_KAPPA, Fraction(0)))


def derive_contact_block(rec: Mapping[str, Any]) -> ContactBlock | str:
    """Re-derive a contact block from its recorded features, with rationals only.

    The gap ``g`` of each contact type (positive = separated) and its extent conditions
    ``h >= 0`` are evaluated to first order at the critical pose with exact dual numbers; the
    model errors are ``δ = M τ + c`` (:class:`_Errors`).  Then ``row · X − rhs`` is the
    linearized gap and every extent condition gives the row ``−∇h · X <= h(0)``:

    * ``vertex_face``: ``g = (move(r + dr) − f − w n) · n`` (eq. (2): row ``[n; r × n]``, rhs
      ``−(r − f)·n``), extent ``(q_s + dq − move(r + dr)) · m_s >= 0`` per side of the face's
      convex piece (barrier plane ``x · m_s = plane_s`` through the polygon side, ``dq`` the
      side's edge or the vertex an artificial cut goes through);
    * ``face_vertex``: ``g = (q + dq − move(f + w n)) · R n``, extent
      ``(move(a_s + da) − q − dq) · R m_s >= 0``;
    * ``edge_edge``: ``g = (move(r1 + dr1) − r2 − dr2) · (R v1 × v2)`` (eq. (3)), ``v = e /
      max|e|``, ``v2`` oriented so that ``v1 × v2`` is positive on the sum of the stationary
      edge's face normals (eq. (3)'s normal out of the stationary part), ``r1``, ``r2`` the
      closest points of the two lines; extent ``0 <= s_1, s_2 <= 1`` for the segment
      parameters of the closest points of the moved lines, each end moving with its vertex;
    * planar ``vertex_edge`` / ``edge_vertex``: the same as vertex–face / face–vertex in the
      x–z plane, extent ``0 <= t <= 1`` along the edge (each end with its vertex).

    Parameters
    ----------
    rec : mapping
        The contact record (``docs/certificates.md``).

    Returns
    -------
    ContactBlock, or str
        The block, or why the record does not re-derive one.
    """
    try:
        base = _derive(rec)
        # every null offset is irrelevant: the rows are affine in each offset, so a block
        # that does not change when one null goes from 0 to 1 does not depend on it
        for name, f in rec["faces"].items():
            t = len(rec["tolerances"])
            nulls = [j for j, v in enumerate(f["offset"]) if v is None]
            nulls += [t] if f["clearance"] is None else []
            for j in nulls:
                if _derive(rec, frozenset({(name, j)})) != base:
                    what = "clearance" if j == t else f"offset[{j}]"
                    return f"faces.{name}.{what} is null, but the block depends on it"
        return base
    except _Bad as exc:
        return str(exc)
    except ZeroDivisionError:
        return "degenerate geometry (a division by zero)"


def _derive(rec: Mapping[str, Any], ones: frozenset[tuple[str, int]] = frozenset()
            ) -> ContactBlock:
    rec = _keys(rec, _RECORD, "a contact record")
    kind = rec["type"]
    if not isinstance(kind, str) or kind not in _KINDS:
        raise _Bad(f"contact type {kind!r} is not re-derived")
    planar = rec["planar"]
    if planar is not (kind in ("vertex_edge", "edge_vertex")):
        raise _Bad(f"planar is {planar} for a {kind} contact")
    d = 2 if planar else 3
    pose, tol = rec["pose"], rec["tolerances"]
    want = ("dx", "dz", "dtheta") if planar else ("dx", "dy", "dz", "rx", "ry", "rz")
    if not isinstance(pose, list) or tuple(pose) != want:
        raise _Bad(f"pose must be {list(want)}")
    if not isinstance(tol, list) or not all(isinstance(v, str) and v for v in tol) \
            or len(set(tol)) != len(tol) or set(tol) & set(pose):
        raise _Bad("tolerances must be the distinct tolerance variable names")
    p = _nums(rec["reference_point"], d, "reference_point")
    mk, sk = _KINDS[kind]
    mv = _feature(rec["moving"], mk, d, "moving")
    st = _feature(rec["stationary"], sk, d, "stationary")
    err = _Errors(rec, d, len(tol), ones)
    K = _Kinematics(pose, planar)
    variables = (*pose, *tol)

    def delta(feature: str | None, size: int, normal: Sequence[Fraction] | None = None
              ) -> list[_D]:
        return err.delta(feature, size, normal, tol)

    extent: list[_D] = []
    if kind in ("vertex_face", "vertex_edge"):
        V, name = mv["position"], mv["name"]
        r = _sub(V, p)
        if kind == "vertex_face":
            n = st["normal"]
            f = _scale((st["plane"] - _dot(p, n)) / _dot(n, n), n)
        else:
            n, f = st["normal"], _sub(st["p0"], p)
        dr = delta(name, d)
        X = K.move(_add(r, dr))
        g = _dot(_sub(X, _add(f, _scale(delta(st["name"], 1, n)[0], n))), n)
        if kind == "vertex_face":
            for i, sd in enumerate(st["sides"]):
                m = sd["m"]
                if sd["plane"] - _dot(V, m) < 0:
                    raise _Bad(f"stationary.sides[{i}]: the vertex is outside this side")
                q = _scale((sd["plane"] - _dot(p, m)) / _dot(m, m), m)
                extent.append(_dot(_sub(_add(q, delta(sd["moves_with"], 3)), X), m))
        else:
            e = _sub(st["p1"], st["p0"])
            for end, k, a in ((0, 1, st["p0"]), (1, -1, st["p1"])):
                da = delta(st["vertices"][end], 2) if st["vertices"][end] else \
                    delta(st["name"], 2, n)
                t = _dot(_sub(X, _add(_sub(a, p), da)), e) / _dot(e, e)
                extent.append(k * t)
    elif kind in ("face_vertex", "edge_vertex"):
        Q, name = st["position"], st["name"]
        q = _sub(Q, p)
        dq = delta(name, d)
        if kind == "face_vertex":
            n = mv["normal"]
            f = _scale((mv["plane"] - _dot(p, n)) / _dot(n, n), n)
        else:
            n, f = mv["normal"], _sub(mv["p0"], p)
        w = delta(mv["name"], 1, n)[0]
        g = _dot(_sub(_add(q, dq), K.move(_add(f, _scale(w, n)))), K.rotate(n))
        if kind == "face_vertex":
            for i, sd in enumerate(mv["sides"]):
                m = sd["m"]
                if sd["plane"] - _dot(Q, m) < 0:
                    raise _Bad(f"moving.sides[{i}]: the vertex is outside this side")
                a = _scale((sd["plane"] - _dot(p, m)) / _dot(m, m), m)
                A = K.move(_add(a, delta(sd["moves_with"], 3)))
                extent.append(_dot(_sub(A, _add(q, dq)), K.rotate(m)))
        else:
            e = _sub(mv["p1"], mv["p0"])
            for end, k, a in ((0, 1, mv["p0"]), (1, -1, mv["p1"])):
                da = delta(mv["vertices"][end], 2) if mv["vertices"][end] else \
                    delta(mv["name"], 2, n)
                t = _dot(_sub(_add(q, dq), K.move(_add(_sub(a, p), da))), K.rotate(e)) \
                    / _dot(e, e)
                extent.append(k * t)
    else:
        g, extent = _edge_edge(mv, st, p, K, delta)
    row, const = _form(g, variables)
    A, b = [], []
    for h in extent:
        coef, c = _form(h, variables)
        A.append(tuple(-x for x in coef))
        b.append(c)
    unused = (set(err.faces) | set(err.vectors)) - err.used - {
        f for src in rec["displaced"].values() if isinstance(src, list) for f in src}
    if unused:
        raise _Bad(f"the error table entry {sorted(unused)[0]} is used by no term")
    return ContactBlock(variables, row, -const, tuple(A), tuple(b), tuple(err.recorded))


def _edge_edge(E1: Mapping[str, Any], E2: Mapping[str, Any], p: Sequence[Fraction],
               K: _Kinematics, delta: Any) -> tuple[_D, list[_D]]:
    """Eq. (3) and the segment-parameter extent of a crossing edge pair (see
    :func:`derive_contact_block`)."""
    a1, e1 = E1["p0"], _sub(E1["p1"], E1["p0"])
    a2, e2 = E2["p0"], _sub(E2["p1"], E2["p0"])
    c = _cross(e1, e2)
    cc = _dot(c, c)
    if cc == 0:
        raise _Bad("the edges are parallel (parallel_edge_edge is not re-derived)")
    s = _dot(_cross(_sub(a2, a1), e2), c) / cc
    t = _dot(_cross(_sub(a2, a1), e1), c) / cc
    v1 = _scale(1 / max(abs(x) for x in e1), e1)
    v2 = _scale(1 / max(abs(x) for x in e2), e2)
    out = sum((_dot(_cross(v1, v2), n) for n in E2["face_normals"]), Fraction(0))
    if out < 0:
        v2 = _scale(-1, v2)
    r1 = _sub(_add(a1, _scale(s, e1)), p)
    r2 = _sub(_add(a2, _scale(t, e2)), p)
    dr1, dr2 = delta(E1["name"], 3), delta(E2["name"], 3)
    g = _dot(_sub(K.move(_add(r1, dr1)), _add(r2, dr2)), _cross(K.rotate(v1), v2))
    A1 = K.move(_add(_sub(a1, p), dr1))
    E1r = K.rotate(e1)
    w = _sub(_add(_sub(a2, p), dr2), A1)
    C = _cross(E1r, e2)
    den = _dot(C, C)
    s1 = _dot(_cross(w, e2), C) / den
    s2 = _dot(_cross(w, E1r), C) / den
    extent = []
    for sv, E, da, e in ((s1, E1, dr1, e1), (s2, E2, dr2, e2)):
        for end, k, c0 in ((0, 1, 0), (1, -1, 1)):
            dv = delta(E["vertices"][end], 3)
            extent.append(k * (sv + _dot(_sub(da, dv), e) / _dot(e, e) - c0))
    return g, extent


def check_features(name: str, rec: Any, block: LPProblem) -> Check:
    """Re-derive a contact block from its recorded features and require it to equal the
    recorded block number by number (:func:`derive_contact_block`).

    Parameters
    ----------
    name : str
        The block's name (for messages).
    rec : mapping
        The contact record.
    block : LPProblem
        The recorded contact block: one equality row (the C-surface), then the extent rows.

    Returns
    -------
    Check
        ``failed = "contacts.<name>"`` at the first difference or malformed field; on success
        ``reason`` lists what was taken as recorded (empty when everything re-derives).
    """
    where = f"contacts.{name}"
    got = derive_contact_block(rec)
    if isinstance(got, str):
        return Check(False, where, f"block {name} : {got}")
    e = block.exact_view
    if tuple(e.variables) != got.variables:
        return Check(False, where, f"block {name} : its variables {list(e.variables)} are not "
                     f"the pose and tolerance variables {list(got.variables)} of the record")
    if e.m_eq != 1 or e.m_ub != len(got.extent_b):
        return Check(False, where, f"block {name} : {e.m_eq} equality and {e.m_ub} extent rows, "
                     f"the features give 1 and {len(got.extent_b)}")
    rows = [("C-surface row", e.A_eq[0], e.b_eq[0], got.row, got.rhs)]
    rows += [(f"extent row {k}", e.A_ub[k], e.b_ub[k], got.extent_A[k], got.extent_b[k])
             for k in range(e.m_ub)]
    for what, a, b, da, db in rows:
        for j, v in enumerate(got.variables):
            if _q(a[j]) != da[j]:
                return Check(False, where, f"block {name} : {what}, {v}: recorded {_q(a[j])}, "
                             f"re-derived from the features {da[j]}")
        if _q(b) != db:
            return Check(False, where, f"block {name} : {what}, right-hand side: recorded "
                         f"{_q(b)}, re-derived from the features {db}")
    return Check(True, None, "; ".join(got.recorded))


# ---------------------------------------------------------------------------------------------
# LEGAL cells, the start region R_0 and the lifted forward projections F_i
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Poly:
    """A derived block (exact rationals), compared number by number with the recorded one.

    Attributes
    ----------
    variables : tuple of str, length n
    lower, upper : tuple of (Fraction or None), length n
    A_eq, A_ub : tuple of tuple of Fraction, shapes (m_eq, n), (m_ub, n)
    b_eq, b_ub : tuple of Fraction
    """

    variables: tuple[str, ...]
    lower: tuple[Fraction | None, ...]
    upper: tuple[Fraction | None, ...]
    A_eq: tuple[tuple[Fraction, ...], ...]
    b_eq: tuple[Fraction, ...]
    A_ub: tuple[tuple[Fraction, ...], ...]
    b_ub: tuple[Fraction, ...]


def poly_of(problem: LPProblem) -> Poly:
    """A recorded block as a :class:`Poly`."""
    e = problem.exact_view
    q = lambda rows: tuple(tuple(_q(a) for a in r) for r in rows)  # noqa: E731
    return Poly(tuple(e.variables), tuple(None if x is None else _q(x) for x in e.lower),
                tuple(None if x is None else _q(x) for x in e.upper), q(e.A_eq),
                tuple(_q(x) for x in e.b_eq), q(e.A_ub), tuple(_q(x) for x in e.b_ub))


def poly_difference(recorded: Poly, derived: Poly) -> str | None:
    """The first number in which two blocks differ (a one-line description), or None."""
    if recorded.variables != derived.variables:
        return f"variables: recorded {list(recorded.variables)}, derived {list(derived.variables)}"
    for side in ("lower", "upper"):
        for j, (g, w) in enumerate(zip(getattr(recorded, side), getattr(derived, side),
                                       strict=True)):
            if g != w:
                return f"{side}[{j}] ({recorded.variables[j]}): recorded {g}, derived {w}"
    for A, b in (("A_eq", "b_eq"), ("A_ub", "b_ub")):
        ra, da = getattr(recorded, A), getattr(derived, A)
        if len(ra) != len(da):
            return f"{A}: {len(ra)} recorded rows, {len(da)} derived"
        for i, (rr, dr) in enumerate(zip(ra, da, strict=True)):
            for j, (g, w) in enumerate(zip(rr, dr, strict=True)):
                if g != w:
                    return f"{A}[{i}][{j}] ({recorded.variables[j]}): recorded {g}, derived {w}"
            if getattr(recorded, b)[i] != getattr(derived, b)[i]:
                return (f"{b}[{i}]: recorded {getattr(recorded, b)[i]}, derived "
                        f"{getattr(derived, b)[i]}")
    return None


def _pose_names(variables: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(translation, rotation) pose variables of a space (planar: ``dx dz``, ``dtheta``)."""
    if "dtheta" in variables:
        return ("dx", "dz"), ("dtheta",)
    return ("dx", "dy", "dz"), ("rx", "ry", "rz")


def _lift_row(row: Sequence[Fraction], names: Sequence[str], onto: Sequence[str]
              ) -> tuple[Fraction, ...]:
    if set(names) - set(onto):
        raise _Bad(f"a row over {sorted(set(names) - set(onto))} does not lift onto "
                   f"{list(onto)}")
    coef = dict(zip(names, row, strict=True))
    return tuple(coef.get(v, Fraction(0)) for v in onto)


def _sign(x: Any, what: str) -> int:
    if isinstance(x, bool) or x not in (1, -1):
        raise _Bad(f"{what} must be 1 or -1")
    return int(x)


def _block(blocks: Mapping[str, Poly], name: Any, what: str) -> Poly:
    if not isinstance(name, str) or name not in blocks:
        raise _Bad(f"{what} names no block of the geometry ({name!r})")
    return blocks[name]


def derive_cell(rec: Any, cell: Poly, blocks: Mapping[str, Poly]) -> Poly | str:
    """A LEGAL cell L_j (paper §4, :mod:`fmkernel.legal`) from the origin of each row.

    ``rec = {"radius": r, "arm": ℓ, "eq": [...], "ub": [...]}``; each row's origin is
    ``{"box": var, "sign": ±1}`` (the neighbourhood box ``±var <= r`` for a translation,
    ``<= r/ℓ`` for a rotation) or ``{"of": contact block, "eq"|"ub": k, "sign": ±1}`` (``±``
    the k-th row of that block with its right-hand side: ``−1`` on the C-surface row is the
    separated side, ``+1`` the penetrating side, ``−1`` on an extent row is past that extent).
    The variables and bounds are the cell's own (tied to the other blocks by the derivations).
    """
    try:
        r = _keys(rec, {"radius", "arm", "eq", "ub"}, "a cell record")
        radius, arm = _num(r["radius"], "radius"), _num(r["arm"], "arm")
        if radius <= 0 or arm <= 0:
            raise _Bad("radius and arm must be positive")
        trans, rot = _pose_names(cell.variables)
        out: dict[str, list[tuple[tuple[Fraction, ...], Fraction]]] = {}
        for side in ("eq", "ub"):
            rows = r[side]
            if not isinstance(rows, list):
                raise _Bad(f"{side} must be a list of row origins")
            out[side] = []
            for i, o in enumerate(rows):
                w = f"{side}[{i}]"
                if isinstance(o, Mapping) and "box" in o:
                    o = _keys(o, {"box", "sign"}, w)
                    s, v = _sign(o["sign"], f"{w}.sign"), o["box"]
                    if v not in trans + rot or v not in cell.variables:
                        raise _Bad(f"{w}: the neighbourhood box bounds pose variables only")
                    a = tuple(Fraction(s if u == v else 0) for u in cell.variables)
                    out[side].append((a, radius if v in trans else radius / arm))
                    continue
                which = "eq" if isinstance(o, Mapping) and "eq" in o else "ub"
                o = _keys(o, {"of", which, "sign"}, w)
                s, b = _sign(o["sign"], f"{w}.sign"), _block(blocks, o["of"], f"{w}.of")
                k = o[which]
                A, rhs = (b.A_eq, b.b_eq) if which == "eq" else (b.A_ub, b.b_ub)
                if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(A):
                    raise _Bad(f"{w}.{which} is not a row index of block {o['of']}")
                a = _lift_row(A[k], b.variables, cell.variables)
                out[side].append((tuple(s * x for x in a), s * rhs[k]))
    except _Bad as exc:
        return str(exc)
    return Poly(cell.variables, cell.lower, cell.upper, tuple(a for a, _ in out["eq"]),
                tuple(b for _, b in out["eq"]), tuple(a for a, _ in out["ub"]),
                tuple(b for _, b in out["ub"]))


def derive_region(rec: Any, region: Poly, blocks: Mapping[str, Poly]) -> Poly | str:
    """The start region R_0 of paper §6 (:func:`fmkernel.uncertainty.initial_region`, then
    :func:`fmkernel.verify.uncertainty_region`): the box ``|X_pose − dX_0| <= h`` and the
    tolerance bounds ``lower_k <= τ_k <= upper_k`` as rows, then the rows of the contact
    blocks of the initial state C_0 in order.

    ``rec = {"center": dX_0, "half_widths": h, "contacts": [block names]}`` (pose order).
    """
    try:
        r = _keys(rec, {"center", "half_widths", "contacts"}, "a region record")
        trans, rot = _pose_names(region.variables)
        pose = [v for v in region.variables if v in trans + rot]
        c = _nums(r["center"], len(pose), "center")
        h = _nums(r["half_widths"], len(pose), "half_widths")
        if any(x < 0 for x in h):
            raise _Bad("half_widths must be non-negative")
        n = len(region.variables)
        A: list[tuple[Fraction, ...]] = []
        b: list[Fraction] = []

        def unit(j: int, s: int) -> tuple[Fraction, ...]:
            return tuple(Fraction(s if i == j else 0) for i in range(n))

        for k, v in enumerate(pose):
            j = region.variables.index(v)
            A += [unit(j, 1), unit(j, -1)]
            b += [c[k] + h[k], -c[k] + h[k]]
        for j, v in enumerate(region.variables):
            if v in pose:
                continue
            lo, hi = region.lower[j], region.upper[j]
            if lo is None or hi is None:
                raise _Bad(f"tolerance variable {v} needs both bounds")
            A += [unit(j, 1), unit(j, -1)]
            b += [hi, -lo]
        Ae: list[tuple[Fraction, ...]] = []
        be: list[Fraction] = []
        if not isinstance(r["contacts"], list):
            raise _Bad("contacts must be a list of block names")
        for i, name in enumerate(r["contacts"]):
            blk = _block(blocks, name, f"contacts[{i}]")
            Ae += [_lift_row(a, blk.variables, region.variables) for a in blk.A_eq]
            be += list(blk.b_eq)
        for name in r["contacts"]:
            blk = blocks[name]
            A += [_lift_row(a, blk.variables, region.variables) for a in blk.A_ub]
            b += list(blk.b_ub)
    except _Bad as exc:
        return str(exc)
    return Poly(region.variables, region.lower, region.upper, tuple(Ae), tuple(be), tuple(A),
                tuple(b))


def _target(blocks: Mapping[str, Poly], name: Any, onto: Sequence[str]
            ) -> tuple[tuple[Fraction, ...], Fraction]:
    """The new contact's "before" row ``−N · y <= −D`` lifted onto ``onto``: the separated side
    ``g = N · y − D >= 0`` of its C-surface (the gap convention of ``docs/contacts.md``: the
    free side is fixed by the contact, not by the motion)."""
    blk = _block(blocks, name, "target")
    if len(blk.A_eq) != 1:
        raise _Bad(f"target block {name} has {len(blk.A_eq)} equality rows, not one C-surface")
    N = _lift_row(blk.A_eq[0], blk.variables, onto)
    return tuple(-x for x in N), -blk.b_eq[0]


def _sqrt_upper(q: Fraction, bits: int = 160) -> Fraction:
    """A rational upper bound of ``sqrt(q)``, ``q >= 0`` (integer square root, rounded up)."""
    num, den = q.numerator * 4 ** bits, q.denominator
    r = math.isqrt(num * den)
    r += r * r < num * den
    return Fraction(r, den * 2 ** bits)


def atan_lower(t: Fraction) -> Fraction:
    """A rational lower bound of ``atan(t)``, ``t >= 0``.

    For ``t <= 1/2``: a partial sum of ``t − t³/3 + t⁵/5 − …`` that ends on a subtracted term
    (the terms decrease, so such a partial sum of the alternating series is below its limit),
    carried on until the next term is below ``t · 2⁻¹⁵⁰``.  Larger t are halved first:
    ``atan t = 2 atan(t / (1 + sqrt(1 + t²)))``, with an upper bound of the square root (atan
    is increasing, so the bound stays a lower bound).
    """
    if t < 0:
        raise _Bad(f"tan ε = {t} is negative")
    if t > Fraction(1, 2):
        return 2 * atan_lower(t / (1 + _sqrt_upper(1 + t * t)))
    total, k, tiny = Fraction(0), 0, t / 2 ** 150
    while True:
        term = t ** (2 * k + 1) / (2 * k + 1)
        total += term if k % 2 == 0 else -term
        if k % 2 == 1 and t ** (2 * k + 3) / (2 * k + 3) <= tiny:
            return total
        k += 1


def _rank(rows: Sequence[Sequence[Fraction]]) -> int:
    """The rank of a list of rational rows (exact elimination)."""
    A = [list(r) for r in rows]
    rank, col = 0, 0
    n = len(A[0]) if A else 0
    while rank < len(A) and col < n:
        piv = next((i for i in range(rank, len(A)) if A[i][col] != 0), None)
        if piv is None:
            col += 1
            continue
        A[rank], A[piv] = A[piv], A[rank]
        for i in range(rank + 1, len(A)):
            f = A[i][col] / A[rank][col]
            A[i] = [x - f * y for x, y in zip(A[i], A[rank], strict=True)]
        rank, col = rank + 1, col + 1
    return rank


def derive_cone(rec: Any, normals: Sequence[Sequence[Fraction]], d: int
                ) -> list[list[Fraction]]:
    """The generators of the velocity cone K_i (:func:`fmkernel.uncertainty.velocity_cone`),
    after proving it contains every admissible velocity.

    ``rec = {"velocity": v, "half_angle": ε, "tan": t, "spokes": [q_1 … q_n]}`` (pose
    order); the generators are ``v ± q_j`` (``v`` alone when n = 0).  With ``N_i`` the pose
    parts of the active contacts' C-surface rows, the checker requires: ``v ≠ 0`` and
    ``N_i · v = 0`` (v is tangent); the ``q_j`` nonzero, pairwise orthogonal, orthogonal to
    ``v`` and every ``N_i``, and as many as the dimension ``d − rank[N; v]`` of the lateral
    space (so they span it); ``|q_j|² >= n |v|² t²``; and ``t >= tan ε``, by
    ``atan_lower(t) >= ε``.  Then for ``w = s v + Σ y_j q_j`` tangent with ``angle(w, v) <= ε``:
    ``Σ |y_j| <= |l| sqrt(Σ 1/|q_j|²) <= |l| / (|v| t) <= s`` (Cauchy–Schwarz, ``l = Σ y_j
    q_j``, ``|l| <= s |v| tan ε``), so ``w ∈ cone{v ± q_j}`` (DESIGN §6).
    """
    r = _keys(rec, {"velocity", "half_angle", "tan", "spokes"}, "a cone record")
    v = _nums(r["velocity"], d, "cone.velocity")
    eps, t = _num(r["half_angle"], "cone.half_angle"), _num(r["tan"], "cone.tan")
    if not isinstance(r["spokes"], list):
        raise _Bad("cone.spokes must be a list")
    Q = [_nums(q, d, f"cone.spokes[{j}]") for j, q in enumerate(r["spokes"])]
    vv = _dot(v, v)
    if vv == 0:
        raise _Bad("cone.velocity is zero")
    if eps < 0 or t < 0:
        raise _Bad("cone: negative half-angle or tan")
    for i, N in enumerate(normals):
        if _dot(N, v) != 0:
            raise _Bad(f"cone.velocity is not tangent to active contact {i}")
    n = d - _rank([*normals, v])
    if len(Q) != n:
        raise _Bad(f"cone: {len(Q)} spokes for a lateral space of dimension {n}")
    for j, q in enumerate(Q):
        if not any(q) or _dot(q, v) != 0 or any(_dot(q, N) != 0 for N in normals) or any(
                _dot(q, Q[k]) != 0 for k in range(j)):
            raise _Bad(f"cone.spokes[{j}] is not a nonzero lateral direction orthogonal to "
                       "the others")
        if _dot(q, q) < n * vv * t * t:
            raise _Bad(f"cone.spokes[{j}] is too short: |q|² < n |v|² tan² ε")
    if eps > atan_lower(t):
        raise _Bad(f"cone: tan = {t} is not above tan ε for ε = {eps}")
    if not Q:
        return [v]
    return [g for q in Q for g in (_add(v, q), _sub(v, q))]


def _active(rec: Mapping[str, Any], records: Mapping[str, Any],
            regions: Mapping[str, Any] | None) -> list[str]:
    """The contact blocks of the state a projection starts in: the initial contacts of its
    start region's record, then the target of every earlier projection of the chain."""
    start = rec.get("start")
    if not isinstance(start, str):
        raise _Bad("start must name a block")
    if start in records:
        prev = records[start]
        return [*_active(prev, records, regions), prev.get("target")]
    if regions is None or start not in regions or not isinstance(regions[start], Mapping):
        raise _Bad("the cone needs the start region's record (its initial contacts)")
    out = regions[start].get("contacts")
    if not isinstance(out, list):
        raise _Bad("the start region's record has no contact list")
    return list(out)


def _generators(rec: Mapping[str, Any], blocks: Mapping[str, Poly], records: Mapping[str, Any],
                pose: Sequence[str]) -> list[list[Fraction]]:
    """A projection record's cone generators (pose order): verified from its ``cone``
    (:func:`derive_cone`, active normals from :func:`_active`) or taken from ``generators``."""
    if "cone" in rec:
        normals = []
        for name in _active(rec, records, records.get(_REGIONS)):
            blk = _block(blocks, name, "an active contact")
            if len(blk.A_eq) != 1:
                raise _Bad(f"active contact {name} has no single C-surface row")
            coef = dict(zip(blk.variables, blk.A_eq[0], strict=True))
            if any(v not in coef for v in pose):
                raise _Bad(f"active contact {name} lacks pose variables")
            normals.append([coef[v] for v in pose])
        return derive_cone(rec["cone"], normals, len(pose))
    G = rec.get("generators")
    if not isinstance(G, list) or not G:
        raise _Bad("generators must be a non-empty list")
    return [_nums(g, len(pose), f"generators[{j}]") for j, g in enumerate(G)]


#: Where check_geometry passes the region records to the projections (inside ``records``).
_REGIONS = "\x00regions"


def derive_projection(rec: Any, blocks: Mapping[str, Poly],
                      records: Mapping[str, Any]) -> Poly | str:
    """The lifted sound forward projection F_i of DESIGN §6 (:func:`fmkernel.sound_proj.
    sound_step`) from its start region and the recorded velocity cone K_i.

    ``rec = {"start", "step", "target", "cone" | "generators"}``: ``start`` names R_i — a
    block, or the F_{i−1} block of another projection record, whose landing set R_i = F_{i−1} ∩
    {−N·y = −D} is used —, ``step`` = i, ``target`` the new contact's block, and the velocity
    cone K_i: a ``cone`` proved by :func:`derive_cone`, or recorded ``generators`` k_j (pose
    order).  Over the variables of R_i, then ``s<i>.<pose>`` and ``lam<i>_<j> >= 0``:

        R_i's rows with their pose columns moved to s;     y_pose − s_pose − Σ_j lam_j k_j = 0;
        −N · y <= −D (before the contact: its separated side);   the space's pose bounds on s.
    """
    try:
        if not isinstance(rec, Mapping) or not (("cone" in rec) ^ ("generators" in rec)):
            raise _Bad("a projection record has a cone or generators")
        r = _keys(rec, {"start", "step", "target", "cone" if "cone" in rec else "generators"},
                  "a projection record")
        i = r["step"]
        if isinstance(i, bool) or not isinstance(i, int) or i < 0:
            raise _Bad("step must be a step index")
        start = _block(blocks, r["start"], "start")
        if r["start"] in records:   # R_i is the landing set of the previous projection
            prev = records[r["start"]]
            if not isinstance(prev, Mapping):
                raise _Bad("start: malformed projection record")
            a, d = _target(blocks, prev.get("target"), start.variables)
            start = Poly(start.variables, start.lower, start.upper, (*start.A_eq, a),
                         (*start.b_eq, d), start.A_ub, start.b_ub)
        trans, rot = _pose_names(start.variables)
        pose = [v for v in start.variables if v in trans + rot]
        pidx = [start.variables.index(v) for v in pose]
        K = _generators(r, blocks, records, pose)
        n_old, n_p, n_l = len(start.variables), len(pose), len(K)
        variables = (*start.variables, *(f"s{i}.{x}" for x in pose),
                     *(f"lam{i}_{j}" for j in range(n_l)))
        m = len(variables)

        def widen(row: Sequence[Fraction]) -> tuple[Fraction, ...]:
            out = list(row) + [Fraction(0)] * (n_p + n_l)
            for k, c in enumerate(pidx):
                out[n_old + k], out[c] = row[c], Fraction(0)
            return tuple(out)

        motion = []
        for k, c in enumerate(pidx):
            row = [Fraction(0)] * m
            row[c], row[n_old + k] = Fraction(1), Fraction(-1)
            for j in range(n_l):
                row[n_old + n_p + j] = -K[j][k]
            motion.append(tuple(row))
        N, D = _target(blocks, r["target"], start.variables)
        A_ub = [widen(a) for a in start.A_ub] + [tuple(N) + (Fraction(0),) * (n_p + n_l)]
        b_ub = [*start.b_ub, D]
        for k, c in enumerate(pidx):
            for s, val in ((1, start.upper[c]), (-1, start.lower[c])):
                if val is not None:
                    row = [Fraction(0)] * m
                    row[n_old + k] = Fraction(s)
                    A_ub.append(tuple(row))
                    b_ub.append(s * val)
    except _Bad as exc:
        return str(exc)
    return Poly(variables, (*start.lower, *(None,) * n_p, *(Fraction(0),) * n_l),
                (*start.upper, *(None,) * (n_p + n_l)),
                tuple(widen(a) for a in start.A_eq) + tuple(motion),
                (*start.b_eq, *(Fraction(0),) * n_p), tuple(A_ub), tuple(b_ub))


#: The geometry item's record sections: how each block is re-derived.
SECTIONS = ("contacts", "cells", "regions", "projections")


def referenced_blocks(item: Mapping[str, Any]) -> set[str]:
    """Blocks a record of the geometry item builds on (used, so not "unused")."""
    out: set[str] = set()
    for section in SECTIONS:
        recs = item.get(section)
        if not isinstance(recs, Mapping):
            continue
        for rec in recs.values():
            if not isinstance(rec, Mapping):
                continue
            if section == "cells":
                rows = [o for side in ("eq", "ub") if isinstance(rec.get(side), list)
                        for o in rec[side]]
                out |= {o["of"] for o in rows
                        if isinstance(o, Mapping) and isinstance(o.get("of"), str)}
            elif section == "regions" and isinstance(rec.get("contacts"), list):
                out |= {x for x in rec["contacts"] if isinstance(x, str)}
            elif section == "projections":
                out |= {x for x in (rec.get("start"), rec.get("target")) if isinstance(x, str)}
    return out


def check_geometry(item: Mapping[str, Any], blocks: Mapping[str, LPProblem]
                   ) -> tuple[Check, tuple[str, ...]]:
    """Re-derive every block that has a record and require it to equal the recorded block.

    Parameters
    ----------
    item : mapping
        The geometry item: ``blocks`` and the record sections :data:`SECTIONS`.
    blocks : mapping of str to LPProblem
        Its blocks, parsed exactly.

    Returns
    -------
    check : Check
        ``failed = "<section>.<block>"`` at the first block that does not re-derive.
    recorded : tuple of str
        What the checker takes as recorded, one line each: blocks with rows but no record, the
        velocity cones of the projections, displacement matrices given explicitly.
    """
    polys = {k: poly_of(b) for k, b in blocks.items()}
    notes: list[str] = []
    seen: dict[str, str] = {}
    projections = item.get("projections") or {}
    for section in SECTIONS:
        recs = item.get(section, {})
        if not isinstance(recs, Mapping):
            return Check(False, section, f"{section} must be an object"), ()
        for name, rec in recs.items():
            where = f"{section}.{name}"
            if name not in blocks:
                return Check(False, where, f"block {name} : no such block"), ()
            if name in seen:
                return Check(False, where, f"block {name} : also a {seen[name]} record"), ()
            seen[name] = section
            if section == "contacts":
                chk = check_features(name, rec, blocks[name])
                if not chk.ok:
                    return chk, ()
                if chk.reason:
                    notes.append(f"{name}: {chk.reason}")
                continue
            if section == "cells":
                got = derive_cell(rec, polys[name], polys)
            elif section == "regions":
                got = derive_region(rec, polys[name], polys)
            else:
                got = derive_projection(rec, polys, {**projections,
                                                     _REGIONS: item.get("regions") or {}})
                if isinstance(rec, Mapping) and "cone" not in rec:
                    notes.append(f"{name}: the generators of the velocity cone K")
            if isinstance(got, str):
                return Check(False, where, f"block {name} : {got}"), ()
            diff = poly_difference(polys[name], got)
            if diff is not None:
                return Check(False, where, f"block {name} : {diff}"), ()
    for name, b in blocks.items():
        if name not in seen and (b.m_eq or b.m_ub):
            notes.append(f"block {name} (no record: its rows)")
    return Check(True), tuple(notes)


# ---------------------------------------------------------------------------------------------
# the step claims of a projection (sound_proj.StepReport.ok besides the excluded contacts)
# ---------------------------------------------------------------------------------------------
#: The claims a ``"step-claim"`` item makes about one projection record's step (DESIGN §6).
CLAIMS = ("lands-within-extent", "starts-before-contact", "generators-approach")


@dataclass(frozen=True)
class BoundClaim:
    """``max objective · x over polytope <= bound`` (exact rationals).

    Attributes
    ----------
    polytope : Poly
    objective : tuple of Fraction, length n (the polytope's variables)
    bound : Fraction
    """

    polytope: Poly
    objective: tuple[Fraction, ...]
    bound: Fraction


def poly_problem(P: Poly) -> LPProblem:
    """A derived :class:`Poly` as an exact :class:`~fmkernel.lp.LPProblem`."""
    from .numbers import Mode

    return LPProblem.build(P.variables, A_eq=[list(r) for r in P.A_eq], b_eq=list(P.b_eq),
                           A_ub=[list(r) for r in P.A_ub], b_ub=list(P.b_ub),
                           bounds=[None if lo is None and hi is None else [lo, hi]
                                   for lo, hi in zip(P.lower, P.upper, strict=True)],
                           mode=Mode.EXACT)


def derive_step_claim(geometry: Mapping[str, Any], blocks: Mapping[str, Poly],
                      projection: Any, claim: Any, row: Any = None
                      ) -> BoundClaim | list[Fraction] | str:
    """What a step claim of the projection record of block ``projection`` asserts, rebuilt
    from the geometry (:func:`fmkernel.sound_proj.verify_pnt`, ``StepReport.ok``).

    With ``−N·y <= −D`` the target's separated side (:func:`_target`, the before-row of
    :func:`derive_projection`):

    * ``"lands-within-extent"``, ``row = k``: every landing point lies within extent row k of
      the target block, ``max a_k·y over R_{i+1} <= b_k``, where R_{i+1} is the F_i block
      with the equality ``−N·y = −D`` appended (``lands_within_extent``);
    * ``"starts-before-contact"``: ``max −N·y over R_i <= −D``, where R_i is the record's
      start block — with ``−N'·y = −D'`` of the previous target appended when the start is
      another projection's F block (``starts_before_contact``);
    * ``"generators-approach"``: the rates ``−N·k_j`` of the record's cone generators k_j
      (pose order; proved by :func:`derive_cone`), each of which must be ``> 0``
      (``SoundStep.all_generators_approach``).

    Returns
    -------
    BoundClaim, list of Fraction (the rates), or str
        A one-line reason when the claim cannot be rebuilt.
    """
    try:
        recs = geometry.get("projections") or {}
        if not isinstance(recs, Mapping) or not isinstance(projection, str) or not isinstance(
                recs.get(projection), Mapping):
            raise _Bad(f"block {projection!r} has no projection record")
        rec = recs[projection]
        F = _block(blocks, projection, "projection")
        if claim == "lands-within-extent":
            if isinstance(row, bool) or not isinstance(row, int):
                raise _Bad("row must be an extent row index of the target block")
            tgt = _block(blocks, rec.get("target"), "target")
            if not 0 <= row < len(tgt.A_ub):
                raise _Bad(f"row {row}: the target block has {len(tgt.A_ub)} extent rows")
            a, d = _target(blocks, rec.get("target"), F.variables)
            P = Poly(F.variables, F.lower, F.upper, (*F.A_eq, a), (*F.b_eq, d), F.A_ub,
                     F.b_ub)
            return BoundClaim(P, _lift_row(tgt.A_ub[row], tgt.variables, F.variables),
                              tgt.b_ub[row])
        if row is not None:
            raise _Bad(f"a {claim} claim has no row")
        if claim == "starts-before-contact":
            S = _block(blocks, rec.get("start"), "start")
            if rec.get("start") in recs:
                prev = recs[rec["start"]]
                if not isinstance(prev, Mapping):
                    raise _Bad("start: malformed projection record")
                a, d = _target(blocks, prev.get("target"), S.variables)
                S = Poly(S.variables, S.lower, S.upper, (*S.A_eq, a), (*S.b_eq, d), S.A_ub,
                         S.b_ub)
            c, bound = _target(blocks, rec.get("target"), S.variables)
            return BoundClaim(S, c, bound)
        if claim == "generators-approach":
            S = _block(blocks, rec.get("start"), "start")
            trans, rot = _pose_names(S.variables)
            pose = [v for v in S.variables if v in trans + rot]
            K = _generators(rec, blocks, {**recs, _REGIONS: geometry.get("regions") or {}},
                            pose)
            c, _ = _target(blocks, rec.get("target"), S.variables)
            cp = [c[S.variables.index(v)] for v in pose]
            return [_dot(cp, k) for k in K]
        raise _Bad(f"claim {claim!r} is not one of {', '.join(CLAIMS)}")
    except _Bad as exc:
        return str(exc)
