"""Linear programs in canonical form, the one LP result type, and backend selection (DESIGN §9).

Canonical problem::

    minimize    c · x              (c = None: pure feasibility)
    subject to  A_eq x  = b_eq
                A_ub x <= b_ub
                lower <= x <= upper   (a side may be absent: None)

Every backend maps its native status to :class:`LPStatus`; infeasible and unbounded are results,
not exceptions.  An infeasible result carries a :class:`Farkas` vector
``(y_eq, y_ub, y_lower, y_upper)`` with ``y_ub, y_lower, y_upper >= 0`` and::

    y_eq·A_eq + y_ub·A_ub − y_lower + y_upper = 0
    y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi < 0

(multipliers of absent bounds are 0).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import InputError
from .numbers import Mode, as_exact_array, as_float_array, parse_exact, parse_float, to_fmpq_mat

__all__ = [
    "Farkas",
    "LPBackend",
    "LPProblem",
    "LPResult",
    "LPStatus",
    "solve",
    "solve_many",
]


class LPStatus(enum.Enum):
    """Canonical status of an LP solve."""

    FEASIBLE = "feasible"      #: a feasible point was found (feasibility problem)
    OPTIMAL = "optimal"        #: an optimal point was found (optimization problem)
    INFEASIBLE = "infeasible"  #: no feasible point; a Farkas vector may be attached
    UNBOUNDED = "unbounded"    #: feasible, objective unbounded below
    ERROR = "error"            #: the backend failed; see ``message``

    @property
    def has_point(self) -> bool:
        return self in (LPStatus.FEASIBLE, LPStatus.OPTIMAL, LPStatus.UNBOUNDED)


def _matrix(data: Any, n: int, mode: Mode, name: str, source: str | None) -> np.ndarray:
    if data is None:
        data = np.zeros((0, n))
    if isinstance(data, np.ndarray) and data.ndim == 2 and data.shape[0] == 0:
        arr_shape = (0, n)
        return np.zeros(arr_shape, dtype=float if mode is Mode.FLOAT else object)
    rows = list(data) if not isinstance(data, np.ndarray) else data
    for i, r in enumerate(rows):
        if len(r) != n:
            raise InputError(
                f"row has {len(r)} entries but there are {n} variables",
                source=source, field=f"{name}[{i}]", fix=f"give {n} coefficients per row")
    if len(rows) == 0:
        return np.zeros((0, n), dtype=float if mode is Mode.FLOAT else object)
    conv = as_float_array if mode is Mode.FLOAT else as_exact_array
    return conv(rows, source=source, field=name).reshape(len(rows), n)


def _vector(data: Any, m: int, mode: Mode, name: str, source: str | None) -> np.ndarray:
    if data is None:
        data = []
    vals = list(data)
    if len(vals) != m:
        raise InputError(f"has {len(vals)} entries but the matrix has {m} rows",
                         source=source, field=name, fix=f"give {m} right-hand sides")
    conv = as_float_array if mode is Mode.FLOAT else as_exact_array
    return conv(vals, source=source, field=name).reshape(m)


@dataclass(frozen=True, eq=False)
class LPProblem:
    """An LP in canonical form over named variables.

    Build with :meth:`LPProblem.build` (validates and converts); arrays are float64 in float
    mode and object arrays of Fractions in exact mode.  Both views are available:
    :attr:`float_data` and :attr:`exact_data` (exact conversion of the binary floats when the
    problem was built in float mode).

    Examples
    --------
    >>> p = LPProblem.build(["x", "y"], A_ub=[[1, 1]], b_ub=["1/2"], bounds=[[0, None], [0, None]],
    ...                     mode=Mode.EXACT)
    >>> p.n, p.m_ub, p.upper
    (2, 1, (None, None))
    """

    variables: tuple[str, ...]
    A_eq: np.ndarray
    b_eq: np.ndarray
    A_ub: np.ndarray
    b_ub: np.ndarray
    lower: tuple[Any, ...]
    upper: tuple[Any, ...]
    mode: Mode = Mode.FLOAT
    c: np.ndarray | None = None
    labels_eq: tuple[str, ...] = field(default=())
    labels_ub: tuple[str, ...] = field(default=())

    @classmethod
    def build(
        cls,
        variables: Sequence[str],
        *,
        A_eq: Any = None,
        b_eq: Any = None,
        A_ub: Any = None,
        b_ub: Any = None,
        bounds: Sequence[Sequence[Any] | None] | None = None,
        c: Any = None,
        mode: Mode = Mode.FLOAT,
        labels_eq: Sequence[str] = (),
        labels_ub: Sequence[str] = (),
        source: str | None = None,
    ) -> LPProblem:
        """Validate and convert raw data; errors name ``source`` and the field."""
        names = tuple(variables)
        if len(set(names)) != len(names):
            raise InputError("variable names repeat", source=source, field="variables",
                             fix="give every variable a unique name")
        n = len(names)
        Aeq = _matrix(A_eq, n, mode, "A_eq", source)
        Aub = _matrix(A_ub, n, mode, "A_ub", source)
        beq = _vector(b_eq, Aeq.shape[0], mode, "b_eq", source)
        bub = _vector(b_ub, Aub.shape[0], mode, "b_ub", source)
        conv = parse_float if mode is Mode.FLOAT else parse_exact
        lo: list[Any] = [None] * n
        hi: list[Any] = [None] * n
        if bounds is not None:
            if len(bounds) != n:
                raise InputError(f"has {len(bounds)} entries for {n} variables", source=source,
                                 field="bounds", fix="give [lo, hi] or null per variable")
            for j, b in enumerate(bounds):
                if b is None:
                    continue
                if len(b) != 2:
                    raise InputError("a bound must be [lo, hi]", source=source,
                                     field=f"bounds[{j}]",
                                     fix="write [lo, hi], null for a free side")
                if b[0] is not None:
                    lo[j] = conv(b[0], source=source, field=f"bounds[{j}][0]")
                if b[1] is not None:
                    hi[j] = conv(b[1], source=source, field=f"bounds[{j}][1]")
                if lo[j] is not None and hi[j] is not None and lo[j] > hi[j]:
                    raise InputError(f"lower bound {lo[j]} exceeds upper bound {hi[j]}",
                                     source=source, field=f"bounds[{j}]",
                                     fix="swap the two bounds")
        cvec = None if c is None else _vector(c, n, mode, "c", source)
        if labels_eq and len(labels_eq) != Aeq.shape[0]:
            raise InputError("one label per equality row", source=source, field="labels_eq")
        if labels_ub and len(labels_ub) != Aub.shape[0]:
            raise InputError("one label per inequality row", source=source, field="labels_ub")
        for arr in (Aeq, beq, Aub, bub):
            arr.flags.writeable = False
        return cls(names, Aeq, beq, Aub, bub, tuple(lo), tuple(hi), mode, cvec,
                   tuple(labels_eq), tuple(labels_ub))

    # -- shape --------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.variables)

    @property
    def m_eq(self) -> int:
        return int(self.A_eq.shape[0])

    @property
    def m_ub(self) -> int:
        return int(self.A_ub.shape[0])

    @property
    def is_exact(self) -> bool:
        return self.mode is Mode.EXACT

    # -- mode views ---------------------------------------------------------------------------
    def to_mode(self, mode: Mode) -> LPProblem:
        """The same problem in another number mode (float→exact is exact: binary values kept)."""
        if mode is self.mode:
            return self
        conv_b = (lambda v: None if v is None else float(v)) if mode is Mode.FLOAT else (
            lambda v: None if v is None else Fraction(v))
        mk = as_float_array if mode is Mode.FLOAT else as_exact_array

        def cm(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
            if a.size == 0:
                out = np.zeros(shape, dtype=float if mode is Mode.FLOAT else object)
                out.flags.writeable = False
                return out
            r = mk(a).reshape(shape)
            r.flags.writeable = False
            return r

        return LPProblem(
            self.variables,
            cm(self.A_eq, self.A_eq.shape), cm(self.b_eq, self.b_eq.shape),
            cm(self.A_ub, self.A_ub.shape), cm(self.b_ub, self.b_ub.shape),
            tuple(conv_b(v) for v in self.lower), tuple(conv_b(v) for v in self.upper),
            mode, None if self.c is None else cm(self.c, self.c.shape),
            self.labels_eq, self.labels_ub,
        )

    @cached_property
    def float_view(self) -> LPProblem:
        return self.to_mode(Mode.FLOAT)

    @cached_property
    def exact_view(self) -> LPProblem:
        return self.to_mode(Mode.EXACT)

    @cached_property
    def flint_data(self) -> tuple[Any, Any, Any, Any]:
        """``(A_eq, b_eq, A_ub, b_ub)`` of the exact view as ``flint.fmpq_mat`` (cached)."""
        e = self.exact_view
        return (to_fmpq_mat(e.A_eq) if e.m_eq else None,
                to_fmpq_mat(e.b_eq.reshape(-1, 1)) if e.m_eq else None,
                to_fmpq_mat(e.A_ub) if e.m_ub else None,
                to_fmpq_mat(e.b_ub.reshape(-1, 1)) if e.m_ub else None)

    def with_objective(self, c: Any) -> LPProblem:
        """The same constraints with objective ``c`` (minimized)."""
        mk = as_float_array if self.mode is Mode.FLOAT else as_exact_array
        cv = mk(list(c)).reshape(self.n)
        return LPProblem(self.variables, self.A_eq, self.b_eq, self.A_ub, self.b_ub,
                         self.lower, self.upper, self.mode, cv, self.labels_eq, self.labels_ub)


@dataclass(frozen=True, eq=False)
class Farkas:
    """Farkas multipliers proving infeasibility (see module docstring for the identity).

    Arrays are float64 or object arrays of Fractions, one entry per equality row, inequality
    row, and variable (lower, upper; 0 where the bound is absent).
    """

    eq: np.ndarray
    ub: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    exact: bool = False


@dataclass(frozen=True, eq=False)
class LPResult:
    """The one result type of every LP backend.

    Attributes
    ----------
    status : LPStatus
    witness : ndarray of shape (n,), or None
        A feasible (optimal) point; Fractions when ``exact``.
    farkas : Farkas or None
        Infeasibility certificate when ``status`` is INFEASIBLE and the backend produced one.
    backend : str
        Name of the backend (or ``"certified(<float backend>)"``).
    exact : bool
        True when witness / Farkas vector are exact rationals **and were checked exactly**, or
        came from an exact solver.
    certified : bool
        True when the verdict was checked in exact arithmetic (certified mode).
    native_status : str
        The backend's own status text.
    objective : float or Fraction or None
    message : str
        Human detail (error text, fallback taken, ...).
    basis : dict or None
        Backend-specific basis information (used by certified mode to rebuild witnesses).
    """

    status: LPStatus
    witness: np.ndarray | None = None
    farkas: Farkas | None = None
    backend: str = ""
    exact: bool = False
    certified: bool = False
    native_status: str = ""
    objective: Any = None
    message: str = ""
    basis: dict[str, Any] | None = None

    @property
    def feasible(self) -> bool:
        return self.status in (LPStatus.FEASIBLE, LPStatus.OPTIMAL, LPStatus.UNBOUNDED)


@runtime_checkable
class LPBackend(Protocol):
    """What an LP-backend plugin registers.

    Attributes
    ----------
    name : str
        Unique backend name (``"highs"``, ``"cdd"``, ``"cdd-gmp"``).
    exact : bool
        True if the backend solves in exact rational arithmetic.
    """

    name: str
    exact: bool

    def available(self) -> tuple[bool, str]:
        """``(True, "")`` when usable here, else ``(False, reason-with-fix)``."""
        ...

    def solve(self, problem: LPProblem) -> LPResult:
        """Solve one problem; never raise for infeasible/unbounded (status ERROR on failure)."""
        ...


def solve(
    problem: LPProblem,
    *,
    backend: str | None = None,
    certify: bool = False,
) -> LPResult:
    """Solve an LP with a registered backend, optionally certified in exact arithmetic.

    Parameters
    ----------
    problem : LPProblem
    backend : str, optional
        Backend name; default ``"highs"`` for float problems and ``"cdd-gmp"`` for exact ones.
    certify : bool
        Solve in float, then check the verdict exactly (certified mode, DESIGN §9): the
        returned verdict is never a float verdict.

    Raises
    ------
    BackendUnavailableError
        If the backend is unknown or not usable here.
    """
    from .registry import get_registry

    reg = get_registry()
    if certify:
        return reg.certifier().certify(problem, backend=backend)
    name = backend or ("cdd-gmp" if problem.is_exact else "highs")
    be = reg.lp_backend(name)
    return be.solve(problem)


def solve_many(
    problems: Sequence[LPProblem],
    *,
    backend: str | None = None,
    certify: bool = False,
) -> list[LPResult]:
    """Solve a batch of LPs: the same verdicts as :func:`solve` on each, in order.

    A backend's (or the certifier's) batch path is used when it has one: in certified mode
    every float solve runs first and every exact proof after, which keeps the float solver hot.
    """
    from .registry import get_registry

    reg = get_registry()
    if certify:
        cert = reg.certifier()
        many = getattr(cert, "certify_many", None)
        if many is not None:
            return list(many(problems, backend=backend))
        return [cert.certify(p, backend=backend) for p in problems]
    out: list[LPResult] = []
    for p in problems:
        out.append(solve(p, backend=backend))
    return out
