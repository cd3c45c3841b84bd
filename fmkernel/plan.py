"""Plan files: TOML describing an assembly task, validated into frozen values (DESIGN §2, §11).

A plan file names the two parts (mesh file or built-in generator), the moving part's reference
point (the twist origin ``p`` of eq. (1)), the nominal trajectory as a list of poses of the moving
part, the critical points (given, or ``"auto"``: found along pure-translation segments, see
:mod:`fmkernel.critical`), the clearances and the tolerance variables.  The schema is documented
in ``docs/plan-format.md``.

Two steps:

* :func:`load_plan` / :func:`loads_plan` read and validate the file itself (keys, types, numbers,
  names) into a :class:`Plan`.  Every number is kept exactly (TOML decimals are parsed with
  :class:`decimal.Decimal` and converted with :func:`fmkernel.numbers.parse_exact`, so ``0.1``
  means 1/10 in exact mode).
* :func:`load_assembly` builds the parts, resolves every feature selector against them, places
  the critical points and checks that no pose interpenetrates the parts: an :class:`Assembly`.

Every problem is an :class:`~fmkernel.errors.InputError` naming the file (with the line when it
can be located), the field and the fix.
"""

from __future__ import annotations

import decimal
import difflib
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .numbers import parse_exact
from .space import Space, Variable

__all__ = [
    "DEFAULT_MAX_PATHS",
    "RESERVED_TABLES",
    "UNITS",
    "Assembly",
    "ClearanceSpec",
    "CriticalPoint",
    "CriticalPointSpec",
    "Displacement",
    "PNTSpec",
    "PartSpec",
    "Plan",
    "Pose",
    "ToleranceSpec",
    "UncertaintySpec",
    "VelocityDirectionSpec",
    "VirtualConstraintSpec",
    "contacts_at",
    "deg_to_rad_upper",
    "dumps_plan",
    "exact_face_offset_displacements",
    "feature_displacements",
    "load_assembly",
    "load_plan",
    "loads_plan",
]

#: Length units accepted by ``units`` (value: length of one unit in millimetres).
UNITS: dict[str, Fraction] = {
    "um": Fraction(1, 1000),
    "mm": Fraction(1),
    "cm": Fraction(10),
    "m": Fraction(1000),
    "in": Fraction(254, 10),
    "ft": Fraction(3048, 10),
}

#: Top-level tables reserved for later stages.  ``[[pnt]]`` and ``[uncertainty]`` were reserved
#: until the verification stage existed; they are now read (:class:`PNTSpec`,
#: :class:`UncertaintySpec`), so nothing is reserved.
RESERVED_TABLES: dict[str, str] = {}

_TOP_KEYS = ("title", "units", "planar", "reference_point", "parts", "trajectory",
             "critical_points", "clearances", "tolerances", "pnt", "uncertainty")
_PART_KEYS = ("role", "file", "scale", "units", "repair", "generator", "pose")
_POSE_KEYS = ("translation", "rotation")
_ROT_KEYS = ("axis", "angle_deg", "angle_rad", "quaternion", "matrix")
_TRAJ_KEYS = ("poses",)
_CP_KEYS = ("id", "pose", "at", "legal_radius")
_CLEAR_KEYS = ("features", "dc")
_TOL_KEYS = ("name", "bound", "displaces")
_DISP_KEYS = ("feature", "offset", "direction")
_ROLES = ("moving", "stationary")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
_POSE_NAMES = ("dx", "dy", "dz", "rx", "ry", "rz", "dtheta")


# ------------------------------------------------------------------------------------------------
# Value types
# ------------------------------------------------------------------------------------------------
Matrix3 = tuple[tuple[Fraction, Fraction, Fraction], tuple[Fraction, Fraction, Fraction],
                tuple[Fraction, Fraction, Fraction]]
Vector3 = tuple[Fraction, Fraction, Fraction]

_I3: Matrix3 = ((Fraction(1), Fraction(0), Fraction(0)), (Fraction(0), Fraction(1), Fraction(0)),
                (Fraction(0), Fraction(0), Fraction(1)))
_ZERO3: Vector3 = (Fraction(0), Fraction(0), Fraction(0))


@dataclass(frozen=True)
class Pose:
    """A rigid placement ``x -> R x + t`` (world from body), kept in rationals.

    ``rotation`` is the 3×3 matrix R and ``translation`` the vector t.  When the plan gives a
    rotation that is exactly rational (a multiple of 90° about a coordinate axis, a quaternion, an
    exactly orthogonal rational matrix) ``rotation_exact`` is True; otherwise R holds the exact
    binary values of the float rotation.

    Examples
    --------
    >>> p = Pose(translation=(Fraction(1), Fraction(0), Fraction(0)))
    >>> p.apply(np.array([[0.0, 0.0, 1.0]])).tolist()
    [[1.0, 0.0, 1.0]]
    """

    rotation: Matrix3 = _I3
    translation: Vector3 = _ZERO3
    rotation_exact: bool = True

    @property
    def R(self) -> np.ndarray:
        """R as a float (3, 3) array."""
        return np.array([[float(v) for v in row] for row in self.rotation])

    @property
    def t(self) -> np.ndarray:
        """t as a float (3,) array."""
        return np.array([float(v) for v in self.translation])

    @property
    def R_exact(self) -> np.ndarray:
        """R as a (3, 3) object array of Fractions."""
        return np.array(self.rotation, dtype=object)

    @property
    def t_exact(self) -> np.ndarray:
        """t as a (3,) object array of Fractions."""
        return np.array(self.translation, dtype=object)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map body points (k, 3) to world points (k, 3) in float."""
        return np.asarray(points, dtype=float) @ self.R.T + self.t

    def apply_exact(self, point: Sequence[Fraction]) -> Vector3:
        """Map one body point exactly (meaningful when ``rotation_exact``)."""
        r = self.rotation
        t = self.translation
        return (r[0][0] * point[0] + r[0][1] * point[1] + r[0][2] * point[2] + t[0],
                r[1][0] * point[0] + r[1][1] * point[1] + r[1][2] * point[2] + t[1],
                r[2][0] * point[0] + r[2][1] * point[1] + r[2][2] * point[2] + t[2])

    def compose(self, inner: Pose) -> Pose:
        """``self ∘ inner``: first ``inner``, then ``self`` (exact)."""
        a, b = self.rotation, inner.rotation
        rot = tuple(tuple(sum((a[i][k] * b[k][j] for k in range(3)), Fraction(0))
                          for j in range(3)) for i in range(3))
        return Pose(rotation=rot,  # type: ignore[arg-type]
                    translation=self.apply_exact(inner.translation),
                    rotation_exact=self.rotation_exact and inner.rotation_exact)

    def same_rotation(self, other: Pose, tol: float = 1e-12) -> bool:
        """Whether the two rotations agree (exactly when both are exact, else to ``tol``)."""
        if self.rotation_exact and other.rotation_exact:
            return self.rotation == other.rotation
        return bool(np.max(np.abs(self.R - other.R)) <= tol)

    def to_toml_value(self) -> dict[str, Any]:
        """The pose as a plan-file table (``translation`` and a ``matrix`` rotation)."""
        out: dict[str, Any] = {"translation": list(self.translation)}
        if self.rotation != _I3:
            out["rotation"] = {"matrix": [list(r) for r in self.rotation]}
        return out


@dataclass(frozen=True)
class PartSpec:
    """One ``[parts.<name>]`` table.

    ``file`` is the resolved absolute path of a mesh (relative names are taken relative to
    the plan file's directory), or None for a generator part; ``params`` the generator's
    parameters as sorted ``(key, value)`` pairs (numbers as Fractions, arrays as tuples).
    """

    name: str
    role: str
    pose: Pose
    file: str | None = None
    scale: Fraction = Fraction(1)
    units: str | None = None
    repair: bool = False
    generator: str | None = None
    params: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class CriticalPointSpec:
    """One ``[[critical_points]]`` entry: an ``id`` and either a ``pose`` of the moving part or a
    trajectory parameter ``at`` (0 = first pose, 1.5 = half-way between poses 1 and 2).
    ``legal_radius`` (> 0, plan length units), when given, replaces the automatic translation
    radius of LEGAL's neighbourhood box (:func:`fmkernel.legal.neighbourhood`)."""

    id: str
    pose: Pose | None = None
    at: Fraction | None = None
    legal_radius: Fraction | None = None


@dataclass(frozen=True)
class ClearanceSpec:
    """One ``[[clearances]]`` entry: the selected faces recede along their negated normals by
    ``dc`` (plan length units, ``dc >= 0``)."""

    features: tuple[str, ...]
    dc: Fraction


@dataclass(frozen=True)
class Displacement:
    """How one tolerance variable τ displaces the selected features.

    Either ``offset`` m (faces: the face moves by m·τ along its outward normal) or ``direction``
    d (vertices and edges: the feature moves by d·τ, a (3,) vector in the world frame).
    """

    feature: str
    offset: Fraction | None = None
    direction: Vector3 | None = None


@dataclass(frozen=True)
class ToleranceSpec:
    """One ``[[tolerances]]`` entry: variable ``name`` with ``|τ| <= bound`` (ε > 0)."""

    name: str
    bound: Fraction
    displaces: tuple[Displacement, ...]


@dataclass(frozen=True)
class Plan:
    """A validated plan file (every number exact).

    ``critical_points`` is empty and ``critical_auto`` True when the file says
    ``critical_points = "auto"``.  ``reference_point`` is in the moving part's frame (the frame
    the trajectory poses place in the world), in plan length units; in planar mode its y is 0.
    """

    source: str
    units: str
    planar: bool
    reference_point: Vector3
    parts: tuple[PartSpec, ...]
    trajectory: tuple[Pose, ...]
    critical_points: tuple[CriticalPointSpec, ...] = ()
    critical_auto: bool = False
    clearances: tuple[ClearanceSpec, ...] = ()
    tolerances: tuple[ToleranceSpec, ...] = ()
    title: str = ""
    text: str = field(default="", compare=False, repr=False)
    pnt: tuple[PNTSpec, ...] = ()
    uncertainty: UncertaintySpec | None = None

    @property
    def moving(self) -> PartSpec:
        return next(p for p in self.parts if p.role == "moving")

    @property
    def stationary(self) -> PartSpec:
        return next(p for p in self.parts if p.role == "stationary")

    @property
    def tolerance_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tolerances)

    def error(self, field_path: str, message: str, fix: str | None = None) -> InputError:
        """An InputError for a field of this plan (file, line when located, field, fix)."""
        return _Reader(self.text, self.source).error(field_path, message, fix)

    def space(self) -> Space:
        """The generalized C-space: pose twist variables, then one tolerance variable per
        ``[[tolerances]]`` entry with bounds ``±ε`` (DESIGN §3)."""
        return Space.pose(planar=self.planar).extend(
            Variable(t.name, -t.bound, t.bound, kind="tolerance") for t in self.tolerances)


@dataclass(frozen=True)
class CriticalPoint:
    """A critical point: the moving part's pose (world from moving frame) and where it came from.

    ``origin`` is ``"given"`` (a ``pose``), ``"trajectory"`` (an ``at`` parameter) or ``"auto"``
    (found by :func:`fmkernel.critical.find_critical_points`); ``parameter`` is the trajectory
    parameter when known.
    """

    id: str
    pose: Pose
    origin: str
    parameter: Fraction | None = None


@dataclass(frozen=True, eq=False)
class Assembly:
    """A plan with its parts built and its selectors resolved.

    ``moving`` is in the moving frame (the part's ``pose`` applied), ``stationary`` in the world
    frame.  ``face_offsets[k]`` maps a face name to the (t,) vector m with face offset m·τ along
    its outward normal; ``directions`` maps a vertex/edge name to an explicit (3, t) displacement
    matrix; ``clearance`` maps a face name to its dc.
    """

    plan: Plan
    moving: Any
    stationary: Any
    critical_points: tuple[CriticalPoint, ...]
    face_offsets: Mapping[str, np.ndarray] = field(default_factory=dict)
    directions: Mapping[str, np.ndarray] = field(default_factory=dict)
    clearance: Mapping[str, Fraction] = field(default_factory=dict)

    def critical_point(self, cp_id: str) -> CriticalPoint:
        """The critical point with this id (InputError listing the ids if unknown)."""
        for cp in self.critical_points:
            if cp.id == cp_id:
                return cp
        ids = [cp.id for cp in self.critical_points]
        close = difflib.get_close_matches(cp_id, ids, n=3)
        raise InputError(f"no critical point {cp_id!r}", source=self.plan.source,
                         field="critical_points",
                         fix=(f"did you mean {', '.join(close)}? " if close else "")
                         + f"known: {', '.join(ids)}")

    def moving_at(self, pose: Pose) -> Any:
        """The moving part placed in the world by ``pose``."""
        return self.moving.transformed(pose.R, pose.t)

    def reference_point_at(self, pose: Pose) -> np.ndarray:
        """World position (3,) of the reference point p at ``pose``."""
        return pose.apply(np.array([[float(v) for v in self.plan.reference_point]]))[0]

    @cached_property
    def part_of(self) -> dict[str, str]:
        return {self.moving.name: "moving", self.stationary.name: "stationary"}


# ------------------------------------------------------------------------------------------------
# Reading
# ------------------------------------------------------------------------------------------------
class _Reader:
    """Error construction with file, line (when it can be located) and field."""

    def __init__(self, text: str, source: str) -> None:
        self.text = text
        self.source = source
        self.lines = text.splitlines()

    def error(self, field_path: str, message: str, fix: str | None = None) -> InputError:
        line = _locate(self.lines, field_path)
        src = f"{self.source}:{line}" if line else self.source
        return InputError(message, source=src, field=field_path, fix=fix)


_HEADER_RE = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*(\]\]?)\s*(#.*)?$")


def _norm_key(k: str) -> str:
    return ".".join(p.strip().strip('"').strip("'") for p in k.split("."))


def _locate(lines: Sequence[str], field_path: str) -> int | None:
    """Best-effort 1-based line of a field such as ``tolerances[1].bound`` or
    ``parts.peg.generator`` (None if not found)."""
    tokens = re.findall(r"[^.\[\]]+|\[\d+\]", field_path)
    if not tokens:
        return None
    headers: list[tuple[int, bool, str]] = []
    for i, ln in enumerate(lines):
        m = _HEADER_RE.match(ln)
        if m and not ln.lstrip().startswith(("#",)) and "=" not in ln.split("]")[0]:
            headers.append((i, m.group(1) == "[[", _norm_key(m.group(2))))
    # find the section: the longest prefix of name tokens (with [i] selecting array tables)
    start, end = 0, next((h[0] for h in headers), len(lines))
    rest = tokens
    best: tuple[int, int, list[str]] | None = None
    for n in range(len(tokens), 0, -1):
        prefix = tokens[:n]
        idx = None
        if prefix[-1].startswith("["):
            idx = int(prefix[-1][1:-1])
            prefix = prefix[:-1]
        name = ".".join(t for t in prefix if not t.startswith("["))
        matches = [h for h in headers if h[2] == name and h[1] == (idx is not None)]
        if matches:
            h = matches[idx] if idx is not None and idx < len(matches) else (
                matches[0] if idx is None else None)
            if h is None:
                continue
            following = [x[0] for x in headers if x[0] > h[0]]
            best = (h[0], following[0] if following else len(lines), tokens[n:])
            break
    if best is not None:
        start, end, rest = best
        start += 1
    key = next((t for t in rest if not t.startswith("[")), None)
    if key is None:
        return start if best is not None else None
    key_re = re.compile(rf"^\s*[\"']?{re.escape(key)}[\"']?\s*=|[{{,]\s*{re.escape(key)}\s*=")
    for i in range(start, end):
        if key_re.search(lines[i]):
            return i + 1
    return start if best is not None else None


def _suggest(word: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    if close:
        return f"did you mean {close[0]!r}?"
    return f"allowed: {', '.join(choices)}"


def _check_keys(rd: _Reader, table: Mapping[str, Any], allowed: Sequence[str], where: str,
                what: str = "key") -> None:
    for k in table:
        if k not in allowed:
            path = f"{where}.{k}" if where else k
            raise rd.error(path, f"unknown {what} {k!r}", fix=_suggest(k, allowed))


def _require(rd: _Reader, table: Mapping[str, Any], key: str, where: str, fix: str) -> Any:
    if key not in table:
        raise rd.error(where, f"missing required key {key!r}", fix=fix)
    return table[key]


def _table(rd: _Reader, value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise rd.error(where, f"expected a table, got {_tname(value)}",
                       fix="write it as a TOML table, e.g. {key = value} or a [section]")
    return value


def _tname(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | decimal.Decimal):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


#: Magnitudes a plan number may have (float64 geometry stays meaningful well inside these).
MAX_MAGNITUDE = Fraction(10) ** 15
MIN_MAGNITUDE = Fraction(1, 10**30)
_DEC_TEXT = re.compile(r"^\s*[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?\s*$")
_RAT_TEXT = re.compile(r"^\s*([+-]?\d+)\s*/\s*([+-]?\d+)\s*$")


def _num(rd: _Reader, value: Any, where: str) -> Fraction:
    """A finite number (TOML integer or float, or a string "p/q" / "0.25"), exactly, with
    ``1e-30 <= |x| <= 1e15`` unless it is 0."""
    if isinstance(value, decimal.Decimal) and not value.is_finite():
        raise rd.error(where, f"{value} is not a finite number",
                       fix="give a finite number (TOML nan and inf are not allowed)")
    if isinstance(value, bool) or not isinstance(value, int | decimal.Decimal | str):
        raise rd.error(where, f"expected a number, got {_tname(value)}",
                       fix='give a number such as 0.25 or a rational string such as "1/4"')
    # check the magnitude before building a Fraction (1e-999999999 would take forever)
    mag: Fraction | None = None
    if isinstance(value, str) and _DEC_TEXT.match(value):
        try:
            value = decimal.Decimal(value.strip())
        except decimal.DecimalException:
            raise rd.error(where, f"number {value!r} is out of range",
                           fix="give a number between 1e-30 and 1e15 in magnitude") from None
    elif isinstance(value, str) and (m := _RAT_TEXT.match(value)):
        if len(m.group(1)) > 60 or len(m.group(2)) > 60:
            raise rd.error(where, "rational with more than 60 digits",
                           fix="give a number between 1e-30 and 1e15 in magnitude")
    if isinstance(value, decimal.Decimal) and value != 0:
        e = value.adjusted()
        if e > 15 or e < -31:
            raise rd.error(where, f"{value} is out of range",
                           fix="give 0 or a number between 1e-30 and 1e15 in magnitude")
    if isinstance(value, int) and abs(value) > 10**16:
        raise rd.error(where, f"{value} is out of range",
                       fix="give a number between 1e-30 and 1e15 in magnitude")
    try:
        q = parse_exact(value)
    except InputError as exc:
        raise rd.error(where, exc.message, fix=exc.fix) from None
    mag = abs(q)
    if mag > MAX_MAGNITUDE or (mag != 0 and mag < MIN_MAGNITUDE):
        raise rd.error(where, f"{_show(q)} is out of range",
                       fix="give 0 or a number between 1e-30 and 1e15 in magnitude")
    return q


def _vec(rd: _Reader, value: Any, n: int, where: str) -> tuple[Fraction, ...]:
    if not isinstance(value, list) or len(value) != n:
        got = f"an array of {len(value)}" if isinstance(value, list) else _tname(value)
        raise rd.error(where, f"expected an array of {n} numbers, got {got}",
                       fix=f"write [{', '.join(['0'] * n)}]-style arrays")
    return tuple(_num(rd, v, f"{where}[{i}]") for i, v in enumerate(value))


def _str(rd: _Reader, value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise rd.error(where, f"expected a string, got {_tname(value)}", fix='quote it: "..."')
    return value


def _bool(rd: _Reader, value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise rd.error(where, f"expected true or false, got {_tname(value)}",
                       fix="write true or false (no quotes)")
    return value


def _name(rd: _Reader, value: Any, where: str, what: str) -> str:
    s = _str(rd, value, where)
    if not _NAME_RE.match(s):
        raise rd.error(where, f"{what} {s!r} is not a valid name",
                       fix="use letters, digits, '_' and '-', starting with a letter or '_'")
    return s


# -- rotations -----------------------------------------------------------------------------------
def _rational_sqrt(q: Fraction) -> Fraction | None:
    if q < 0:
        return None
    n, d = math.isqrt(q.numerator), math.isqrt(q.denominator)
    if n * n == q.numerator and d * d == q.denominator:
        return Fraction(n, d)
    return None


def _exact_cos_sin(angle_deg: Fraction) -> tuple[Fraction, Fraction] | None:
    if angle_deg.denominator != 1 or angle_deg.numerator % 90:
        return None
    k = (angle_deg.numerator // 90) % 4
    return ((Fraction(1), Fraction(0)), (Fraction(0), Fraction(1)), (Fraction(-1), Fraction(0)),
            (Fraction(0), Fraction(-1)))[k]


def _axis_angle(axis: Sequence[Any], cos_sin: tuple[Any, Any], exact: bool) -> Matrix3:
    """Rodrigues: R = c I + s [u]x + (1 - c) u uᵀ for a unit axis u."""
    u = axis
    c, s = cos_sin
    one_c = 1 - c
    rot = (
        (c + one_c * u[0] * u[0], one_c * u[0] * u[1] - s * u[2], one_c * u[0] * u[2] + s * u[1]),
        (one_c * u[1] * u[0] + s * u[2], c + one_c * u[1] * u[1], one_c * u[1] * u[2] - s * u[0]),
        (one_c * u[2] * u[0] - s * u[1], one_c * u[2] * u[1] + s * u[0], c + one_c * u[2] * u[2]),
    )
    if exact:
        return rot
    return tuple(tuple(Fraction(float(v)) for v in row) for row in rot)  # type: ignore


def _rotation(rd: _Reader, value: Any, where: str, planar: bool) -> tuple[Matrix3, bool]:
    tab = _table(rd, value, where)
    _check_keys(rd, tab, _ROT_KEYS, where)
    kinds = [k for k in ("angle_deg", "angle_rad", "quaternion", "matrix") if k in tab]
    if len(kinds) != 1:
        raise rd.error(where, "a rotation needs exactly one of angle_deg, angle_rad, quaternion, "
                       f"matrix (got {', '.join(kinds) or 'none'})",
                       fix="e.g. rotation = {axis = [0, 0, 1], angle_deg = 90}")
    kind = kinds[0]
    if "axis" in tab and kind in ("quaternion", "matrix"):
        raise rd.error(f"{where}.axis", f"axis does not go with {kind}",
                       fix="remove axis, or use angle_deg/angle_rad with it")
    if kind in ("angle_deg", "angle_rad"):
        if "axis" in tab:
            axis = _vec(rd, tab["axis"], 3, f"{where}.axis")
        elif planar:
            axis = (Fraction(0), Fraction(-1), Fraction(0))
        else:
            raise rd.error(where, "a 3-D rotation by an angle needs an axis",
                           fix="add axis = [x, y, z]")
        n2 = sum((a * a for a in axis), Fraction(0))
        if n2 == 0:
            raise rd.error(f"{where}.axis", "the rotation axis is the zero vector",
                           fix="give a non-zero axis")
        if planar and (axis[0] != 0 or axis[2] != 0):
            raise rd.error(f"{where}.axis", "planar rotations are about the y axis",
                           fix="omit axis (angles are counter-clockwise in the x–z plane)")
        angle = _num(rd, tab[kind], f"{where}.{kind}")
        norm = _rational_sqrt(n2)
        cs = _exact_cos_sin(angle) if kind == "angle_deg" else (
            (Fraction(1), Fraction(0)) if angle == 0 else None)
        if norm is not None and cs is not None:
            return _axis_angle([a / norm for a in axis], cs, True), True
        rad = math.radians(float(angle)) if kind == "angle_deg" else float(angle)
        fn = math.sqrt(float(n2))
        return _axis_angle([float(a) / fn for a in axis], (math.cos(rad), math.sin(rad)),
                           False), False
    if kind == "quaternion":
        q = _vec(rd, tab["quaternion"], 4, f"{where}.quaternion")
        w, x, y, z = q
        n2 = w * w + x * x + y * y + z * z
        if n2 == 0:
            raise rd.error(f"{where}.quaternion", "the quaternion is zero",
                           fix="give [w, x, y, z] with a non-zero norm (it is normalized)")
        s = 2 / n2
        rot = ((1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)),
               (s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)),
               (s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)))
        if planar and not (rot[0][1] == rot[1][0] == rot[1][2] == rot[2][1] == 0):
            raise rd.error(f"{where}.quaternion", "planar rotations are about the y axis",
                           fix="use rotation = {angle_deg = θ}")
        return rot, True
    raw = tab["matrix"]
    if not isinstance(raw, list) or len(raw) != 3:
        raise rd.error(f"{where}.matrix", "expected a 3×3 array of numbers",
                       fix="matrix = [[1,0,0],[0,1,0],[0,0,1]]")
    rows = tuple(_vec(rd, r, 3, f"{where}.matrix[{i}]") for i, r in enumerate(raw))
    m = np.array([[float(v) for v in r] for r in rows])
    exact_orth = all(
        sum((rows[k][i] * rows[k][j] for k in range(3)), Fraction(0)) == (1 if i == j else 0)
        for i in range(3) for j in range(3))
    det = np.linalg.det(m)
    if not (exact_orth or np.max(np.abs(m.T @ m - np.eye(3))) <= 1e-9) or det <= 0:
        raise rd.error(f"{where}.matrix", "the matrix is not a rotation (orthonormal with "
                       "determinant +1, to 1e-9)", fix="give an exact rotation matrix or use a "
                       "quaternion / axis and angle")
    if planar and (m[0, 1] != 0 or m[1, 0] != 0 or m[1, 2] != 0 or m[2, 1] != 0):
        raise rd.error(f"{where}.matrix", "planar rotations are about the y axis",
                       fix="use rotation = {angle_deg = θ}")
    if exact_orth:
        return rows, True  # type: ignore[return-value]
    if np.max(np.abs(m.T @ m - np.eye(3))) <= 1e-14:
        return rows, False  # type: ignore[return-value]  # a float rotation, kept as written
    u, _, vt = np.linalg.svd(m)
    r = u @ vt
    return tuple(tuple(Fraction(float(v)) for v in row) for row in r), False  # type: ignore


def _pose(rd: _Reader, value: Any, where: str, planar: bool) -> Pose:
    tab = _table(rd, value, where)
    _check_keys(rd, tab, _POSE_KEYS, where)
    t: Vector3 = _ZERO3
    if "translation" in tab:
        if planar and isinstance(tab["translation"], list) and len(tab["translation"]) == 2:
            x, z = _vec(rd, tab["translation"], 2, f"{where}.translation")
            t = (x, Fraction(0), z)
        else:
            t = _vec(rd, tab["translation"], 3, f"{where}.translation")  # type: ignore[assignment]
            if planar and t[1] != 0:
                raise rd.error(f"{where}.translation", "planar poses have y = 0",
                               fix="write translation = [x, z]")
    rot, exact = _I3, True
    if "rotation" in tab:
        rot, exact = _rotation(rd, tab["rotation"], f"{where}.rotation", planar)
    return Pose(rotation=rot, translation=t, rotation_exact=exact)


def _point(rd: _Reader, value: Any, where: str, planar: bool) -> Vector3:
    if planar and isinstance(value, list) and len(value) == 2:
        x, z = _vec(rd, value, 2, where)
        return (x, Fraction(0), z)
    p = _vec(rd, value, 3, where)
    if planar and p[1] != 0:
        raise rd.error(where, "planar points have y = 0", fix="write [x, z]")
    return p  # type: ignore[return-value]


def _param(rd: _Reader, value: Any, where: str) -> Any:
    """A generator parameter: numbers exact, arrays as tuples, strings and booleans as is."""
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int | decimal.Decimal):
        return _num(rd, value, where)
    if isinstance(value, list):
        return tuple(_param(rd, v, f"{where}[{i}]") for i, v in enumerate(value))
    if isinstance(value, dict):
        return tuple(sorted((k, _param(rd, v, f"{where}.{k}")) for k, v in value.items()))
    raise rd.error(where, f"unsupported value {_tname(value)}", fix="give numbers or arrays")


def _selectors(rd: _Reader, value: Any, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v
                                                           for v in value):
        raise rd.error(where, "expected a feature selector or an array of selectors",
                       fix='e.g. "hole.wall_*" or ["hole.wall_xp", "hole.wall_xn"]')
    return tuple(value)


def _parts(rd: _Reader, value: Any, base_dir: Path, planar: bool) -> tuple[PartSpec, ...]:
    tab = _table(rd, value, "parts")
    out = []
    for name, raw in tab.items():
        where = f"parts.{name}"
        _name(rd, name, where, "part name")
        p = _table(rd, raw, where)
        role = _str(rd, _require(rd, p, "role", where, 'add role = "moving" or "stationary"'),
                    f"{where}.role")
        if role not in _ROLES:
            raise rd.error(f"{where}.role", f"unknown role {role!r}", fix=_suggest(role, _ROLES))
        has_file, has_gen = "file" in p, "generator" in p
        if has_file == has_gen:
            raise rd.error(where, "a part needs exactly one of file or generator",
                           fix='add file = "peg.stl" or generator = "box" (with its parameters)')
        pose = _pose(rd, p["pose"], f"{where}.pose", planar) if "pose" in p else Pose()
        if has_file:
            _check_keys(rd, p, _PART_KEYS, where)
            fname = _str(rd, p["file"], f"{where}.file")
            path = ((base_dir / fname) if not Path(fname).is_absolute() else Path(fname)).resolve()
            scale = _num(rd, p["scale"], f"{where}.scale") if "scale" in p else Fraction(1)
            if scale <= 0:
                raise rd.error(f"{where}.scale", f"scale must be positive, got {_show(scale)}",
                               fix="give a positive scale factor")
            units = None
            if "units" in p:
                units = _str(rd, p["units"], f"{where}.units")
                if units not in UNITS:
                    raise rd.error(f"{where}.units", f"unknown unit {units!r}",
                                   fix=_suggest(units, list(UNITS)))
            repair = _bool(rd, p["repair"], f"{where}.repair") if "repair" in p else False
            out.append(PartSpec(name=name, role=role, pose=pose, file=str(path), scale=scale,
                                units=units, repair=repair))
        else:
            gen = _str(rd, p["generator"], f"{where}.generator")
            for k in ("file", "scale", "units", "repair"):
                if k in p:
                    raise rd.error(f"{where}.{k}", f"{k} applies to mesh files, not generators",
                                   fix="give generator parameters in the plan's units")
            params = tuple(sorted((k, _param(rd, v, f"{where}.{k}")) for k, v in p.items()
                                  if k not in ("role", "generator", "pose")))
            out.append(PartSpec(name=name, role=role, pose=pose, generator=gen, params=params))
    for role in _ROLES:
        n = sum(1 for s in out if s.role == role)
        if n != 1:
            raise rd.error("parts", f"expected exactly one {role} part, found {n}",
                           fix='give one part role = "moving" and one role = "stationary"')
    if len(out) != 2:
        raise rd.error("parts", f"expected two parts, found {len(out)}",
                       fix="one moving and one stationary part")
    return tuple(out)


# ------------------------------------------------------------------------------------------------
# [[pnt]] and [uncertainty] (verification stage, paper §6; docs/plan-format.md)
# ------------------------------------------------------------------------------------------------
_PNT_KEYS = ("critical_point", "states", "virtual", "start", "velocities", "pose_error", "goal",
             "start_state", "max_paths")
#: the default ``max_paths`` of the goal form (candidate paths tried by the path search)
DEFAULT_MAX_PATHS = 24
_VC_KEYS = ("row", "d", "contact", "offset")
_UNC_KEYS = ("pose_error", "velocity_error_deg", "velocity_error_rad", "velocity_error", "mu")
_VTAB_KEYS = ("direction", "angle_deg", "angle_rad")


@dataclass(frozen=True)
class VirtualConstraintSpec:
    """One virtual constraint (an imaginary face, paper §6, fig. 4b).

    Either a named plane over the pose variables, ``row · X = d`` (``row`` as sorted
    ``(pose variable, coefficient)`` pairs), or an existing contact's C-surface moved off by
    ``offset``: ``N^pose · X = D + offset`` (the contact's linearized gap held at ``offset``).
    """

    row: tuple[tuple[str, Fraction], ...] = ()
    d: Fraction = Fraction(0)
    contact: str | None = None
    offset: Fraction = Fraction(0)


@dataclass(frozen=True)
class PNTSpec:
    """One ``[[pnt]]`` entry: the PNT through one critical point.

    ``states`` are the contact states C_0 .. C_l as tuples of contact references (a contact id
    such as ``"P2"`` or a feature pair ``"peg.V2 ~ slot.E6"``, resolved by
    :func:`fmkernel.verify.resolve_contact`).  Either ``virtual`` (one tuple of
    :class:`VirtualConstraintSpec` per state) or ``start`` (dX_0) plus ``velocities`` (the
    command velocities, ray shooting; ``states`` then holds at most C_0, or the whole path to
    check).  Pose vectors are sorted ``(pose variable, value)`` pairs (missing variables are 0).
    """

    critical_point: str
    states: tuple[tuple[str, ...], ...] = ()
    virtual: tuple[tuple[VirtualConstraintSpec, ...], ...] = ()
    start: tuple[tuple[str, Fraction], ...] | None = None
    velocities: tuple[tuple[tuple[str, Fraction], ...], ...] = ()
    #: this PNT's own R_0 half-widths (else a chained PNT starts from the region the previous
    #: PNT ended in, see docs/verify.md)
    pose_error: tuple[tuple[str, Fraction], ...] | None = None
    #: the goal form: only the goal contact state is named and ``fmkernel plan`` searches the
    #: lattice for the path (:mod:`fmkernel.path_search`); ``states``, ``virtual``, ``start``
    #: and ``velocities`` are then empty
    goal: tuple[str, ...] | None = None
    #: the goal form's start state (None: ∅ for the first PNT, else the state the previous PNT
    #: ends in)
    start_state: tuple[str, ...] | None = None
    #: the goal form's limit on the candidate paths tried
    max_paths: int = DEFAULT_MAX_PATHS


@dataclass(frozen=True)
class VelocityDirectionSpec:
    """An entry of a direction table of ε_v: the lateral direction (pose components, sorted
    pairs) and its half-angle in radians (converted from degrees outward, see
    :func:`deg_to_rad_upper`)."""

    direction: tuple[tuple[str, Fraction], ...]
    angle_rad: Fraction


@dataclass(frozen=True)
class UncertaintySpec:
    """The ``[uncertainty]`` table: pose error bounds (half-widths of R_0 per pose variable,
    sorted pairs; missing = 0), the velocity error (a constant half-angle in radians, or a
    direction table) and the friction coefficient μ of the wrench constraints (paper §7)."""

    pose_error: tuple[tuple[str, Fraction], ...] = ()
    velocity_half_angle: Fraction | None = None
    velocity_table: tuple[VelocityDirectionSpec, ...] = ()
    mu: Fraction | None = None


def deg_to_rad_upper(deg: Fraction) -> Fraction:
    """A rational upper bound of ``deg · π / 180`` (interval arithmetic, about 1e-24 wide)."""
    import mpmath  # type: ignore[import-untyped]

    if deg == 0:
        return Fraction(0)
    old = mpmath.iv.prec
    mpmath.iv.prec = 90
    try:
        x = mpmath.iv.pi * mpmath.iv.mpf(deg.numerator) / (
            mpmath.iv.mpf(deg.denominator) * 180)
        sign, man, exp, _ = x._mpi_[1]
        q = Fraction(int(man)) * Fraction(2) ** int(exp)
        return -q if sign else q
    finally:
        mpmath.iv.prec = old


def _pose_vector(rd: _Reader, value: Any, where: str, planar: bool
                 ) -> tuple[tuple[str, Fraction], ...]:
    names = ("dx", "dz", "dtheta") if planar else ("dx", "dy", "dz", "rx", "ry", "rz")
    if isinstance(value, list):
        vec = _vec(rd, value, len(names), where)
        return tuple(sorted((n, q) for n, q in zip(names, vec, strict=True) if q != 0))
    tab = _table(rd, value, where)
    _check_keys(rd, tab, names, where, what="pose variable")
    return tuple(sorted((k, _num(rd, v, f"{where}.{k}")) for k, v in tab.items()))


def _angle(rd: _Reader, tab: Mapping[str, Any], where: str, deg_key: str, rad_key: str
           ) -> Fraction:
    if (deg_key in tab) == (rad_key in tab):
        raise rd.error(where, f"give exactly one of {deg_key} or {rad_key}",
                       fix=f"e.g. {deg_key} = 2")
    if deg_key in tab:
        a = _num(rd, tab[deg_key], f"{where}.{deg_key}")
        rad = deg_to_rad_upper(a)
        path = f"{where}.{deg_key}"
    else:
        rad = _num(rd, tab[rad_key], f"{where}.{rad_key}")
        path = f"{where}.{rad_key}"
    if not 0 <= rad < Fraction(314159, 200000):
        raise rd.error(path, "the velocity half-angle must lie in [0°, 90°)",
                       fix="give a non-negative angle below 90 degrees")
    return rad


def _uncertainty(rd: _Reader, value: Any, planar: bool) -> UncertaintySpec:
    tab = _table(rd, value, "uncertainty")
    _check_keys(rd, tab, _UNC_KEYS, "uncertainty")
    pose = _pose_vector(rd, tab["pose_error"], "uncertainty.pose_error", planar) \
        if "pose_error" in tab else ()
    for k, q in pose:
        if q < 0:
            raise rd.error(f"uncertainty.pose_error.{k}", f"negative pose error bound {_show(q)}",
                           fix="a pose error bound is a half-width >= 0")
    given = [k for k in ("velocity_error_deg", "velocity_error_rad", "velocity_error")
             if k in tab]
    if len(given) != 1:
        raise rd.error("uncertainty", "give exactly one of velocity_error_deg, "
                       "velocity_error_rad or a velocity_error direction table",
                       fix="e.g. velocity_error_deg = 2")
    half: Fraction | None = None
    table: list[VelocityDirectionSpec] = []
    if given[0] == "velocity_error":
        raw = tab["velocity_error"]
        if not isinstance(raw, list) or not raw:
            raise rd.error("uncertainty.velocity_error", "expected a non-empty array of tables",
                           fix='velocity_error = [{direction = {dx = 1}, angle_deg = 2}, ...]')
        for i, e in enumerate(raw):
            w = f"uncertainty.velocity_error[{i}]"
            e = _table(rd, e, w)
            _check_keys(rd, e, _VTAB_KEYS, w)
            d = _pose_vector(rd, _require(rd, e, "direction", w, "add direction = {dx = 1}"),
                             f"{w}.direction", planar)
            if not any(q != 0 for _, q in d):
                raise rd.error(f"{w}.direction", "zero direction",
                               fix="give a non-zero lateral direction")
            table.append(VelocityDirectionSpec(d, _angle(rd, e, w, "angle_deg", "angle_rad")))
    else:
        half = _angle(rd, tab, "uncertainty", "velocity_error_deg", "velocity_error_rad")
    mu = None
    if "mu" in tab:
        mu = _num(rd, tab["mu"], "uncertainty.mu")
        if mu < 0:
            raise rd.error("uncertainty.mu", f"negative friction coefficient {_show(mu)}",
                           fix="give mu >= 0")
    return UncertaintySpec(pose, half, tuple(table), mu)


def _contact_ref(rd: _Reader, value: Any, where: str) -> str:
    s = _str(rd, value, where).strip()
    if not s:
        raise rd.error(where, "empty contact reference",
                       fix='give a contact id ("P2") or a feature pair ("peg.V2 ~ slot.E6")')
    return s


def _vc(rd: _Reader, value: Any, where: str, planar: bool) -> VirtualConstraintSpec:
    tab = _table(rd, value, where)
    _check_keys(rd, tab, _VC_KEYS, where)
    if ("row" in tab) == ("contact" in tab):
        raise rd.error(where, "a virtual constraint needs exactly one of row (a named plane) "
                       "or contact (an existing contact's C-surface offset)",
                       fix='e.g. {row = {dx = 1}, d = 0.1} or {contact = "P3", offset = 0.1}')
    if "row" in tab:
        if "offset" in tab:
            raise rd.error(f"{where}.offset", "offset belongs to the contact form",
                           fix="use d for a named plane")
        row = _pose_vector(rd, tab["row"], f"{where}.row", planar)
        if not any(q != 0 for _, q in row):
            raise rd.error(f"{where}.row", "zero row", fix="give a non-zero coefficient")
        d = _num(rd, tab.get("d", 0), f"{where}.d")
        return VirtualConstraintSpec(row=row, d=d)
    if "d" in tab:
        raise rd.error(f"{where}.d", "d belongs to the named-plane form",
                       fix="use offset for a contact's C-surface")
    return VirtualConstraintSpec(contact=_contact_ref(rd, tab["contact"], f"{where}.contact"),
                                 offset=_num(rd, tab.get("offset", 0), f"{where}.offset"))


def _pnts(rd: _Reader, value: Any, planar: bool, cp_ids: Sequence[str] | None
          ) -> tuple[PNTSpec, ...]:
    if not isinstance(value, list) or not value:
        raise rd.error("pnt", "expected [[pnt]] tables (one per critical point)",
                       fix='write [[pnt]] with critical_point = "..." and states = [...]')
    out: list[PNTSpec] = []
    for i, raw in enumerate(value):
        w = f"pnt[{i}]"
        tab = _table(rd, raw, w)
        _check_keys(rd, tab, _PNT_KEYS, w)
        cp = _name(rd, _require(rd, tab, "critical_point", w, 'add critical_point = "rim"'),
                   f"{w}.critical_point", "critical point id")
        if cp_ids is not None and cp not in cp_ids:
            raise rd.error(f"{w}.critical_point", f"no critical point {cp!r}",
                           fix=_suggest(cp, list(cp_ids)) if cp_ids else
                           "declare [[critical_points]]")
        states: list[tuple[str, ...]] = []
        if "states" in tab:
            sr = tab["states"]
            if not isinstance(sr, list) or not sr:
                raise rd.error(f"{w}.states", "expected a non-empty array of contact states",
                               fix='states = [[], ["peg.V2 ~ slot.E6"]]')
            for j, st in enumerate(sr):
                if not isinstance(st, list):
                    raise rd.error(f"{w}.states[{j}]", "a contact state is an array of contact "
                                   "references", fix='e.g. ["P1", "peg.V2 ~ slot.E6"]')
                states.append(tuple(_contact_ref(rd, c, f"{w}.states[{j}][{k}]")
                                    for k, c in enumerate(st)))
        own: tuple[tuple[str, Fraction], ...] | None = None
        if "pose_error" in tab:
            own = _pose_vector(rd, tab["pose_error"], f"{w}.pose_error", planar)
            for k, q in own:
                if q < 0:
                    raise rd.error(f"{w}.pose_error.{k}", f"negative pose error bound {_show(q)}",
                                   fix="give half-widths >= 0")
        if "goal" in tab:
            out.append(_goal_pnt(rd, tab, w, cp, own))
            continue
        for key in ("start_state", "max_paths"):
            if key in tab:
                raise rd.error(f"{w}.{key}", f"{key} belongs to the goal form",
                               fix="add goal = [...] (the goal contact state), or remove "
                                   f"{key}")
        rays = "start" in tab or "velocities" in tab
        if rays and "virtual" in tab:
            raise rd.error(w, "give either virtual constraints or start + velocities, not both",
                           fix="remove one of the two forms")
        if rays:
            if "start" not in tab or "velocities" not in tab:
                raise rd.error(w, "the ray form needs both start (dX_0) and velocities",
                               fix="add start = {dx = ...} and velocities = [{dz = -1}, ...]")
            vr = tab["velocities"]
            if not isinstance(vr, list) or not vr:
                raise rd.error(f"{w}.velocities", "expected a non-empty array of velocities",
                               fix="velocities = [{dz = -1}]")
            vels = tuple(_pose_vector(rd, v, f"{w}.velocities[{j}]", planar)
                         for j, v in enumerate(vr))
            for j, v in enumerate(vels):
                if not any(q != 0 for _, q in v):
                    raise rd.error(f"{w}.velocities[{j}]", "zero command velocity",
                                   fix="give a non-zero velocity")
            out.append(PNTSpec(cp, tuple(states), (),
                               _pose_vector(rd, tab["start"], f"{w}.start", planar), vels,
                               pose_error=own))
            continue
        if "virtual" not in tab:
            raise rd.error(w, "a PNT needs virtual constraints or start + velocities",
                           fix="add virtual = [[...], ...] (one list per state) or the ray form")
        if len(states) < 2:
            raise rd.error(f"{w}.states", "the virtual-constraint form needs at least two "
                           "contact states", fix='states = [[], ["P1"]]')
        vr = tab["virtual"]
        if not isinstance(vr, list) or len(vr) != len(states):
            raise rd.error(f"{w}.virtual", f"expected one array of virtual constraints per "
                           f"state ({len(states)})", fix="virtual = [[{row = {dx = 1}, d = 0}]]")
        virt = []
        for j, lst in enumerate(vr):
            if not isinstance(lst, list):
                raise rd.error(f"{w}.virtual[{j}]", "expected an array of virtual constraints",
                               fix="[{row = {dx = 1}, d = 0}]")
            virt.append(tuple(_vc(rd, c, f"{w}.virtual[{j}][{k}]", planar)
                              for k, c in enumerate(lst)))
        out.append(PNTSpec(cp, tuple(states), tuple(virt), pose_error=own))
    return tuple(out)


def _refs(rd: _Reader, value: Any, where: str, *, empty: bool) -> tuple[str, ...]:
    if not isinstance(value, list) or (not value and not empty):
        raise rd.error(where, "expected a non-empty array of contact references" if not empty
                       else "expected an array of contact references",
                       fix='e.g. ["P1", "peg.V2 ~ slot.E6"]')
    refs = tuple(_contact_ref(rd, c, f"{where}[{k}]") for k, c in enumerate(value))
    for k, r in enumerate(refs):
        if r in refs[:k]:
            raise rd.error(f"{where}[{k}]", f"contact {r!r} is named twice",
                           fix="name each contact of the state once")
    return refs


def _goal_pnt(rd: _Reader, tab: Mapping[str, Any], w: str, cp: str,
              own: tuple[tuple[str, Fraction], ...] | None) -> PNTSpec:
    """The goal form of ``[[pnt]]``: ``goal`` (+ ``start_state``, ``max_paths``)."""
    for key in ("states", "virtual", "start", "velocities"):
        if key in tab:
            raise rd.error(f"{w}.{key}", f"give either goal (the path is searched) or {key}, "
                           "not both", fix=f"remove {key} to let fmkernel plan search the "
                           "path, or remove goal")
    goal = _refs(rd, tab["goal"], f"{w}.goal", empty=False)
    start = None
    if "start_state" in tab:
        start = _refs(rd, tab["start_state"], f"{w}.start_state", empty=True)
    mp = DEFAULT_MAX_PATHS
    if "max_paths" in tab:
        raw = tab["max_paths"]
        if isinstance(raw, bool) or not isinstance(raw, int) or raw < 1:
            raise rd.error(f"{w}.max_paths", f"max_paths = {raw!r} is not a positive integer",
                           fix=f"give the number of candidate paths to try, e.g. "
                               f"max_paths = {DEFAULT_MAX_PATHS}")
        mp = raw
    return PNTSpec(cp, pose_error=own, goal=goal, start_state=start, max_paths=mp)


def _pnt_toml(p: PNTSpec) -> list[str]:
    out = ["\n[[pnt]]", f"critical_point = {_toml_value(p.critical_point)}"]
    if p.goal is not None:
        out.append(f"goal = {_toml_value(list(p.goal))}")
        if p.start_state is not None:
            out.append(f"start_state = {_toml_value(list(p.start_state))}")
        if p.max_paths != DEFAULT_MAX_PATHS:
            out.append(f"max_paths = {p.max_paths}")
    if p.states:
        out.append(f"states = {_toml_value([list(s) for s in p.states])}")
    if p.start is not None:
        out.append(f"start = {_toml_value(dict(p.start))}")
        out.append(f"velocities = {_toml_value([dict(v) for v in p.velocities])}")
    if p.virtual:
        lists = []
        for lst in p.virtual:
            items = []
            for c in lst:
                if c.contact is not None:
                    items.append({"contact": c.contact, "offset": c.offset})
                else:
                    items.append({"row": dict(c.row), "d": c.d})
            lists.append(items)
        out.append(f"virtual = {_toml_value(lists)}")
    if p.pose_error is not None:
        out.append(f"pose_error = {_toml_value(dict(p.pose_error))}")
    return out


def _uncertainty_toml(u: UncertaintySpec) -> list[str]:
    out = ["\n[uncertainty]"]
    if u.pose_error:
        out.append(f"pose_error = {_toml_value(dict(u.pose_error))}")
    if u.velocity_half_angle is not None:
        out.append(f"velocity_error_rad = {_toml_value(u.velocity_half_angle)}")
    if u.velocity_table:
        out.append("velocity_error = " + _toml_value(
            [{"direction": dict(e.direction), "angle_rad": e.angle_rad}
             for e in u.velocity_table]))
    if u.mu is not None:
        out.append(f"mu = {_toml_value(u.mu)}")
    return out


def loads_plan(text: str, *, source: str = "<plan>", base_dir: str | Path | None = None) -> Plan:
    """Parse and validate plan-file text.

    Parameters
    ----------
    text : str
        TOML text.
    source : str
        The file name used in messages.
    base_dir : path, optional
        Directory that relative mesh paths are resolved against (default: the current one).

    Raises
    ------
    InputError
        With the file, line, field and fix for any problem of the file itself (syntax, keys,
        types, non-finite numbers, negative clearance, non-positive tolerance bound, duplicate
        names, missing parts).  Problems that need the parts (unknown features, interpenetration)
        are found by :func:`load_assembly`.
    """
    rd = _Reader(text, source)
    base = Path(base_dir) if base_dir is not None else Path(".")
    try:
        doc = tomllib.loads(text, parse_float=decimal.Decimal)
    except decimal.DecimalException:
        raise InputError("a number in the file is out of range", source=source,
                         fix="give numbers between 1e-30 and 1e15 in magnitude") from None
    except RecursionError:
        raise InputError("arrays or tables are nested too deeply", source=source,
                         fix="a plan nests at most a few levels (see docs/plan-format.md)"
                         ) from None
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        line = _syntax_line(text, msg)
        src = f"{source}:{line}" if line else source
        raise InputError(f"TOML syntax error: {msg}", source=src,
                         fix="correct the TOML syntax at that line") from None
    for k in doc:
        if k in RESERVED_TABLES:
            raise rd.error(k, f"table [{k}] is reserved for {RESERVED_TABLES[k]}, which this "
                           "version of fmkernel does not implement yet",
                           fix=f"remove [{k}] (see docs/plan-format.md, reserved tables)")
    _check_keys(rd, doc, _TOP_KEYS, "", what="top-level key or table")

    title = _str(rd, doc["title"], "title") if "title" in doc else ""
    units = _str(rd, doc.get("units", "mm"), "units")
    if units not in UNITS:
        raise rd.error("units", f"unknown unit {units!r}", fix=_suggest(units, list(UNITS)))
    planar = _bool(rd, doc["planar"], "planar") if "planar" in doc else False
    parts = _parts(rd, _require(rd, doc, "parts", "parts",
                                "add [parts.<name>] tables for the moving and stationary part"),
                   base, planar)
    ref = (_point(rd, doc["reference_point"], "reference_point", planar)
           if "reference_point" in doc else _ZERO3)

    trajectory: tuple[Pose, ...] = ()
    if "trajectory" in doc:
        tr = _table(rd, doc["trajectory"], "trajectory")
        _check_keys(rd, tr, _TRAJ_KEYS, "trajectory")
        poses = _require(rd, tr, "poses", "trajectory", "add poses = [{translation = [...]}, ...]")
        if not isinstance(poses, list) or not poses:
            raise rd.error("trajectory.poses", "expected a non-empty array of poses",
                           fix="poses = [{translation = [0, 0, 10]}, {translation = [0, 0, 0]}]")
        trajectory = tuple(_pose(rd, p, f"trajectory.poses[{i}]", planar)
                           for i, p in enumerate(poses))

    cps: list[CriticalPointSpec] = []
    auto = False
    raw_cp = _require(rd, doc, "critical_points", "critical_points",
                      'add [[critical_points]] tables (id, pose or at) or critical_points = "auto"')
    if isinstance(raw_cp, str):
        if raw_cp != "auto":
            raise rd.error("critical_points", f"unknown value {raw_cp!r}",
                           fix='write critical_points = "auto" or [[critical_points]] tables')
        if len(trajectory) < 2:
            raise rd.error("critical_points", '"auto" needs a trajectory of at least two poses',
                           fix="add [trajectory] poses, or give [[critical_points]] explicitly")
        auto = True
    elif isinstance(raw_cp, list) and raw_cp:
        for i, c in enumerate(raw_cp):
            where = f"critical_points[{i}]"
            c = _table(rd, c, where)
            _check_keys(rd, c, _CP_KEYS, where)
            cid = _name(rd, _require(rd, c, "id", where, 'add id = "rim"'), f"{where}.id",
                        "critical point id")
            if any(x.id == cid for x in cps):
                raise rd.error(f"{where}.id", f"duplicate critical point id {cid!r}",
                               fix="give every critical point a unique id")
            if ("pose" in c) == ("at" in c):
                raise rd.error(where, "a critical point needs exactly one of pose or at",
                               fix="give pose = {translation = [...]} or at = <trajectory index>")
            legal_radius = None
            if "legal_radius" in c:
                legal_radius = _num(rd, c["legal_radius"], f"{where}.legal_radius")
                if legal_radius <= 0:
                    raise rd.error(f"{where}.legal_radius",
                                   f"legal_radius = {_show(legal_radius)} is not positive",
                                   fix="give LEGAL's neighbourhood radius in plan length units, "
                                   "e.g. legal_radius = 0.1, or drop the key for the automatic "
                                   "one")
            if "pose" in c:
                cps.append(CriticalPointSpec(id=cid, pose=_pose(rd, c["pose"], f"{where}.pose",
                                                                planar),
                                             legal_radius=legal_radius))
            else:
                at = _num(rd, c["at"], f"{where}.at")
                if not trajectory:
                    raise rd.error(f"{where}.at", "at refers to the trajectory, which is missing",
                                   fix="add [trajectory] poses, or give pose instead of at")
                if not 0 <= at <= len(trajectory) - 1:
                    raise rd.error(f"{where}.at", f"at = {_show(at)} is outside the trajectory "
                                   f"(0 .. {len(trajectory) - 1})",
                                   fix="give a pose index or parameter within the trajectory")
                cps.append(CriticalPointSpec(id=cid, at=at, legal_radius=legal_radius))
    else:
        raise rd.error("critical_points", "expected [[critical_points]] tables or \"auto\"",
                       fix='add [[critical_points]] with id and pose, or critical_points = "auto"')

    clearances = []
    raw = doc.get("clearances", [])
    if not isinstance(raw, list):
        raise rd.error("clearances", "expected [[clearances]] tables",
                       fix='write [[clearances]] with features = "..." and dc = ...')
    for i, c in enumerate(raw):
        where = f"clearances[{i}]"
        c = _table(rd, c, where)
        _check_keys(rd, c, _CLEAR_KEYS, where)
        feats = _selectors(rd, _require(rd, c, "features", where, 'add features = "hole.wall_*"'),
                           f"{where}.features")
        dc = _num(rd, _require(rd, c, "dc", where, "add dc = 0.01"), f"{where}.dc")
        if dc < 0:
            raise rd.error(f"{where}.dc", f"negative clearance {_show(dc)}",
                           fix="a clearance is a recession dc >= 0; to make a face grow use a "
                           "tolerance variable")
        clearances.append(ClearanceSpec(features=feats, dc=dc))

    tolerances: list[ToleranceSpec] = []
    raw = doc.get("tolerances", [])
    if not isinstance(raw, list):
        raise rd.error("tolerances", "expected [[tolerances]] tables",
                       fix='write [[tolerances]] with name, bound and displaces')
    for i, c in enumerate(raw):
        where = f"tolerances[{i}]"
        c = _table(rd, c, where)
        _check_keys(rd, c, _TOL_KEYS, where)
        name = _name(rd, _require(rd, c, "name", where, 'add name = "tau_w"'), f"{where}.name",
                     "tolerance name")
        if name in _POSE_NAMES:
            raise rd.error(f"{where}.name", f"{name!r} is a pose variable name",
                           fix=f"choose a name other than {', '.join(_POSE_NAMES)}")
        if any(t.name == name for t in tolerances):
            raise rd.error(f"{where}.name", f"duplicate tolerance name {name!r}",
                           fix="give every tolerance variable a unique name")
        bound = _num(rd, _require(rd, c, "bound", where, "add bound = 0.002"), f"{where}.bound")
        if bound <= 0:
            raise rd.error(f"{where}.bound",
                           f"tolerance bound must be positive, got {_show(bound)}",
                           fix="give the half-width ε > 0 of |τ| <= ε")
        disp_raw = _require(rd, c, "displaces", where,
                            'add displaces = [{feature = "hole.wall_xp", offset = 1.0}]')
        if not isinstance(disp_raw, list) or not disp_raw:
            raise rd.error(f"{where}.displaces", "expected a non-empty array of tables",
                           fix='displaces = [{feature = "hole.wall_xp", offset = 1.0}]')
        disps = []
        for j, d in enumerate(disp_raw):
            dw = f"{where}.displaces[{j}]"
            d = _table(rd, d, dw)
            _check_keys(rd, d, _DISP_KEYS, dw)
            feat = _str(rd, _require(rd, d, "feature", dw, 'add feature = "hole.wall_xp"'),
                        f"{dw}.feature")
            if ("offset" in d) == ("direction" in d):
                raise rd.error(dw, "give exactly one of offset (faces) or direction "
                               "(vertices, edges)", fix="e.g. offset = 1.0")
            if "offset" in d:
                off = _num(rd, d["offset"], f"{dw}.offset")
                if off == 0:
                    raise rd.error(f"{dw}.offset", "offset 0 displaces nothing",
                                   fix="give a non-zero offset or remove the entry")
                disps.append(Displacement(feature=feat, offset=off))
            else:
                dvec = _point(rd, d["direction"], f"{dw}.direction", planar)
                if all(v == 0 for v in dvec):
                    raise rd.error(f"{dw}.direction", "zero direction displaces nothing",
                                   fix="give a non-zero direction or remove the entry")
                disps.append(Displacement(feature=feat, direction=dvec))
        tolerances.append(ToleranceSpec(name=name, bound=bound, displaces=tuple(disps)))

    pnts = _pnts(rd, doc["pnt"], planar, None if auto else [c.id for c in cps]) \
        if "pnt" in doc else ()
    unc = _uncertainty(rd, doc["uncertainty"], planar) if "uncertainty" in doc else None
    return Plan(source=source, units=units, planar=planar, reference_point=ref, parts=parts,
                trajectory=trajectory, critical_points=tuple(cps), critical_auto=auto,
                clearances=tuple(clearances), tolerances=tuple(tolerances), title=title,
                text=text, pnt=pnts, uncertainty=unc)


def _syntax_line(text: str, msg: str) -> int | None:
    m = re.search(r"at line (\d+)", msg)
    if m:
        return int(m.group(1))
    if "overwrite" in msg or "already" in msg:
        # tomllib reports duplicate keys "at end of document": find the second definition.
        section = ""
        seen: set[tuple[str, str]] = set()
        for i, ln in enumerate(text.splitlines()):
            hm = _HEADER_RE.match(ln)
            if hm:
                section = _norm_key(hm.group(2)) + (f"@{i}" if hm.group(1) == "[[" else "")
                if hm.group(1) == "[" and (section, "") in seen:
                    return i + 1
                seen.add((section, ""))
                continue
            km = re.match(r"^\s*([A-Za-z0-9_\-\"'.]+)\s*=", ln)
            if km:
                key = (section, _norm_key(km.group(1)))
                if key in seen:
                    return i + 1
                seen.add(key)
    return None


def load_plan(path: str | Path) -> Plan:
    """Read and validate a plan file (see :func:`loads_plan`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("plan file not found", source=str(path),
                         fix="check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the plan file: {exc}", source=str(path),
                         fix="give a readable UTF-8 TOML file") from None
    return loads_plan(text, source=str(path), base_dir=p.parent)


# ------------------------------------------------------------------------------------------------
# Writing (round trip)
# ------------------------------------------------------------------------------------------------
def _toml_num(q: Fraction) -> str:
    """Exact TOML text of a rational: a decimal when it terminates, else a "p/q" string."""
    q = Fraction(q)
    if q.denominator == 1:
        return str(q.numerator)
    d = q.denominator
    twos = fives = 0
    while d % 2 == 0:
        d //= 2
        twos += 1
    while d % 5 == 0:
        d //= 5
        fives += 1
    if d != 1:
        return f'"{q.numerator}/{q.denominator}"'
    digits = max(twos, fives)
    scaled = q * 10**digits
    assert scaled.denominator == 1
    n = abs(scaled.numerator)
    s = str(n).rjust(digits + 1, "0")
    text = f"{s[:-digits]}.{s[-digits:]}"
    return ("-" if q < 0 else "") + text


def _show(q: Fraction) -> str:
    """A number for messages: its decimal when it terminates, else p/q."""
    return _toml_num(q).strip('"')


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, Fraction | int):
        return _toml_num(Fraction(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, tuple | list):
        if v and all(isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str) for x in v):
            return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v) + "}"
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _pose_value(pose: Pose, planar: bool) -> str:
    d = pose.to_toml_value()
    if planar:
        d["translation"] = [pose.translation[0], pose.translation[2]]
    return _toml_value(d)


def dumps_plan(plan: Plan) -> str:
    """TOML text that :func:`loads_plan` reads back into an equal :class:`Plan` (numbers exact;
    rotations written as matrices; mesh paths absolute)."""
    out: list[str] = []
    if plan.title:
        out.append(f"title = {_toml_value(plan.title)}")
    out.append(f"units = {_toml_value(plan.units)}")
    out.append(f"planar = {_toml_value(plan.planar)}")
    ref: list[Fraction] = list(plan.reference_point)
    if plan.planar:
        ref = [ref[0], ref[2]]
    out.append(f"reference_point = {_toml_value(ref)}")
    if plan.critical_auto:
        out.append('critical_points = "auto"')
    for p in plan.parts:
        out.append(f"\n[parts.{p.name}]")
        out.append(f"role = {_toml_value(p.role)}")
        if p.file is not None:
            out.append(f"file = {_toml_value(p.file)}")
            out.append(f"scale = {_toml_value(p.scale)}")
            if p.units is not None:
                out.append(f"units = {_toml_value(p.units)}")
            out.append(f"repair = {_toml_value(p.repair)}")
        else:
            out.append(f"generator = {_toml_value(p.generator)}")
            for k, v in p.params:
                out.append(f"{k} = {_toml_value(v)}")
        out.append(f"pose = {_pose_value(p.pose, plan.planar)}")
    if plan.trajectory:
        out.append("\n[trajectory]")
        out.append("poses = [")
        out.extend(f"  {_pose_value(q, plan.planar)}," for q in plan.trajectory)
        out.append("]")
    for c in plan.critical_points:
        out.append("\n[[critical_points]]")
        out.append(f"id = {_toml_value(c.id)}")
        if c.pose is not None:
            out.append(f"pose = {_pose_value(c.pose, plan.planar)}")
        else:
            assert c.at is not None
            out.append(f"at = {_toml_value(c.at)}")
        if c.legal_radius is not None:
            out.append(f"legal_radius = {_toml_value(c.legal_radius)}")
    for cl in plan.clearances:
        out.append("\n[[clearances]]")
        out.append(f"features = {_toml_value(list(cl.features))}")
        out.append(f"dc = {_toml_value(cl.dc)}")
    for t in plan.tolerances:
        out.append("\n[[tolerances]]")
        out.append(f"name = {_toml_value(t.name)}")
        out.append(f"bound = {_toml_value(t.bound)}")
        items = []
        for d in t.displaces:
            if d.offset is not None:
                items.append({"feature": d.feature, "offset": d.offset})
            else:
                assert d.direction is not None
                dv = list(d.direction)
                items.append({"feature": d.feature,
                              "direction": [dv[0], dv[2]] if plan.planar else dv})
        out.append(f"displaces = {_toml_value(items)}")
    if plan.uncertainty is not None:
        out.extend(_uncertainty_toml(plan.uncertainty))
    for pn in plan.pnt:
        out.extend(_pnt_toml(pn))
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------------------------------
# Assembly
# ------------------------------------------------------------------------------------------------
def _plan_error(plan: Plan, field_path: str, message: str, fix: str | None = None
                ) -> InputError:
    """An InputError for a plan field, with the line when the plan text locates it."""
    return _Reader(plan.text, plan.source).error(field_path, message, fix)


def _relocate(plan: Plan, exc: InputError, field_prefix: str | None = None) -> InputError:
    """``exc`` with the plan as its source (plus the line of its field) unless it names another
    file (a mesh)."""
    exc = exc.with_context(field_prefix=field_prefix)
    if exc.source and exc.source != plan.source:
        return exc
    line = _locate(plan.text.splitlines(), exc.field) if exc.field and plan.text else None
    src = f"{plan.source}:{line}" if line else plan.source
    return InputError(exc.message, source=src, field=exc.field, fix=exc.fix)


def _build_part(plan: Plan, spec: PartSpec) -> Any:
    where = f"parts.{spec.name}"
    if spec.file is not None:
        try:
            from .parts import load_part
        except ImportError as exc:
            raise InputError(f"the part loader (fmkernel.parts) is not built yet: {exc}",
                             source=plan.source, field=where,
                             fix="install a version of fmkernel with fmkernel.parts") from None
        factor = spec.scale * UNITS[spec.units or plan.units] / UNITS[plan.units]
        if not Path(spec.file).exists():
            raise _relocate(plan, InputError(
                f"mesh file not found: {spec.file}", source=plan.source, field=f"{where}.file",
                             fix="give a path relative to the plan file, or an absolute path"))
        try:
            part = load_part(spec.file, spec.name, scale=float(factor), repair=spec.repair)
        except InputError as exc:
            raise _relocate(plan, exc, where) from None
    else:
        try:
            from .generators import build_part
        except ImportError as exc:
            raise InputError(f"the part generators (fmkernel.generators) are not built yet: "
                             f"{exc}", source=plan.source, field=where,
                             fix="install a version of fmkernel with fmkernel.generators"
                             ) from None
        params = {k: _plain(v) for k, v in spec.params}
        assert spec.generator is not None
        try:
            part = build_part(spec.generator, params, spec.name, where)
        except InputError as exc:
            raise _relocate(plan, exc) from None
    if bool(getattr(part, "planar", False)) != plan.planar:
        raise _relocate(plan, InputError(
            f"part {spec.name!r} is {'planar' if part.planar else 'a 3-D solid'} but the plan "
            f"has planar = {'true' if plan.planar else 'false'}", source=plan.source,
            field=where, fix="use planar generators with planar = true, 3-D parts otherwise"))
    if spec.pose != Pose():
        part = part.transformed(spec.pose.R, spec.pose.t)
    return part


def _plain(v: Any) -> Any:
    """Generator parameters as plain Python values (floats for non-integers)."""
    if isinstance(v, Fraction):
        return int(v) if v.denominator == 1 else float(v)
    if isinstance(v, tuple):
        if v and all(isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str) for x in v):
            return {k: _plain(x) for k, x in v}
        return [_plain(x) for x in v]
    return v


def _select(plan: Plan, parts: Sequence[Any], selector: str, where: str) -> list[tuple[Any, str]]:
    """(part, feature name) pairs a selector matches.  A selector starting with a part name and a
    dot searches that part only; otherwise (``*.F1``) both."""
    named = [p for p in parts if selector.startswith(p.name + ".")]
    if not named and "." in selector and not any(ch in selector.split(".")[0] for ch in "*?["):
        prefix = selector.split(".")[0]
        close = difflib.get_close_matches(prefix, [p.name for p in parts], n=1)
        raise _relocate(plan, InputError(
            f"selector {selector!r}: there is no part {prefix!r} (the parts are "
            f"{', '.join(p.name for p in parts)})", source=plan.source, field=where,
            fix=(f"did you mean {close[0]}.{selector.split('.', 1)[1]}? " if close else "")
            + "feature names start with the part name"))
    search = named or list(parts)
    hits: list[tuple[Any, str]] = []
    errors: list[InputError] = []
    for part in search:
        try:
            names = part.select(selector)
        except InputError as exc:
            errors.append(exc)
            continue
        for n in names:
            n = n if isinstance(n, str) else n.name
            hits.append((part, n))
    if not hits:
        if len(errors) == 1:
            raise _relocate(plan, InputError(errors[0].message, source=plan.source,
                                             field=where, fix=errors[0].fix))
        raise _relocate(plan, InputError(
            f"selector {selector!r} matches no feature of "
            f"{' or '.join(p.name for p in search)}", source=plan.source, field=where,
            fix="use feature names such as peg.F3, block.wall_xp or a glob such as "
            "block.wall_*"))
    return hits


def _is_face(part: Any, name: str, planar: bool) -> bool:
    feat = part.feature(name)
    if planar:
        return type(feat).__name__ == "Edge"
    return type(feat).__name__ == "Face"


def _canonical(part: Any, name: str) -> str:
    return str(part.feature(name).name)


def load_assembly(plan: Plan, *, check_poses: bool = True) -> Assembly:
    """Build the parts of a plan, resolve its selectors and place its critical points.

    Parameters
    ----------
    plan : Plan
    check_poses : bool
        Check every trajectory pose and critical point for interpenetration of the parts
        (:func:`fmkernel.critical.interpenetration`).

    Raises
    ------
    InputError
        Unknown feature or selector (with close names), a clearance or offset on something that
        is not a face, a selector matching no feature, errors of the part loader (not closed,
        zero-length edge, unknown generator parameter), an interpenetrating pose, or
        ``"auto"`` critical points that find nothing.
    """
    from . import critical

    moving = _build_part(plan, plan.moving)
    stationary = _build_part(plan, plan.stationary)
    parts = (moving, stationary)
    kind = "edge (planar faces are edges)" if plan.planar else "face"

    clearance: dict[str, Fraction] = {}
    for i, cl in enumerate(plan.clearances):
        where = f"clearances[{i}].features"
        for sel in cl.features:
            for part, name in _select(plan, parts, sel, where):
                if not _is_face(part, name, plan.planar):
                    raise _relocate(plan, InputError(
                                     f"clearances apply to faces; {name!r} is not a {kind}",
                                     source=plan.source, field=where,
                                     fix="select faces only (vertex and edge clearances follow "
                                     "from their faces)"))
                key = _canonical(part, name)
                if key in clearance:
                    raise _relocate(plan, InputError(f"face {key!r} is given a clearance twice",
                                     source=plan.source, field=where,
                                     fix="give each face at most one clearance"))
                clearance[key] = cl.dc

    t = len(plan.tolerances)
    face_offsets: dict[str, np.ndarray] = {}
    directions: dict[str, np.ndarray] = {}
    for k, tol in enumerate(plan.tolerances):
        for j, d in enumerate(tol.displaces):
            where = f"tolerances[{k}].displaces[{j}].feature"
            for part, name in _select(plan, parts, d.feature, where):
                key = _canonical(part, name)
                if d.offset is not None:
                    if not _is_face(part, name, plan.planar):
                        raise _relocate(plan, InputError(
                            f"offset moves a face along its normal; {name!r} is not a {kind}",
                            source=plan.source, field=where,
                            fix="select faces, or give direction = [x, y, z] for vertices "
                            "and edges"))
                    vec = face_offsets.setdefault(key, np.zeros(t))
                    vec[k] += float(d.offset)
                else:
                    assert d.direction is not None
                    if not plan.planar and _is_face(part, name, plan.planar):
                        raise _relocate(plan, InputError(
                            f"direction moves a vertex or an edge; {name!r} is a face",
                            source=plan.source, field=where,
                            fix="give offset = m for faces (the face moves by m·τ along its "
                            "outward normal)"))
                    mat = directions.setdefault(key, np.zeros((3, t)))
                    mat[:, k] += [float(v) for v in d.direction]
    for arr in (*face_offsets.values(), *directions.values()):
        arr.flags.writeable = False

    asm = Assembly(plan=plan, moving=moving, stationary=stationary, critical_points=(),
                   face_offsets=face_offsets, directions=directions, clearance=clearance)
    if check_poses:
        critical.check_trajectory(asm)
    cps = critical.critical_points_of(asm)
    asm = Assembly(plan=plan, moving=moving, stationary=stationary, critical_points=tuple(cps),
                   face_offsets=face_offsets, directions=directions, clearance=clearance)
    if check_poses:
        critical.check_critical_points(asm)
    return asm


# ------------------------------------------------------------------------------------------------
# Contacts at a critical point
# ------------------------------------------------------------------------------------------------
def _owned(part: Any, names: Mapping[str, Any]) -> dict[str, Any]:
    prefix = part.name + "."
    return {k: v for k, v in names.items() if k.startswith(prefix)}


def _exact_normal(part: Any, name: str) -> np.ndarray:
    """A face's (planar: an edge's) outward unit normal as exact rationals: the Newell normal of
    the exactly read polygon (planar: the edge's perpendicular) made a rational unit vector
    (:func:`fmkernel.exact_geometry.rational_unit_vector`, exact for axis-aligned geometry)."""
    from .exact_geometry import exact_vector, rational_unit_vector

    feat = part.feature(name)
    if part.planar:
        p0, p1 = exact_vector(feat.p0), exact_vector(feat.p1)
        d = [p1[2] - p0[2], p0[0] - p1[0]]
        if float(d[0]) * float(feat.normal[0]) + float(d[1]) * float(feat.normal[2]) < 0:
            d = [-d[0], -d[1]]
        n2, _ = rational_unit_vector(d)
        return np.array([n2[0], Fraction(0), n2[1]], dtype=object)
    loop = [exact_vector(q) for q in feat.polygon]
    k = len(loop)
    d3 = [sum((loop[i][a] * loop[(i + 1) % k][b] - loop[i][b] * loop[(i + 1) % k][a]
               for i in range(k)), Fraction(0)) for a, b in ((1, 2), (2, 0), (0, 1))]
    if sum(float(x) * float(y) for x, y in zip(d3, feat.normal, strict=True)) < 0:
        d3 = [-x for x in d3]
    n3, _ = rational_unit_vector(d3)
    return np.array(n3, dtype=object)


def _solve_min_norm(N: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """pinv(N) @ rhs exactly when N (k, 3) has full row rank (k <= 3) or full column rank
    (k >= 3): Nᵀ (N Nᵀ)⁻¹ rhs, resp. (Nᵀ N)⁻¹ Nᵀ rhs.  None if N is rank deficient."""
    from .numbers import fmpq_mat_to_array, to_fmpq_mat

    A = to_fmpq_mat(N)
    B = to_fmpq_mat(rhs)
    At = A.transpose()
    try:
        if N.shape[0] <= 3:
            X = At * (A * At).inv() * B
        else:
            X = (At * A).inv() * At * B
    except ZeroDivisionError:
        return None
    return fmpq_mat_to_array(X)


def exact_face_offset_displacements(part: Any, offsets: Mapping[str, Sequence[Fraction]]
                                    ) -> dict[str, np.ndarray]:
    """:func:`fmkernel.parts.face_offset_displacements` in exact rationals (object arrays).

    The same model (faces move by m·τ along their normals; a vertex by the minimum-norm
    solution of its incident planes, an edge line from its two faces), solved exactly with
    rational unit normals (:func:`_exact_normal`).  A rank-deficient vertex falls back to the
    float solution, read exactly.
    """
    from .exact_geometry import exact_from_float
    from .parts import face_offset_displacements

    ms = {part.feature(k).name: np.array(list(v), dtype=object) for k, v in offsets.items()}
    if not ms:
        return {}
    t = len(next(iter(ms.values())))
    zero = np.array([Fraction(0)] * t, dtype=object)
    normals: dict[str, np.ndarray] = {}

    def normal(name: str) -> np.ndarray:
        if name not in normals:
            normals[name] = _exact_normal(part, name)
        return normals[name]

    out: dict[str, np.ndarray] = {}
    fallback: dict[str, np.ndarray] | None = None
    if part.planar:
        for en, m in ms.items():
            out[en] = np.outer(normal(en), m)
        groups = [(v.name, v.edges) for v in part.vertices]
    else:
        out.update(ms)
        groups = [(v.name, v.faces) for v in part.vertices] + [(e.name, e.faces)
                                                               for e in part.edges]
    for name, feats in groups:
        if not any(f in ms for f in feats):
            continue
        N = np.array([list(normal(f)) for f in feats], dtype=object)
        rhs = np.array([list(ms.get(f, zero)) for f in feats], dtype=object)
        M = _solve_min_norm(N, rhs)
        if M is None:
            if fallback is None:
                fallback = face_offset_displacements(
                    part, {k: np.array([float(x) for x in v]) for k, v in ms.items()})
            M = np.vectorize(lambda x: exact_from_float(float(x)), otypes=[object])(
                fallback[name])
        out[name] = M
    return out


def feature_displacements(asm: Assembly, pose: Pose, mode: Any
                          ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Tolerance displacements and clearance offsets of every affected feature, world frame.

    Parameters
    ----------
    asm : Assembly
    pose : Pose
        The moving part's pose at the critical point.
    mode : Mode
        Float: :func:`fmkernel.parts.face_offset_displacements` on the posed parts.  Exact:
        :func:`exact_face_offset_displacements` with the plan's exact numbers.

    Returns
    -------
    displacements : dict
        Feature name → (t,) face offset vector m (offset m·τ along the outward normal), or
        (3, t) matrix M (displacement M τ) for vertices and edges (planar: for edges too).
        Explicit ``direction`` displacements are added (moving part: rotated by the pose).
    clearances : dict
        The same shapes with one column: a face receding by dc has offset −dc.
    """
    from .numbers import Mode
    from .parts import face_offset_displacements

    exact = mode is Mode.EXACT
    t = len(asm.plan.tolerances)
    moving_world = asm.moving_at(pose)
    offsets: dict[str, list[Fraction]] = {}
    directions: dict[str, np.ndarray] = {}
    for k, tol in enumerate(asm.plan.tolerances):
        for d in tol.displaces:
            for part in (asm.moving, asm.stationary):
                try:
                    names = part.select(d.feature)
                except InputError:
                    continue
                for n in names:
                    if d.offset is not None:
                        offsets.setdefault(n, [Fraction(0)] * t)[k] += d.offset
                    else:
                        assert d.direction is not None
                        mat = directions.setdefault(
                            n, np.array([[Fraction(0)] * t for _ in range(3)], dtype=object))
                        for i in range(3):
                            mat[i, k] += d.direction[i]
    disp: dict[str, Any] = {}
    clear: dict[str, Any] = {}
    for part, world in ((asm.moving, moving_world), (asm.stationary, asm.stationary)):
        offs = _owned(part, offsets)
        cls = {k: [-v] for k, v in _owned(part, asm.clearance).items()}
        if exact:
            disp.update(exact_face_offset_displacements(world, offs))
            clear.update(exact_face_offset_displacements(world, cls))
        else:
            disp.update(face_offset_displacements(
                world, {k: np.array([float(x) for x in v]) for k, v in offs.items()}))
            clear.update(face_offset_displacements(
                world, {k: np.array([float(x) for x in v]) for k, v in cls.items()}))
        for name, mat in _owned(part, directions).items():
            if part is asm.moving:
                if exact and pose.rotation_exact:
                    mat = pose.R_exact @ mat
                else:
                    mat = pose.R @ mat.astype(float)
            if not exact:
                mat = np.asarray(mat, dtype=float)
            elif mat.dtype != object:
                from .exact_geometry import exact_from_float
                mat = np.vectorize(lambda x: exact_from_float(float(x)), otypes=[object])(mat)
            base = disp.get(name)
            disp[name] = mat if base is None else base + mat
    return disp, clear


def contacts_at(plan: Plan | Assembly, critical_point_id: str, mode: Any = None) -> list[Any]:
    """The primitive contacts at a critical point (paper §2–4), as polytopes H_i.

    The contacts are enumerated on the clearance-free models posed at the critical point
    (:func:`fmkernel.enumerate.enumerate_contacts`), then each is built
    (:func:`fmkernel.contacts.build_contact`) in the plan's space — the pose twist about the
    reference point, then the tolerance variables with bounds ±ε — with the clearances and
    tolerance displacements of its features.

    Parameters
    ----------
    plan : Plan or Assembly
    critical_point_id : str
    mode : Mode, optional
        Float (default) or exact.

    Returns
    -------
    list of PrimitiveContact
        Ids ``P1, P2, ...`` in enumeration order (pieces of a split face ``P3.1, P3.2``).
    """
    from .numbers import Mode

    mode = Mode.FLOAT if mode is None else mode
    try:
        from .contacts import build_contact
        from .enumerate import enumerate_contacts
    except ImportError as exc:
        raise InputError(f"fmkernel contacts needs a stage that is not built yet: {exc}",
                         fix="install a version of fmkernel with fmkernel.enumerate and "
                         "fmkernel.contacts.build_contact") from None
    asm = plan if isinstance(plan, Assembly) else load_assembly(plan)
    cp = asm.critical_point(critical_point_id)
    moving = asm.moving_at(cp.pose)
    stationary = asm.stationary
    pairs = enumerate_contacts(moving, stationary)
    space = asm.plan.space()
    disp, clear = feature_displacements(asm, cp.pose, mode)
    if mode is Mode.EXACT and cp.pose.rotation_exact:
        ref: Any = np.array(cp.pose.apply_exact(asm.plan.reference_point), dtype=object)
    else:
        ref = asm.reference_point_at(cp.pose)
    out: list[Any] = []
    for k, pair in enumerate(pairs):
        built = build_contact(pair, moving, stationary, space=space, reference_point=ref,
                              displacements=disp, clearances=clear, mode=mode,
                              contact_id=f"P{k + 1}")
        out.extend(built if isinstance(built, list | tuple) else [built])
    return out
