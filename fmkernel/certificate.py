"""Exact certificates: build, serialize, load and verify (DESIGN §9, issue 2 deliverable 7).

A certificate is a JSON object::

    {
      "format": "fmkernel-certificate",
      "version": 1,
      "producer": {"tool": "fmkernel", "version": "0.1.0"},      # informational only
      "items": [ {"kind": "lp-feasibility", "id": "problem 0", ...}, ... ]
    }

Every item has a ``kind`` and a unique ``id``; the kind decides the remaining fields and how the
item is checked.  Kind ``"lp-feasibility"`` (this module) holds an LP in canonical form
(:mod:`fmkernel.lp`) with exact ``"p/q"`` strings, a ``verdict`` (``"feasible"`` or
``"infeasible"``) and the proof: a ``witness`` (one value per variable) or a ``farkas`` vector
``{"eq", "ub", "lower", "upper"}``.  Later stages add kinds with :func:`register_item_kind`.

An optional item of kind ``"geometry"`` holds named blocks (polytopes over named variables) and
the records they are re-derived from (contact features, cell row origins, start regions,
forward projections with their velocity cones; :func:`fmkernel.certgeom.check_geometry`); an
``lp-feasibility`` item with a ``derivation`` has its rows rebuilt from those blocks by
:mod:`fmkernel.certgeom` and compared number by number with its recorded problem before its
proof is checked, so a proof of a different problem fails.

Kind ``"step-claim"`` (this module) proves the other decisions of a verified PNT step
(``sound_proj.StepReport.ok``): every landing point within an extent row, R_i before the new
C-surface (each "max of a linear function over a polytope <= bound", by an exact dual vector,
:func:`fmkernel.exactcheck.check_bound`), every cone generator approaching it (exact rates).
The item names a projection block; the polytope, objective and bound are rebuilt from its
record (:func:`fmkernel.certgeom.derive_step_claim`), and the geometry item fails if a
projection record lacks any of its claims.

The geometry item's optional ``plan`` record lists, per PNT, every contact block of its
critical point, its contact states and its F_i blocks; :func:`plan_record_failure` derives the
undesired contacts of each step from it (:func:`undesired_contacts`) and requires exactly one
exclusion item per undesired contact, the step claims, the chain of states and (when covered)
a lattice validity item per state.  The top-level ``claim`` (:func:`plan_claim`) is confirmed
only if it is the one that record supports and every item holds.

:func:`check_certificate` re-verifies every item with rational arithmetic only
(:mod:`fmkernel.exactcheck`; no LP solver).  A structurally broken file raises
:class:`CertificateFormatError` (exit 2 in the CLI); a well-formed certificate whose proof does
not hold gives a :class:`CheckReport` with ``valid == False`` naming the item (exit 1).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from importlib import metadata
from typing import Any

import numpy as np

from .errors import FmkernelError, InputError
from .exactcheck import Check, check_bound, check_farkas, check_witness
from .io import dumps_json
from .lp import Farkas, LPProblem, LPResult, LPStatus
from .numbers import Mode, exact_values, fraction_to_str, load_json_exact, parse_exact

__all__ = [
    "COVERS",
    "FORMAT",
    "KIND_GEOMETRY",
    "KIND_LP",
    "KIND_STEP",
    "VERSION",
    "CertificateFormatError",
    "CheckReport",
    "ItemReport",
    "build_certificate",
    "check_certificate",
    "dumps_certificate",
    "item_kinds",
    "load_certificate",
    "lp_item",
    "plan_claim",
    "plan_record_failure",
    "problem_from_json",
    "problem_to_json",
    "register_item_kind",
    "undesired_contacts",
]

FORMAT = "fmkernel-certificate"
VERSION = 1
KIND_LP = "lp-feasibility"
KIND_GEOMETRY = "geometry"
KIND_STEP = "step-claim"

PROBLEM_KEYS = ("variables", "A_eq", "b_eq", "A_ub", "b_ub", "bounds")


class CertificateFormatError(InputError):
    """The input is not a certificate at all (bad JSON, wrong format, missing fields)."""


@dataclass(frozen=True)
class ItemReport:
    """The check of one certificate item.

    Attributes
    ----------
    index : int
        Position in ``items``.
    id, kind : str
    verdict : str
        What the item claims (``"feasible"``/``"infeasible"`` for LP items).
    ok : bool
    failed : str or None
        The row, bound, multiplier or column that failed (see :class:`exactcheck.Check`).
    reason : str
    """

    index: int
    id: str
    kind: str
    verdict: str
    ok: bool
    failed: str | None = None
    reason: str = ""


@dataclass(frozen=True)
class CheckReport:
    """The check of a whole certificate: valid iff every item holds and its top-level
    ``claim`` (if any) is the one its geometry's plan record supports.

    Attributes
    ----------
    items : tuple of ItemReport
    claim : dict or None
        The certificate's top-level claim (``{"verified", "plan", "covers", "pnts"}``), or
        None when it makes none (it then proves its items only).
    claim_failure : str or None
        Why the claim is not the one the plan record supports.
    """

    items: tuple[ItemReport, ...]
    claim: Mapping[str, Any] | None = None
    claim_failure: str | None = None

    @property
    def valid(self) -> bool:
        return all(it.ok for it in self.items) and self.claim_failure is None

    @property
    def proves(self) -> str:
        """One line: what a valid certificate proves."""
        c = self.claim
        if c is None:
            return "its items only (no plan claim)"
        n = len(c["pnts"])
        nots = [] if "path-states" in c["covers"] else [
            "the lattice validity of the path's states is not covered"]
        return (f"plan {c['plan']} verified over {n} PNT{'s' if n != 1 else ''} "
                f"(covers: {', '.join(c['covers'])}"
                + "".join(f"; {x}" for x in nots) + ")")

    @property
    def failures(self) -> tuple[ItemReport, ...]:
        return tuple(it for it in self.items if not it.ok)

    def to_json(self) -> dict[str, Any]:
        return {"valid": self.valid, "format": FORMAT, "version": VERSION,
                "claim": None if self.claim is None else dict(self.claim),
                "claim_confirmed": self.valid and self.claim is not None,
                "claim_failure": self.claim_failure,
                "items": [{"index": it.index, "id": it.id, "kind": it.kind,
                           "verdict": it.verdict, "ok": it.ok, "failed": it.failed,
                           "reason": it.reason} for it in self.items]}


#: An item checker: ``(item, where) -> (verdict, Check)``; raises CertificateFormatError when
#: the item is malformed.
ItemChecker = Callable[[Mapping[str, Any], str], tuple[str, Check]]

_KINDS: dict[str, ItemChecker] = {}


def register_item_kind(kind: str, checker: ItemChecker) -> None:
    """Teach :func:`check_certificate` a new item kind (later stages: contact states, ...).

    Parameters
    ----------
    kind : str
        The item's ``kind`` value; must not be registered already.
    checker : callable
        ``checker(item, where) -> (verdict, Check)`` using rational arithmetic only; raise
        :class:`CertificateFormatError` (with ``source=where``) for a malformed item.
    """
    if kind in _KINDS:
        raise ValueError(f"certificate item kind {kind!r} is already registered")
    _KINDS[kind] = checker


def item_kinds() -> tuple[str, ...]:
    """The item kinds :func:`check_certificate` knows."""
    return tuple(sorted(_KINDS))


# --------------------------------------------------------------------------------------------
# problems as JSON
# --------------------------------------------------------------------------------------------
def _err(cls: type[InputError], msg: str, source: str | None, field: str | None,
         fix: str | None = None) -> InputError:
    return cls(msg, source=source, field=field, fix=fix)


def problem_from_json(obj: Any, *, mode: Mode = Mode.EXACT, source: str | None = None,
                      error: type[InputError] = InputError) -> LPProblem:
    """An :class:`~fmkernel.lp.LPProblem` from its JSON form.

    Parameters
    ----------
    obj : dict
        ``{"variables": [names], "A_eq": [[...]], "b_eq": [...], "A_ub": [[...]],
        "b_ub": [...], "bounds": [[lo, hi] or null per variable]}``; every key but
        ``variables`` may be absent, a bound side may be null.  Numbers are JSON numbers
        (``decimal.Decimal`` from :func:`~fmkernel.numbers.load_json_exact`) or strings
        (integer, decimal, ``"p/q"``).
    mode : Mode
        EXACT reads every number exactly (``0.1`` is 1/10); FLOAT rounds to float64.
    source : str, optional
        Names the problem in error messages (``"in.json, problem 3"``).
    error : type
        The InputError subclass to raise.

    Raises
    ------
    InputError
        Naming ``source`` and the field: wrong types, unknown keys, wrong row lengths, NaN or
        infinite values.
    """
    if not isinstance(obj, Mapping):
        raise _err(error, f"a problem must be a JSON object, got {type(obj).__name__}", source,
                   None, 'write {"variables": [...], "A_ub": [[...]], "b_ub": [...]}')
    unknown = sorted(set(obj) - set(PROBLEM_KEYS))
    if unknown:
        raise _err(error, f"unknown key {unknown[0]!r}", source, unknown[0],
                   f"use only {', '.join(PROBLEM_KEYS)}")
    if "variables" not in obj:
        raise _err(error, "missing", source, "variables", 'give "variables": [names]')
    names = obj["variables"]
    if not isinstance(names, list) or not all(isinstance(v, str) and v for v in names):
        raise _err(error, "must be a list of non-empty strings", source, "variables")
    for key in ("A_eq", "A_ub"):
        A = obj.get(key)
        if A is None:
            continue
        if not isinstance(A, list) or not all(isinstance(r, list) for r in A):
            raise _err(error, "must be a list of rows (lists of numbers)", source, key)
        for i, r in enumerate(A):
            for j, v in enumerate(r):
                if isinstance(v, list | dict):
                    raise _err(error, "must be a number", source, f"{key}[{i}][{j}]")
    for key in ("b_eq", "b_ub"):
        b = obj.get(key)
        if b is not None and not isinstance(b, list):
            raise _err(error, "must be a list of numbers", source, key)
        for i, v in enumerate(b or []):
            if isinstance(v, list | dict):
                raise _err(error, "must be a number", source, f"{key}[{i}]")
    bounds = obj.get("bounds")
    if bounds is not None:
        if not isinstance(bounds, list):
            raise _err(error, "must be a list of [lo, hi] or null", source, "bounds")
        for j, bd in enumerate(bounds):
            if bd is not None and not (isinstance(bd, list) and len(bd) == 2
                                       and not any(isinstance(v, list | dict) for v in bd)):
                raise _err(error, "a bound must be [lo, hi] or null", source, f"bounds[{j}]",
                           "write [lo, hi], null for a free side")
    try:
        return LPProblem.build(names, A_eq=obj.get("A_eq"), b_eq=obj.get("b_eq"),
                               A_ub=obj.get("A_ub"), b_ub=obj.get("b_ub"), bounds=bounds,
                               mode=mode, source=source)
    except InputError as exc:
        if isinstance(exc, error):
            raise
        raise error(exc.message, source=exc.source or source, field=exc.field,
                    fix=exc.fix) from None


def _strs(values: Any) -> list[str]:
    return [fraction_to_str(v) for v in exact_values(list(values))]


def problem_to_json(problem: LPProblem) -> dict[str, Any]:
    """The JSON form of a problem with every number an exact ``"p/q"`` string.

    Float problems are written at the exact values of their binary floats.
    """
    e = problem.exact_view
    bounds: list[list[str | None] | None] = []
    for lo, hi in zip(e.lower, e.upper, strict=True):
        if lo is None and hi is None:
            bounds.append(None)
        else:
            bounds.append([None if lo is None else fraction_to_str(lo),
                           None if hi is None else fraction_to_str(hi)])
    return {"variables": list(e.variables),
            "A_eq": [_strs(r) for r in e.A_eq], "b_eq": _strs(e.b_eq),
            "A_ub": [_strs(r) for r in e.A_ub], "b_ub": _strs(e.b_ub),
            "bounds": bounds}


# --------------------------------------------------------------------------------------------
# building
# --------------------------------------------------------------------------------------------
def lp_item(problem: LPProblem, result: LPResult, id: str) -> dict[str, Any]:
    """A ``"lp-feasibility"`` item for an exact verdict, checked before it is written.

    Parameters
    ----------
    problem : LPProblem
    result : LPResult
        Exact (``result.exact``): FEASIBLE/OPTIMAL with a witness, or INFEASIBLE with a
        Farkas vector.
    id : str
        Unique within the certificate.

    Raises
    ------
    FmkernelError
        If the result is not exact, carries no proof, or its proof fails the exact check.
    """
    if not result.exact:
        raise FmkernelError(f"{id}: a certificate needs an exact verdict (use --certify or an "
                            "exact backend)")
    item: dict[str, Any] = {"kind": KIND_LP, "id": id, "problem": problem_to_json(problem)}
    if result.status.has_point and result.witness is not None:
        x = [parse_exact(v) for v in result.witness]
        chk = check_witness(problem, x)
        item["verdict"] = "feasible"
        item["witness"] = [fraction_to_str(v) for v in x]
    elif result.status is LPStatus.INFEASIBLE and result.farkas is not None:
        f = result.farkas
        chk = check_farkas(problem, f)
        item["verdict"] = "infeasible"
        item["farkas"] = {k: _strs(getattr(f, k)) for k in ("eq", "ub", "lower", "upper")}
    else:
        raise FmkernelError(f"{id}: the result ({result.status.value}) carries no exact proof")
    if not chk.ok:
        raise FmkernelError(f"{id}: refusing to write a certificate that fails its own check: "
                            f"{chk.reason}")
    if result.message:
        item["note"] = result.message
    return item


def build_certificate(items: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A certificate object holding ``items`` (ids must be unique), with the top-level
    ``claim`` its geometry item's plan record supports (:func:`plan_claim`), if it has one."""
    ids = [it["id"] for it in items]
    if len(set(ids)) != len(ids):
        raise FmkernelError("certificate item ids must be unique")
    try:
        version = metadata.version("fmkernel")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree
        version = None
    out: dict[str, Any] = {"format": FORMAT, "version": VERSION,
                           "producer": {"tool": "fmkernel", "version": version}}
    claim = plan_claim(items)
    if claim is not None:
        out["claim"] = claim
    out["items"] = [dict(it) for it in items]
    return out


def dumps_certificate(cert: Mapping[str, Any]) -> str:
    """JSON text of a certificate (indented, trailing newline)."""
    return dumps_json(cert)


# --------------------------------------------------------------------------------------------
# loading and checking
# --------------------------------------------------------------------------------------------
def load_certificate(text: str, *, source: str | None = None) -> dict[str, Any]:
    """Parse certificate text (numbers exactly) and check its outer structure.

    Raises
    ------
    CertificateFormatError
        Bad JSON (including a truncated file), not an object, wrong ``format`` or
        ``version``, or ``items`` not a non-empty list.
    """
    try:
        obj = load_json_exact(text)
    except (ValueError, RecursionError) as exc:
        raise CertificateFormatError(f"not valid JSON ({exc})", source=source,
                                     fix="give a certificate written by fmkernel") from None
    _check_header(obj, source)
    return obj


def _check_header(obj: Any, source: str | None) -> None:
    if not isinstance(obj, dict):
        raise CertificateFormatError("a certificate is a JSON object", source=source)
    if obj.get("format") != FORMAT:
        raise CertificateFormatError(f"format is {obj.get('format')!r}, not {FORMAT!r}",
                                     source=source, field="format",
                                     fix="give a certificate written by fmkernel")
    if obj.get("version") != VERSION or isinstance(obj.get("version"), bool):
        raise CertificateFormatError(f"unsupported version {obj.get('version')!r}",
                                     source=source, field="version",
                                     fix=f"this fmkernel reads version {VERSION}")
    items = obj.get("items")
    if not isinstance(items, list) or not items:
        raise CertificateFormatError("must be a non-empty list of items", source=source,
                                     field="items")


def _load_builtin_item_kinds() -> None:
    """Import the modules that register fmkernel's own item kinds beyond ``lp-feasibility``
    (imported here, lazily, because they import this module)."""
    from . import plan_certificate  # noqa: F401  (registers "wrench-halfspaces")


def check_certificate(obj: Mapping[str, Any], *, source: str | None = None) -> CheckReport:
    """Re-verify every item with rational arithmetic only.

    Parameters
    ----------
    obj : dict
        A certificate (from :func:`load_certificate` or :func:`build_certificate`).

    Returns
    -------
    CheckReport
        One :class:`ItemReport` per item, in order.

    Raises
    ------
    CertificateFormatError
        If the object is not a certificate (see :func:`load_certificate`), an item lacks
        ``kind``/``id``, has an unknown kind, a repeated id, or malformed kind-specific fields.
    """
    _check_header(obj, source)
    _load_builtin_item_kinds()
    _GEOMETRY_CACHE.clear()
    _POLY_CACHE.clear()
    try:
        rep = _check_items(obj, source)
        claim = obj.get("claim")
        if claim is None:
            return rep
        want = plan_claim(obj["items"])
        fail = None if claim == want else (
            f"the claim {dumps_json(claim).strip()} is not the one the geometry's plan record "
            f"supports ({'none' if want is None else dumps_json(want).strip()})")
        return CheckReport(rep.items, claim if isinstance(claim, Mapping) else None, fail)
    finally:
        _GEOMETRY_CACHE.clear()
        _POLY_CACHE.clear()


def _check_items(obj: Mapping[str, Any], source: str | None) -> CheckReport:
    reports: list[ItemReport] = []
    seen: set[str] = set()
    for k, item in enumerate(obj["items"]):
        where = f"{source + ': ' if source else ''}item {k}"
        if not isinstance(item, Mapping):
            raise CertificateFormatError("an item is a JSON object", source=where)
        kind, ident = item.get("kind"), item.get("id")
        if not isinstance(ident, str) or not ident:
            raise CertificateFormatError("missing or not a string", source=where, field="id")
        if ident in seen:
            raise CertificateFormatError(f"id {ident!r} repeats", source=where, field="id")
        seen.add(ident)
        where = f"{where} ({ident})"
        if not isinstance(kind, str) or kind not in _KINDS:
            raise CertificateFormatError(f"unknown item kind {kind!r}", source=where,
                                         field="kind",
                                         fix=f"known kinds: {', '.join(item_kinds())}")
        if kind == KIND_GEOMETRY:
            reports.append(_check_geometry_item(obj["items"], item, k, where))
            continue
        if kind == KIND_STEP:
            verdict, chk = _check_step_item(obj["items"], item, where)
            reports.append(ItemReport(k, ident, kind, verdict, chk.ok, chk.failed, chk.reason))
            continue
        verdict, chk = _KINDS[kind](item, where)
        if chk.ok and kind == KIND_LP and "derivation" in item:
            chk = _check_item_derivation(obj["items"], item, where)
        elif chk.ok and "blocks" in item and kind != KIND_LP:
            chk = _check_item_rows(obj["items"], item, where)
        reports.append(ItemReport(k, ident, kind, verdict, chk.ok, chk.failed, chk.reason))
    return CheckReport(tuple(reports))


# --------------------------------------------------------------------------------------------
# geometry blocks and derivations (fmkernel.certgeom)
# --------------------------------------------------------------------------------------------
#: The parsed geometry of the certificate being checked (cleared by check_certificate).
_GEOMETRY_CACHE: dict[int, tuple[dict[str, LPProblem], str | None]] = {}
#: Its blocks as certgeom polytopes, for the step claims (cleared with it).
_POLY_CACHE: dict[int, dict[str, Any]] = {}


def _geometry(items: Sequence[Any]) -> tuple[dict[str, LPProblem], str | None]:
    """The blocks of the certificate's (single) geometry item, parsed exactly (once per
    check)."""
    if id(items) not in _GEOMETRY_CACHE:
        _GEOMETRY_CACHE[id(items)] = _parse_geometry(items)
    return _GEOMETRY_CACHE[id(items)]


def _parse_geometry(items: Sequence[Any]) -> tuple[dict[str, LPProblem], str | None]:
    geo = [it for it in items if isinstance(it, Mapping) and it.get("kind") == KIND_GEOMETRY]
    if not geo:
        return {}, None
    if len(geo) > 1:
        raise CertificateFormatError("a certificate holds at most one geometry item",
                                     field="items")
    where = f"geometry item ({geo[0].get('id')})"
    blocks = geo[0].get("blocks")
    if set(geo[0]) - {"kind", "id", "blocks", "contacts", "cells", "regions", "projections",
                      "plan", "note"} or not isinstance(blocks, Mapping) or not isinstance(
                          geo[0].get("contacts", {}), Mapping):
        raise CertificateFormatError('a geometry item is {"kind", "id", "blocks", "contacts", '
                                     '"cells", "regions", "projections"}', source=where,
                                     field="blocks")
    return ({name: problem_from_json(b, mode=Mode.EXACT, source=f"{where}: block {name}",
                                     error=CertificateFormatError)
             for name, b in blocks.items()}, where)


def _derivation(item: Mapping[str, Any], where: str) -> dict[str, Any]:
    d = item["derivation"]
    if not isinstance(d, Mapping) or set(d) - {"blocks", "tighten"}:
        raise CertificateFormatError('must be {"blocks", "tighten"?}', source=where,
                                     field="derivation")
    out = dict(d)
    t = d.get("tighten")
    if isinstance(t, Mapping) and "delta" in t and "rows" in t:
        delta = _exact_list([t["delta"]], 1, where, "derivation.tighten.delta")[0]
        rows = t["rows"]
        ints = []
        for r in rows if isinstance(rows, list) else [None]:
            q = None if isinstance(r, bool | float | str) else _as_fraction(r)
            if q is None or q.denominator != 1:
                raise CertificateFormatError("must be a list of row indices", source=where,
                                             field="derivation.tighten.rows")
            ints.append(int(q))
        out["tighten"] = {**t, "delta": delta, "rows": ints}
    return out


def _as_fraction(x: Any) -> Fraction | None:
    try:
        return Fraction(x)
    except (TypeError, ValueError):
        return None


def _check_item_derivation(items: Sequence[Any], item: Mapping[str, Any], where: str) -> Check:
    """Rebuild the item's rows from the geometry blocks and compare (fmkernel.certgeom)."""
    from .certgeom import check_derivation

    blocks, _ = _geometry(items)
    p = problem_from_json(item["problem"], mode=Mode.EXACT, source=where,
                          error=CertificateFormatError)
    return check_derivation(p, blocks, _derivation(item, where))


def _check_item_rows(items: Sequence[Any], item: Mapping[str, Any], where: str) -> Check:
    """An item (``wrench-halfspaces``) whose ``contacts[i].row`` must be the C-surface row of
    contact block ``blocks[i]`` on that block's pose variables, exactly."""
    blocks, _ = _geometry(items)
    geo = next(it for it in items if isinstance(it, Mapping) and it.get("kind") == KIND_GEOMETRY
               ) if blocks else {}
    recs = geo.get("contacts", {}) if isinstance(geo, Mapping) else {}
    names, cts = item["blocks"], item.get("contacts")
    if not isinstance(names, list) or not isinstance(cts, list) or len(names) != len(cts):
        raise CertificateFormatError("must name one contact block per contact", source=where,
                                     field="blocks")
    for i, (name, c) in enumerate(zip(names, cts, strict=True)):
        rec = recs.get(name) if isinstance(name, str) and isinstance(recs, Mapping) else None
        pose = rec.get("pose") if isinstance(rec, Mapping) else None
        if name not in blocks or not isinstance(pose, list) or blocks[name].m_eq == 0 \
                or not all(isinstance(v, str) for v in pose):
            return Check(False, f"blocks[{i}]", f"{name!r} is not a contact block of the "
                         "geometry")
        e = blocks[name].exact_view
        coef = dict(zip(e.variables, e.A_eq[0], strict=True))
        want = [Fraction(coef.get(v, 0)) for v in pose]
        got = _exact_list(c["row"], len(c["row"]), where, f"contacts[{i}].row")
        if got != want:
            return Check(False, f"contacts[{i}].row", f"recorded {[str(x) for x in got]}, the "
                         f"C-surface row of block {name} is {[str(x) for x in want]}")
    return Check(True)


def _check_geometry_item(items: Sequence[Any], item: Mapping[str, Any], k: int, where: str
                         ) -> ItemReport:
    """The geometry item holds iff every block is used by some item's derivation or record,
    and every block with a record re-derives (:func:`certgeom.check_geometry`); on success the
    reason lists what is taken as recorded."""
    from .certgeom import SECTIONS, check_geometry, referenced_blocks, unused_blocks

    blocks, _ = _geometry(items)
    ders = [it["derivation"] for it in items if isinstance(it, Mapping)
            and isinstance(it.get("derivation"), Mapping)]
    refs = referenced_blocks(item) | {it.get("projection") for it in items
                                      if isinstance(it, Mapping) and it.get("kind") == KIND_STEP}
    plan = item.get("plan")
    if isinstance(plan, Mapping) and isinstance(plan.get("pnts"), list):
        refs |= {c for e in plan["pnts"] if isinstance(e, Mapping)
                 and isinstance(e.get("contacts"), list) for c in e["contacts"]
                 if isinstance(c, str)}
    unused = [b for b in unused_blocks(blocks, ders) if b not in refs]
    ident = str(item["id"])
    if unused:
        return ItemReport(k, ident, KIND_GEOMETRY, "blocks", False, f"blocks.{unused[0]}",
                          f"block {unused[0]!r} is used by no item, so its numbers are "
                          "checked by nothing")
    for sec in SECTIONS:
        if not isinstance(item.get(sec, {}), Mapping):
            raise CertificateFormatError("must be an object {block: record}", source=where,
                                         field=sec)
    chk, recorded = check_geometry(item, blocks)
    if not chk.ok:
        return ItemReport(k, ident, KIND_GEOMETRY, "blocks", False, chk.failed, chk.reason)
    missing = _missing_step_claims(items, item, blocks)
    if missing is None:
        missing = plan_record_failure(items, item, blocks)
    if missing is not None:
        return ItemReport(k, ident, KIND_GEOMETRY, "blocks", False, missing[0], missing[1])
    note = ("taken as recorded: " + "; ".join(recorded)) if recorded else ""
    return ItemReport(k, ident, KIND_GEOMETRY, "blocks", True, None, note)


def _missing_step_claims(items: Sequence[Any], item: Mapping[str, Any],
                         blocks: Mapping[str, LPProblem]) -> tuple[str, str] | None:
    """The first claim of ``StepReport.ok`` that no ``step-claim`` item makes for a projection
    record of the geometry: ``starts-before-contact``, ``generators-approach`` and one
    ``lands-within-extent`` per extent row of the record's target block."""
    have = {(it.get("projection"), it.get("claim"), it.get("row")) for it in items
            if isinstance(it, Mapping) and it.get("kind") == KIND_STEP}
    for name, rec in (item.get("projections") or {}).items():
        target = rec.get("target") if isinstance(rec, Mapping) else None
        rows = blocks[target].m_ub if isinstance(target, str) and target in blocks else 0
        need = [(name, "starts-before-contact", None), (name, "generators-approach", None)] + [
            (name, "lands-within-extent", r) for r in range(rows)]
        for want in need:
            if want not in have:
                what = want[1] + ("" if want[2] is None else f" (extent row {want[2]})")
                return (f"claims.{name}", f"no step-claim item proves {what} for projection "
                        f"{name}, so the step's verdict rests on an unchecked decision")
    return None


#: What a plan record may cover: the first two always, ``path-states`` when the certificate
#: holds the lattice validity of every state (``fmkernel certify``).
COVERS = ("exclusions", "step-claims", "path-states")
_PNT_KEYS = {"index", "critical_point", "contacts", "states", "projections", "carried_from"}


def _plan_shape(rec: Any) -> None:
    """The ``plan`` record's structure (else CertificateFormatError)."""
    where = "geometry item: plan"
    ok = (isinstance(rec, Mapping) and set(rec) == {"source", "covers", "pnts"}
          and isinstance(rec["source"], str) and isinstance(rec["covers"], list)
          and isinstance(rec["pnts"], list) and rec["pnts"])
    if not ok:
        raise CertificateFormatError('must be {"source", "covers", "pnts": [non-empty]}',
                                     source=where, field="plan")
    for k, e in enumerate(rec["pnts"]):
        names = lambda x: isinstance(x, list) and all(  # noqa: E731
            isinstance(v, str) for v in x)
        if not (isinstance(e, Mapping) and set(e) == _PNT_KEYS and e["index"] == k
                and not isinstance(e["index"], bool) and isinstance(e["critical_point"], str)
                and names(e["contacts"]) and names(e["projections"])
                and isinstance(e["states"], list) and all(names(x) for x in e["states"])
                and len(e["states"]) == len(e["projections"]) + 1
                and (e["carried_from"] is None or (e["carried_from"] == k - 1 and not
                                                   isinstance(e["carried_from"], bool)))):
            raise CertificateFormatError(
                "a PNT is {index: k, critical_point, contacts: [blocks], states: [[blocks], "
                "...] (one more than projections), projections: [F blocks], carried_from: "
                "k-1 or null}", source=where, field=f"pnts[{k}]")


def _pairs(recs: Mapping[str, Any], state: Sequence[str]) -> list[tuple[str, str]] | None:
    """The (moving, stationary) feature names of a state's contact blocks, from their
    records (None if a block has none)."""
    out = []
    for b in state:
        r = recs.get(b)
        if not isinstance(r, Mapping) or not all(isinstance(r.get(s), Mapping) and isinstance(
                r[s].get("name"), str) for s in ("moving", "stationary")):
            return None
        out.append((r["moving"]["name"], r["stationary"]["name"]))
    return sorted(out)


def undesired_contacts(rec: Mapping[str, Any]) -> dict[tuple[int, int], list[str]]:
    """The undesired contacts of each step, derived from a ``plan`` record: for PNT k and
    step i, every contact block of the PNT's critical point not in C_{i+1} (paper §6: every
    contact not in the next state is undesired), in the record's contact order."""
    _plan_shape(rec)
    return {(k, i): [h for h in e["contacts"] if h not in e["states"][i + 1]]
            for k, e in enumerate(rec["pnts"]) for i in range(len(e["projections"]))}


def plan_record_failure(items: Sequence[Any], item: Mapping[str, Any],
                        blocks: Mapping[str, LPProblem]) -> tuple[str, str] | None:
    """Check the geometry item's ``plan`` record against the items (the plan claim).

    For PNT k at critical point cp with contact blocks ``contacts`` (every ``cp/contact/*``
    block of the geometry, none other), states C_0 … C_m (contact blocks) and projections
    F_0 … F_{m−1}:

    * F_i has a projection record with ``step`` i, its start is F_{i−1} (i > 0) or a region
      block whose record's initial contacts are C_0, and its target is the one block of
      C_{i+1} − C_i (C_i ⊂ C_{i+1});
    * the undesired contacts of step i are ``contacts − C_{i+1}``: each has exactly one
      ``lp-feasibility`` item with derivation ``[F_i, H]`` and verdict ``infeasible``, and no
      such item names another contact or an F block of no step;
    * with ``path-states`` covered, every C_s has a feasible ``lattice/cp/…`` item whose
      derivation is ``[cp/space, a cell with a record, the blocks of C_s]``;
    * C_0 of PNT k is the last state of PNT k − 1: the same blocks at the same critical
      point, the same feature pairs (from the contact records) at another;
    * every projection record belongs to a step.

    (Each item's own proof and derivation are checked by its item; the step claims of each
    projection record by :func:`_missing_step_claims`.)

    Returns
    -------
    (failed, reason) or None
        ``failed`` names the PNT, step and contact: ``plan.pnt0/rim/step0/rim/contact/P1``.
    """
    rec = item.get("plan")
    if rec is None:
        return None
    _plan_shape(rec)
    covers = rec["covers"]
    if not all(isinstance(c, str) for c in covers) or set(covers) - set(COVERS) or not {
            "exclusions", "step-claims"} <= set(covers) or len(set(covers)) != len(covers):
        return ("plan.covers", f"covers {covers}: must hold exclusions and step-claims, and "
                "may hold path-states")
    projs = item.get("projections") or {}
    regions = item.get("regions") or {}
    cells = item.get("cells") or {}
    crecs = item.get("contacts") or {}
    excl: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    lattice: list[tuple[str, list[str]]] = []
    for it in items:
        if not isinstance(it, Mapping) or it.get("kind") != KIND_LP:
            continue
        der = it.get("derivation")
        bl = der.get("blocks") if isinstance(der, Mapping) else None
        if not isinstance(bl, list) or not all(isinstance(b, str) for b in bl):
            continue
        if len(bl) == 2 and bl[0] in projs:
            excl.setdefault((bl[0], bl[1]), []).append(it)
        elif str(it.get("id")).startswith("lattice/") and it.get("verdict") == "feasible" \
                and len(bl) >= 2 and bl[1] in cells:
            lattice.append((bl[0], bl[2:]))
    stepped: set[str] = set()
    pnts = rec["pnts"]
    undesired = undesired_contacts(rec)
    for k, e in enumerate(pnts):
        cp, cts, states = e["critical_point"], e["contacts"], e["states"]
        pre, tag = f"{cp}/contact/", f"plan.pnt{k}"
        if len(set(cts)) != len(cts):
            return (f"{tag}.contacts", f"PNT {k}: a contact block is listed twice")
        for c in cts:
            if not c.startswith(pre) or c not in blocks:
                return (f"{tag}.contacts", f"PNT {k}: {c!r} is not a contact block "
                        f"{pre}* of the geometry")
        left = sorted(b for b in blocks if b.startswith(pre) and b not in cts)
        if left:
            return (f"{tag}.contacts", f"PNT {k}: contact block {left[0]} of {cp} is not in "
                    "its contact list, so its undesired-contact exclusion would go unchecked")
        for s, st in enumerate(states):
            bad = [b for b in st if b not in cts]
            if bad or len(set(st)) != len(st):
                return (f"{tag}.states[{s}]", f"PNT {k}: state {s} {st} is not a set of its "
                        "contact blocks")
        for i, F in enumerate(e["projections"]):
            where = f"{tag}/{cp}/step{i}"
            pr = projs.get(F)
            if F in stepped or not isinstance(pr, Mapping) or pr.get("step") != i:
                return (where, f"PNT {k} step {i}: {F!r} is not the projection record of "
                        f"step {i} (or belongs to another step)")
            stepped.add(F)
            start = pr.get("start")
            if i > 0 and start != e["projections"][i - 1]:
                return (where, f"PNT {k} step {i}: F_{i} starts from {start!r}, not from "
                        f"F_{i - 1} {e['projections'][i - 1]!r}")
            if i == 0:
                reg = regions.get(start) if isinstance(start, str) else None
                if start in projs or (isinstance(reg, Mapping) and sorted(
                        map(str, reg.get("contacts") or [])) != sorted(states[0])):
                    return (where, f"PNT {k} step 0: the start region {start!r} is not one "
                            f"in the first state {states[0]}")
            now, nxt = set(states[i]), set(states[i + 1])
            if not now <= nxt or nxt - now != {pr.get("target")}:
                return (f"{tag}.states[{i + 1}]", f"PNT {k} step {i}: state {states[i + 1]} "
                        f"is not state {states[i]} plus the step's target contact "
                        f"{pr.get('target')}")
            und = undesired[(k, i)]
            for h in und:
                got = excl.get((F, h), [])
                if len(got) != 1:
                    return (f"{where}/{h}", f"PNT {k} step {i}: undesired contact {h} has "
                            f"{len(got)} exclusion items (lp-feasibility over [{F}, {h}]), "
                            "needs exactly 1")
                if got[0].get("verdict") != "infeasible":
                    return (f"{where}/{h}", f"PNT {k} step {i}: undesired contact {h} is not "
                            f"excluded (item {got[0].get('id')} is {got[0].get('verdict')})")
            for (F2, h), its in excl.items():
                if F2 == F and h not in und:
                    return (f"{where}/{h}", f"PNT {k} step {i}: item {its[0].get('id')} "
                            f"excludes {h}, which is not an undesired contact of the step")
        if "path-states" in covers:
            for s, st in enumerate(states):
                if not any(sp == f"{cp}/space" and len(bl) == len(st) and set(bl) == set(st)
                           for sp, bl in lattice):
                    return (f"{tag}.states[{s}]", f"PNT {k}: state {s} {st} has no lattice "
                            f"validity item (lattice/{cp}/…: feasible over [{cp}/space, a "
                            "cell, its contact blocks])")
        if k > 0:
            pk = pnts[k - 1]
            last, first = pk["states"][-1], states[0]
            same = (sorted(last) == sorted(first) if pk["critical_point"] == cp else
                    _pairs(crecs, last) is not None and _pairs(crecs, last) == _pairs(crecs,
                                                                                     first))
            if not same:
                return (f"{tag}.states[0]", f"PNT {k}: its first state {first} is not the last "
                        f"state {last} of PNT {k - 1}")
    for (F, h), its in excl.items():
        if F not in stepped:
            return (f"plan.{F}", f"item {its[0].get('id')} excludes {h} from {F}, a "
                    "projection of no PNT step")
    for F in projs:
        if F not in stepped:
            return (f"plan.{F}", f"projection record {F} belongs to no PNT step")
    return None


def plan_claim(items: Sequence[Any]) -> dict[str, Any] | None:
    """The top-level claim a certificate's ``plan`` record supports (None without one):
    ``{"verified": true, "plan": source, "covers": [...], "pnts": [{"index",
    "critical_point", "steps"}]}``."""
    geo = next((it for it in items if isinstance(it, Mapping)
                and it.get("kind") == KIND_GEOMETRY), None)
    rec = geo.get("plan") if isinstance(geo, Mapping) else None
    if rec is None:
        return None
    _plan_shape(rec)
    return {"verified": True, "plan": rec["source"], "covers": list(rec["covers"]),
            "pnts": [{"index": e["index"], "critical_point": e["critical_point"],
                      "steps": len(e["projections"])} for e in rec["pnts"]]}


def _check_step_item(items: Sequence[Any], item: Mapping[str, Any], where: str
                     ) -> tuple[str, Check]:
    """Checker of ``"step-claim"`` items: the claim is rebuilt from the geometry
    (:func:`fmkernel.certgeom.derive_step_claim`), then its dual vector (``max <= bound``),
    Farkas vector (the polytope is empty, so the maximum is below any bound) or rates
    (``N·k_j > 0``) are checked exactly."""
    from .certgeom import CLAIMS, derive_step_claim, poly_of

    allowed = {"kind", "id", "claim", "projection", "row", "dual", "farkas", "rates", "note"}
    extra = sorted(set(item) - allowed)
    if extra:
        raise CertificateFormatError(f"unknown field {extra[0]!r}", source=where,
                                     field=extra[0])
    claim = item.get("claim")
    if claim not in CLAIMS:
        raise CertificateFormatError(f"claim is {claim!r}", source=where, field="claim",
                                     fix=f"use one of {', '.join(CLAIMS)}")
    proofs = [key for key in ("dual", "farkas", "rates") if key in item]
    want = ["rates"] if claim == "generators-approach" else ["dual", "farkas"]
    if len(proofs) != 1 or proofs[0] not in want:
        raise CertificateFormatError(f"a {claim} item has exactly one of {' or '.join(want)}",
                                     source=where, field=want[0])
    blocks, _ = _geometry(items)
    geo = next((it for it in items if isinstance(it, Mapping)
                and it.get("kind") == KIND_GEOMETRY), {})
    if id(items) not in _POLY_CACHE:
        _POLY_CACHE[id(items)] = {k: poly_of(b) for k, b in blocks.items()}
    row = item.get("row")
    if isinstance(row, bool) or not (row is None or isinstance(row, int)):
        raise CertificateFormatError("must be a row index (an integer)", source=where,
                                     field="row")
    got = derive_step_claim(geo, _POLY_CACHE[id(items)], item.get("projection"), claim, row)
    chk = Check(False, "claim", got) if isinstance(got, str) else _step_proof(item, got,
                                                                                proofs[0], where)
    if chk.ok:
        return claim, chk
    names = ", ".join(f"block {b} " for b in _claim_blocks(geo, item.get("projection")))
    return claim, Check(False, chk.failed, f"{chk.reason} (the claim is rebuilt from {names})")


def _claim_blocks(geo: Mapping[str, Any], projection: Any) -> list[str]:
    """The blocks a step claim of ``projection`` is rebuilt from (for messages): the F block,
    its target and start, and down the chain of starts every earlier target and the start
    region with its initial contacts (the active contacts of the velocity cone)."""
    recs = geo.get("projections") or {}
    regions = geo.get("regions") or {}
    out, name = [str(projection)], projection
    while isinstance(recs, Mapping) and isinstance(name, str) and isinstance(
            recs.get(name), Mapping) and len(out) < 4 * len(recs) + 4:
        rec = recs[name]
        out += [str(rec.get("target")), str(rec.get("start"))]
        name = rec.get("start")
    reg = regions.get(name) if isinstance(regions, Mapping) and isinstance(name, str) else None
    if isinstance(reg, Mapping) and isinstance(reg.get("contacts"), list):
        out += [str(x) for x in reg["contacts"]]
    return list(dict.fromkeys(out))


def _step_proof(item: Mapping[str, Any], got: Any, key: str, where: str) -> Check:
    """The exact check of a rebuilt step claim's rates, dual or Farkas vector."""
    from .certgeom import poly_problem

    if isinstance(got, list):
        rates = _exact_list(item["rates"], len(got), where, "rates")
        for j, (g, w) in enumerate(zip(rates, got, strict=True)):
            if g != w:
                return Check(False, f"rates[{j}]", f"recorded {g}, −N·k_{j} of the recorded "
                             f"cone is {w}")
            if not w > 0:
                return Check(False, f"rates[{j}]", f"−N·k_{j} = {w}: generator {j} does not "
                             "approach the new C-surface")
        return Check(True)
    p = poly_problem(got.polytope)
    fk = item[key]
    if not isinstance(fk, Mapping) or set(fk) != {"eq", "ub", "lower", "upper"}:
        raise CertificateFormatError('must be {"eq", "ub", "lower", "upper"}', source=where,
                                     field=key)
    sizes = {"eq": p.m_eq, "ub": p.m_ub, "lower": p.n, "upper": p.n}
    parts = {k: np.array(_exact_list(fk[k], sizes[k], where, f"{key}.{k}"), dtype=object)
             for k in sizes}
    vec = Farkas(parts["eq"], parts["ub"], parts["lower"], parts["upper"], exact=True)
    if key == "farkas":
        return check_farkas(p, vec)
    return check_bound(p, got.objective, got.bound, vec)


def _exact_list(values: Any, n: int, where: str, field: str) -> list[Fraction]:
    if not isinstance(values, list):
        raise CertificateFormatError("must be a list of exact numbers", source=where,
                                     field=field)
    if len(values) != n:
        raise CertificateFormatError(f"has {len(values)} entries, needs {n}", source=where,
                                     field=field)
    out = []
    for t, v in enumerate(values):
        if isinstance(v, float):
            raise CertificateFormatError("binary floats are not exact", source=where,
                                         field=f"{field}[{t}]", fix='write "p/q" strings')
        try:
            out.append(parse_exact(v))
        except InputError as exc:
            raise CertificateFormatError(exc.message, source=where, field=f"{field}[{t}]",
                                         fix=exc.fix) from None
    return out


def _check_lp_item(item: Mapping[str, Any], where: str) -> tuple[str, Check]:
    """Checker of ``"lp-feasibility"`` items (exact witness or Farkas vector)."""
    allowed = {"kind", "id", "problem", "verdict", "witness", "farkas", "note", "derivation"}
    extra = sorted(set(item) - allowed)
    if extra:
        raise CertificateFormatError(f"unknown field {extra[0]!r}", source=where,
                                     field=extra[0])
    if "problem" not in item:
        raise CertificateFormatError("missing", source=where, field="problem")
    p = problem_from_json(item["problem"], mode=Mode.EXACT, source=where,
                          error=CertificateFormatError)
    verdict = item.get("verdict")
    if verdict == "feasible":
        if "witness" not in item or "farkas" in item:
            raise CertificateFormatError("a feasible item has a witness and no farkas",
                                         source=where, field="witness")
        x = _exact_list(item["witness"], p.n, where, "witness")
        return verdict, check_witness(p, x)
    if verdict == "infeasible":
        if "farkas" not in item or "witness" in item:
            raise CertificateFormatError("an infeasible item has a farkas vector and no "
                                         "witness", source=where, field="farkas")
        fk = item["farkas"]
        if not isinstance(fk, Mapping) or set(fk) != {"eq", "ub", "lower", "upper"}:
            raise CertificateFormatError('must be {"eq", "ub", "lower", "upper"}',
                                         source=where, field="farkas")
        sizes = {"eq": p.m_eq, "ub": p.m_ub, "lower": p.n, "upper": p.n}
        parts = {k: np.array(_exact_list(fk[k], sizes[k], where, f"farkas.{k}"), dtype=object)
                 for k in sizes}
        return verdict, check_farkas(p, Farkas(parts["eq"], parts["ub"], parts["lower"],
                                               parts["upper"], exact=True))
    raise CertificateFormatError(f"verdict is {verdict!r}", source=where, field="verdict",
                                 fix='use "feasible" or "infeasible"')


register_item_kind(KIND_LP, _check_lp_item)
_KINDS[KIND_GEOMETRY] = lambda item, where: ("blocks", Check(True))  # checked in the loop
_KINDS[KIND_STEP] = lambda item, where: ("claim", Check(True))       # checked in the loop
