"""Smoke test of benchmarks/lattice.py (issue 4, deliverable 5): the quick examples run, the
naive baseline (one cold scipy linprog per candidate, its own apriori loop) and the batched
float and certified lattices agree, and the counts add up."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import lattice as bench
import pytest

from fmkernel.lattice import contact_lattice


def test_box_split_cells_naive_float_certified_agree() -> None:
    cts, cells = bench.box_inputs(split=True)
    assert len(cts) == 5 and len(cells) == 1 + 5 * 4     # one cell per (contact, extent row)
    row = bench.run("box", cts, cells, repeat=1)
    assert row["agree_float"]
    assert row["naive_lps"] == row["verdicts"]           # naive: one LP per (C, cell)
    # every verdict solved or inferred, plus the pairs decided ahead that were no candidates
    assert row["float_lps"] + row["float_inferred"] == row["verdicts"] + row["float_discarded"]
    assert row["float_lps"] < row["naive_lps"]
    assert row["float_s"] < row["naive_s"]
    # the lattice is closed under subsets (ground truth of the apriori enumeration)
    lat = contact_lattice(cts, cells, dimensions=False)
    valid = {s.key for s in lat.states if s.valid}
    assert all(s.key - {c} in valid for s in lat.states if s.valid for c in s.key)


def test_prism_subset_naive_and_float_agree() -> None:
    cts, _ = bench.prism_inputs(6)
    assert len(cts) > 12                      # 3 vertex-face per base corner, edge-edge, pieces
    sub = cts[:9]
    cells = bench.split_cells(sub, extent_cells=False)
    valid, exact, lps = bench.naive_lattice(sub, cells)
    lat = contact_lattice(sub, cells, dimensions=False)
    pos = {c.id: k for k, c in enumerate(sub)}
    assert {frozenset(pos[i] for i in s.contacts) for s in lat.states if s.valid} == set(valid)
    assert {frozenset(pos[i] for i in s.contacts) for s in lat.states if s.exact} == set(exact)
    verdicts = (sum(len(s.verdicts) for s in lat.states if s.valid)
                + sum(len(s.verdicts) for s in lat.invalid))
    assert lps == verdicts == (lat.stats.lattice_lps + lat.stats.inferred
                               - lat.stats.discarded)


def test_certified_split_box_reports_every_overturned_float_verdict(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Certified = float except where the stats say the exact proof overturned the float
    verdict; every certificate re-checks with Fractions (test_lattice's own checker) and
    ``check-certificate``; the no-re-solve proofs are the ones used, among them a point
    proved in a smaller region of its cell and re-proved on the added blocks only, and the
    exact re-solves started from the hot basis."""
    from test_lattice import _check_certificate

    import fmkernel.lattice as lattice_mod
    from fmkernel.certificate import check_certificate, dumps_certificate, load_certificate
    from fmkernel.lattice import lattice_certificate

    cts, cells = bench.box_inputs(split=True)
    fl = contact_lattice(cts, cells, dimensions=False)
    in_blocks = []
    real = lattice_mod._proved_in_blocks

    def spy(*args: object) -> object:
        got = real(*args)  # type: ignore[arg-type]
        in_blocks.append(got is not None)
        return got

    monkeypatch.setattr(lattice_mod, "_proved_in_blocks", spy)
    ce = contact_lattice(cts, cells, dimensions=False, certify=True)
    assert any(in_blocks) and not all(in_blocks)
    # the exact simplex started from the hot basis decides some re-solves
    assert any(c.result.backend == "certified(exact-simplex)"
               for s in (*ce.states, *ce.invalid) for v in s.verdicts for c in v.certificates)

    def table(lat: object) -> dict[tuple[frozenset[str], str], tuple[bool, bool]]:
        out = {}
        for s in (*lat.states, *lat.invalid):  # type: ignore[attr-defined]
            for v in s.verdicts:
                out[(s.key, v.cell)] = (v.valid, v.exact)
        return out

    tf, tc = table(fl), table(ce)
    differ = {k for k in tf.keys() & tc.keys() if tf[k] != tc[k]}
    listed = {(frozenset(d.split("contacts {")[1].split("}")[0].split(", ")) - {""},
               d.split("cell ")[1].split(",")[0]) for d in ce.stats.disagreements}
    assert differ == listed
    st = ce.stats
    assert st.point_certified > 0 and st.motzkin_certified > 0 and st.batch_certified > 0
    for s in (*ce.states, *ce.invalid):
        for v in s.verdicts:
            assert v.certificates
            for c in v.certificates:
                if c.kind != "exact-lp":     # an exact cdd-gmp optimum, not a vector
                    _check_certificate(c)
    cert = lattice_certificate(ce)
    assert check_certificate(load_certificate(dumps_certificate(cert))).valid
