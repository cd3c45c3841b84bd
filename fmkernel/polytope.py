"""H-polytopes over a named :class:`~fmkernel.space.Space` (DESIGN §3, §9).

An :class:`HPolytope` is ``{x : A_eq x = b_eq, A_ub x <= b_ub, bounds of the space}`` in float or
exact mode.  Every row may carry a label (its reason: which contact, which side), kept through
intersection and lifting.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from .errors import InputError
from .lp import LPProblem, LPResult, solve
from .numbers import Mode, as_exact_array, as_float_array
from .space import Space

__all__ = ["HPolytope"]


def _conv(mode: Mode) -> Any:
    return as_float_array if mode is Mode.FLOAT else as_exact_array


def _empty(n: int, mode: Mode) -> np.ndarray:
    out = np.zeros((0, n), dtype=float if mode is Mode.FLOAT else object)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class HPolytope:
    """``{x in space : A_eq x = b_eq, A_ub x <= b_ub}`` intersected with the space's bounds.

    Examples
    --------
    >>> from fmkernel.space import Space
    >>> s = Space.from_names(["x", "y"])
    >>> square = HPolytope.from_rows(s, ub=[({"x": 1}, 1), ({"x": -1}, 0), ({"y": 1}, 1),
    ...                                      ({"y": -1}, 0)], mode=Mode.EXACT)
    >>> square.contains([Fraction(1, 2), 1]), square.contains([2, 0])
    (True, False)
    """

    space: Space
    A_eq: np.ndarray
    b_eq: np.ndarray
    A_ub: np.ndarray
    b_ub: np.ndarray
    mode: Mode = Mode.FLOAT
    labels_eq: tuple[str, ...] = field(default=())
    labels_ub: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = self.space.dim
        for name, A, b in (("A_eq", self.A_eq, self.b_eq), ("A_ub", self.A_ub, self.b_ub)):
            if A.ndim != 2 or A.shape[1] != n or b.shape != (A.shape[0],):
                raise InputError(f"{name} has shape {A.shape} / {b.shape} for a {n}-D space")
        if self.labels_eq and len(self.labels_eq) != self.A_eq.shape[0]:
            raise InputError("labels_eq must have one label per equality row")
        if self.labels_ub and len(self.labels_ub) != self.A_ub.shape[0]:
            raise InputError("labels_ub must have one label per inequality row")

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def build(cls, space: Space, *, A_eq: Any = None, b_eq: Any = None, A_ub: Any = None,
              b_ub: Any = None, mode: Mode = Mode.FLOAT, labels_eq: Sequence[str] = (),
              labels_ub: Sequence[str] = ()) -> HPolytope:
        """From dense arrays (converted to the mode's number type)."""
        n = space.dim
        conv = _conv(mode)

        def mat(A: Any) -> np.ndarray:
            if A is None or len(A) == 0:
                return _empty(n, mode)
            r = conv(A)
            if r.ndim != 2 or r.shape[1] != n:
                raise InputError(f"constraint matrix has shape {r.shape}, expected (m, {n})",
                                 fix=f"give {n} coefficients per row, one per space variable")
            r.flags.writeable = False
            return r

        def vec(b: Any, m: int) -> np.ndarray:
            r = conv([] if b is None else list(b)).reshape(-1)
            if r.shape != (m,):
                raise InputError(f"right-hand side has {r.shape[0]} entries for {m} rows")
            r.flags.writeable = False
            return r

        Aeq, Aub = mat(A_eq), mat(A_ub)
        return cls(space, Aeq, vec(b_eq, Aeq.shape[0]), Aub, vec(b_ub, Aub.shape[0]), mode,
                   tuple(labels_eq) or ("",) * Aeq.shape[0] if Aeq.shape[0] else (),
                   tuple(labels_ub) or ("",) * Aub.shape[0] if Aub.shape[0] else ())

    @classmethod
    def from_rows(cls, space: Space, *, eq: Sequence[tuple[Mapping[str, Any], Any]] = (),
                  ub: Sequence[tuple[Mapping[str, Any], Any]] = (), mode: Mode = Mode.FLOAT,
                  labels_eq: Sequence[str] = (), labels_ub: Sequence[str] = ()) -> HPolytope:
        """From sparse rows ``({name: coeff}, rhs)``; unknown names are an :class:`InputError`."""
        def dense(rows: Sequence[tuple[Mapping[str, Any], Any]]) -> tuple[list[Any], list[Any]]:
            A, b = [], []
            for coeffs, rhs in rows:
                r: list[Any] = [0] * space.dim
                for name, v in coeffs.items():
                    r[space.index(name)] = v
                A.append(r)
                b.append(rhs)
            return A, b
        Aeq, beq = dense(eq)
        Aub, bub = dense(ub)
        return cls.build(space, A_eq=Aeq, b_eq=beq, A_ub=Aub, b_ub=bub, mode=mode,
                         labels_eq=labels_eq, labels_ub=labels_ub)

    @classmethod
    def whole(cls, space: Space, mode: Mode = Mode.FLOAT) -> HPolytope:
        """The whole space (only its bounds)."""
        return cls.build(space, mode=mode)

    # -- operations ---------------------------------------------------------------------------
    @property
    def dim_ambient(self) -> int:
        return self.space.dim

    def to_mode(self, mode: Mode) -> HPolytope:
        """The same polytope in another number mode (float→exact keeps the binary values)."""
        if mode is self.mode:
            return self
        conv = _conv(mode)

        def c(a: np.ndarray) -> np.ndarray:
            if a.size == 0:
                return _empty(a.shape[1], mode) if a.ndim == 2 else conv([]).reshape(0)
            r = conv(a).reshape(a.shape)
            r.flags.writeable = False
            return r

        return HPolytope(self.space, c(self.A_eq), c(self.b_eq), c(self.A_ub), c(self.b_ub),
                         mode, self.labels_eq, self.labels_ub)

    def lift(self, space: Space) -> HPolytope:
        """Embed into a larger space (which must contain every variable of this one)."""
        if space is self.space or space == self.space:
            return self
        cols = space.embed_columns(self.space)
        dt = float if self.mode is Mode.FLOAT else object

        def widen(A: np.ndarray) -> np.ndarray:
            out = np.zeros((A.shape[0], space.dim), dtype=dt)
            if self.mode is Mode.EXACT:
                out[:] = Fraction(0)
            out[:, cols] = A
            out.flags.writeable = False
            return out

        return HPolytope(space, widen(self.A_eq), self.b_eq, widen(self.A_ub), self.b_ub,
                         self.mode, self.labels_eq, self.labels_ub)

    def intersect(self, *others: HPolytope) -> HPolytope:
        """Intersection; spaces are joined by variable name, modes must agree."""
        space = self.space
        for o in others:
            if o.mode is not self.mode:
                raise InputError("cannot intersect polytopes of different number modes",
                                 fix="convert one with to_mode()")
            space = space.join(o.space)
        parts = [p.lift(space) for p in (self, *others)]
        dt = float if self.mode is Mode.FLOAT else object

        def cat(arrs: list[np.ndarray], n: int | None) -> np.ndarray:
            nonempty = [a for a in arrs if a.shape[0]]
            if not nonempty:
                return _empty(n, self.mode) if n is not None else np.zeros(0, dtype=dt)
            r = np.concatenate(nonempty, axis=0).astype(dt)
            r.flags.writeable = False
            return r

        return HPolytope(
            space,
            cat([p.A_eq for p in parts], space.dim), cat([p.b_eq for p in parts], None),
            cat([p.A_ub for p in parts], space.dim), cat([p.b_ub for p in parts], None),
            self.mode,
            sum((p.labels_eq or ("",) * p.A_eq.shape[0] for p in parts), ()),
            sum((p.labels_ub or ("",) * p.A_ub.shape[0] for p in parts), ()),
        )

    def contains(self, point: Sequence[Any] | Mapping[str, Any], tol: float = 1e-9) -> bool:
        """Membership test: exact in exact mode, with absolute tolerance ``tol`` in float mode.

        ``point`` is a sequence in space order or a mapping by variable name.
        """
        if isinstance(point, Mapping):
            vals = [point[n] for n in self.space.names]
        else:
            vals = list(point)
        if len(vals) != self.space.dim:
            raise InputError(f"point has {len(vals)} coordinates for a {self.space.dim}-D space")
        if self.mode is Mode.EXACT:
            x = as_exact_array(vals)
            ok_eq = all(v == 0 for v in (self.A_eq.dot(x) - self.b_eq)) if self.A_eq.size else True
            ok_ub = all(v <= 0 for v in (self.A_ub.dot(x) - self.b_ub)) if self.A_ub.size else True
            lo, hi = self.space.bounds(Mode.EXACT)
            tol_q: Any = 0
        else:
            x = as_float_array(vals)
            ok_eq = bool(np.all(np.abs(self.A_eq @ x - self.b_eq) <= tol))
            ok_ub = bool(np.all(self.A_ub @ x - self.b_ub <= tol))
            lo, hi = self.space.bounds(Mode.FLOAT)
            tol_q = tol
        ok_b = all(
            (lo[j] is None or x[j] >= lo[j] - tol_q) and (hi[j] is None or x[j] <= hi[j] + tol_q)
            for j in range(len(x)))
        return bool(ok_eq and ok_ub and ok_b)

    def to_lp(self, objective: Mapping[str, Any] | Sequence[Any] | None = None) -> LPProblem:
        """The LP ``minimize objective · x`` over this polytope (the space bounds included)."""
        lo, hi = self.space.bounds(self.mode)
        c = None
        if objective is not None:
            if isinstance(objective, Mapping):
                cv: list[Any] = [0] * self.space.dim
                for k, v in objective.items():
                    cv[self.space.index(k)] = v
                c = cv
            else:
                c = list(objective)
        return LPProblem.build(
            self.space.names, A_eq=self.A_eq, b_eq=self.b_eq, A_ub=self.A_ub, b_ub=self.b_ub,
            bounds=list(zip(lo, hi, strict=True)), c=c, mode=self.mode,
            labels_eq=self.labels_eq, labels_ub=self.labels_ub)

    def feasible(self, *, backend: str | None = None, certify: bool = False) -> LPResult:
        """LP feasibility test of this polytope."""
        return solve(self.to_lp(), backend=backend, certify=certify)
