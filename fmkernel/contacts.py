"""Contact types, linearized C-surfaces and primitive-contact polytopes (paper §3–4, DESIGN §4).

A *contact type* (a plugin, see :class:`ContactType`) gives its nonlinear gap function
``g(dX, δ; geometry)`` symbolically in sympy (positive = separated), where ``dX`` is the twist
about the critical pose and ``δ`` are the model-error displacements of its features.  The kernel
differentiates it at ``dX = 0, δ = 0`` with :func:`sympy.Matrix.jacobian` once per function
(:func:`linearize`, cached), compiles the result with :func:`sympy.lambdify` for float mode and
evaluates it with sympy rationals in exact mode.  Eq. (2) and eq. (3) of the paper are what this
derivation yields for the vertex–face and edge–edge gaps; they are not typed in anywhere.

Extent rules (paper §4) are given the same way: functions ``h(dX, δ) >= 0`` (a vertex–face
C-surface against a barrier plane, a segment parameter bound), linearized by the same code.

Sign convention
---------------
A C-surface is stored as ``row · X = rhs`` (the paper's ``N · dX = D``) in the generalized space
(pose variables, then the tolerance variables of the :class:`~fmkernel.space.Space`), with the
linearized gap ``g(X) ≈ row · X − rhs``.  Hence ``row · X >= rhs`` is the *separated* side and
``row · X <= rhs`` the *penetrating* side.  For vertex–face this is eq. (2) exactly
(``rhs = −dc``), for edge–edge eq. (3) (``rhs = (v1 × v2) · dc``).  Extent rows are
``extent_A X <= extent_b``.

Displacement convention (``docs/conventions.md``): a moving point at ``p + r`` goes to
``p + dx + R(δx) r`` with ``R`` the exponential map of the rotation vector (a real finite
rotation, so the linearization is a derivation); a face is displaced by ``w`` along its outward
normal (a clearance ``dc`` is ``w = −dc``); vertices and edge lines are displaced by vectors.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Protocol, runtime_checkable

import numpy as np
import sympy as sp

from .errors import InputError
from .exact_geometry import (
    ModelChange,
    exact_from_float,
    exact_part_model,
    exact_vector,
)
from .numbers import Mode, format_number
from .polytope import HPolytope
from .space import PLANAR_POSE, POSE_6DOF, Space

__all__ = [
    "Bound",
    "ContactGeometry",
    "ContactType",
    "GapSymbols",
    "Linearization",
    "Piece",
    "PolygonSide",
    "PrimitiveContact",
    "SymbolicFunction",
    "Term",
    "build_contact",
    "compile_function",
    "convex_pieces",
    "cross3",
    "evaluate_linearization",
    "exp_map",
    "feature_geometry",
    "get_contact_type",
    "linear_form",
    "linearize",
    "linearize_contact",
    "planar_rotation",
    "pose_symbols",
]


# ------------------------------------------------------------------------------------------------
# Finite rotations in sympy
# ------------------------------------------------------------------------------------------------

def _num_expA(s: float) -> float:
    s = float(s)
    if s > 1e-6:
        r = math.sqrt(s)
        return math.sin(r) / r
    return 1.0 - s / 6.0 + s * s / 120.0


def _num_expB(s: float) -> float:
    s = float(s)
    if s > 1e-4:
        r = math.sqrt(s)
        return (1.0 - math.cos(r)) / s
    return 0.5 - s / 24.0 + s * s / 720.0


def _num_expAd(s: float) -> float:
    s = float(s)
    if s > 1e-3:
        return (math.cos(math.sqrt(s)) - _num_expA(s)) / (2.0 * s)
    return -1.0 / 6.0 + s / 60.0 - s * s / 1680.0


def _num_expBd(s: float) -> float:
    s = float(s)
    if s > 1e-3:
        return (_num_expA(s) / 2.0 - _num_expB(s)) / s
    return -1.0 / 24.0 + s / 360.0 - s * s / 13440.0


class ExpAd(sp.Function):
    """``d/ds [sin(√s)/√s]`` (value −1/6 at 0)."""

    @classmethod
    def eval(cls, s: Any) -> Any:
        if s.is_zero:
            return sp.Rational(-1, 6)
        return None


class ExpBd(sp.Function):
    """``d/ds [(1 − cos √s)/s]`` (value −1/24 at 0)."""

    @classmethod
    def eval(cls, s: Any) -> Any:
        if s.is_zero:
            return sp.Rational(-1, 24)
        return None


class ExpA(sp.Function):
    """``sin(√s)/√s``, analytic in ``s = θ²`` (value 1 at 0)."""

    @classmethod
    def eval(cls, s: Any) -> Any:
        if s.is_zero:
            return sp.Integer(1)
        return None

    def fdiff(self, argindex: int = 1) -> Any:
        return ExpAd(self.args[0])


class ExpB(sp.Function):
    """``(1 − cos √s)/s``, analytic in ``s = θ²`` (value 1/2 at 0)."""

    @classmethod
    def eval(cls, s: Any) -> Any:
        if s.is_zero:
            return sp.Rational(1, 2)
        return None

    def fdiff(self, argindex: int = 1) -> Any:
        return ExpBd(self.args[0])


_NUMERIC_FUNCS = {"ExpA": _num_expA, "ExpB": _num_expB, "ExpAd": _num_expAd,
                  "ExpBd": _num_expBd}


def exp_map(omega: sp.Matrix) -> sp.Matrix:
    """The rotation matrix ``exp([ω]×)`` of a rotation vector, by Rodrigues' formula.

    ``R = I + A(θ²) K + B(θ²) K²`` with ``K = [ω]×``, ``A = sin θ/θ``, ``B = (1 − cos θ)/θ²``
    written as functions of ``θ² = ω·ω`` so that sympy can differentiate at ``ω = 0``.

    Parameters
    ----------
    omega : sympy.Matrix, shape (3, 1)

    Returns
    -------
    sympy.Matrix, shape (3, 3)
    """
    wx, wy, wz = omega
    K = sp.Matrix([[0, -wz, wy], [wz, 0, -wx], [-wy, wx, 0]])
    s = wx**2 + wy**2 + wz**2
    return sp.eye(3) + ExpA(s) * K + ExpB(s) * (K * K)


def planar_rotation(theta: Any) -> sp.Matrix:
    """Counter-clockwise rotation of the x–z plane by ``theta`` (a rotation about −y).

    Acts on column vectors ``(x, z)``: a point at ``(rx, rz)`` moves to first order by
    ``(−θ rz, θ rx)`` (``docs/conventions.md``).
    """
    return sp.Matrix([[sp.cos(theta), -sp.sin(theta)], [sp.sin(theta), sp.cos(theta)]])


# ------------------------------------------------------------------------------------------------
# Symbolic functions and their linearization
# ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GapSymbols:
    """The symbols a gap (or extent) function is written in.

    Attributes
    ----------
    planar : bool
        Planar mode (2-D vectors ``(x, z)``, pose ``dx dz dtheta``).
    dx : sympy.Matrix, shape (3, 1) or (2, 1)
        Translation of the reference point ``p``.
    rot : sympy.Matrix, shape (3, 1) or (1, 1)
        Rotation vector ``δx = (rx, ry, rz)``, or ``(dtheta,)`` in planar mode.
    R : sympy.Matrix, shape (3, 3) or (2, 2)
        The finite rotation (:func:`exp_map` or :func:`planar_rotation`).
    params : mapping
        Geometry parameters by name: a ``sympy.Symbol`` (size 1) or a column ``sympy.Matrix``.
    errors : mapping
        Model-error displacements by name, same shapes.
    """

    planar: bool
    dx: sp.Matrix
    rot: sp.Matrix
    R: sp.Matrix
    params: Mapping[str, Any]
    errors: Mapping[str, Any]

    def move(self, r: Any) -> Any:
        """Offset from ``p`` of the moved moving-part point that was at ``p + r``: ``dx + R r``."""
        return self.dx + self.R * r

    def rotate(self, v: Any) -> Any:
        """A moving-part direction after the motion: ``R v``."""
        return self.R * v


@dataclass(frozen=True)
class SymbolicFunction:
    """A nonlinear function of the twist, model errors and geometry, given in sympy.

    Attributes
    ----------
    name : str
        Unique name (the cache key together with the other fields).
    planar : bool
        Planar (3-dof, 2-D vectors) or spatial (6-dof, 3-D vectors).
    parameters : tuple of (name, size)
        Geometry parameters; size 1 is a scalar, 2 or 3 a vector (planar vectors are ``(x, z)``).
    errors : tuple of (name, size)
        Model-error displacements: size 1 is a face offset along its outward normal, 2/3 a
        displacement vector of a vertex or an edge line.
    expr : callable
        ``expr(symbols: GapSymbols) -> sympy expression`` (a scalar or a 1×1 matrix).
    """

    name: str
    planar: bool
    parameters: tuple[tuple[str, int], ...]
    errors: tuple[tuple[str, int], ...]
    expr: Callable[[GapSymbols], Any]


def _components(planar: bool, size: int) -> tuple[str, ...]:
    if size == 1:
        return ("",)
    if size == 2:
        return ("x", "z")
    if size == 3:
        return ("x", "y", "z")
    raise InputError(f"symbol groups have size 1, 2 or 3, got {size}")


def _group(name: str, size: int, planar: bool) -> tuple[Any, list[sp.Symbol]]:
    if size == 1:
        s = sp.Symbol(name, real=True)
        return s, [s]
    syms = [sp.Symbol(f"{name}_{c}", real=True) for c in _components(planar, size)]
    return sp.Matrix(syms), syms


def pose_symbols(planar: bool) -> tuple[sp.Symbol, ...]:
    """The pose symbols, named as the Space's pose variables."""
    return tuple(sp.Symbol(n, real=True) for n in (PLANAR_POSE if planar else POSE_6DOF))


def _symbols(fn: SymbolicFunction) -> tuple[GapSymbols, tuple[sp.Symbol, ...],
                                               tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
    pose = pose_symbols(fn.planar)
    if fn.planar:
        dx = sp.Matrix(pose[:2])
        rot = sp.Matrix([pose[2]])
        R = planar_rotation(pose[2])
    else:
        dx = sp.Matrix(pose[:3])
        rot = sp.Matrix(pose[3:])
        R = exp_map(rot)
    params: dict[str, Any] = {}
    pflat: list[sp.Symbol] = []
    for name, size in fn.parameters:
        params[name], syms = _group(name, size, fn.planar)
        pflat += syms
    errors: dict[str, Any] = {}
    eflat: list[sp.Symbol] = []
    for name, size in fn.errors:
        errors[name], syms = _group(name, size, fn.planar)
        eflat += syms
    names = [s.name for s in (*pose, *pflat, *eflat)]
    if len(set(names)) != len(names):
        raise InputError(f"symbolic function {fn.name}: symbol names clash ({names})",
                         fix="rename the parameters or errors")
    return GapSymbols(fn.planar, dx, rot, R, params, errors), pose, tuple(pflat), tuple(eflat)


def _scalar(e: Any) -> Any:
    if isinstance(e, sp.MatrixBase):
        if e.shape != (1, 1):
            raise InputError(f"a gap function must be scalar, got shape {e.shape}")
        return e[0, 0]
    return sp.sympify(e)


@dataclass(frozen=True, eq=False)
class Linearization:
    """First-order expansion of a :class:`SymbolicFunction` at ``dX = 0, δ = 0``.

    ``f(dX, δ) ≈ value + grad_pose · dX + grad_errors · δ`` with every coefficient a sympy
    expression in the geometry parameters only.

    Attributes
    ----------
    function : SymbolicFunction
    pose, params, errors : tuple of sympy.Symbol
        Flat symbol lists (pose in Space order; parameters and errors in declaration order,
        vectors by component).
    value : sympy.Expr
        ``f`` at 0.
    grad_pose : tuple of sympy.Expr, length 6 or 3
    grad_errors : tuple of sympy.Expr
    expression : sympy.Expr
        The nonlinear function itself.
    """

    function: SymbolicFunction
    pose: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    errors: tuple[sp.Symbol, ...]
    value: Any
    grad_pose: tuple[Any, ...]
    grad_errors: tuple[Any, ...]
    expression: Any
    _float: Callable[..., Any] = field(repr=False)


_CACHE: dict[SymbolicFunction, Linearization] = {}


def linearize(fn: SymbolicFunction) -> Linearization:
    """Differentiate ``fn`` at ``dX = 0, δ = 0`` (``sympy.Matrix.jacobian``) and compile it.

    Done once per function (cached); the float evaluator is a ``lambdify`` to numpy of
    ``[value, *grad_pose, *grad_errors]`` in the parameters.
    """
    hit = _CACHE.get(fn)
    if hit is not None:
        return hit
    syms, pose, pflat, eflat = _symbols(fn)
    g = _scalar(fn.expr(syms))
    variables = list(pose) + list(eflat)
    J = sp.Matrix([g]).jacobian(variables)
    zero = {v: 0 for v in variables}
    value = g.xreplace(zero)
    grads = [J[0, i].xreplace(zero) for i in range(len(variables))]
    for e in (value, *grads):
        if e.has(sp.nan, sp.zoo, sp.oo, ExpA, ExpB, ExpAd, ExpBd):
            raise InputError(f"symbolic function {fn.name}: the linearization at 0 is not finite",
                             fix="write the gap so that it is differentiable at the critical pose")
    compiled = sp.lambdify(list(pflat), [value, *grads], modules="numpy")
    lin = Linearization(fn, pose, pflat, eflat, value, tuple(grads[:len(pose)]),
                        tuple(grads[len(pose):]), g, compiled)
    _CACHE[fn] = lin
    return lin


def compile_function(fn: SymbolicFunction) -> Callable[..., float]:
    """The nonlinear function as a float callable ``f(pose, params, errors)``.

    ``pose`` is a sequence in Space order (6 or 3), ``params``/``errors`` mappings by name
    (scalars or vectors).  Used to check linearizations against finite differences.
    """
    lin = linearize(fn)
    f = sp.lambdify([*lin.pose, *lin.params, *lin.errors], lin.expression,
                    modules=[_NUMERIC_FUNCS, "math"])

    def call(pose: Sequence[float], params: Mapping[str, Any],
             errors: Mapping[str, Any] | None = None) -> float:
        pv = _flatten(fn.parameters, params, Mode.FLOAT, fn.name)
        ev = _flatten(fn.errors, errors or {}, Mode.FLOAT, fn.name, default_zero=True)
        return float(f(*[float(x) for x in pose], *pv, *ev))

    return call


def _exact_scalar(c: Any) -> Fraction:
    """A number as a Fraction: floats by their decimal (:func:`exact_from_float`)."""
    if isinstance(c, float | np.floating):
        return exact_from_float(float(c))
    if isinstance(c, Fraction):
        return c
    return Fraction(c)


def _flatten(groups: Sequence[tuple[str, int]], values: Mapping[str, Any], mode: Mode,
             owner: str, default_zero: bool = False) -> list[Any]:
    out: list[Any] = []
    for name, size in groups:
        if name not in values:
            if default_zero:
                out += [0] * size
                continue
            raise InputError(f"{owner}: parameter {name!r} is missing",
                             fix=f"give all of {[g for g, _ in groups]}")
        v = np.asarray(values[name], dtype=object).reshape(-1)
        if v.size != size:
            raise InputError(f"{owner}: parameter {name!r} has {v.size} components, "
                             f"expected {size}")
        out += [float(c) if mode is Mode.FLOAT else _exact_scalar(c) for c in v]
    return out


def evaluate_linearization(lin: Linearization, params: Mapping[str, Any], mode: Mode
                           ) -> tuple[Any, np.ndarray, np.ndarray]:
    """Evaluate a linearization at numeric geometry.

    Returns
    -------
    value : float or Fraction
    grad_pose : ndarray, shape (6,) or (3,)
    grad_errors : ndarray, shape (number of error components,)
        float64 in float mode; object arrays of Fractions in exact mode (evaluated by
        substituting sympy Rationals, so the result is exact or an :class:`InputError`).
    """
    pv = _flatten(lin.function.parameters, params, mode, lin.function.name)
    if mode is Mode.FLOAT:
        vals = [float(x) for x in lin._float(*pv)]
        arr = np.array(vals, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{lin.function.name}: linearization is not finite at this geometry",
                             fix="check for degenerate features (zero-length edge, parallel edges)")
        return arr[0], arr[1:1 + len(lin.pose)], arr[1 + len(lin.pose):]
    sub = {s: sp.Rational(q.numerator, q.denominator) for s, q in zip(lin.params, pv, strict=True)}
    out = []
    for e in (lin.value, *lin.grad_pose, *lin.grad_errors):
        r = e.xreplace(sub)
        if not isinstance(r, sp.Rational):
            raise InputError(f"{lin.function.name}: exact evaluation gave a non-rational {r}",
                             fix="exact mode needs rational geometry (see docs/contacts.md)")
        out.append(Fraction(int(r.p), int(r.q)))
    arr_q = np.empty(len(out), dtype=object)
    arr_q[:] = out
    n = len(lin.pose)
    return arr_q[0], arr_q[1:1 + n], arr_q[1 + n:]


# ------------------------------------------------------------------------------------------------
# Binding functions to geometry and to the generalized space
# ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Bound:
    """Which feature's model-error displacement an error symbol group stands for.

    ``feature`` is looked up in the ``displacements`` and ``clearances`` maps.  ``normal`` (the
    feature's outward normal, (3,) world) converts between a face offset ``m`` (t,) and a vector
    displacement ``normal ⊗ m`` when the map and the symbol have different shapes.  ``sign``
    multiplies the displacement (−1 when a function uses the opposite orientation).
    """

    feature: str
    normal: Any = None
    sign: int = 1


@dataclass(frozen=True)
class Term:
    """A :class:`SymbolicFunction` bound to numeric geometry: one gap or one extent condition.

    Attributes
    ----------
    label : str
        Human-readable reason (which feature pair, which side).
    function : SymbolicFunction
    params : mapping name -> scalar or vector (floats or Fractions by mode)
    errors : mapping error name -> Bound
        Error groups not listed have no model error (zero).
    """

    label: str
    function: SymbolicFunction
    params: Mapping[str, Any]
    errors: Mapping[str, Bound] = field(default_factory=dict)


@dataclass(frozen=True)
class Piece:
    """One convex piece of a contact's extent: the conditions ``h >= 0`` of its terms."""

    label: str
    terms: tuple[Term, ...]


@dataclass(frozen=True)
class ContactGeometry:
    """What a contact type sees of a feature pair (world frame at the critical pose).

    Attributes
    ----------
    moving, stationary : mapping
        Feature dictionaries ``{"name", "kind", ...}``: a vertex has ``position`` (3,); a face
        ``normal`` (3,) unit outward, ``point`` (3,), ``loops`` (outer loop counter-clockwise
        about the normal, then holes clockwise; arrays (k, 3)), ``loop_edges`` (per loop, the
        edge name of each segment ``i -> i+1`` or None) and ``loop_vertices`` (per loop, the
        vertex name of each corner or None); an edge ``p0``, ``p1`` (3,), ``vertices`` (the
        names of its end vertices at p0 and p1, optional),
        ``face_normals`` (outward normals of its two faces) and, in planar mode, ``normal``.
        Numbers are floats (float mode) or Fractions (exact mode).
    reference_point : ndarray, shape (3,)
        ``p`` of eq. (1).
    mode : Mode
    options : mapping
        Type-specific options (``direction`` for parallel edge–edge).
    """

    moving: Mapping[str, Any]
    stationary: Mapping[str, Any]
    reference_point: np.ndarray
    mode: Mode = Mode.FLOAT
    options: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class ContactType(Protocol):
    """What a contact-type plugin provides (register it with ``fmkernel_register_contact_types``).

    Attributes
    ----------
    name : str
        Unique, as used in ``FeaturePair.type``.
    planar : bool
        True for a planar-mode type (3 dofs ``dx dz dtheta``), False for a 6-dof type.
    gap : SymbolicFunction
        The nonlinear gap ``g(dX, δ; geometry)``, positive when separated.

    Methods
    -------
    gap_term(geom) -> Term
        Bind the gap's parameters and errors to a feature pair.
    extent(geom) -> sequence of Piece
        The extent rule: one :class:`Piece` per convex piece (usually one), each a set of
        conditions ``h >= 0`` linearized by the kernel.
    """

    name: str
    planar: bool
    gap: SymbolicFunction

    def gap_term(self, geom: ContactGeometry) -> Term: ...

    def extent(self, geom: ContactGeometry) -> Sequence[Piece]: ...


def _tolerance_names(space: Space) -> tuple[str, ...]:
    return space.names_of_kind("tolerance")


def _convert(value: Any, mode: Mode) -> np.ndarray:
    arr = np.asarray(value, dtype=object)
    out = np.empty(arr.shape, dtype=object if mode is Mode.EXACT else float)
    flat = out.reshape(-1)
    for i, c in enumerate(arr.reshape(-1)):
        if mode is Mode.FLOAT:
            flat[i] = float(c)
        else:
            flat[i] = _exact_scalar(c)
    return out


def _error_map(bound: Bound, size: int, table: Mapping[str, Any], ncols: int, mode: Mode,
               what: str) -> np.ndarray | None:
    """The (size, ncols) matrix of an error group from a displacement/clearance table."""
    if bound.feature not in table:
        return None
    m = _convert(table[bound.feature], mode)
    if m.ndim == 1:
        # 1-D: a face offset (t,) for displacements; a single column for clearances
        m = m.reshape(1, -1) if m.size == ncols and (ncols > 1 or size == 1) else m.reshape(-1, 1)
    if m.shape[1] != ncols:
        raise InputError(f"{what} of feature {bound.feature!r} has {m.shape[1]} columns, "
                         f"expected {ncols}", fix="give one column per tolerance variable")
    nrm = None if bound.normal is None else _convert(bound.normal, mode).reshape(-1)
    if size == 1 and m.shape[0] == 1:
        out = m
    elif size == 1 and m.shape[0] in (2, 3):
        if nrm is None:
            raise InputError(f"{what} of face {bound.feature!r} is a vector; a face offset "
                             "(one row) was expected")
        v = nrm if m.shape[0] == 3 else nrm[[0, 2]] if nrm.size == 3 else nrm
        out = (v.reshape(1, -1) @ m).reshape(1, ncols)
    elif size in (2, 3) and m.shape[0] == 1:
        if nrm is None:
            raise InputError(f"{what} of feature {bound.feature!r} is a scalar offset but a "
                             "displacement vector is needed", fix="give a (3, t) matrix")
        v = nrm if nrm.size == size else nrm[[0, 2]]
        out = v.reshape(-1, 1) @ m
    elif size == 2 and m.shape[0] == 3:
        out = m[[0, 2], :]
    elif m.shape[0] == size:
        out = m
    else:
        raise InputError(f"{what} of feature {bound.feature!r} has shape {m.shape}, "
                         f"expected ({size}, {ncols})")
    return out * bound.sign


def linear_form(term: Term, *, space: Space, displacements: Mapping[str, Any],
                clearances: Mapping[str, Any], mode: Mode) -> tuple[np.ndarray, Any]:
    """The first-order expansion of a bound term as ``coef · X + const`` in ``space``.

    With ``δ = M τ + c`` for every error group (``M`` from ``displacements``, ``c`` from
    ``clearances``), ``f ≈ value + grad_pose · dX + grad_errors · (M τ + c)``.

    Returns
    -------
    coef : ndarray, shape (space.dim,)
    const : float or Fraction
    """
    fn = term.function
    lin = linearize(fn)
    value, gp, ge = evaluate_linearization(lin, term.params, mode)
    zero: Any = 0.0 if mode is Mode.FLOAT else Fraction(0)
    coef = np.full(space.dim, zero, dtype=float if mode is Mode.FLOAT else object)
    pose_names = PLANAR_POSE if fn.planar else POSE_6DOF
    for name, g in zip(pose_names, gp, strict=True):
        if name not in space:
            raise InputError(f"contact function {fn.name} needs pose variable {name!r}, which "
                             f"the space lacks", fix="use a planar space for planar contact types "
                             "and a 6-dof space otherwise")
        coef[space.index(name)] = g
    tol = _tolerance_names(space)
    tcols = space.indices(tol)
    const = value
    k = 0
    for name, size in fn.errors:
        g = ge[k:k + size]
        k += size
        bound = term.errors.get(name)
        if bound is None:
            continue
        M = _error_map(bound, size, displacements, len(tol), mode, "displacement")
        if M is not None and len(tol):
            contrib = g @ M
            for j, c in zip(tcols, contrib, strict=True):
                coef[j] = coef[j] + c
        C = _error_map(bound, size, clearances, 1, mode, "clearance")
        if C is not None:
            const = const + (g @ C)[0]
    coef.flags.writeable = False
    return coef, const


# ------------------------------------------------------------------------------------------------
# Primitive contacts
# ------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class PrimitiveContact:
    """A primitive contact P_i as a polytope H_i in the generalized C-space (paper §4).

    H_i = {X : row · X = rhs, extent_A X <= extent_b}.  The linearized gap is
    ``row · X − rhs`` (positive = separated).

    Attributes
    ----------
    id : str
    type : str
        Contact-type name.
    moving, stationary : str
        Feature names.
    features : dict
        World geometry of both features (``{"moving": {...}, "stationary": {...}}``).
    space : Space
    row : ndarray, shape (n,)
        C-surface normal ``N_i`` (eq. (2)/(3) generalized to tolerance variables).
    rhs : float or Fraction
        ``D_i``.
    extent_A : ndarray, shape (m, n)
    extent_b : ndarray, shape (m,)
    extent_labels : tuple of str, length m
    mode : Mode
    reference_point : tuple
    piece : str
        Which convex piece of a split (concave) face this is, ``""`` if not split.
    model_changes : tuple of ModelChange
        Exact-mode replacements of irrational geometry (DESIGN §8).
    """

    id: str
    type: str
    moving: str
    stationary: str
    features: Mapping[str, Any]
    space: Space
    row: np.ndarray
    rhs: Any
    extent_A: np.ndarray
    extent_b: np.ndarray
    extent_labels: tuple[str, ...]
    mode: Mode
    reference_point: tuple[Any, ...]
    piece: str = ""
    model_changes: tuple[ModelChange, ...] = ()

    @property
    def label(self) -> str:
        return f"{self.id}: {self.type} {self.moving} / {self.stationary}"

    def gap(self, x: Sequence[Any]) -> Any:
        """Linearized gap ``row · x − rhs`` at a point of the space (positive = separated)."""
        return np.dot(self.row, np.asarray(x, dtype=self.row.dtype)) - self.rhs

    def polytope(self) -> HPolytope:
        """H_i: the C-surface equality plus the extent inequalities."""
        return HPolytope.build(self.space, A_eq=[list(self.row)], b_eq=[self.rhs],
                               A_ub=[list(r) for r in self.extent_A], b_ub=list(self.extent_b),
                               mode=self.mode, labels_eq=[f"{self.label} C-surface"],
                               labels_ub=list(self.extent_labels))

    def halfspace(self, side: str) -> HPolytope:
        """``{row · X >= rhs}`` for ``"separated"`` or ``{row · X <= rhs}`` for ``"penetrating"``.

        Returned as one ``<=`` row (the separated side is ``−row · X <= −rhs``).
        """
        if side == "separated":
            A, b = [list(-self.row)], [-self.rhs]
        elif side == "penetrating":
            A, b = [list(self.row)], [self.rhs]
        else:
            raise InputError(f"unknown side {side!r}", fix='use "separated" or "penetrating"')
        return HPolytope.build(self.space, A_ub=A, b_ub=b, mode=self.mode,
                               labels_ub=[f"{self.label} {side}"])

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (numbers as ``"p/q"`` strings in exact mode)."""
        def num(x: Any) -> Any:
            return format_number(x) if self.mode is Mode.EXACT else float(x)

        def conv(obj: Any) -> Any:
            if isinstance(obj, Mapping):
                return {k: conv(v) for k, v in obj.items()}
            if isinstance(obj, np.ndarray | list | tuple):
                return [conv(v) for v in obj]
            if obj is None or isinstance(obj, str | bool):
                return obj
            return num(obj)

        names = self.space.names
        return {
            "id": self.id, "type": self.type, "moving": self.moving,
            "stationary": self.stationary, "piece": self.piece,
            "features": conv(self.features),
            "reference_point": conv(self.reference_point),
            "variables": list(names),
            "row": {n: num(c) for n, c in zip(names, self.row, strict=True)},
            "rhs": num(self.rhs),
            "extent": [{"label": lab, "row": {n: num(c) for n, c in zip(names, r, strict=True)},
                        "rhs": num(b)}
                       for lab, r, b in zip(self.extent_labels, self.extent_A, self.extent_b,
                                            strict=True)],
            "model_changes": [{"what": m.what, "angle": m.angle,
                               **({} if m.distance is None else {"distance": m.distance})}
                              for m in self.model_changes],
        }


def get_contact_type(name: str) -> ContactType:
    """The registered contact type ``name`` (from the plugin registry)."""
    from .registry import get_registry
    ct = get_registry().contact_type(name)
    return ct


def _frozen(obj: Any) -> Any:
    """A read-only copy of a feature dictionary (arrays copied and made read-only)."""
    if isinstance(obj, Mapping):
        return {k: _frozen(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        out = obj.copy()
        out.flags.writeable = False
        return out
    if isinstance(obj, list | tuple):
        return tuple(_frozen(v) for v in obj)
    return obj


def linearize_contact(ctype: ContactType, geom: ContactGeometry, *, space: Space,
                      displacements: Mapping[str, Any] | None = None,
                      clearances: Mapping[str, Any] | None = None, contact_id: str = "P",
                      model_changes: Sequence[ModelChange] = ()) -> list[PrimitiveContact]:
    """Primitive contacts of one feature pair from plain geometry (one per convex extent piece).

    Parameters
    ----------
    ctype : ContactType
    geom : ContactGeometry
    space : Space
        Pose variables (6-dof or planar, matching ``ctype.planar``) then tolerance variables.
    displacements : mapping feature name -> array
        (t,) face offsets along the outward normal, (3, t) vertex/edge displacements, columns in
        the order of ``space``'s tolerance variables.
    clearances : mapping feature name -> array
        The same shapes with one column: the constant clearance offset (a face receding by dc
        is ``-dc``).
    contact_id : str
        Id of the contact; pieces of a split get ``<id>.<k>``.

    Returns
    -------
    list of PrimitiveContact
    """
    displacements = displacements or {}
    clearances = clearances or {}
    mode = geom.mode
    gap = ctype.gap_term(geom)
    row, const = linear_form(gap, space=space, displacements=displacements,
                             clearances=clearances, mode=mode)
    rhs = -const
    pieces = list(ctype.extent(geom))
    out = []
    ref = tuple(_convert(geom.reference_point, mode).reshape(-1))
    feats = {"moving": _frozen(geom.moving), "stationary": _frozen(geom.stationary)}
    for k, piece in enumerate(pieces):
        A, b, labels = [], [], []
        for term in piece.terms:
            coef, c = linear_form(term, space=space, displacements=displacements,
                                  clearances=clearances, mode=mode)
            A.append(-coef)
            b.append(c)
            labels.append(term.label)
        dt = float if mode is Mode.FLOAT else object
        A_arr = np.array(A, dtype=dt).reshape(len(A), space.dim)
        b_arr = np.array(b, dtype=dt).reshape(len(b))
        A_arr.flags.writeable = False
        b_arr.flags.writeable = False
        cid = contact_id if len(pieces) == 1 else f"{contact_id}.{k + 1}"
        out.append(PrimitiveContact(
            id=cid, type=ctype.name, moving=str(geom.moving["name"]),
            stationary=str(geom.stationary["name"]), features=feats, space=space, row=row,
            rhs=rhs, extent_A=A_arr, extent_b=b_arr, extent_labels=tuple(labels), mode=mode,
            reference_point=ref, piece=piece.label if len(pieces) > 1 else "",
            model_changes=tuple(model_changes)))
    return out


# ------------------------------------------------------------------------------------------------
# Convex pieces of a face polygon (artificial splits of concave faces, paper §4)
# ------------------------------------------------------------------------------------------------

def cross3(a: Any, b: Any) -> np.ndarray:
    """Cross product that works for float and Fraction (object) vectors."""
    out = np.empty(3, dtype=object if isinstance(a[0], Fraction) else float)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@dataclass(frozen=True)
class PolygonSide:
    """One side of a convex piece of a face polygon, as a barrier plane.

    The piece lies where ``(point − x) · m >= 0``.  ``kind`` is ``"real"`` (a polygon segment:
    ``loop``, ``index`` of the segment ``index -> index+1``; the plane contains the segment and is
    perpendicular to the face) or ``"cut"`` (an artificial split along the coordinate plane
    ``x[axis] = point[axis]``: an imaginary face through the polygon vertex ``loop``, ``index``,
    which it moves with under model error).
    """

    kind: str
    point: np.ndarray
    m: np.ndarray
    loop: int = -1
    index: int = -1
    axis: int = -1


def convex_pieces(loops: Sequence[np.ndarray], normal: Any, tol: float = 0.0
                  ) -> list[tuple[PolygonSide, ...]]:
    """Split a planar polygon with holes into convex pieces (paper §4's imaginary faces).

    The polygon is projected to the coordinate plane that drops the largest component of its
    normal (exact for rational input), cut into trapezoids by lines through every vertex
    (slab decomposition) and adjacent trapezoids are merged left to right while the union stays
    convex.  A convex polygon comes back as one piece with no cut.

    Parameters
    ----------
    loops : sequence of ndarray, each (k, 3)
        Outer loop then holes (any orientation), floats or Fractions.
    normal : array_like, shape (3,)
    tol : float
        Coincidence tolerance for floats (0 for exact input).  With Fraction coordinates it is
        used as the Fraction it stands for, so ``tol=0.0`` never turns a comparison such as
        ``x <= xl + tol`` into a float one (``-4/5 + 0.0`` is the double nearest ``-0.8``).

    Returns
    -------
    list of tuple of PolygonSide
        One tuple per convex piece.
    """
    first = np.asarray(loops[0], dtype=object).reshape(-1)[0] if len(loops) else 0.0
    if isinstance(first, Fraction):
        tol = Fraction(tol)  # type: ignore[assignment]  # exact input: exact comparisons
    nf = np.array([float(c) for c in np.asarray(normal, dtype=object).reshape(-1)])
    k = int(np.argmax(np.abs(nf)))
    X, Y = [a for a in range(3) if a != k]
    nv = np.asarray(normal, dtype=object).reshape(-1)
    segs = []
    for li, L in enumerate(loops):
        L = np.asarray(L, dtype=object)
        for i in range(len(L)):
            P, Q = L[i], L[(i + 1) % len(L)]
            segs.append((li, i, P, Q))
    xs: list[Any] = []
    for _, _, P, _ in segs:
        if not any(abs(P[X] - x) <= tol for x in xs):
            xs.append(P[X])
    xs.sort()

    def vertical(s: Any) -> bool:
        return bool(abs(s[2][X] - s[3][X]) <= tol)

    def y_at(s: Any, x: Any) -> Any:
        P, Q = s[2], s[3]
        return P[Y] + (Q[Y] - P[Y]) * (x - P[X]) / (Q[X] - P[X])

    def slope(s: Any) -> Any:
        P, Q = s[2], s[3]
        return (Q[Y] - P[Y]) / (Q[X] - P[X])

    def real_side(s: Any, out2d: tuple[int, int]) -> PolygonSide:
        P, Q = s[2], s[3]
        m = cross3(Q - P, nv)
        if m[X] * out2d[0] + m[Y] * out2d[1] < 0:
            m = -m
        return PolygonSide("real", P, m, loop=s[0], index=s[1])

    def end_side(x: Any, yb: Any, yt: Any, out: int) -> PolygonSide | None:
        if yt - yb <= tol:
            return None
        for s in segs:
            if vertical(s) and abs(s[2][X] - x) <= tol and \
                    min(s[2][Y], s[3][Y]) <= yb + tol and max(s[2][Y], s[3][Y]) >= yt - tol:
                return real_side(s, (out, 0))
        zero: Any = Fraction(0) if isinstance(x, Fraction) else 0.0
        point = np.array([zero, zero, zero], dtype=object if isinstance(x, Fraction) else float)
        point[X] = x
        m = np.array([zero, zero, zero], dtype=point.dtype)
        m[X] = out
        # the cut passes through a polygon vertex; it moves with that vertex
        src = next(sg for sg in segs if abs(sg[2][X] - x) <= tol)
        return PolygonSide("cut", point, m, loop=src[0], index=src[1], axis=X)

    finished: list[tuple[PolygonSide, ...]] = []
    open_: list[dict[str, Any]] = []

    def close(p: dict[str, Any], x: Any) -> None:
        sides: list[PolygonSide] = []
        left = p["left"]
        if left is not None:
            sides.append(left)
        for chain, out2d in ((p["bottom"], (0, -1)), (p["top"], (0, 1))):
            seen: set[tuple[int, int]] = set()
            for s in chain:
                if (s[0], s[1]) not in seen:
                    seen.add((s[0], s[1]))
                    sides.append(real_side(s, out2d))
        right = end_side(x, p["yb"], p["yt"], 1)
        if right is not None:
            sides.append(right)
        finished.append(tuple(sides))

    for xl, xr in itertools.pairwise(xs):
        xm = (xl + xr) / 2
        span = [s for s in segs if not vertical(s)
                and min(s[2][X], s[3][X]) <= xl + tol and max(s[2][X], s[3][X]) >= xr - tol]
        span.sort(key=lambda s: float(y_at(s, xm)))
        nxt: list[dict[str, Any]] = []
        used: set[int] = set()
        for j in range(0, len(span) - 1, 2):
            bot, top = span[j], span[j + 1]
            yb_l, yt_l = y_at(bot, xl), y_at(top, xl)
            target = None
            for i, p in enumerate(open_):
                if i in used:
                    continue
                if abs(p["yb"] - yb_l) <= tol and abs(p["yt"] - yt_l) <= tol \
                        and slope(bot) >= slope(p["bottom"][-1]) - tol \
                        and slope(top) <= slope(p["top"][-1]) + tol:
                    target = i
                    break
            if target is not None:
                used.add(target)
                p = dict(open_[target])
                p["bottom"] = [*p["bottom"], bot]
                p["top"] = [*p["top"], top]
            else:
                p = {"left": end_side(xl, yb_l, yt_l, -1), "bottom": [bot], "top": [top]}
            p["yb"], p["yt"] = y_at(bot, xr), y_at(top, xr)
            nxt.append(p)
        for i, p in enumerate(open_):
            if i not in used:
                close(p, xl)
        open_ = nxt
    for p in open_:
        close(p, xs[-1])
    return finished


# ------------------------------------------------------------------------------------------------
# From the part model (fmkernel.parts) to contact geometry
# ------------------------------------------------------------------------------------------------

def _point(x: Any, mode: Mode) -> np.ndarray:
    if mode is Mode.FLOAT:
        return np.array(x, dtype=float).reshape(-1)
    out = np.empty(3, dtype=object)
    out[:] = list(exact_vector(x))
    return out


def _note(changes: list[ModelChange], ch: ModelChange | None) -> None:
    if ch is not None and all(c.what != ch.what for c in changes):
        changes.append(ch)


def _face_normal(part: Any, face: Any, mode: Mode, changes: list[ModelChange]) -> np.ndarray:
    if mode is Mode.FLOAT:
        return np.array(face.normal, dtype=float)
    plane = exact_part_model(part).planes[face.name]
    _note(changes, plane.change)
    out = np.empty(3, dtype=object)
    out[:] = list(plane.normal)
    return out


def _planar_edge_normal(part: Any, edge: Any, mode: Mode, changes: list[ModelChange]
                        ) -> np.ndarray:
    if mode is Mode.FLOAT:
        return np.array(edge.normal, dtype=float)
    plane = exact_part_model(part).planes[edge.name]
    _note(changes, plane.change)
    out = np.empty(3, dtype=object)
    out[:] = [plane.normal[0], Fraction(0), plane.normal[1]]
    return out


def _exact_position(part: Any, vertex: str | None, read: np.ndarray,
                    changes: list[ModelChange]) -> np.ndarray:
    """A vertex's position in the exact part model (:func:`exact_part_model`), noting a move."""
    model = exact_part_model(part)
    if vertex is None or vertex not in model.positions:
        return read
    _note(changes, model.moved.get(vertex))
    out = np.empty(3, dtype=object)
    out[:] = list(model.positions[vertex])
    return out


def _loop_edge_names(part: Any, face: Any, loop: np.ndarray) -> list[str | None]:
    edges = [part.feature(e) for e in face.edges]
    tol = 1e-6 * max(float(getattr(part, "scale", 1.0)), 1e-12)
    names: list[str | None] = []
    for i in range(len(loop)):
        P, Q = np.asarray(loop[i], float), np.asarray(loop[(i + 1) % len(loop)], float)
        hit = None
        for e in edges:
            a, b = np.asarray(e.p0, float), np.asarray(e.p1, float)
            ab = b - a
            L2 = float(ab @ ab)
            if L2 == 0:
                continue
            ok = True
            for X in (P, Q):
                s = float((X - a) @ ab) / L2
                if s < -1e-9 or s > 1 + 1e-9 or np.linalg.norm(a + s * ab - X) > tol:
                    ok = False
            if ok:
                hit = e.name
                break
        names.append(hit)
    return names


def _loop_vertex_names(part: Any, loops: Sequence[np.ndarray]) -> list[list[str | None]]:
    pos = [(v.name, np.asarray(v.position, float)) for v in part.vertices]
    tol = 1e-6 * max(float(getattr(part, "scale", 1.0)), 1e-12)
    out: list[list[str | None]] = []
    for L in loops:
        row: list[str | None] = []
        for P in L:
            Pf = np.asarray(P, dtype=float)
            row.append(next((n for n, x in pos if np.linalg.norm(x - Pf) <= tol), None))
        out.append(row)
    return out


def feature_geometry(part: Any, name: str, mode: Mode = Mode.FLOAT,
                     changes: list[ModelChange] | None = None) -> dict[str, Any]:
    """The world geometry of a part feature as a :class:`ContactGeometry` feature dictionary.

    Float mode: float64 arrays.  Exact mode: the exact part model
    (:func:`fmkernel.exact_geometry.exact_part_model`): coordinates read as their shortest
    decimals (:func:`fmkernel.exact_geometry.exact_from_float`), normals replaced by rational
    unit vectors and vertices next to such a face moved onto its faces' exact planes (both
    reported in ``changes``).  A face's ``point`` is its first outer-loop vertex in both
    modes, so that float and exact rows describe the same plane.
    """
    changes = changes if changes is not None else []
    exact = mode is Mode.EXACT
    feat = part.feature(name)
    if hasattr(feat, "position"):
        pos = _point(feat.position, mode)
        if exact:
            pos = _exact_position(part, feat.name, pos, changes)
        return {"name": feat.name, "kind": "vertex", "position": pos}
    if hasattr(feat, "polygon"):
        loops = [np.array([_point(p, mode) for p in L], dtype=object if exact else float)
                 for L in (feat.polygon, *feat.holes)]
        vnames = _loop_vertex_names(part, loops)
        if exact:
            # the polygon of the exact model: its vertices lie in the face's exact plane.  Their
            # moves (far below float round-off) are not listed per contact: the face's normal
            # change is, and a vertex feature's or an edge's end's move is
            polygon_moves: list[ModelChange] = []
            for L, row in zip(loops, vnames, strict=True):
                for i, vn in enumerate(row):
                    L[i] = _exact_position(part, vn, L[i], polygon_moves)
        nrm = _face_normal(part, feat, mode, changes)
        return {"name": feat.name, "kind": "face", "normal": nrm,
                "point": loops[0][0], "polygon": loops[0], "holes": loops[1:], "loops": loops,
                "loop_edges": [_loop_edge_names(part, feat, L) for L in loops],
                "loop_vertices": vnames}
    if hasattr(feat, "p0"):
        p0, p1 = _point(feat.p0, mode), _point(feat.p1, mode)
        if exact:
            p0 = _exact_position(part, feat.vertices[0], p0, changes)
            p1 = _exact_position(part, feat.vertices[1], p1, changes)
        d: dict[str, Any] = {"name": feat.name, "kind": "edge", "p0": p0,
                             "p1": p1, "vertices": list(feat.vertices)}
        if getattr(part, "planar", False):
            d["normal"] = _planar_edge_normal(part, feat, mode, changes)
            d["face_normals"] = [d["normal"]]
        else:
            d["face_normals"] = [_face_normal(part, part.feature(f), mode, changes)
                                 for f in feat.faces]
        return d
    raise InputError(f"{name}: unknown feature kind {type(feat).__name__}")


def build_contact(pair: Any, moving_part: Any, stationary_part: Any, *, space: Space,
                  reference_point: Any, displacements: Mapping[str, Any] | None = None,
                  clearances: Mapping[str, Any] | None = None, mode: Mode = Mode.FLOAT,
                  contact_id: str = "P", options: Mapping[str, Any] | None = None
                  ) -> PrimitiveContact | list[PrimitiveContact]:
    """The primitive contact of an enumerated feature pair (paper §3–4).

    Parameters
    ----------
    pair : FeaturePair
        ``type``, ``moving``, ``stationary`` (feature names).
    moving_part, stationary_part : Part
        Both in the world frame at the critical pose, clearance-free.
    space : Space
        Pose variables (matching the type: 6-dof or planar) then tolerance variables.
    reference_point : array_like, shape (3,)
        ``p`` of eq. (1), the twist's origin.
    displacements, clearances : mapping, optional
        As :func:`linearize_contact` (from :func:`fmkernel.parts.face_offset_displacements`).
    mode : Mode
    contact_id : str
    options : mapping, optional
        Type options (``direction`` for ``parallel_edge_edge``).

    Returns
    -------
    PrimitiveContact, or a list of them when a concave face is split into convex pieces
    (ids ``<contact_id>.1``, ``.2``, ...).
    """
    ctype = get_contact_type(pair.type)
    changes: list[ModelChange] = []
    geom = ContactGeometry(
        moving=feature_geometry(moving_part, pair.moving, mode, changes),
        stationary=feature_geometry(stationary_part, pair.stationary, mode, changes),
        reference_point=_point(reference_point, mode), mode=mode, options=dict(options or {}))
    out = linearize_contact(ctype, geom, space=space, displacements=displacements,
                            clearances=clearances, contact_id=contact_id, model_changes=changes)
    return out[0] if len(out) == 1 else out

