"""Named variable spaces: the generalized C-space of pose twist plus tolerance variables.

See DESIGN §3.

A :class:`Space` names every variable of a problem, in order, with optional bounds and a kind
(``"pose"``, ``"tolerance"`` or ``"aux"``).  Rows, points and polytopes are always expressed in a
Space; nothing relies on column order by habit.

Pose variables of the 6-dof twist ``dX = [dx; δx]`` are named ``dx dy dz rx ry rz`` (translation
of the reference point, then the small rotation vector about it).  Planar mode works in the
x–z plane with ``dx dz dtheta`` (θ counter-clockwise with x to the right and z up, i.e. a
rotation about −y); see ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from typing import Any

import numpy as np

from .errors import InputError
from .numbers import Mode, parse_exact

__all__ = ["PLANAR_POSE", "POSE_6DOF", "Space", "Variable"]

POSE_6DOF: tuple[str, ...] = ("dx", "dy", "dz", "rx", "ry", "rz")
PLANAR_POSE: tuple[str, ...] = ("dx", "dz", "dtheta")

_KINDS = ("pose", "tolerance", "aux")


@dataclass(frozen=True)
class Variable:
    """One named variable with optional bounds ``lower <= x <= upper`` (exact rationals or None).

    Examples
    --------
    >>> Variable("tau_w", "-1/100", "1/100", kind="tolerance").upper
    Fraction(1, 100)
    """

    name: str
    lower: Fraction | None = None
    upper: Fraction | None = None
    kind: str = "aux"

    def __init__(
        self, name: str, lower: Any = None, upper: Any = None, kind: str = "aux"
    ) -> None:
        if not isinstance(name, str) or not name:
            raise InputError(f"variable name must be a non-empty string, got {name!r}")
        if kind not in _KINDS:
            raise InputError(f"variable {name}: kind must be one of {_KINDS}, got {kind!r}")
        lo = None if lower is None else parse_exact(lower, field=f"{name}.lower")
        hi = None if upper is None else parse_exact(upper, field=f"{name}.upper")
        if lo is not None and hi is not None and lo > hi:
            raise InputError(
                f"variable {name}: lower bound {lo} exceeds upper bound {hi}",
                fix="swap the bounds or widen them",
            )
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "kind", kind)


@dataclass(frozen=True)
class Space:
    """An ordered tuple of uniquely named :class:`Variable` s.

    Examples
    --------
    >>> s = Space.pose(planar=True).extend([Variable("tau", -1, 1, kind="tolerance")])
    >>> s.names, s.dim, s.index("tau")
    (('dx', 'dz', 'dtheta', 'tau'), 4, 3)
    """

    variables: tuple[Variable, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", tuple(self.variables))
        seen: set[str] = set()
        for v in self.variables:
            if not isinstance(v, Variable):
                raise TypeError(f"Space takes Variable objects, got {type(v).__name__}")
            if v.name in seen:
                raise InputError(f"variable {v.name!r} appears twice in the space",
                                 fix="give every variable a unique name")
            seen.add(v.name)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_names(cls, names: Iterable[str], kind: str = "aux") -> Space:
        """A space of unbounded variables with the given names."""
        return cls(tuple(Variable(n, kind=kind) for n in names))

    @classmethod
    def pose(cls, planar: bool = False, bound: Any = None) -> Space:
        """The pose twist space (6 dofs, or 3 in planar mode), optionally boxed by ``±bound``."""
        names = PLANAR_POSE if planar else POSE_6DOF
        lo = None if bound is None else -parse_exact(bound)
        hi = None if bound is None else parse_exact(bound)
        return cls(tuple(Variable(n, lo, hi, kind="pose") for n in names))

    def extend(self, variables: Iterable[Variable]) -> Space:
        """This space followed by more variables."""
        return Space(self.variables + tuple(variables))

    def join(self, other: Space) -> Space:
        """This space plus the variables of ``other`` it lacks (same-named variables must agree)."""
        if other is self or other.variables is self.variables:
            return self
        extra = []
        for v in other.variables:
            if v.name in self._index:
                mine = self.variables[self._index[v.name]]
                if mine is not v and mine != v:
                    raise InputError(
                        f"variable {v.name!r} is defined differently in the two spaces "
                        f"({mine} vs {v})", fix="use one definition of each variable")
            else:
                extra.append(v)
        return self.extend(extra) if extra else self

    def with_bounds(self, bounds: Mapping[str, tuple[Any, Any]]) -> Space:
        """A copy with the bounds of the named variables replaced."""
        for name in bounds:
            self.index(name)
        return Space(tuple(
            Variable(v.name, *bounds[v.name], kind=v.kind) if v.name in bounds else v
            for v in self.variables
        ))

    # -- queries ------------------------------------------------------------------------------
    @cached_property
    def _index(self) -> dict[str, int]:
        return {v.name: i for i, v in enumerate(self.variables)}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    @property
    def dim(self) -> int:
        return len(self.variables)

    def __len__(self) -> int:
        return len(self.variables)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __getitem__(self, name: str) -> Variable:
        return self.variables[self.index(name)]

    def index(self, name: str) -> int:
        """Column of a variable; :class:`InputError` naming the known variables if absent."""
        try:
            return self._index[name]
        except KeyError:
            raise InputError(
                f"unknown variable {name!r}",
                fix=f"use one of {', '.join(self.names)}",
            ) from None

    def indices(self, names: Sequence[str]) -> list[int]:
        return [self.index(n) for n in names]

    def names_of_kind(self, kind: str) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables if v.kind == kind)

    def bounds(self, mode: Mode = Mode.FLOAT) -> tuple[list[Any], list[Any]]:
        """Lower and upper bound lists (None where absent), floats or Fractions by ``mode``."""
        conv = float if mode is Mode.FLOAT else (lambda q: q)
        lo = [None if v.lower is None else conv(v.lower) for v in self.variables]
        hi = [None if v.upper is None else conv(v.upper) for v in self.variables]
        return lo, hi

    def embed_columns(self, sub: Space) -> np.ndarray:
        """Column indices in this space of each variable of ``sub`` (which must be a subset)."""
        return np.array([self.index(n) for n in sub.names], dtype=int)
