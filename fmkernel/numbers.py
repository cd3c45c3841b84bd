"""Number modes and exact conversions at the boundary (DESIGN §8).

fmkernel computes in one of two number modes:

* ``Mode.FLOAT``: numpy float64 arrays;
* ``Mode.EXACT``: rationals.  Scalars are :class:`fractions.Fraction` (hashable, JSON-friendly,
  accepted by ``cdd.gmp``); heavy linear algebra converts explicitly to python-flint
  ``fmpq``/``fmpq_mat`` with :func:`to_fmpq_mat` (flint and ``Fraction`` do not mix:
  ``fmpq(Fraction(1, 3))`` fails and ``fmpq(1, 3) == Fraction(1, 3)`` is False).

Exact arrays are numpy ``object`` arrays of ``Fraction``.  Decimal input is read exactly:
``parse_exact("0.1") == Fraction(1, 10)``, and so is the JSON number ``0.1`` when the JSON was
read with :func:`load_json_exact`.
"""

from __future__ import annotations

import decimal
import enum
import json
import math
import re
from collections.abc import Iterable, Sequence
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from .errors import InputError

__all__ = [
    "MAX_DECIMAL_EXPONENT",
    "Mode",
    "as_exact_array",
    "as_float_array",
    "exact_values",
    "float_to_fraction",
    "fmpq_mat_to_array",
    "fmpq_to_fraction",
    "format_number",
    "fraction_to_str",
    "load_json_exact",
    "parse_exact",
    "parse_float",
    "to_fmpq",
    "to_fmpq_mat",
]


class Mode(enum.Enum):
    """Number mode of a computation."""

    FLOAT = "float"
    EXACT = "exact"


#: Largest decimal exponent read (``1e1000`` is accepted, ``1e1001`` is not): ``1e999999999`` would
#: otherwise become a billion-digit integer.  No plan, tolerance or LP needs more than float64's
#: range (about 1e±308); the limit only guards against absurd input.
MAX_DECIMAL_EXPONENT = 1000

_RATIONAL_RE = re.compile(r"^\s*([+-]?\d+)\s*/\s*([+-]?\d+)\s*$")
_DECIMAL_RE = re.compile(r"^\s*[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?\s*$")


def _bad(what: str, value: object, source: str | None, field: str | None) -> InputError:
    return InputError(
        f"{what}: {value!r}",
        source=source,
        field=field,
        fix='give an integer, a decimal such as "0.25", or a rational such as "1/4"',
    )


def parse_exact(value: Any, *, source: str | None = None, field: str | None = None) -> Fraction:
    """Read a number exactly as a :class:`~fractions.Fraction`.

    Parameters
    ----------
    value : int, str, Fraction, Decimal, float or flint.fmpq
        Strings may be integers, decimals (with optional exponent) or ``"p/q"``.  A Python
        float is taken at its exact binary value (use strings or :func:`load_json_exact` to
        keep decimal meaning).
    source, field : str, optional
        Used in the error message.

    Raises
    ------
    InputError
        For booleans, NaN, infinities, zero denominators, decimal exponents beyond
        ``MAX_DECIMAL_EXPONENT`` (``"1e999999999"``) and anything that is not a number.

    Examples
    --------
    >>> parse_exact("0.1"), parse_exact("-3/6"), parse_exact(2), parse_exact("1e-3")
    (Fraction(1, 10), Fraction(-1, 2), Fraction(2, 1), Fraction(1, 1000))
    """
    if isinstance(value, bool):
        raise _bad("expected a number, got a boolean", value, source, field)
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, decimal.Decimal):
        if not value.is_finite():
            raise _bad("not a finite number", value, source, field)
        return _decimal_to_fraction(value, str(value), source, field)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise _bad("not a finite number", value, source, field)
        return Fraction(value)
    if isinstance(value, flint.fmpq):
        return Fraction(int(value.p), int(value.q))
    if isinstance(value, flint.fmpz):
        return Fraction(int(value))
    if isinstance(value, np.integer):
        return Fraction(int(value))
    if isinstance(value, np.floating):
        return parse_exact(float(value), source=source, field=field)
    if isinstance(value, str):
        m = _RATIONAL_RE.match(value)
        if m:
            den = int(m.group(2))
            if den == 0:
                raise _bad("zero denominator", value, source, field)
            return Fraction(int(m.group(1)), den)
        if _DECIMAL_RE.match(value):
            try:
                d = decimal.Decimal(value.strip())
            except decimal.InvalidOperation:    # an exponent beyond the decimal module's range
                raise _bad_exponent(value, source, field) from None
            return _decimal_to_fraction(d, value, source, field)
        raise _bad("not a number", value, source, field)
    raise _bad("not a number", value, source, field)


def _bad_exponent(value: object, source: str | None, field: str | None) -> InputError:
    return InputError(
        f"decimal exponent out of range (at most {MAX_DECIMAL_EXPONENT} either way): {value!r}",
        source=source,
        field=field,
        fix=f"give a number between 1e-{MAX_DECIMAL_EXPONENT} and 1e{MAX_DECIMAL_EXPONENT} "
            "in magnitude (or 0)",
    )


def _decimal_to_fraction(d: decimal.Decimal, shown: object, source: str | None,
                         field: str | None) -> Fraction:
    """``Fraction(d)`` for a finite Decimal whose exponent is within ``MAX_DECIMAL_EXPONENT``."""
    if d and abs(d.adjusted()) > MAX_DECIMAL_EXPONENT:
        raise _bad_exponent(shown, source, field)
    if not d:
        return Fraction(0)          # "0e999999999" and "-0" are zero
    return Fraction(d)


def parse_float(value: Any, *, source: str | None = None, field: str | None = None) -> float:
    """Read a number as a finite float (strings as in :func:`parse_exact`).

    Examples
    --------
    >>> parse_float("1/4"), parse_float(3)
    (0.25, 3.0)
    """
    if isinstance(value, float) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise _bad("not a finite number", value, source, field)
        return value
    try:
        return float(parse_exact(value, source=source, field=field))
    except OverflowError:
        raise _bad("too large for a float64", value, source, field) from None


def exact_values(values: list[Any], *, source: str | None = None,
                 field: str | None = None) -> list[Fraction]:
    """``values`` read with :func:`parse_exact`; a list of Fractions is returned as it is.

    Examples
    --------
    >>> exact_values([1, "1/2", 0.25])
    [Fraction(1, 1), Fraction(1, 2), Fraction(1, 4)]
    """
    if all(type(v) is Fraction for v in values):
        return values
    return [parse_exact(v, source=source, field=field) for v in values]


def float_to_fraction(x: float) -> Fraction:
    """The exact rational value of a binary float (no rounding)."""
    return Fraction(float(x))


def fraction_to_str(q: Fraction | int) -> str:
    """``"p/q"`` (or ``"p"`` for integers): the exact text form used in JSON output.

    Examples
    --------
    >>> fraction_to_str(Fraction(-6, 4)), fraction_to_str(Fraction(3)), fraction_to_str(-7)
    ('-3/2', '3', '-7')
    """
    if type(q) is int:
        return str(q)
    if type(q) is not Fraction:
        q = Fraction(q)
    n, d = q.numerator, q.denominator
    return str(n) if d == 1 else f"{n}/{d}"


def format_number(x: Any) -> str:
    """A number as the string used in JSON output: ``"p/q"`` for rationals, ``repr`` for floats."""
    if isinstance(x, Fraction | int) and not isinstance(x, bool):
        return fraction_to_str(x)
    if isinstance(x, flint.fmpq):
        return fraction_to_str(fmpq_to_fraction(x))
    return repr(float(x))


def to_fmpq(q: Fraction | int) -> flint.fmpq:
    """Convert a Fraction (or int) to ``flint.fmpq`` explicitly."""
    q = Fraction(q)
    return flint.fmpq(q.numerator, q.denominator)


def fmpq_to_fraction(q: flint.fmpq) -> Fraction:
    """Convert ``flint.fmpq`` to :class:`~fractions.Fraction`."""
    return Fraction(int(q.p), int(q.q))


#: ``Fraction(v)`` of the finite floats converted so far (Fractions are immutable; geometry
#: repeats few distinct numbers: a 5-contact box's rows hold 24 among 423).  Cleared past
#: :data:`_FLOAT_FRACTIONS_MAX` entries.
_FLOAT_FRACTIONS: dict[float, Fraction] = {}
_FLOAT_FRACTIONS_MAX = 1 << 16


def _float_fractions(vals: list[float]) -> list[Fraction]:
    """``[Fraction(v) for v in vals]`` (finite floats) through :data:`_FLOAT_FRACTIONS`."""
    cache = _FLOAT_FRACTIONS
    out: list[Fraction] = []
    for v in vals:
        f = cache.get(v)
        if f is None:
            if len(cache) >= _FLOAT_FRACTIONS_MAX:
                cache.clear()
            f = cache[v] = Fraction(v)
        out.append(f)
    return out


def as_exact_array(data: Any, *, source: str | None = None, field: str | None = None) -> np.ndarray:
    """An object array of Fractions with the shape of ``data`` (read-only copy).

    Examples
    --------
    >>> as_exact_array([["1/2", 1], [0.5, "0.25"]]).tolist()
    [[Fraction(1, 2), Fraction(1, 1)], [Fraction(1, 2), Fraction(1, 4)]]
    """
    if isinstance(data, np.ndarray) and data.dtype != object:
        arr = np.asarray(data, dtype=float)
        out = np.empty(arr.shape, dtype=object)
        flat = out.reshape(-1)
        vals = arr.reshape(-1).tolist()
        if np.isfinite(arr).all():         # a finite float's exact value is Fraction(v)
            flat[:] = _float_fractions(vals)
        else:                              # parse_exact names the bad value
            for i, v in enumerate(vals):
                flat[i] = parse_exact(v, source=source, field=field)
    else:
        src = np.asarray(data, dtype=object)
        out = np.empty(src.shape, dtype=object)
        out.reshape(-1)[:] = exact_values(src.reshape(-1).tolist(), source=source, field=field)
    out.flags.writeable = False
    return out


def as_float_array(data: Any, *, source: str | None = None, field: str | None = None) -> np.ndarray:
    """A float64 array with the shape of ``data``; rejects NaN and infinities."""
    if isinstance(data, np.ndarray) and data.dtype != object:
        arr = np.array(data, dtype=float)
    else:
        src = np.asarray(data, dtype=object)
        arr = np.empty(src.shape, dtype=float)
        flat = arr.reshape(-1)
        vals = src.reshape(-1).tolist()
        fast = all(type(v) is Fraction for v in vals)
        if fast:
            # float(q) is q.numerator / q.denominator (correctly rounded true division)
            try:
                flat[:] = [v.numerator / v.denominator for v in vals]
            except OverflowError:
                fast = False                # the loop below names the value
        if not fast:
            for i, v in enumerate(vals):
                flat[i] = parse_float(v, source=source, field=field)
    if not np.all(np.isfinite(arr)):
        raise InputError("NaN or infinite value", source=source, field=field,
                         fix="give finite numbers")
    return arr


def to_fmpq_mat(arr: Sequence[Sequence[Any]] | np.ndarray) -> flint.fmpq_mat:
    """Convert a 2-D array of Fractions (or ints/floats, exactly) to ``flint.fmpq_mat``."""
    a = np.asarray(arr, dtype=object)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    m, n = a.shape
    entries: list[flint.fmpq] = []
    for v in a.reshape(-1):
        q = v if isinstance(v, Fraction) else parse_exact(v)
        entries.append(flint.fmpq(q.numerator, q.denominator))
    return flint.fmpq_mat(m, n, entries)


def fmpq_mat_to_array(m: flint.fmpq_mat) -> np.ndarray:
    """Convert ``flint.fmpq_mat`` to a 2-D object array of Fractions."""
    out = np.empty((m.nrows(), m.ncols()), dtype=object)
    for i in range(m.nrows()):
        for j in range(m.ncols()):
            out[i, j] = fmpq_to_fraction(m[i, j])
    return out


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a finite number")


def _json_decimal(text: str) -> decimal.Decimal:
    try:
        return decimal.Decimal(text)
    except decimal.InvalidOperation:    # "1e99999999999999999999": beyond the decimal module
        raise ValueError(f"number {text} has an exponent out of range") from None


def load_json_exact(text: str) -> Any:
    """``json.loads`` that keeps JSON numbers as :class:`decimal.Decimal` (exact decimals).

    ``NaN``/``Infinity`` literals, and exponents beyond the decimal module's range, raise
    ``ValueError``.  Pass the resulting numbers to
    :func:`parse_exact` (exact) or :func:`parse_float`.

    Examples
    --------
    >>> parse_exact(load_json_exact('{"x": 0.1}')["x"])
    Fraction(1, 10)
    """
    return json.loads(text, parse_float=_json_decimal, parse_constant=_reject_constant)


def iter_fractions(values: Iterable[Any]) -> list[Fraction]:
    """``[parse_exact(v) for v in values]``."""
    return [parse_exact(v) for v in values]
