"""LP problems whose answers are known by construction, and exact checkers that use no solver.

Shared by the LP tests (``from lp_cases import ...``; pytest puts ``tests/`` on ``sys.path``).

* :func:`suite_cases` — problems of the benchmark suite (``benchmarks/lp_suite.py``: dyadic data,
  so the float problem *is* the constructed rational problem) with their construction point or
  construction Farkas multipliers.
* :func:`hand_cases` — small problems derived by hand in the docstrings below, in float and
  exact mode, including a rational gap of 1e-12 that only an exact solver decides correctly.
* :func:`witness_violation`, :func:`farkas_defect` — exact (Fraction) checks written out here,
  independent of the backends and of the certifier.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from fmkernel.lp import Farkas, LPProblem
from fmkernel.numbers import Mode

__all__ = [
    "Case",
    "exact_farkas",
    "farkas_defect",
    "hand_cases",
    "lp_suite",
    "suite_cases",
    "witness_violation",
]

REPO = Path(__file__).resolve().parent.parent


def lp_suite() -> ModuleType:
    """The benchmark suite module ``benchmarks/lp_suite.py`` (loaded by path)."""
    name = "lp_suite"
    mod = sys.modules.get(name)
    if mod is None:
        spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / "lp_suite.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return mod


@dataclass(frozen=True, eq=False)
class Case:
    """A problem and its answer by construction.

    Attributes
    ----------
    name : str
    problem : LPProblem
    feasible : bool
    gap : float
        Margin of the verdict by construction (0 for degenerate feasible sets); a float solver
        is only expected to agree when ``gap > 1e-6``.
    witness : list of Fraction or None
        A feasible point (feasible cases).
    farkas : Farkas or None
        Exact multipliers proving infeasibility (infeasible cases).
    """

    name: str
    problem: LPProblem
    feasible: bool
    gap: float
    witness: list[Fraction] | None = None
    farkas: Farkas | None = None


def _fr(v: Any) -> Fraction:
    return v if isinstance(v, Fraction) else Fraction(v)


def exact_farkas(f: Farkas) -> Farkas:
    """The same multipliers as Fractions (float values taken at their exact binary value)."""
    def conv(a: np.ndarray) -> np.ndarray:
        out = np.empty(len(a), dtype=object)
        out[:] = [_fr(v) for v in a]
        return out

    return Farkas(conv(f.eq), conv(f.ub), conv(f.lower), conv(f.upper), exact=True)


def witness_violation(p: LPProblem, x: Any) -> Fraction:
    """Largest constraint violation of ``x`` in exact arithmetic (0 iff ``x`` is feasible).

    Every row of the exact view of ``p`` is evaluated with Fractions: ``|A_eq x − b_eq|``,
    ``max(A_ub x − b_ub, 0)``, ``max(lo − x, 0)``, ``max(x − hi, 0)``.
    """
    e = p.exact_view
    xs = [_fr(v) for v in x]
    assert len(xs) == e.n
    worst = Fraction(0)
    for i in range(e.m_eq):
        worst = max(worst, abs(sum((a * v for a, v in zip(e.A_eq[i], xs, strict=True)),
                                   Fraction(0)) - e.b_eq[i]))
    for i in range(e.m_ub):
        worst = max(worst, sum((a * v for a, v in zip(e.A_ub[i], xs, strict=True)),
                               Fraction(0)) - e.b_ub[i])
    for j in range(e.n):
        if e.lower[j] is not None:
            worst = max(worst, e.lower[j] - xs[j])
        if e.upper[j] is not None:
            worst = max(worst, xs[j] - e.upper[j])
    return worst


def farkas_defect(p: LPProblem, f: Farkas) -> tuple[Fraction, Fraction, Fraction]:
    """Exact defects of a Farkas vector: ``(sign, identity, value)``.

    ``sign`` is the most negative of ``y_ub, y_lower, y_upper`` and the multipliers on absent
    bounds (as ``-|y|``), negated (0 when all signs are right); ``identity`` is
    ``max_j |(y_eq A_eq + y_ub A_ub − y_lower + y_upper)_j|``; ``value`` is
    ``y_eq·b_eq + y_ub·b_ub − y_lower·lo + y_upper·hi``.  A valid certificate has
    ``sign == 0``, ``identity == 0`` and ``value < 0``.
    """
    e = p.exact_view
    g = exact_farkas(f)
    assert (len(g.eq), len(g.ub), len(g.lower), len(g.upper)) == (e.m_eq, e.m_ub, e.n, e.n)
    sign = Fraction(0)
    for v in (*g.ub, *g.lower, *g.upper):
        sign = max(sign, -v)
    for j in range(e.n):
        if e.lower[j] is None:
            sign = max(sign, abs(g.lower[j]))
        if e.upper[j] is None:
            sign = max(sign, abs(g.upper[j]))
    identity = Fraction(0)
    for j in range(e.n):
        col = (sum((g.eq[i] * e.A_eq[i, j] for i in range(e.m_eq)), Fraction(0))
               + sum((g.ub[i] * e.A_ub[i, j] for i in range(e.m_ub)), Fraction(0))
               - g.lower[j] + g.upper[j])
        identity = max(identity, abs(col))
    value = (sum((g.eq[i] * e.b_eq[i] for i in range(e.m_eq)), Fraction(0))
             + sum((g.ub[i] * e.b_ub[i] for i in range(e.m_ub)), Fraction(0)))
    for j in range(e.n):
        if e.lower[j] is not None:
            value -= g.lower[j] * e.lower[j]
        if e.upper[j] is not None:
            value += g.upper[j] * e.upper[j]
    return sign, identity, value


def suite_cases(count: int = 60, seed: int | None = None) -> list[Case]:
    """The first ``count`` problems of the benchmark suite as cases (exact witness/Farkas)."""
    S = lp_suite()
    out = []
    for sp in S.make_suite(count, S.DEFAULT_SEED if seed is None else seed):
        out.append(Case(
            name=f"suite[{sp.index}]:{sp.category}", problem=sp.problem, feasible=sp.feasible,
            gap=sp.gap,
            witness=None if sp.witness is None else [Fraction(v) for v in sp.witness],
            farkas=None if sp.farkas is None else exact_farkas(sp.farkas)))
    return out


def _exact(name: str, variables: list[str], feasible: bool, gap: float, *,
           witness: list[Any] | None = None, farkas: tuple[list[Any], ...] | None = None,
           mode: Mode = Mode.EXACT, **data: Any) -> Case:
    p = LPProblem.build(variables, mode=mode, **data)
    f = None
    if farkas is not None:
        f = exact_farkas(Farkas(*(np.array([Fraction(v) for v in part] or [], dtype=object)
                                  for part in farkas)))
    return Case(name, p, feasible, gap,
                witness=None if witness is None else [Fraction(v) for v in witness], farkas=f)


def hand_cases() -> list[Case]:
    """Small problems with answers derived by hand.

    * ``triangle``: x, y >= 0, x + y <= 1 — feasible at (1/4, 1/4), gap 1/2.
    * ``empty_by_sum``: x, y >= 0, x + y <= -1 — infeasible: 1·(x + y <= -1) plus
      1·(x >= 0) and 1·(y >= 0) give 0 <= -1 (y_ub = 1, y_lower = (1, 1)), gap 1.
    * ``single_point_2d``: x + y <= 1, x - y <= 0, -2x <= -1 (x >= 1/2) — summing the rows
      with weights (1, 1, 1) gives 0 <= 0, so all three are tight at the only point (1/2, 1/2).
    * ``segment_3d``: x + y + z = 1, x - y <= 0, y - x <= 0, 0 <= x, y, z <= 1 — the set
      {x = y, z = 1 − 2x, 0 <= x <= 1/2} is one-dimensional; (1/4, 1/4, 1/2) is in it.
    * ``equality_clash``: x + y = 1, x + y = 2 (free) — infeasible with y_eq = (1, −1):
      0 = 1 − 2 = −1 < 0.
    * ``thirds_gap`` (exact mode): x >= 1/3 + 10^-12, 3x <= 1 — infeasible: 3·(−x <=
      −1/3 − 10^-12) + (3x <= 1) gives 0 <= −3·10^-12, so y_ub = (3, 1); gap 3e-12: float
      solvers need not see it.
    * ``thirds_touch`` (exact mode): x >= 1/3, 3x <= 1 — the single point x = 1/3.
    * ``decimal_tenths`` (exact mode): x + y = 0.3 read exactly as 3/10, x = 0.1, y = 0.2:
      feasible exactly at (1/10, 2/10) (binary floats of 0.1 + 0.2 miss 0.3).
    """
    F = Fraction
    return [
        _exact("triangle", ["x", "y"], True, 0.5, witness=["1/4", "1/4"], mode=Mode.FLOAT,
               A_ub=[[1, 1]], b_ub=[1], bounds=[[0, None], [0, None]]),
        _exact("empty_by_sum", ["x", "y"], False, 1.0, mode=Mode.FLOAT,
               farkas=([], [1], [1, 1], [0, 0]),
               A_ub=[[1, 1]], b_ub=[-1], bounds=[[0, None], [0, None]]),
        _exact("single_point_2d", ["x", "y"], True, 0.0, witness=["1/2", "1/2"],
               mode=Mode.FLOAT, A_ub=[[1, 1], [1, -1], [-2, 0]], b_ub=[1, 0, -1]),
        _exact("segment_3d", ["x", "y", "z"], True, 0.0, witness=["1/4", "1/4", "1/2"],
               mode=Mode.FLOAT, A_eq=[[1, 1, 1]], b_eq=[1], A_ub=[[1, -1, 0], [-1, 1, 0]],
               b_ub=[0, 0], bounds=[[0, 1]] * 3),
        _exact("equality_clash", ["x", "y"], False, 1.0, mode=Mode.FLOAT,
               farkas=([1, -1], [], [0, 0], [0, 0]), A_eq=[[1, 1], [1, 1]], b_eq=[1, 2]),
        _exact("thirds_gap", ["x"], False, 3e-12, farkas=([], [3, 1], [0], [0]),
               A_ub=[[-1], [3]], b_ub=[-(F(1, 3) + F(1, 10**12)), 1]),
        _exact("thirds_touch", ["x"], True, 0.0, witness=["1/3"],
               A_ub=[[-1], [3]], b_ub=[F(-1, 3), 1]),
        _exact("decimal_tenths", ["x", "y"], True, 0.0, witness=["0.1", "0.2"],
               A_eq=[[1, 1], [1, 0]], b_eq=["0.3", "0.1"]),
    ]
