"""Exact number parsing and conversions (DESIGN §8)."""

from __future__ import annotations

import decimal
from fractions import Fraction

import flint
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fmkernel.errors import InputError
from fmkernel.numbers import (
    as_exact_array,
    as_float_array,
    fmpq_mat_to_array,
    fraction_to_str,
    load_json_exact,
    parse_exact,
    parse_float,
    to_fmpq,
    to_fmpq_mat,
)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0.1", Fraction(1, 10)),
        ("-0.125", Fraction(-1, 8)),
        ("1e-3", Fraction(1, 1000)),
        ("2.5E2", Fraction(250)),
        (".5", Fraction(1, 2)),
        ("3/6", Fraction(1, 2)),
        (" -7 / 14 ", Fraction(-1, 2)),
        ("42", Fraction(42)),
        (7, Fraction(7)),
        (decimal.Decimal("0.3"), Fraction(3, 10)),
    ],
)
def test_parse_exact_reads_decimals_exactly(text, expected):
    assert parse_exact(text) == expected


def test_float_input_is_its_binary_value_not_the_decimal():
    # 0.1 as a binary double is 3602879701896397 / 2**55, not 1/10.
    assert parse_exact(0.1) == Fraction(3602879701896397, 2**55)


@pytest.mark.parametrize("bad", ["nan", "inf", "1/0", "abc", True, None, float("nan"),
                                 float("inf"), decimal.Decimal("NaN"), [1]])
def test_parse_exact_rejects(bad):
    with pytest.raises(InputError):
        parse_exact(bad, field="x")


def test_error_names_source_and_field():
    with pytest.raises(InputError) as info:
        parse_exact("zz", source="p.json", field="A_ub[1]")
    msg = str(info.value)
    assert "p.json" in msg and "A_ub[1]" in msg and "fix" in msg


def test_json_number_keeps_decimal_meaning():
    data = load_json_exact('{"a": 0.1, "b": [1e-13, 2], "c": "1/3"}')
    assert parse_exact(data["a"]) == Fraction(1, 10)
    assert parse_exact(data["b"][0]) == Fraction(1, 10**13)
    assert parse_exact(data["c"]) == Fraction(1, 3)


def test_json_nan_literal_rejected():
    with pytest.raises(ValueError):
        load_json_exact('{"a": NaN}')


@given(st.fractions(max_denominator=10**12))
def test_fraction_string_round_trip(q):
    assert parse_exact(fraction_to_str(q)) == q


@given(st.lists(st.lists(st.fractions(max_denominator=1000), min_size=3, max_size=3),
                min_size=1, max_size=4))
def test_flint_round_trip(rows):
    m = to_fmpq_mat(rows)
    back = fmpq_mat_to_array(m)
    assert back.tolist() == [[Fraction(v) for v in r] for r in rows]


def test_flint_and_fraction_do_not_mix_but_convert():
    assert to_fmpq(Fraction(1, 3)) == flint.fmpq(1, 3)
    assert parse_exact(flint.fmpq(-2, 6)) == Fraction(-1, 3)


def test_arrays():
    e = as_exact_array([["1/2", 0.25], [3, "0.1"]])
    assert e.dtype == object and e[1, 1] == Fraction(1, 10)
    assert not e.flags.writeable
    f = as_float_array([["1/2", 3]])
    assert f.dtype == float and f[0, 0] == 0.5
    with pytest.raises(InputError):
        as_float_array([1.0, np.nan])
    assert parse_float("1/4") == 0.25


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=40))
def test_float_arrays_read_exactly_through_the_fraction_cache(vals):
    """A float array's exact values are each float's own value (``as_integer_ratio``), also
    when the cache of converted floats holds them already or is cleared in between."""
    from fmkernel import numbers

    want = [Fraction(*v.as_integer_ratio()) for v in vals]
    for _ in range(2):                              # cold, then from the cache
        got = as_exact_array(np.array(vals, dtype=float)).tolist()
        assert got == want and all(type(g) is Fraction for g in got)
    keep = numbers._FLOAT_FRACTIONS_MAX
    numbers._FLOAT_FRACTIONS_MAX = 1                # cleared before every new entry
    numbers._FLOAT_FRACTIONS.clear()                # (earlier tests filled it)
    try:
        assert as_exact_array(np.array([*vals, 0.1, -0.0], dtype=float)).tolist() == [
            *want, Fraction(3602879701896397, 36028797018963968), Fraction(0)]
        assert len(numbers._FLOAT_FRACTIONS) <= 1
    finally:
        numbers._FLOAT_FRACTIONS_MAX = keep
