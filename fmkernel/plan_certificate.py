"""The certificate of a certified pipeline report (paper §4–7, issue 7): the items
:func:`certificate_items` writes and the ``"wrench-halfspaces"`` item kind.

:func:`certificate_items` turns a certified :class:`fmkernel.pipeline.PipelineReport` into
``fmkernel-certificate`` items: the validity witness of every traversed state (from the
certified lattice), every forward-projection emptiness proof (Farkas vectors of the certified
projection), the other decisions of each step — landing within the extent, R_i before the
new contact, every generator approaching it (item kind ``"step-claim"``, exact duals:
:func:`step_claim_items`) — and the wrench halfspaces of every sliding state (item kind
``"wrench-halfspaces"``, registered when this module is imported: its checker ties each
recorded normal and contact point to the recorded C-surface row ``[N; r × N]`` and re-derives
η and m_i of eq. (5)–(16) from the recorded points, normals, velocities and μ with rationals).
Each LP item carries a ``derivation`` from the ``"geometry"`` item's blocks, and each block
the record the checker re-derives it from (:mod:`fmkernel.certgeom`): a contact's features and
model-error tables, a LEGAL cell's row origins, R_0's box and initial contacts, F_i's start,
target and velocity cone.  A record is written only after the checker's own derivation has
reproduced the block from it; otherwise the block goes without one and the checker reports it
as taken as recorded.  When the plan verifies, the geometry item also carries the ``plan``
record (:func:`plan_record`: all contact blocks, the states, the F_i of each step), from which
the checker requires the exclusions to be complete and :func:`fmkernel.certificate.
build_certificate` writes the top-level claim.  :func:`verification_certificate_items` is the
verification part alone (``fmkernel verify --certify --certificate``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

from .certgeom import check_derivation
from .certificate import (
    KIND_GEOMETRY,
    KIND_STEP,
    CertificateFormatError,
    problem_from_json,
    problem_to_json,
    register_item_kind,
)
from .errors import FmkernelError, InputError
from .exactcheck import Check, check_bound, check_farkas
from .lattice import Lattice
from .numbers import Mode, fraction_to_str, parse_exact
from .polytope import HPolytope
from .uncertainty import pose_indices
from .verify import StateWrench, VerifyReport

if TYPE_CHECKING:
    from .pipeline import PipelineReport

__all__ = ["KIND_WRENCH", "bound_proof", "certificate_items", "derive_wrench_halfspaces",
           "plan_record", "step_claim_items", "verification_certificate_items", "wrench_item"]

KIND_WRENCH = "wrench-halfspaces"


def _set(st: Sequence[str]) -> str:
    return "{" + ", ".join(st) + "}"


# ---------------------------------------------------------------------------------------------
# the wrench-halfspaces certificate item
# ---------------------------------------------------------------------------------------------
def _cross(a: Sequence[Fraction], b: Sequence[Fraction]) -> list[Fraction]:
    if len(a) == 2:   # planar (x, z): M = x F_z − z F_x
        return [a[0] * b[1] - a[1] * b[0]]
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def _residual(x: Sequence[Fraction], others: Sequence[Sequence[Fraction]]) -> list[Fraction]:
    """x minus its orthogonal projection on span(others), by exact Gram–Schmidt."""
    basis: list[list[Fraction]] = []
    for o in others:
        r = list(o)
        for b in basis:
            c = _dot(r, b) / _dot(b, b)
            r = [ri - c * bi for ri, bi in zip(r, b, strict=True)]
        if any(r):
            basis.append(r)
    out = list(x)
    for b in basis:
        c = _dot(out, b) / _dot(b, b)
        out = [oi - c * bi for oi, bi in zip(out, b, strict=True)]
    return out


def derive_wrench_halfspaces(r: Sequence[Sequence[Fraction]], n: Sequence[Sequence[Fraction]],
                             v: Sequence[Sequence[Fraction]], mu: Fraction
                             ) -> tuple[list[Fraction], list[list[Fraction]],
                                        list[list[Fraction]], list[Fraction]]:
    """η and m_i of paper §7 in rationals, from the contact data as given (not normalized).

    Parameters
    ----------
    r, n, v : sequence of k vectors, each of length p (2 planar ``(x, z)``, 3 in 6-dof form)
        Contact points (relative to the moment origin), unit normals, unit velocities.
    mu : Fraction

    Returns
    -------
    eta : list of Fraction, length d
        Residual of ``s = [V; W]`` against ``u_1 … u_k`` (eq. (7), (10), (13)).
    m : list of k lists, length d
        Residual of ``u_i`` against the other ``u_j`` and s (eq. (15), (16)).
    U : list of k lists
        ``u_i = [A_i; B_i]``, ``A_i = −n_i + μ v_i``, ``B_i = r_i × A_i`` (eq. (5)).
    s : list of Fraction
        ``[Σ v_i; Σ r_i × v_i]``.
    """
    U = []
    for ri, ni, vi in zip(r, n, v, strict=True):
        A = [-a + mu * b for a, b in zip(ni, vi, strict=True)]
        U.append(A + _cross(ri, A))
    p = len(v[0])
    V = [sum((vi[j] for vi in v), Fraction(0)) for j in range(p)]
    Ws = [_cross(ri, vi) for ri, vi in zip(r, v, strict=True)]
    W = [sum((w[j] for w in Ws), Fraction(0)) for j in range(len(Ws[0]))]
    s = V + W
    eta = _residual(s, U)
    m = [_residual(U[i], [*U[:i], *U[i + 1:], s]) for i in range(len(U))]
    return eta, m, U, s


def _q(x: Any) -> Fraction:
    """A float as a short rational within 1e-15 relative (the certificate's data)."""
    f = Fraction(x) if not isinstance(x, float) else Fraction(x).limit_denominator(10**15)
    return f


def _point_on_row(N: Sequence[Fraction], M: Sequence[Fraction], near: Sequence[Fraction]
                  ) -> list[Fraction]:
    """The point r with ``r × N = M`` (a C-surface row ``[N; M]``) closest to ``near``:
    ``r = (N × M) / (N·N) + ((near·N) / (N·N)) N`` (planar: ``M (N_z, −N_x) / (N·N) + …``)."""
    nn = _dot(N, N)
    t = _dot(near, N) / nn
    if len(N) == 2:
        base = [M[0] * N[1] / nn, -M[0] * N[0] / nn]
    else:
        base = [c / nn for c in _cross(N, M)]
    return [b + t * x for b, x in zip(base, N, strict=True)]


def wrench_item(w: StateWrench, ident: str, mu: Any,
                rows: Sequence[Sequence[Any]]) -> dict[str, Any]:
    """A ``"wrench-halfspaces"`` item for one sliding state's constraints.

    Parameters
    ----------
    w : StateWrench
        With constraints (float, from :func:`fmkernel.verify.verify_plan`).
    ident : str
    mu : number
        The plan's friction coefficient.
    rows : sequence of k rows, each of length 2p (3 planar, 6 in 6-dof form)
        The pose part ``[N_i; M_i]`` of each contact's C-surface row (exact), with
        ``M_i = r_i × N_i`` for the contact point r_i relative to the reference point.

    The recorded unit normal is ``N_i`` scaled by a rational near ``1/|N_i|`` (so exactly
    parallel to the row), the recorded point the one on the row's line of action nearest the
    float contact point, the velocity the float one made exactly tangent; η and m_i are derived
    from exactly these numbers.

    Raises
    ------
    FmkernelError
        If ``w`` has no constraints, a row is not of the form ``[N; r × N]``, or the derived
        halfspaces are degenerate.
    """
    if w.constraints is None:
        raise FmkernelError(f"{ident}: no wrench constraints ({w.reason})")
    st = w.constraints.state
    p = 2 if st.planar else 3
    muq = mu if isinstance(mu, Fraction) else Fraction(parse_exact(str(mu)))
    rec = []
    for lab, row, rf, vf in zip(w.state, rows, st.r.tolist(), st.v.tolist(), strict=True):
        R = [Fraction(parse_exact(x)) if not isinstance(x, float) else _q(x) for x in row]
        N, M = R[:p], R[p:]
        if _dot(N, N) == 0 or (p == 3 and _dot(N, M) != 0):
            raise FmkernelError(f"{ident}: the C-surface row of {lab} is not [N; r × N]")
        scale = Fraction(1 / float(np.sqrt(float(_dot(N, N))))).limit_denominator(10**15)
        n = [x * scale for x in N]
        r = _point_on_row(N, M, [_q(x) for x in rf])
        if max(abs(float(a) - b) for a, b in zip(r, rf, strict=True)) > 1e-9 * (
                1 + max(abs(b) for b in rf)):
            raise FmkernelError(f"{ident}: the contact point of {lab} is not on its C-surface "
                                "row's line of action")
        vi = [_q(x) for x in vf]
        c = _dot(n, vi) / _dot(n, n)
        rec.append((lab, R, r, n, [a - c * b for a, b in zip(vi, n, strict=True)]))
    eta, m, U, s = derive_wrench_halfspaces([x[2] for x in rec], [x[3] for x in rec],
                                            [x[4] for x in rec], muq)
    if _dot(eta, s) <= 0 or any(_dot(mi, ui) <= 0 for mi, ui in zip(m, U, strict=True)):
        raise FmkernelError(f"{ident}: degenerate wrench halfspaces in rationals")
    strs = lambda xs: [fraction_to_str(x) for x in xs]  # noqa: E731
    return {"kind": KIND_WRENCH, "id": ident, "state": list(w.state), "planar": st.planar,
            "mu": fraction_to_str(muq),
            "contacts": [{"row": strs(R), "r": strs(r), "normal": strs(n), "velocity": strs(v)}
                         for _, R, r, n, v in rec],
            "jamming": {"normal": strs(eta), "offset": "0", "sense": ">="},
            "maintenance": [{"normal": strs(mi), "offset": "0", "sense": ">"} for mi in m]}


def _fracs(x: Any, length: int, where: str, field: str) -> list[Fraction]:
    if not isinstance(x, list) or len(x) != length:
        raise CertificateFormatError(f"must be a list of {length} exact numbers", source=where,
                                     field=field)
    out = []
    for t, val in enumerate(x):
        if isinstance(val, float | bool) or isinstance(val, list | dict):
            raise CertificateFormatError("must be an exact number", source=where,
                                         field=f"{field}[{t}]", fix='write "p/q" strings')
        try:
            out.append(parse_exact(val))
        except InputError as exc:
            raise CertificateFormatError(exc.message, source=where, field=f"{field}[{t}]"
                                         ) from None
    return out


def _check_wrench_item(item: Mapping[str, Any], where: str) -> tuple[str, Check]:
    """Checker of ``"wrench-halfspaces"``: re-derive η, m_i (§7) from the recorded contacts."""
    allowed = {"kind", "id", "state", "planar", "mu", "contacts", "jamming", "maintenance",
               "blocks"}
    extra = sorted(set(item) - allowed)
    if extra:
        raise CertificateFormatError(f"unknown field {extra[0]!r}", source=where,
                                     field=extra[0])
    planar = item.get("planar")
    if not isinstance(planar, bool):
        raise CertificateFormatError("must be true or false", source=where, field="planar")
    p, d = (2, 3) if planar else (3, 6)
    mu = _fracs([item.get("mu")], 1, where, "mu")[0]
    cts = item.get("contacts")
    if not isinstance(cts, list) or not cts or len(cts) + 1 > d:
        raise CertificateFormatError(f"must be a list of 1 to {d - 1} contacts", source=where,
                                     field="contacts")
    r, n, v, rows = [], [], [], []
    for i, c in enumerate(cts):
        if not isinstance(c, Mapping) or set(c) != {"row", "r", "normal", "velocity"}:
            raise CertificateFormatError('a contact is {"row", "r", "normal", "velocity"}',
                                         source=where, field=f"contacts[{i}]")
        rows.append(_fracs(c["row"], d, where, f"contacts[{i}].row"))
        r.append(_fracs(c["r"], p, where, f"contacts[{i}].r"))
        n.append(_fracs(c["normal"], p, where, f"contacts[{i}].normal"))
        v.append(_fracs(c["velocity"], p, where, f"contacts[{i}].velocity"))
    jam, mnt = item.get("jamming"), item.get("maintenance")
    if not isinstance(jam, Mapping) or not isinstance(mnt, list) or len(mnt) != len(cts) \
            or not all(isinstance(h, Mapping) for h in mnt):
        raise CertificateFormatError("jamming is a halfspace, maintenance one per contact",
                                     source=where, field="maintenance")
    claimed = [("jamming", jam, ">=")] + [(f"maintenance[{i}]", h, ">")
                                          for i, h in enumerate(mnt)]
    normals = []
    for name, h, sense in claimed:
        if h.get("sense") != sense or h.get("offset") not in ("0", 0):
            return "halfspaces", Check(False, f"{name}.sense", f"{name} must be normal·w "
                                       f"{sense} 0")
        normals.append(_fracs(h.get("normal"), d, where, f"{name}.normal"))
    if mu < 0:
        return "halfspaces", Check(False, "mu", f"μ = {mu} is negative")
    for i in range(len(cts)):
        N, M = rows[i][:p], rows[i][p:]
        if _cross(n[i], N) != [0] * (d - p) or _dot(n[i], N) <= 0:
            return "halfspaces", Check(False, f"contacts[{i}].normal",
                                       "not along the C-surface row's normal N")
        if _cross(r[i], N) != M:
            return "halfspaces", Check(False, f"contacts[{i}].r",
                                       f"r × N = {_cross(r[i], N)}, the row has {M}")
        if _dot(n[i], v[i]) != 0:
            return "halfspaces", Check(False, f"contacts[{i}].velocity",
                                       f"not tangent: n·v = {_dot(n[i], v[i])}")
    eta, m, U, s = derive_wrench_halfspaces(r, n, v, mu)
    for (name, _, _), got, want in zip(claimed, normals, [eta, *m], strict=True):
        for t, (g, w) in enumerate(zip(got, want, strict=True)):
            if g != w:
                return "halfspaces", Check(False, f"{name}.normal[{t}]",
                                           f"recorded {g}, re-derived {w}")
    if _dot(eta, s) <= 0:
        return "halfspaces", Check(False, "jamming.normal", "η·[V;W] <= 0: [V;W] lies in S")
    for i, (mi, ui) in enumerate(zip(m, U, strict=True)):
        if _dot(mi, ui) <= 0:
            return "halfspaces", Check(False, f"maintenance[{i}].normal",
                                       "m_i·u_i <= 0: u_i in the span of the others")
    return "halfspaces", Check(True)


register_item_kind(KIND_WRENCH, _check_wrench_item)


# ---------------------------------------------------------------------------------------------
def certificate_items(report: PipelineReport) -> list[dict[str, Any]]:
    """Every decision the verdict of a certified report rests on, as certificate items.

    * ``lattice/{cp}/{C} in L: valid`` (and ``exact`` when proved): the exact witness of each
      traversed state C (from :func:`fmkernel.lattice.lattice_certificate`);
    * ``pnt{k}/{cp}/step{i}/{H}``: the Farkas vector (or witness) of each undesired contact's
      forward-projection test (:func:`fmkernel.verify.certificate_items`);
    * ``pnt{k}/{cp}/step{i}/generators approach {H}``, ``…/starts before {H}``, ``…/lands
      within {H} ub[r]``: the other decisions of ``StepReport.ok`` (kind ``"step-claim"``,
      :func:`step_claim_items`);
    * ``wrench/pnt{k}/{cp}/{C}``: the §7 halfspaces of each sliding state.

    Raises
    ------
    InputError
        If the report is not certified.
    """
    from .lattice import lattice_certificate
    from .verify import certificate_items as verify_items

    if not report.certify:
        raise InputError("certificate items need certified mode", fix="run with --certify")
    items: list[dict[str, Any]] = []
    geo = _Geometry(report.plan)
    done: set[str] = set()
    for c in report.critical_points:
        if c.critical_point in done:
            continue
        done.add(c.critical_point)
        keys = {n.key for other in report.critical_points
                if other.critical_point == c.critical_point for n in other.path.nodes
                if n is not None}
        prefixes = [f"{{{','.join(n.contacts)}}} in " for n in c.lattice.states if n.key in keys]
        for it in lattice_certificate(c.lattice, keys)["items"]:
            if any(it["id"].startswith(pf) for pf in prefixes):
                it = {**it, "id": f"lattice/{c.critical_point}/{it['id']}"}
                items.append(_with_derivation(it, geo, _lattice_derivation(
                    it, c.lattice, c.critical_point, geo, c.verify.contacts,
                    len(pose_indices(c.verify.R0.space)) == 3)))
    for it in verify_items(report.verify):
        items.append(_with_derivation(it, geo, _projection_derivation(it, report, geo)))
    for k, vcp in enumerate(report.verify.critical_points):
        for step in range(len(vcp.sound or ())):
            items += step_claim_items(geo, report, k, step)
    if _verified(report.verify):
        geo.plan = plan_record(geo, report.verify, ("exclusions", "step-claims", "path-states"))
    mu = report.plan.uncertainty.mu if report.plan.uncertainty is not None else None
    for c in report.critical_points:
        space = c.verify.R0.space
        pidx = pose_indices(space)
        for w in c.strategy.wrench:
            if w.constraints is not None:
                rows = [np.asarray(c.verify.contacts[lab].row, dtype=object)[pidx].tolist()
                        for lab in w.state]
                it = wrench_item(w, f"wrench/pnt{c.pnt_index}/{c.critical_point}/"
                                 f"{_set(w.state)}", mu, rows)
                names = [_row_block(geo, f"{c.critical_point}/contact/{lab}", it["contacts"][t]
                                    ["row"]) for t, lab in enumerate(w.state)]
                if all(n is not None for n in names):
                    it["blocks"] = names
                items.append(it)
    if geo.blocks:
        items.insert(0, geo.item())
    return items


def _verified(vr: VerifyReport) -> bool:
    """The plan verifies by the sound method at every PNT (so every step has its claims)."""
    return vr.ok and all(cp.sound is not None for cp in vr.critical_points)


def plan_record(geo: _Geometry, vr: VerifyReport, covers: Sequence[str]) -> dict[str, Any]:
    """The ``plan`` record of the geometry item: per PNT k its critical point, the blocks of
    *all* its primitive contacts (each added with its feature record), its contact states
    C_0 … C_m as contact blocks and the F_i block of each step, from which the checker derives
    the undesired contacts of step i (every contact block not in C_{i+1}) and requires one
    exclusion item for each (``docs/certificates.md``, "The plan claim").

    Parameters
    ----------
    geo : _Geometry
    vr : VerifyReport
        Verified by the sound method (:func:`_verified`).
    covers : sequence of str
        What the certificate proves besides the step claims and exclusions
        (``"path-states"``: every state has a lattice validity item).
    """
    pnts = []
    for k, cp in enumerate(vr.critical_points):
        planar = len(pose_indices(cp.R0.space)) == 3
        name = {lab: geo.add_contact(f"{cp.critical_point}/contact/{lab}", pc.polytope(), pc,
                                     planar, cp.critical_point)
                for lab, pc in cp.contacts.items()}
        geo.use(list(name.values()))
        pnts.append({"index": k, "critical_point": cp.critical_point,
                     "contacts": list(name.values()),
                     "states": [[name[lab] for lab in st] for st in cp.pnt.states],
                     "projections": [_projection_block(geo, vr, k, i)
                                     for i in range(len(cp.sound or ()))],
                     "carried_from": cp.carried_from})
    return {"source": str(vr.plan.source), "covers": list(covers), "pnts": pnts}


def verification_certificate_items(report: VerifyReport) -> list[dict[str, Any]]:
    """The certificate of ``fmkernel verify --certify --certificate``: the verification part of
    :func:`certificate_items` (no lattice, no wrench halfspaces).

    Every undesired contact's ``lp-feasibility`` item with its derivation from the geometry;
    when the plan verifies, also every step claim (:func:`step_claim_items`) and the ``plan``
    record (:func:`plan_record`, covering ``exclusions`` and ``step-claims``; the lattice
    validity of the path's states is not covered).  A plan that fails gets its bare LP items
    only (each verdict's witness or Farkas vector for its recorded problem: no geometry, no
    step claims, no plan claim).

    Raises
    ------
    InputError
        If the report is not certified.
    FmkernelError
        If a step claim of a verified plan has no exact proof.
    """
    from .verify import certificate_items as verify_items

    if not report.certify:
        raise InputError("certificate items need certified mode", fix="run with --certify")
    if not _verified(report):
        return verify_items(report)
    geo = _Geometry(report.plan)
    items = [_with_derivation(it, geo, _projection_derivation(it, report, geo))
             for it in verify_items(report)]
    for k, vcp in enumerate(report.critical_points):
        for step in range(len(vcp.sound or ())):
            items += step_claim_items(geo, report, k, step)
    geo.plan = plan_record(geo, report, ("exclusions", "step-claims"))
    items.insert(0, geo.item())
    return items


# ---------------------------------------------------------------------------------------------
# the step claims: landing within the extent, R_i before the contact, the generators approach
# ---------------------------------------------------------------------------------------------
def _to_float(rows: Any, n: int) -> np.ndarray:
    return np.array([[float(x) for x in r] for r in rows], dtype=float).reshape(-1, n)


def _absorb(P: Any, c: Sequence[Fraction], y_eq: Sequence[Fraction], y_ub: Sequence[Fraction]
            ) -> tuple[list[Fraction], ...] | None:
    """Complete rounded row multipliers to a dual vector whose column identity holds exactly:
    the residual ``r = c − y_eq·A_eq − y_ub·A_ub`` goes to the bound multipliers
    (``y_upper_j = max(r_j, 0)``, ``y_lower_j = max(−r_j, 0)``); None if it needs an absent
    bound."""
    e = P.exact_view
    n = len(e.variables)
    r = list(c)
    for A, y in ((e.A_eq, y_eq), (e.A_ub, y_ub)):
        for i, yi in enumerate(y):
            if yi:
                for j in range(n):
                    r[j] -= yi * Fraction(A[i][j])
    lo = [max(-x, Fraction(0)) for x in r]
    hi = [max(x, Fraction(0)) for x in r]
    if any((lo[j] and e.lower[j] is None) or (hi[j] and e.upper[j] is None) for j in range(n)):
        return None
    return list(y_eq), list(y_ub), lo, hi


def _exact_dual(P: Any, c: Sequence[Fraction]) -> tuple[list[Fraction], ...] | None:
    """The optimal dual vector by the exact solver (``cdd-gmp``): minimize
    ``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi`` subject to the column identity."""
    from .lp import LPProblem, LPStatus, solve

    e = P.exact_view
    n, me, mu = len(e.variables), len(e.b_eq), len(e.b_ub)
    lo_j = [j for j in range(n) if e.lower[j] is not None]
    hi_j = [j for j in range(n) if e.upper[j] is not None]
    names = ([f"eq{i}" for i in range(me)] + [f"ub{i}" for i in range(mu)]
             + [f"lo{j}" for j in lo_j] + [f"hi{j}" for j in hi_j])
    A = [[Fraction(e.A_eq[i][j]) for i in range(me)] + [Fraction(e.A_ub[i][j]) for i in range(mu)]
         + [Fraction(-1 if j == k else 0) for k in lo_j] + [Fraction(1 if j == k else 0)
                                                           for k in hi_j] for j in range(n)]
    cost = ([Fraction(x) for x in e.b_eq] + [Fraction(x) for x in e.b_ub]
            + [-Fraction(e.lower[j]) for j in lo_j] + [Fraction(e.upper[j]) for j in hi_j])
    dual = LPProblem.build(names, A_eq=A, b_eq=list(c), c=cost, mode=Mode.EXACT,
                           bounds=[None] * me + [[0, None]] * (len(names) - me))
    res = solve(dual, backend="cdd-gmp")
    if res.status is not LPStatus.OPTIMAL or res.witness is None:
        return None
    w = [Fraction(x) for x in res.witness]
    lo, hi = [Fraction(0)] * n, [Fraction(0)] * n
    for t, j in enumerate(lo_j):
        lo[j] = w[me + mu + t]
    for t, j in enumerate(hi_j):
        hi[j] = w[me + mu + len(lo_j) + t]
    return w[:me], w[me:me + mu], lo, hi


def bound_proof(claim: Any, ident: str) -> dict[str, Any]:
    """The exact proof of ``max c·x over P <= bound`` (a :class:`fmkernel.certgeom.BoundClaim`):
    ``{"dual": {...}}``, or ``{"farkas": {...}}`` when P is empty.

    The dual is HiGHS' optimal row duals (``scipy.optimize.linprog``) rounded to the grid
    ``2^-K`` (``max |y| 2^K < 2^48``), then snapped to denominators up to 10⁶, each completed by
    :func:`_absorb`; if neither holds exactly, the dual LP solved by ``cdd-gmp``.  Every
    candidate is checked by :func:`fmkernel.exactcheck.check_bound` before it is returned.

    Raises
    ------
    FmkernelError
        If no exact proof is found (the claim is then not certified).
    """
    from scipy.optimize import linprog

    from .certgeom import poly_problem
    from .lp import Farkas, LPStatus, solve

    P = poly_problem(claim.polytope)
    e = P.exact_view
    n = len(e.variables)
    c = list(claim.objective)
    vec = lambda parts: {k: _strs(v) for k, v in zip(("eq", "ub", "lower", "upper"),  # noqa: E731
                                                      parts, strict=True)}
    res = linprog(-np.array([float(x) for x in c]),
                  A_ub=_to_float(e.A_ub, n) if len(e.b_ub) else None,
                  b_ub=[float(x) for x in e.b_ub] if len(e.b_ub) else None,
                  A_eq=_to_float(e.A_eq, n) if len(e.b_eq) else None,
                  b_eq=[float(x) for x in e.b_eq] if len(e.b_eq) else None,
                  bounds=[(None if lo is None else float(lo), None if hi is None else float(hi))
                          for lo, hi in zip(e.lower, e.upper, strict=True)], method="highs")
    if res.status == 2:
        r = solve(P, certify=True)
        if r.status is LPStatus.INFEASIBLE and r.farkas is not None and check_farkas(
                P, r.farkas).ok:
            return {"farkas": vec([r.farkas.eq, r.farkas.ub, r.farkas.lower, r.farkas.upper]),
                    "note": f"the polytope is empty ({r.message})"}
    cands: list[tuple[str, Any]] = []
    if res.status == 0:
        ye = [-x for x in (res.eqlin.marginals if len(e.b_eq) else [])]
        yu = [max(-x, 0.0) for x in (res.ineqlin.marginals if len(e.b_ub) else [])]
        top = max([abs(x) for x in [*ye, *yu]] + [1e-300])
        K = max(0, 48 - int(np.ceil(np.log2(top))) - 1)
        grid = lambda x: Fraction(round(x * 2 ** K), 2 ** K)  # noqa: E731
        snap = lambda x: Fraction(x / top).limit_denominator(10**6) * Fraction(top)  # noqa: E731
        for note, f in (("dual from HiGHS, rounded", grid), ("dual from HiGHS, snapped", snap)):
            cands.append((note, lambda f=f: _absorb(P, c, [f(x) for x in ye],
                                                    [max(f(x), Fraction(0)) for x in yu])))
    cands.append(("dual by cdd-gmp", lambda: _exact_dual(P, c)))
    for note, make in cands:
        parts = make()
        if parts is None:
            continue
        y_eq, y_ub, y_lo, y_hi = (np.array(p, dtype=object) for p in parts)
        if check_bound(P, c, claim.bound, Farkas(y_eq, y_ub, y_lo, y_hi, exact=True)).ok:
            return {"dual": vec(parts), "note": note}
    raise FmkernelError(f"{ident}: no exact dual proves max <= {claim.bound}, so the step is not "
                        "certified")


def step_claim_items(geo: _Geometry, report: PipelineReport | VerifyReport, k: int, step: int
                     ) -> list[dict[str, Any]]:
    """The ``"step-claim"`` items of step ``step`` of pnt k (``StepReport.ok`` besides the
    excluded contacts, :mod:`fmkernel.sound_proj`): every generator of K_i approaches the new
    C-surface, R_i lies before it, and every landing point lies within each extent row of the
    target block — each rebuilt by :func:`fmkernel.certgeom.derive_step_claim` from the
    projection record, and proved exactly (:func:`bound_proof`).

    Raises
    ------
    FmkernelError
        If F_i has no projection record (nothing to rebuild the claims from) or a claim is
        not proved.
    """
    from .certgeom import BoundClaim, derive_step_claim

    cp = _verify_of(report).critical_points[k]
    name = _projection_block(geo, report, k, step)
    base = f"pnt{k}/{cp.critical_point}/step{step}"
    rec = geo.records["projections"].get(name)
    if rec is None:
        raise FmkernelError(f"{base}: F_{step} does not re-derive from a projection record, so "
                            "its landing, start and approach claims cannot be certified")
    geo.use([name])
    geometry = {"projections": geo.records["projections"], "regions": geo.records["regions"]}
    polys = {b: geo.poly(b) for b in geo.blocks}
    target = rec["target"]
    head = {"kind": KIND_STEP, "projection": name}
    rates = derive_step_claim(geometry, polys, name, "generators-approach")
    if not isinstance(rates, list) or not all(r > 0 for r in rates):
        raise FmkernelError(f"{base}: the cone generators do not all approach {target} "
                            f"({rates})")
    out = [{**head, "id": f"{base}/generators approach {target}",
            "claim": "generators-approach", "rates": _strs(rates)}]
    claims: list[tuple[str, str, int | None]] = [
        (f"{base}/starts before {target}", "starts-before-contact", None)]
    claims += [(f"{base}/lands within {target} ub[{r}]", "lands-within-extent", r)
               for r in range(len(polys[target].A_ub))]
    for ident, claim, row in claims:
        got = derive_step_claim(geometry, polys, name, claim, row)
        if not isinstance(got, BoundClaim):
            raise FmkernelError(f"{ident}: {got}")
        item: dict[str, Any] = {**head, "id": ident, "claim": claim}
        if row is not None:
            item["row"] = row
        out.append({**item, **bound_proof(got, ident)})
    return out


# ---------------------------------------------------------------------------------------------
# derivations: how each LP item's rows are built from the geometry blocks (fmkernel.certgeom)
# ---------------------------------------------------------------------------------------------
class _Geometry:
    """Named geometry blocks in JSON problem form; a name is reused only for equal content.
    ``records`` holds, per section of :data:`fmkernel.certgeom.SECTIONS`, the record each block
    is re-derived from (a record is kept only if the checker re-derives its block from it)."""

    def __init__(self, plan: Any = None) -> None:
        self.blocks: dict[str, dict[str, Any]] = {}
        self.contacts: dict[str, dict[str, Any]] = {}
        self.records: dict[str, dict[str, dict[str, Any]]] = {
            "contacts": self.contacts, "cells": {}, "regions": {}, "projections": {}}
        self._used: set[str] = set()
        self._plan = plan
        self._tables: dict[str, _Tables] = {}
        self._polys: dict[str, Any] = {}
        self.plan: dict[str, Any] | None = None

    def add_contact(self, name: str, poly: HPolytope, pc: Any, planar: bool, cp: str) -> str:
        """A contact block, with the features it is re-derived from (when it is)."""
        name = self.add(name, poly)
        if name not in self.contacts and pc is not None and self._plan is not None:
            if cp not in self._tables:
                self._tables[cp] = _Tables(self._plan, cp)
            rec = _contact_record(pc, planar, self._tables[cp], self.blocks[name])
            if rec is not None:
                self.contacts[name] = rec
        return name

    def add(self, name: str, poly: HPolytope) -> str:
        obj = problem_to_json(poly.to_mode(Mode.EXACT).to_lp())
        k, cand = 1, name
        while cand in self.blocks and self.blocks[cand] != obj:
            k += 1
            cand = f"{name}#{k}"
        self.blocks[cand] = obj
        return cand

    def poly(self, name: str) -> Any:
        from .certgeom import poly_of

        if name not in self._polys:
            self._polys[name] = poly_of(problem_from_json(self.blocks[name], mode=Mode.EXACT))
        return self._polys[name]

    def record(self, section: str, name: str, rec: dict[str, Any] | None) -> None:
        """Keep ``rec`` for block ``name`` if the checker re-derives the block from it."""
        from .certgeom import derive_cell, derive_projection, derive_region, poly_difference

        if rec is None or name in self.records[section]:
            return
        polys = {k: self.poly(k) for k in self.blocks}
        if section == "cells":
            got = derive_cell(rec, polys[name], polys)
        elif section == "regions":
            got = derive_region(rec, polys[name], polys)
        else:
            from .certgeom import _REGIONS

            got = derive_projection(rec, polys, {**self.records["projections"],
                                                 _REGIONS: self.records["regions"]})
        if not isinstance(got, str) and poly_difference(polys[name], got) is None:
            self.records[section][name] = rec

    def use(self, names: Sequence[str]) -> None:
        self._used.update(names)

    def used(self) -> dict[str, dict[str, Any]]:
        """The used blocks and every block a record of a used block builds on."""
        from .certgeom import referenced_blocks

        names = set(self._used)
        while True:
            more = set().union(*[referenced_blocks({sec: {n: r}})
                                 for sec, recs in self.records.items()
                                 for n, r in recs.items() if n in names])
            if more <= names:
                break
            names |= more
        return {k: v for k, v in self.blocks.items() if k in names}

    def item(self) -> dict[str, Any]:
        """The ``"geometry"`` item of the used blocks and their records."""
        used = self.used()
        out: dict[str, Any] = {"kind": KIND_GEOMETRY, "id": "geometry", "blocks": used}
        for sec, recs in self.records.items():
            kept = {k: v for k, v in recs.items() if k in used}
            if kept or sec == "contacts":
                out[sec] = kept
        if self.plan is not None:
            out["plan"] = self.plan
        return out


def _cell_record(geo: _Geometry, name: str, cell: Any, contacts: Mapping[str, Any],
                 prim: Mapping[str, Any], planar: bool, cp: str) -> dict[str, Any] | None:
    """The origin of every row of a LEGAL cell (its labels name the contact; the numbers say
    which row of that contact's block, with which sign), or None."""
    from .certgeom import _pose_names

    blk = geo.blocks[name]
    variables = blk["variables"]
    if blk["A_eq"]:
        return None
    trans, rot = _pose_names(variables)
    labels = cell.polytope.labels_ub or ()
    origins: list[dict[str, Any]] = []
    radius = rot_bound = None
    for i, (a_s, b_s) in enumerate(zip(blk["A_ub"], blk["b_ub"], strict=True)):
        a, b = [parse_exact(x) for x in a_s], parse_exact(b_s)
        lab = labels[i] if i < len(labels) else ""
        nz = [j for j, x in enumerate(a) if x != 0]
        if lab.startswith("neighbourhood:") and len(nz) == 1 and abs(a[nz[0]]) == 1:
            v = variables[nz[0]]
            origins.append({"box": v, "sign": int(a[nz[0]])})
            if v in trans:
                radius = b
            elif v in rot:
                rot_bound = b
            continue
        cid = lab.split(" ", 1)[0]
        if cid not in contacts:
            return None
        bn = geo.add_contact(f"{cp}/contact/{cid}", contacts[cid].polytope, prim.get(cid),
                             planar, cp)
        cb = geo.blocks[bn]
        found = None
        for which, rows, rhs in (("eq", cb["A_eq"], cb["b_eq"]), ("ub", cb["A_ub"], cb["b_ub"])):
            for k, (r, d) in enumerate(zip(rows, rhs, strict=True)):
                coef = dict(zip(cb["variables"], r, strict=True))
                lifted = [parse_exact(coef.get(v, "0")) for v in variables]
                for sg in (-1, 1):
                    if found is None and [sg * x for x in lifted] == a and sg * parse_exact(d) == b:
                        found = {"of": bn, which: k, "sign": sg}
        if found is None:
            return None
        origins.append(found)
    if radius is None or rot_bound is None or rot_bound == 0:
        return None
    return {"radius": fraction_to_str(radius), "arm": fraction_to_str(radius / rot_bound),
            "eq": [], "ub": origins}


def _verify_of(report: PipelineReport | VerifyReport) -> VerifyReport:
    """The verification part of a pipeline report (or the verification report itself)."""
    return report.verify if hasattr(report, "verify") else report


def _projection_block(geo: _Geometry, report: PipelineReport | VerifyReport, k: int,
                      step: int) -> str:
    """The block of F_step of pnt k, with its projection record (and, for step 0, the start
    region R_0's block and record)."""
    cp = _verify_of(report).critical_points[k]
    assert cp.sound is not None
    st = cp.sound[step].step
    planar = len(pose_indices(cp.R0.space)) == 3
    name = geo.add(f"pnt{k}/{cp.critical_point}/step{step}/F", st.F.lifted)
    if step > 0:
        start = _projection_block(geo, report, k, step - 1)
    elif isinstance(cp.R0, HPolytope):
        start = geo.add(f"pnt{k}/{cp.critical_point}/R0", cp.R0)
        n = len(pose_indices(cp.R0.space))
        b = [Fraction(x) for x in cp.R0.to_mode(Mode.EXACT).b_ub]
        if len(b) >= 2 * n:
            names = [geo.add_contact(f"{cp.critical_point}/contact/{lab}",
                                     cp.contacts[lab].polytope(), cp.contacts[lab], planar,
                                     cp.critical_point) for lab in cp.pnt.states[0]]
            geo.record("regions", start, {
                "center": _strs([(b[2 * j] - b[2 * j + 1]) / 2 for j in range(n)]),
                "half_widths": _strs([(b[2 * j] + b[2 * j + 1]) / 2 for j in range(n)]),
                "contacts": names})
    else:
        start = geo.add(f"pnt{k}/{cp.critical_point}/R0", cp.R0.lifted)
    lab = cp.pnt.new_contacts[step]
    target = geo.add_contact(f"{cp.critical_point}/contact/{lab}", cp.contacts[lab].polytope(),
                             cp.contacts[lab], planar, cp.critical_point)
    pidx = pose_indices(cp.R0.space)
    G = np.asarray(st.cone.generators, dtype=object)[:, pidx]
    v = np.asarray(st.cone.v, dtype=object)[pidx]
    spokes = [] if len(G) == 1 and list(G[0]) == list(v) else [
        [(a - b) / 2 for a, b in zip(G[2 * j], G[2 * j + 1], strict=True)]
        for j in range(len(G) // 2)]
    base = {"start": start, "step": step, "target": target}
    geo.record("projections", name, {**base, "cone": {
        "velocity": _strs(v), "half_angle": fraction_to_str(Fraction(cp.error.bound())),
        "tan": fraction_to_str(Fraction(st.cone.tan_bound)), "spokes": [_strs(q) for q in spokes]}})
    geo.record("projections", name, {**base, "generators": [_strs(row) for row in G]})
    return name


def _row_block(geo: _Geometry, base: str, row: Sequence[str]) -> str | None:
    """The used contact block named ``base`` (or ``base#k``) whose C-surface row on the pose
    variables is ``row``."""
    for name in geo.used():
        rec = geo.contacts.get(name)
        if (name == base or name.startswith(base + "#")) and rec is not None:
            b = geo.blocks[name]
            coef = dict(zip(b["variables"], b["A_eq"][0], strict=True))
            if [parse_exact(coef.get(v, "0")) for v in rec["pose"]] == [parse_exact(x)
                                                                        for x in row]:
                return name
    return None


def _with_derivation(item: dict[str, Any], geo: _Geometry, der: dict[str, Any] | None
                     ) -> dict[str, Any]:
    """The item with its derivation, if the blocks rebuild exactly its recorded problem."""
    if der is None:
        return item
    p = problem_from_json(item["problem"], mode=Mode.EXACT)
    blocks = {b: problem_from_json(geo.blocks[b], mode=Mode.EXACT) for b in der["blocks"]}
    if not check_derivation(p, blocks, der).ok:
        return item
    geo.use(der["blocks"])
    out = {**item, "derivation": der}
    if "tighten" in der:
        out["derivation"] = {**der, "tighten": {**der["tighten"],
                                                "delta": fraction_to_str(der["tighten"]["delta"])}}
    return out


def _lattice_derivation(item: Mapping[str, Any], lattice: Lattice, cp: str, geo: _Geometry,
                        prim: Mapping[str, Any], planar: bool) -> dict[str, Any] | None:
    """``valid``: space, L_j, H_i (i ∈ C) — :func:`fmkernel.lattice.region`; ``exact``: the
    same, then the separation rows of the other contacts in L_j tightened by δ."""
    head, claim = item["id"].rsplit(": ", 1)
    st, cell_id = head.split("/", 2)[2].split(" in ", 1)
    ids = [x for x in st.strip("{}").split(",") if x]
    cts = {c.id: c for c in lattice.contacts}
    cells = {c.id: c for c in lattice.cells}
    if cell_id not in cells or any(i not in cts for i in ids) or claim not in ("valid",
                                                                              "exact"):
        return None
    space = HPolytope(lattice.space, *_no_rows(lattice.space.dim))
    names = [geo.add(f"{cp}/space", space), geo.add(f"{cp}/cell/{cell_id}",
                                                  cells[cell_id].polytope)]
    geo.record("cells", names[1], _cell_record(geo, names[1], cells[cell_id], cts, prim, planar,
                                               cp))
    names += [geo.add_contact(f"{cp}/contact/{i}", cts[i].polytope, prim.get(i), planar, cp)
              for i in ids]
    der: dict[str, Any] = {"blocks": names}
    if claim == "exact":
        cell = cells[cell_id]
        rows = [cell.separation[c] for c in cts if c not in ids]
        m = sum(problem_from_json(geo.blocks[b], mode=Mode.EXACT).m_ub for b in names)
        p = problem_from_json(item["problem"], mode=Mode.EXACT)
        if not rows or p.m_ub != m + len(rows):
            return None
        cb = problem_from_json(geo.blocks[names[1]], mode=Mode.EXACT)
        delta = Fraction(cb.b_ub[rows[0]]) - Fraction(p.b_ub[m])
        der["tighten"] = {"block": names[1], "rows": rows, "delta": delta}
    return der


def _no_rows(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return (np.zeros((0, n), dtype=object), np.zeros(0, dtype=object),
            np.zeros((0, n), dtype=object), np.zeros(0, dtype=object))


def _projection_derivation(item: Mapping[str, Any], report: PipelineReport | VerifyReport,
                           geo: _Geometry) -> dict[str, Any] | None:
    """``pnt{k}/{cp}/step{i}/{H}``: the lifted sound forward projection F_i, then H."""
    parts = item["id"].split("/")
    k, step, lab = int(parts[0][3:]), int(parts[2][4:]), parts[3]
    cp = _verify_of(report).critical_points[k]
    if cp.sound is None:
        return None
    F = cp.sound[step].step.F
    H = cp.undesired(step)[lab]
    planar = len(pose_indices(cp.R0.space)) == 3
    return {"blocks": [_projection_block(geo, report, k, step),
                       geo.add_contact(f"{cp.critical_point}/contact/{lab}",
                                       H.to_mode(F.mode), cp.contacts.get(lab), planar,
                                       cp.critical_point)]}


def _strs(xs: Any) -> list[str]:
    return [fraction_to_str(Fraction(x)) for x in xs]


def _xz(v: Any, planar: bool) -> list[Any]:
    v = list(v)
    return [v[0], v[2]] if planar and len(v) == 3 else v


class _Tables:
    """The posed parts and the exact model-error tables of one critical point (the data
    :func:`fmkernel.plan.contacts_at` builds the contacts from)."""

    def __init__(self, plan: Any, cp: str) -> None:
        from .plan import feature_displacements, load_assembly

        asm = load_assembly(plan)
        pose = asm.critical_point(cp).pose
        self.parts = (asm.moving_at(pose), asm.stationary)
        self.disp, self.clear = feature_displacements(asm, pose, Mode.EXACT)

    def feature(self, name: str) -> tuple[Any, Any]:
        for part in self.parts:
            try:
                return part, part.feature(name)
            except InputError:
                continue
        raise InputError(f"no feature {name}")


def _side_records(pc: Any, face_side: str) -> list[dict[str, Any]]:
    """The barrier planes of the contact's convex face piece, from the contact type's own
    extent terms (``m``, the side's point, the feature it moves with)."""
    from .contacts import ContactGeometry, get_contact_type

    ctype = get_contact_type(pc.type)
    p = np.array([Fraction(x) for x in pc.reference_point], dtype=object)
    geom = ContactGeometry(pc.features["moving"], pc.features["stationary"], p, Mode.EXACT)
    pieces = list(ctype.extent(geom))
    piece = pieces[0] if len(pieces) == 1 else next(x for x in pieces if x.label == pc.piece)
    key, moves = ("q", "dq") if face_side == "stationary" else ("a", "da")
    out = []
    for term in piece.terms:
        m = [Fraction(x) for x in term.params["m"]]
        pt = [Fraction(a) + b for a, b in zip(term.params[key], p, strict=True)]
        b = term.errors.get(moves)
        out.append({"kind": "cut" if "artificial cut" in term.label else "real", "m": _strs(m),
                    "plane": fraction_to_str(sum((x * y for x, y in zip(m, pt, strict=True)),
                                                 Fraction(0))),
                    "moves_with": None if b is None else b.feature})
    return out


def _feature_record(pc: Any, side: str, kind: str, planar: bool) -> dict[str, Any]:
    f = pc.features[side]
    out: dict[str, Any] = {"name": str(f["name"])}
    if kind == "vertex":
        out["position"] = _strs(_xz(f["position"], planar))
    elif kind == "face":
        n = [Fraction(x) for x in f["normal"]]
        out["normal"] = _strs(n)
        out["plane"] = fraction_to_str(sum((a * Fraction(b) for a, b in zip(n, f["point"],
                                                                           strict=True)),
                                           Fraction(0)))
        out["sides"] = _side_records(pc, side)
    else:
        out["p0"], out["p1"] = _strs(_xz(f["p0"], planar)), _strs(_xz(f["p1"], planar))
        vs = list(f.get("vertices") or [None, None])
        out["vertices"] = [None if v is None else str(v) for v in vs]
        if planar:
            out["normal"] = _strs(_xz(f["normal"], True))
        else:
            out["face_normals"] = [_strs(v) for v in f["face_normals"]]
    return out


#: (moving, stationary) feature kinds per re-derived contact type (fmkernel.certgeom).
_RECORD_KINDS = {"vertex_face": ("vertex", "face"), "face_vertex": ("face", "vertex"),
                 "edge_edge": ("edge", "edge"), "vertex_edge": ("vertex", "edge"),
                 "edge_vertex": ("edge", "vertex")}


def _error_tables(rec: dict[str, Any], tables: _Tables, t: int, planar: bool,
                  explicit: bool) -> None:
    """Fill ``faces`` (offset, clearance and unit normal of each face — planar: edge — whose
    offsets move a bound feature) and ``displaced`` (per displaced vertex or edge line: its
    incident faces, or with ``explicit`` its displacement matrix as the kernel has it)."""
    from .plan import _exact_normal

    bound: list[str] = []
    for side in ("moving", "stationary"):
        f = rec[side]
        bound.append(f["name"])
        bound += [v for v in f.get("vertices", []) if v is not None]
        bound += [sd["moves_with"] for sd in f.get("sides", []) if sd["moves_with"]]
    faces: dict[str, dict[str, Any]] = {}
    displaced: dict[str, Any] = {}

    def face(part: Any, name: str) -> None:
        if name in faces:
            return
        n = _xz(_exact_normal(part, name), planar)
        zero = [Fraction(0)] * t
        m, c = tables.disp.get(name), tables.clear.get(name)
        if planar:   # the kernel's tables hold n ⊗ m for an edge
            n3 = list(_exact_normal(part, name))
            off = zero if m is None else [sum((n3[i] * Fraction(m[i][j]) for i in range(3)),
                                              Fraction(0)) for j in range(t)]
            cl = Fraction(0) if c is None else sum((n3[i] * Fraction(c[i][0]) for i in range(3)),
                                                   Fraction(0))
        else:
            off = zero if m is None else [Fraction(x) for x in m]
            cl = Fraction(0) if c is None else Fraction(c[0])
        faces[name] = {"normal": _strs(n), "offset": _strs(off), "clearance": fraction_to_str(cl)}

    for name in dict.fromkeys(bound):
        if name not in tables.disp and name not in tables.clear:
            continue
        part, feat = tables.feature(name)
        is_face = hasattr(feat, "p0") if planar else hasattr(feat, "polygon")
        if is_face:
            face(part, name)
        elif explicit:
            m, c = tables.disp.get(name), tables.clear.get(name)
            rows = [0, 2] if planar else [0, 1, 2]
            displaced[name] = {
                "matrix": [_strs([0] * t if m is None else [m[i][j] for j in range(t)])
                           for i in rows],
                "clearance": _strs([0 if c is None else c[i][0] for i in rows])}
        else:
            inc = list(feat.edges if planar else feat.faces)
            for fn in inc:
                face(part, fn)
            displaced[name] = inc
    rec["faces"], rec["displaced"] = faces, displaced


def _contact_record(pc: Any, planar: bool, tables: _Tables, block: Mapping[str, Any]
                   ) -> dict[str, Any] | None:
    """The certificate record of a primitive contact's features, from which
    :func:`fmkernel.certgeom.derive_contact_block` re-derives the whole block; None if the
    contact type is not re-derived or neither record gives the block (the checker then reports
    the block as taken as recorded)."""
    from .certgeom import check_features

    if pc is None or pc.type not in _RECORD_KINDS or pc.mode is not Mode.EXACT:
        return None
    t = len(pc.space.names_of_kind("tolerance"))
    mk, sk = _RECORD_KINDS[pc.type]
    prob = problem_from_json(block, mode=Mode.EXACT)
    for explicit in (False, True):
        try:
            rec: dict[str, Any] = {
                "type": pc.type, "planar": planar,
                "reference_point": _strs(_xz(pc.reference_point, planar)),
                "pose": [pc.space.names[i] for i in pose_indices(pc.space)],
                "tolerances": list(pc.space.names_of_kind("tolerance")),
                "moving": _feature_record(pc, "moving", mk, planar),
                "stationary": _feature_record(pc, "stationary", sk, planar)}
            _error_tables(rec, tables, t, planar, explicit)
        except (InputError, KeyError, StopIteration, TypeError, ValueError):
            return None
        if check_features("contact", rec, prob).ok:
            return _null_irrelevant(rec)
    return None


def _null_irrelevant(rec: dict[str, Any]) -> dict[str, Any]:
    """Write null for every face offset or clearance the block does not depend on (e.g. the
    offset of a face that moves a vertex only across the barrier plane it bounds): a number
    that decides nothing is not a number of the certificate."""
    from .certgeom import derive_contact_block

    base = derive_contact_block(rec)
    for f in rec["faces"].values():
        for key, idx in [("offset", j) for j in range(len(f["offset"]))] + [("clearance", None)]:
            old = f[key] if idx is None else f[key][idx]
            new = fraction_to_str(parse_exact(old) + 1)
            if idx is None:
                f[key] = new
            else:
                f[key][idx] = new
            same = derive_contact_block(rec) == base
            if idx is None:
                f[key] = None if same else old
            else:
                f[key][idx] = None if same else old
    return rec
