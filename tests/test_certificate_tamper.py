"""Tampering with real certificates of ``fmkernel certify`` (issue 7 acceptance).

"The tampering test changes each number of a real certificate in turn (or a random sample of at
least 300) and every change is rejected" — and the message names the item that failed.  The
3-D box certificate has 8888 numbers; a random sample of 400 of *all* of them (proofs, recorded
problems, derivations, geometry blocks and every record the checker re-derives blocks from) is
changed, plus every number of every record (contacts, cells, regions, projections) and every
wrench and derivation number.  The two planar certificates are small enough to change every
number.

A change is "+1" (a number ``v`` becomes ``v + 1``): it keeps the file well formed, so the
rejection must come from the arithmetic, not from the parser.
"""

from __future__ import annotations

import copy
import random
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fmkernel.certgeom import SECTIONS
from fmkernel.certificate import (
    KIND_STEP,
    CertificateFormatError,
    build_certificate,
    check_certificate,
)
from fmkernel.pipeline import KIND_WRENCH, certificate_items, run_pipeline
from fmkernel.plan import load_plan

EX = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def box_cert() -> dict[str, Any]:
    rep = run_pipeline(load_plan(EX / "box_peg_rim_verify.toml"), certify=True)
    return build_certificate(certificate_items(rep))


def _number_paths(obj: Any, path: tuple[Any, ...]) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k in ("kind", "id", "note", "variables", "state", "type", "planar", "pose",
                     "tolerances", "name", "vertices", "moves_with", "of", "box", "start",
                     "target"):
                continue
            out.extend(_number_paths(v, (*path, k)))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out.extend(_number_paths(v, (*path, i)))
    elif isinstance(obj, int) and not isinstance(obj, bool):
        out.append(path)
    elif isinstance(obj, str):
        try:
            F(obj)
        except ValueError:
            return out
        out.append(path)
    return out


def _all_paths(cert: dict[str, Any]) -> list[tuple[Any, ...]]:
    return [("items", k, *p) for k, it in enumerate(cert["items"])
            for p in _number_paths(it, ())]


def _record_paths(cert: dict[str, Any]) -> list[tuple[Any, ...]]:
    """Every number of every record of the geometry item (features, error tables, cell row
    origins and radii, region boxes, cone generators)."""
    geo = cert["items"][0]
    return [("items", 0, s, *p) for s in SECTIONS for p in _number_paths(geo.get(s, {}), ())]


def _value(cert: dict[str, Any], path: tuple[Any, ...]) -> Any:
    o: Any = cert
    for k in path:
        o = o[k]
    return o


def _tampered(cert: dict[str, Any], path: tuple[Any, ...]) -> dict[str, Any]:
    c = copy.deepcopy(cert)
    o: Any = c
    for k in path[:-1]:
        o = o[k]
    v = o[path[-1]]
    o[path[-1]] = v + 1 if isinstance(v, int) else str(F(v) + 1)
    return c


def _rejected(cert: dict[str, Any], path: tuple[Any, ...]) -> bool:
    """Rejected, and the message names the changed item — for a geometry block number, the
    items whose rebuilt rows disagree and the block's name; for a record, the geometry item
    and the record's block."""
    index = path[1]
    geo = cert["items"][index]["kind"] == "geometry"
    block = path[3] if geo else None
    try:
        rep = check_certificate(cert)
    except CertificateFormatError as exc:
        return f"item {index} " in str(exc) or (block is not None and block in str(exc))
    if rep.valid:
        return False
    if block is None:   # (a changed extent row index also leaves that row's claim missing)
        proj = cert["items"][index].get("projection")
        return [f.index for f in rep.failures if f.failed != f"claims.{proj}"] == [index]

    def rebuilt_from_it(f: Any) -> bool:   # a step claim rebuilt from the changed block
        return cert["items"][f.index]["kind"] == KIND_STEP and f"block {block} " in f.reason

    if path[2] in SECTIONS:
        return [(f.index, f.failed) for f in rep.failures if not rebuilt_from_it(f)] == [
            (0, f"{path[2]}.{block}")]
    return all((f.failed.startswith(("derivation", *SECTIONS)) or rebuilt_from_it(f))
               and f"{block} " in f.reason for f in rep.failures)


def test_box_certificate_holds_and_re_derives_every_block(box_cert) -> None:
    """Every block of the 3-D certificate has a record (so its rows are re-derived), and
    nothing is taken as recorded: the velocity cones are proved to contain every admissible
    velocity."""
    geo = box_cert["items"][0]
    rep = check_certificate(box_cert)
    assert rep.valid
    recorded = {n for s in SECTIONS for n in geo.get(s, {})}
    rows = {n for n, b in geo["blocks"].items() if b["A_eq"] or b["A_ub"]}
    assert rows <= recorded
    assert set(geo["contacts"]) == {n for n in geo["blocks"] if "/contact/" in n}
    assert set(geo["cells"]) == {"rim/cell/L1"}
    assert set(geo["regions"]) == {"pnt0/rim/R0", "pnt1/rim/R0"}
    assert set(geo["projections"]) == {"pnt0/rim/step0/F", "pnt1/rim/step0/F"}
    assert all("cone" in r for r in geo["projections"].values())
    assert rep.items[0].reason == ""


def test_tampering_any_number_is_rejected_naming_the_item(box_cert) -> None:
    """A random sample of 400 of all numbers of the 3-D certificate (feature records
    included), plus every wrench and derivation number, each +1: every change is rejected and
    the message names the changed item."""
    paths = _all_paths(box_cert)
    assert len(paths) > 9500
    assert {box_cert["items"][p[1]]["kind"] for p in paths} == {"geometry", "lp-feasibility",
                                                                KIND_WRENCH, KIND_STEP}
    sample = random.Random(7).sample(paths, 400)
    sample += [p for p in paths if (box_cert["items"][p[1]]["kind"] == KIND_WRENCH
                                    or "derivation" in p) and p not in sample]
    # the step claims: every rate, row index and nonzero multiplier, 60 of the zero ones
    step = [p for p in paths if box_cert["items"][p[1]]["kind"] == KIND_STEP
            and p not in sample]
    zero = [p for p in step if p[2] == "dual" and _value(box_cert, p) in ("0", 0)]
    sample += [p for p in step if p not in zero] + random.Random(8).sample(zero, 60)
    # the sample reaches every part: blocks, records, problems, proofs, derivations, wrenches,
    # step claims (rates, extent rows, duals)
    assert {p[2] for p in sample} >= {"blocks", "contacts", "projections", "problem", "farkas",
                                      "witness", "derivation", "jamming", "rates", "row",
                                      "dual"}
    bad = [p for p in sample if not _rejected(_tampered(box_cert, p), p)]
    assert bad == []


def test_every_record_number_change_is_rejected(box_cert) -> None:
    """Every number of every record — each contact's features (vertex positions, unit
    normals, face planes, polygon sides, edge ends and face normals), its error tables (face
    offsets and clearances), the cells' row origins and radii, the regions' boxes and the
    cones (velocity, half-angle, tan bound, spokes) — changed in turn is rejected by the
    geometry item naming the block."""
    paths = _record_paths(box_cert)
    by = {s: sum(1 for p in paths if p[2] == s) for s in SECTIONS}
    assert by == {"contacts": 237, "cells": 24, "regions": 24, "projections": 72}
    bad = [p for p in paths if not _rejected(_tampered(box_cert, p), p)]
    assert bad == []


@pytest.mark.parametrize("name", ["planar_peg_rim_verify", "planar_peg_rim_chain"])
def test_planar_certificates_reject_every_change(name) -> None:
    rep = run_pipeline(load_plan(EX / f"{name}.toml"), certify=True)
    cert = build_certificate(certificate_items(rep))
    assert check_certificate(cert).valid
    geo = cert["items"][0]
    assert {r["type"] for r in geo["contacts"].values()} == {"vertex_edge", "edge_vertex"}
    paths = _all_paths(cert)
    assert len(paths) > 250
    bad = [p for p in paths if not _rejected(_tampered(cert, p), p)]
    assert bad == []


def test_every_contact_block_is_re_derived_from_its_features(box_cert) -> None:
    """Moving the vertex of P2 along the rim normal (only the right-hand side D changes),
    rescaling the rim normal, moving an end of the rim edge of P4 along the edge (only the
    segment-parameter extent rows change), or a wall's tolerance offset (only the tolerance
    column of the extent) is rejected by the geometry item naming the contact."""
    base = ("items", 0, "contacts")
    for path in [("rim/contact/P2", "moving", "position", 2),
                 ("rim/contact/P2", "stationary", "normal", 2),
                 ("rim/contact/P2", "stationary", "plane"),
                 ("rim/contact/P4", "stationary", "p1", 0),
                 ("rim/contact/P4", "stationary", "face_normals", 1, 1),
                 ("rim/contact/P2", "faces", "block.F8", "offset", 0),
                 ("rim/contact/P2", "reference_point", 1)]:
        c = _tampered(box_cert, (*base, *path))
        rep = check_certificate(c)
        assert [(f.index, f.failed) for f in rep.failures] == [(0, f"contacts.{path[0]}")], path
    # the rescaled normal is refused as such
    c = copy.deepcopy(box_cert)
    c["items"][0]["contacts"]["rim/contact/P2"]["stationary"]["normal"] = ["0", "0", "2"]
    assert "is not a unit vector" in check_certificate(c).failures[0].reason


def test_wrench_rows_are_the_contact_blocks_c_surface_rows(box_cert) -> None:
    """The wrench items name the contact blocks of their state; the C-surface row of P2
    changed in the geometry (M_x: -5 -> 7) is rejected by the features check, by both lattice
    items using P2 and by both wrench items."""
    cert = box_cert
    w = [it for it in cert["items"] if it["kind"] == KIND_WRENCH]
    assert [it["blocks"] for it in w] == [["rim/contact/P2"], ["rim/contact/P2",
                                                               "rim/contact/P3"]]
    block = cert["items"][0]["blocks"]["rim/contact/P2"]
    col = block["variables"].index("rx")
    # P2: vertex r = (5, -5, 0) from p, rim normal n = z: r × n = (r_y, -r_x, 0) = (-5, -5, 0)
    assert [block["A_eq"][0][block["variables"].index(v)] for v in ("rx", "ry")] == ["-5", "-5"]
    c = copy.deepcopy(cert)
    c["items"][0]["blocks"]["rim/contact/P2"]["A_eq"][0][col] = "7"
    failed = {(c["items"][f.index]["kind"], f.failed) for f in check_certificate(c).failures}
    assert ("geometry", "contacts.rim/contact/P2") in failed
    assert (KIND_WRENCH, "contacts[0].row") in failed
    assert ("lp-feasibility", f"derivation: A_eq[0][{col}]") in failed


def test_every_lp_item_of_a_certificate_is_rebuilt_from_geometry(box_cert) -> None:
    """Every lp-feasibility item of the 3-D certificate has a derivation (so none is taken
    as recorded), and a deleted geometry block or an unused one is refused."""
    cert = box_cert
    lp = [it for it in cert["items"] if it["kind"] == "lp-feasibility"]
    assert lp and all("derivation" in it for it in lp)
    assert all(b.startswith("rim/") or "/step0/F" in b or b.endswith("/R0")
               for b in cert["items"][0]["blocks"])
    c = copy.deepcopy(cert)
    name = lp[-1]["derivation"]["blocks"][-1]
    del c["items"][0]["blocks"][name]
    rep = check_certificate(c)
    assert not rep.valid and all(f.failed in ("derivation", f"contacts.{name}")
                                 and name in f.reason for f in rep.failures)
    c = copy.deepcopy(cert)
    c["items"][0]["blocks"]["extra"] = c["items"][0]["blocks"][name]
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(0, "blocks.extra")]


def test_a_valid_proof_of_a_different_problem_is_rejected(box_cert) -> None:
    """Change a coefficient of a row whose Farkas multiplier is 0 — the proof still holds for
    the changed problem, but the rows no longer follow from the recorded geometry."""
    from fmkernel.certificate import problem_from_json
    from fmkernel.exactcheck import check_farkas
    from fmkernel.lp import Farkas

    cert = box_cert
    k, it = next((k, it) for k, it in enumerate(cert["items"]) if it.get("verdict")
                 == "infeasible" and "0" in it["farkas"]["ub"])
    r = it["farkas"]["ub"].index("0")
    c = copy.deepcopy(cert)
    row = c["items"][k]["problem"]["A_ub"][r]
    row[0] = str(F(row[0]) + 1)
    p = problem_from_json(c["items"][k]["problem"])
    fk = {q: [F(x) for x in v] for q, v in it["farkas"].items()}
    assert check_farkas(p, Farkas(*(np.array(fk[q], dtype=object) for q in
                                    ("eq", "ub", "lower", "upper")), exact=True)).ok
    rep = check_certificate(c)
    assert [(f.index, f.failed) for f in rep.failures] == [(k, f"derivation: A_ub[{r}][0]")]


@pytest.mark.parametrize("value", [[], {}, None, "x", [[1]], {"a": 1}, -1])
def test_malformed_records_give_a_message_not_a_traceback(box_cert, value) -> None:
    """A record field of the wrong shape fails the geometry item (or is a format error) with a
    message; it never raises anything else."""
    for path in [("contacts", "rim/contact/P2", "type"), ("contacts", "rim/contact/P2", "pose"),
                 ("contacts", "rim/contact/P1", "displaced", "block.V5", 0),
                 ("contacts", "rim/contact/P4", "stationary", "face_normals"),
                 ("cells", "rim/cell/L1", "ub"), ("cells", "rim/cell/L1", "ub", 12, "of"),
                 ("regions", "pnt1/rim/R0", "contacts"),
                 ("projections", "pnt0/rim/step0/F", "start"),
                 ("projections", "pnt0/rim/step0/F", "cone", "spokes", 0)]:
        c = copy.deepcopy(box_cert)
        o: Any = c["items"][0]
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = value
        try:
            rep = check_certificate(c)
        except CertificateFormatError:
            continue
        assert not rep.valid, path


def test_a_modelled_irrational_normal_is_re_derived_and_tamper_proof() -> None:
    """The chamfer (a 45° edge) has an irrational normal, modelled by a rational unit vector
    (DESIGN §8) not exactly perpendicular to the edge; its contact block still re-derives, and
    every number of the certificate changed in turn is rejected."""
    rep = run_pipeline(load_plan(EX / "planar_peg_chamfer_descent.toml"), certify=True)
    cert = build_certificate(certificate_items(rep))
    check = check_certificate(cert)
    assert check.valid and check.items[0].reason == ""
    geo = cert["items"][0]
    n = [F(x) for x in geo["contacts"]["chamfer/contact/P1"]["stationary"]["normal"]]
    assert n[0] ** 2 + n[1] ** 2 == 1 and n[0] != -n[1]
    paths = _all_paths(cert)
    bad = [p for p in paths if not _rejected(_tampered(cert, p), p)]
    assert len(paths) > 200 and bad == []
