"""Certified lattices of decimal geometry: integer row scaling (certified mode's fast path).

The certified lattice (:func:`fmkernel.lattice.contact_lattice` with ``certify=True``) proves
its verdicts from the float solver's own data only when the exact contact and cell rows are
binary floats: then the float problems it solves *are* the exact problems.  A plan with
decimal dimensions (a wall receding by 0.05, a clearance of 0.02) has exact rows such as
``x <= 1/20``, which no binary float equals, and every verdict would be re-solved exactly.

A positive multiple of a row is the same constraint.  :func:`integer_scaled` multiplies every
row (equality or inequality, with its right-hand side) of every contact and cell by the least
common multiple ``f`` of its denominators: the scaled rows are integers, binary floats while
they stay below ``2^53``.  The lattice is built on the scaled inputs — the same polytopes, so
the same states, cells, witnesses and verdicts — and given back its original contacts and
cells; its certificates are proofs over the scaled rows.  :class:`RowScales` remembers every
scaled row's factor, and :func:`original_certificate` re-expresses a certificate over the
original rows when it is exported (:func:`fmkernel.lattice.lattice_certificate`,
:func:`fmkernel.lattice.lattice_to_json`):

* the problem: every row divided by its factor, except the strictness column ``_t`` of the
  homogenized problems (coefficient 1 on separation rows, not scaled) — so the problem equals
  the one built from the original rows (:func:`~fmkernel.lattice.region`,
  :func:`~fmkernel.lattice.homogenized_problem`, ...) number by number;
* a witness of a region or max-slack problem: unchanged; of a homogenized problem
  ``(x̃, λ, t)``: ``(F x̃, F λ, t)`` with ``F`` the largest factor of its separation rows (the
  rows ``f(B x̃ − d λ) + t <= 0`` give ``F(B x̃ − d λ) + t <= 0``);
* a Farkas vector: the multiplier ``y_i`` of a scaled row becomes ``f_i y_i`` (the same
  combination of the same constraints); the bound multipliers are unchanged except that of
  ``_t >= 1`` in a homogenized problem, which absorbs the changed ``_t`` column sum.

A row whose factor is not known (no scaled row has its coefficients, or two scaled rows with
the same coefficients have different factors) makes :func:`original_certificate` decide the
claim again on the original problem with the certifier.  Every exported vector is checked
exactly against its exported problem by the checkers (``fmkernel check-certificate``), and
the tests check every certificate of a scaled lattice that way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from .lp import Farkas, LPProblem, LPResult
from .numbers import Mode, exact_values
from .polytope import HPolytope

__all__ = ["RowScales", "integer_scaled", "needs_scaling", "original_certificate"]

_BINARY = 2**53
_LAMBDA = "_lambda"
_T = "_t"

RowKey = tuple[Any, ...]


@dataclass(frozen=True, eq=False)
class RowScales:
    """The factor of every scaled row, by the row's coefficients and right-hand side.

    Attributes
    ----------
    names : tuple of str
        The lattice space's variables (the key's coefficient order).
    factor : dict
        ``(a_1, …, a_n, b)`` of a scaled row ``a·x <= b`` (or ``=``), over ``names``, and of
        its negation → the factor ``f`` (original row = scaled row / f).  The space bounds
        ``±x_j <= ±v`` are keys with factor 1.  Keys are unique: a row whose scaled form
        would repeat a key of another factor (the same constraint given at another scale,
        as a separation row is a multiple of its C-surface) is scaled by ``2f``, ``4f``, …
    rows : dict
        Cache of rows converted back (:func:`original_certificate`).
    found : dict
        Cache of the factors of certificate rows looked up (:func:`original_certificate`):
        (row, columns of ``names``, column of ``_lambda``) → factor or None.
    """

    names: tuple[str, ...]
    factor: dict[RowKey, Fraction]
    rows: dict[tuple[Any, ...], tuple[list[Fraction], Fraction]] = field(default_factory=dict)
    found: dict[tuple[Any, ...], Fraction | None] = field(default_factory=dict)

    def of(self, key: RowKey) -> Fraction | None:
        return self.factor.get(key)


def _key(values: Sequence[Any]) -> RowKey:
    """A row as a dict key: integral Fractions as ints (ints and floats hash and compare
    fast with each other; equal numbers of any type hash equal), other numbers as they are.

    A row of Fractions only is read through their numerator and denominator slots (the
    properties are Python calls); any other number ends that and the row is read again."""
    try:
        return tuple([v._numerator if v._denominator == 1 else v for v in values])
    except AttributeError:              # not every number is a Fraction
        return tuple([v.numerator if isinstance(v, Fraction) and v.denominator == 1 else v
                      for v in values])


def needs_scaling(contacts: Sequence[Any], cells: Sequence[Any]) -> bool:
    """True when the inputs are exact and some contact or cell number is not a binary float
    (:func:`fmkernel.lattice._is_binary`)."""
    from .lattice import _is_binary

    polys = [*(c.polytope for c in contacts), *(c.separated for c in contacts),
             *(c.polytope for c in cells)]
    if any(P.mode is not Mode.EXACT for P in polys):
        return False
    return not all(_is_binary(v if type(v) is Fraction else Fraction(v)) for P in polys
                   for arr in (P.A_eq, P.b_eq, P.A_ub, P.b_ub) for v in arr.ravel().tolist())


class _Fractions(dict[int, Fraction]):
    """The one integral Fraction of each int (made when first asked for)."""

    def __missing__(self, v: int) -> Fraction:
        q = self[v] = Fraction(v)
        return q


def _scale_row(row: list[Fraction], cols: Sequence[int] | None, table: dict[RowKey, int],
               fractions: _Fractions) -> list[Fraction] | None:
    """``row`` (coefficients, then right-hand side) times its factor (:func:`integer_scaled`),
    or None when a scaled number is ``2^53`` or more; ``row`` itself when its factor is 1.

    Works in Python ints: ``n_k / d_k`` times ``f = lcm(d)`` is the int ``n_k (f // d_k)``.
    ``table`` (the factors as ints) gets the scaled row's key and its negation; ``cols``
    places the row's numbers at the lattice variables (None: the row is over them)."""
    nd = [q.as_integer_ratio() for q in row]
    f = math.lcm(*[d for _, d in nd])
    vals = [n for n, _ in nd] if f == 1 else [n * (f // d) for n, d in nd]
    scaled = f != 1
    while True:
        if max(vals) >= _BINARY or min(vals) <= -_BINARY:
            return None
        key = (tuple(vals) if cols is None else
               (*[vals[c] if c >= 0 else 0 for c in cols], vals[-1]))
        neg = tuple([-v for v in key])
        # the same constraint may come scaled differently (a separation row is a multiple of
        # its C-surface): double f until the scaled row names its factor
        if table.get(key, f) == f and table.get(neg, f) == f:
            break
        f *= 2
        vals = [2 * v for v in vals]
        scaled = True
    table[key] = table[neg] = f
    return [fractions[v] for v in vals] if scaled else row


def _scale_poly(P: HPolytope, names: Sequence[str], table: dict[RowKey, int],
                fractions: _Fractions,
                memo: dict[tuple[str, ...], dict[Any, tuple[list[Fraction], bool]]]
                ) -> HPolytope | None:
    """``P`` with every row times its factor (:func:`_scale_row`), or None (``2^53``).

    The arrays hold Fractions, as exact polytopes do (a row of factor 1 keeps its own; an
    array none of whose rows changes is kept).  ``memo`` keeps each scaled row by the
    identities of its numbers: a row given again (a cell repeats its contacts' separated
    rows, the same objects) scales as the first time did, since ``table`` only gains keys."""
    own_names = P.space.names
    cols = None
    if own_names != tuple(names):
        pos = {v: k for k, v in enumerate(own_names)}
        cols = [pos.get(v, -1) for v in names]   # -1: a lattice variable P does not have
    seen = memo.setdefault(own_names, {})
    out = []
    for A, b in ((P.A_eq, P.b_eq), (P.A_ub, P.b_ub)):
        rows = A.tolist()
        for row, rhs in zip(rows, b.tolist(), strict=True):
            row.append(rhs)
        own = {type(v) for row in rows for v in row} <= {Fraction}
        if not own:                 # numbers made here: no identity to remember them by
            rows = [[Fraction(v) for v in row] for row in rows]
        new = []
        changed = not own
        for row in rows:
            ident = tuple(map(id, row)) if own else None
            hit = seen.get(ident) if own else None
            if hit is None:
                got = _scale_row(row, cols, table, fractions)
                if got is None:
                    return None
                hit = (got, got is not row)
                if own:
                    seen[ident] = hit
            new.append(hit[0])
            changed = changed or hit[1]
        if not (changed or A.flags.writeable or b.flags.writeable):
            out += [A, b]                              # nothing scaled: the same arrays
            continue
        m, n = A.shape
        if A.dtype == object and b.dtype == object:
            A2 = np.fromiter([v for row in new for v in row[:-1]], dtype=object,
                             count=m * n).reshape(m, n)
            b2 = np.fromiter([row[-1] for row in new], dtype=object, count=m)
        else:
            A2, b2 = A.copy(), b.copy()
            for i, row in enumerate(new):
                A2[i], b2[i] = row[:-1], row[-1]
        for arr in (A2, b2):
            arr.flags.writeable = False
        out += [A2, b2]
    return HPolytope(P.space, out[0], out[1], out[2], out[3], P.mode, P.labels_eq, P.labels_ub)


def integer_scaled(contacts: Sequence[Any], cells: Sequence[Any], space: Any
                   ) -> tuple[list[Any], list[Any], RowScales] | None:
    """Every row of every contact and cell times the lcm of its denominators (exact inputs).

    Parameters
    ----------
    contacts, cells : sequences of :class:`fmkernel.lattice.Contact` / ``Cell`` (exact)
    space : Space
        The lattice space (the keys of :class:`RowScales`).

    Returns
    -------
    (contacts, cells, RowScales) or None
        The scaled copies (same ids, labels, features and separation rows), or None when
        some scaled entry is ``2^53`` or more (no binary float either).
    """
    from .lattice import Cell, Contact

    names = tuple(space.names)
    table: dict[RowKey, int] = {}              # the factors as ints (Fractions at the end)
    fractions = _Fractions()
    memo: dict[tuple[str, ...], dict[Any, tuple[list[Fraction], bool]]] = {}
    lo, hi = space.bounds(Mode.EXACT)
    n = len(names)
    for j in range(n):                      # the bound rows of the homogenized problems
        for sign, v in ((-1, lo[j]), (1, hi[j])):
            if v is not None:
                q = v if type(v) is Fraction else Fraction(v)
                table[_key((*[sign if k == j else 0 for k in range(n)],
                            q if sign > 0 else -q))] = 1
    out_c: list[Any] = []
    for c in contacts:
        P = _scale_poly(c.polytope, names, table, fractions, memo)
        S = _scale_poly(c.separated, names, table, fractions, memo)
        if P is None or S is None:
            return None
        out_c.append(Contact(c.id, P, S, c.features))
    out_l: list[Any] = []
    for cell in cells:
        P = _scale_poly(cell.polytope, names, table, fractions, memo)
        if P is None:
            return None
        out_l.append(Cell(cell.id, P, dict(cell.separation)))
    factor = {k: fractions[f] for k, f in table.items()}
    return out_c, out_l, RowScales(names, factor)


# ---------------------------------------------------------------------------------------------
# certificates over the original rows
# ---------------------------------------------------------------------------------------------

_MISSING = object()


def _row_keys(p: LPProblem, idx: Sequence[int] | None = None) -> dict[int, Any]:
    """A value key of each stacked row of ``p`` (coefficients, then right-hand side), by
    stacked index (``idx``; None: every row); :func:`_row_values` gives the row back.

    A row of a float problem is keyed by its float64 bytes (rows of equal bytes are equal
    rows; no float objects are made); any other row by ``_key((*row, rhs))``."""
    n = len(p.variables)
    arrays = [np.asarray(a) for a in (p.A_eq, p.b_eq, p.A_ub, p.b_ub)]
    if all(a.dtype == np.float64 for a in arrays):
        M = np.empty((p.m_eq + p.m_ub, n + 1), dtype=np.float64)
        M[:p.m_eq, :n] = arrays[0].reshape(-1, n)
        M[:p.m_eq, n] = arrays[1]
        M[p.m_eq:, :n] = arrays[2].reshape(-1, n)
        M[p.m_eq:, n] = arrays[3]
        buf = M.tobytes()
        w = 8 * (n + 1)
        return {i: buf[i * w:(i + 1) * w] for i in (range(len(M)) if idx is None else idx)}
    rows = arrays[0].reshape(-1, n).tolist() + arrays[2].reshape(-1, n).tolist()
    rhs = arrays[1].tolist() + arrays[3].tolist()
    if idx is None:
        idx = range(len(rows))
    out: dict[int, Any] = {}
    for i in idx:
        row = rows[i]
        row.append(rhs[i])
        out[i] = _key(row)
    return out


def _row_values(key: Any) -> Sequence[Any]:
    """The numbers of a row from its :func:`_row_keys` key (floats, ints or Fractions)."""
    return np.frombuffer(key, dtype=np.float64).tolist() if type(key) is bytes else key


def _row_factors(p: LPProblem, scales: RowScales, rows: Sequence[int] | None = None,
                 keys: dict[int, Any] | None = None) -> dict[int, Fraction | None]:
    """The factor of stacked rows (equalities, then ``A_ub``) of ``p`` (None: unknown).

    Keys are looked up with the problem's own numbers (binary floats or Fractions: equal
    numbers hash equal in Python), so no row is converted.  ``keys`` are the rows'
    :func:`_row_keys` (made here when None); each (row, columns) is looked up once per
    lattice (``scales.found`` caches the factor by value)."""
    col = {v: k for k, v in enumerate(p.variables)}
    m = p.m_eq + p.m_ub
    idx = range(m) if rows is None else rows
    if any(v not in col for v in scales.names):
        return {i: None for i in idx}
    sp = tuple([col[v] for v in scales.names])
    lam = col.get(_LAMBDA)
    if keys is None:
        keys = _row_keys(p, idx)
    cache = scales.found
    out: dict[int, Fraction | None] = {}
    for i in idx:
        key = keys[i]
        ck = (key, sp, lam)
        got = cache.get(ck, _MISSING)
        if got is _MISSING:
            vals = _row_values(key)
            beta = -vals[lam] if lam is not None else vals[-1]
            got = cache[ck] = scales.of(_key((*(vals[k] for k in sp), beta)))
        out[i] = got  # type: ignore[assignment]
    return out


def _objects(values: Sequence[Any]) -> np.ndarray:
    out = np.empty(len(values), dtype=object)
    out[:] = list(values)
    return out


def _problem(p: LPProblem, f: Sequence[Fraction], scales: RowScales,
             keys: dict[int, Any] | None = None) -> LPProblem:
    """``p`` (exact) with stacked row ``i`` divided by ``f[i]`` (``_t`` kept in homogenized
    rows).  Rows are converted once per lattice (``scales.rows`` caches them by value, the
    row's :func:`_row_keys` key with its factor; ``keys`` made here when None)."""
    keep = p.variables.index(_T) if (_T in p.variables and _LAMBDA in p.variables) else -1
    cache = scales.rows
    if keys is None:
        keys = _row_keys(p)
    n = len(p.variables)
    coeffs: list[Fraction] = []
    rhs: list[Fraction] = []
    for i, fi in enumerate(f):
        key = keys[i]
        ck = (key, fi.numerator, fi.denominator, keep)    # ints hash fast, Fractions do not
        got = cache.get(ck)
        if got is None:
            row = [Fraction(v) if (k == keep or fi == 1) else Fraction(v) / fi
                   for k, v in enumerate(_row_values(key))]
            got = cache[ck] = (row[:-1], row[-1])
        coeffs.extend(got[0])
        rhs.append(got[1])

    def arrays(lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.fromiter(coeffs[lo * n:hi * n], dtype=object, count=(hi - lo) * n
                         ).reshape(hi - lo, n)
        b2 = np.fromiter(rhs[lo:hi], dtype=object, count=hi - lo)
        for arr in (A2, b2):
            arr.flags.writeable = False
        return A2, b2

    Ae, be = arrays(0, p.m_eq)
    Au, bu = arrays(p.m_eq, p.m_eq + p.m_ub)

    def exact(bounds: Sequence[Any]) -> tuple[Fraction | None, ...]:
        return tuple(None if v is None else Fraction(v) for v in bounds)

    c = None if p.c is None else _objects([Fraction(v) for v in p.c])
    return LPProblem(p.variables, Ae, be, Au, bu, exact(p.lower), exact(p.upper), Mode.EXACT,
                     c, p.labels_eq, p.labels_ub)


def _witness(p: LPProblem, x: Any, f: dict[int, Fraction | None]) -> np.ndarray:
    xs = exact_values(list(x))
    if _LAMBDA not in p.variables or _T not in p.variables:
        return _objects(xs)
    t = p.variables.index(_T)
    F = max((v for v in f.values() if v is not None), default=Fraction(1))
    return _objects([v if k == t else F * v for k, v in enumerate(xs)])


def _strict_rows(p: LPProblem) -> list[int]:
    """Stacked indices of the rows with a ``_t`` coefficient (homogenized problems)."""
    if _LAMBDA not in p.variables or _T not in p.variables:
        return []
    t = p.variables.index(_T)
    col = np.asarray(p.A_ub).reshape(-1, len(p.variables))[:, t].tolist()
    return [p.m_eq + i for i, v in enumerate(col) if v != 0]


def _farkas(p: LPProblem, fk: Farkas, f: dict[int, Fraction | None]) -> Farkas:
    y = exact_values([*fk.eq, *fk.ub])
    nz = [i for i, v in enumerate(y) if v]
    yo = list(y)
    for i in nz:
        yo[i] = y[i] * f[i]                                        # type: ignore[operator]
    lower = exact_values(list(fk.lower))     # a new list (mutated below)
    if _LAMBDA in p.variables and _T in p.variables:
        t = p.variables.index(_T)
        # the _t column sum changes by Σ (f_i − 1) y_i c_i; y_lower[_t] absorbs it
        lower[t] += sum((Fraction(p.A_ub[i - p.m_eq, t]) * (yo[i] - y[i])
                         for i in nz if i >= p.m_eq), Fraction(0))
    return Farkas(_objects(yo[:p.m_eq]), _objects(yo[p.m_eq:]), _objects(lower),
                  _objects(exact_values(list(fk.upper))), exact=True)


def original_certificate(c: Any, scales: RowScales, problem: bool = True) -> Any:
    """A certificate of a row-scaled lattice over the original rows (module docstring).

    Parameters
    ----------
    c : fmkernel.lattice.Certificate
        Proved over the scaled rows.
    scales : RowScales
    problem : bool
        Also rebuild the problem (``lattice_certificate``); False maps only the vectors (the
        JSON output prints no problem rows) — the returned certificate's ``problem`` is then
        still the scaled one.

    Returns
    -------
    fmkernel.lattice.Certificate
        The same claim and kind; when some row's factor is unknown, the claim decided again
        by the certifier on the original problem.
    """
    from .lattice import Certificate

    r: LPResult = c.result
    P = c.problem
    if problem:
        need: Sequence[int] | None = None
    elif c.kind == "farkas" and r.farkas is not None:
        need = [i for i, v in enumerate((*r.farkas.eq, *r.farkas.ub)) if v != 0]
    elif c.kind == "witness":
        need = _strict_rows(P)
    else:
        need = []
    keys = _row_keys(P, need)
    f = _row_factors(P, scales, need, keys)
    if any(v is None for v in f.values()):
        if c.kind != "witness" or any(f.get(i) is None for i in _strict_rows(P)):
            return _resolved(c, scales)
        # a witness's tightened rows (a·x <= b − δ, no input row) stay as they are: the
        # point satisfies them; lattice_certificate rebuilds the exact claim from the point
        f = {i: (Fraction(1) if v is None else v) for i, v in f.items()}
    if c.kind == "witness" and r.witness is not None:
        res = replace(r, witness=_witness(P, r.witness,
                                          {i: f[i] for i in _strict_rows(P)}))
    elif c.kind == "farkas" and r.farkas is not None:
        res = replace(r, farkas=_farkas(P, r.farkas, f))
    else:                                    # exact-lp: the optimum x, t is scale-free
        res = r
    if not problem:
        return Certificate(c.claim, c.kind, P, res)
    one = Fraction(1)
    fs = [one if v is None else v for v in (f[i] for i in range(P.m_eq + P.m_ub))]
    return Certificate(c.claim, c.kind, _problem(P, fs, scales, keys), res)


def _resolved(c: Any, scales: RowScales) -> Any:
    """Decide ``c``'s claim again on the original problem (rows whose factor is unknown
    are kept as they are: they came from no scaled input row, so they are original)."""
    from .lattice import Certificate
    from .lp import LPStatus, solve

    keys = _row_keys(c.problem)
    got = _row_factors(c.problem, scales, keys=keys)
    po = _problem(c.problem, [got[i] or Fraction(1) for i in range(len(got))], scales, keys)
    res = solve(po, backend="cdd-gmp") if po.c is not None else solve(po, certify=True)
    kind = c.kind if po.c is not None else ("witness" if res.status is LPStatus.FEASIBLE
                                            else "farkas")
    if po.c is None and (kind == "witness") != (c.claim in ("valid", "exact")):
        raise RuntimeError(f"the {c.claim!r} certificate does not hold for the original rows "
                           f"(the certifier says {res.status.value})")
    return Certificate(c.claim, kind, po, res)
