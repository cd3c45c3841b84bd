"""Rational unit vectors (inverse stereographic projection) and exact reading of coordinates."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from fmkernel.errors import InputError
from fmkernel.exact_geometry import (
    exact_from_float,
    inverse_stereographic,
    rational_sqrt,
    rational_unit_vector,
)


def test_inverse_stereographic_lands_on_the_sphere_exactly():
    # hand example: y = (1/2,) from the pole -e_1 in 2-D: s = 1/4 -> (2y/(1+s), (1-s)/(1+s))
    assert inverse_stereographic([Fraction(1, 2)], 1, 1) == (Fraction(4, 5), Fraction(3, 5))
    rng = np.random.default_rng(3)
    for _ in range(100):
        y = [Fraction(int(rng.integers(-99, 99)), int(rng.integers(1, 99))) for _ in range(2)]
        for axis in range(3):
            n = inverse_stereographic(y, axis, int(rng.choice([-1, 1])))
            assert sum(c * c for c in n) == 1


@pytest.mark.parametrize("dim", [2, 3])
def test_rational_unit_vector_is_unit_and_close(dim):
    rng = np.random.default_rng(dim)
    for _ in range(200):
        d = rng.normal(size=dim)
        n, change = rational_unit_vector(d, tol=1e-12)
        assert all(isinstance(c, Fraction) for c in n)
        assert sum(c * c for c in n) == 1
        f = np.array([float(c) for c in n])
        u = d / np.linalg.norm(d)
        # the chord |f - u| equals the angle to first order
        assert np.linalg.norm(f - u) <= 1.5e-12
        assert change is not None and change.angle <= 1e-12
        assert np.allclose(f, u, atol=1e-12)


def test_rational_directions_are_kept_exactly():
    n, change = rational_unit_vector(["0.6", "0", "-0.8"])
    assert n == (Fraction(3, 5), 0, Fraction(-4, 5)) and change is None
    n, change = rational_unit_vector([0, 0, 7])
    assert n == (0, 0, 1) and change is None
    n, change = rational_unit_vector([1, 1, 0], what="block.F3 normal")
    assert change is not None and change.what == "block.F3 normal"
    assert "block.F3 normal" in change.describe()


def test_zero_vector_is_an_input_error():
    with pytest.raises(InputError, match="zero vector"):
        rational_unit_vector([0, 0, 0])


def test_exact_from_float_reads_the_decimal():
    assert exact_from_float(0.1) == Fraction(1, 10)
    # float round-off next to a small-denominator rational is read as that rational ...
    assert exact_from_float(0.1 + 0.2) == Fraction(3, 10)
    assert exact_from_float(1 / 3) == Fraction(1, 3)
    assert exact_from_float(0.9999999999999998) == 1
    # ... but a genuine decimal stays itself
    assert exact_from_float(0.123456789) == Fraction(123456789, 10**9)
    assert exact_from_float(1e-9) == Fraction(1, 10**9)
    assert exact_from_float(-1.25) == Fraction(-5, 4)
    with pytest.raises(InputError):
        exact_from_float(float("nan"))


def test_rational_sqrt():
    assert rational_sqrt(Fraction(25, 16)) == Fraction(5, 4)
    assert rational_sqrt(Fraction(3, 4)) is None
    assert rational_sqrt(Fraction(-1)) is None
