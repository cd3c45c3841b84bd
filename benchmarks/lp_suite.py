"""Reproducible suite of small dense LP feasibility problems with answers known by construction.

The problems have the size fmkernel meets (issue 2, deliverable 9): 12–18 variables, 1–4
equalities and 26–60 inequalities counting a box ``-B_j <= x_j <= B_j`` on every variable (the
box is given as variable bounds).  Six categories, problem ``i`` having category
``CATEGORIES[i % 6]``:

``interior``
    a point ``x0`` strictly inside every inequality (slacks in [1/16, 1]).
``near_feasible``
    feasible by a hair: a few rows are tight at ``x0`` and a *shifted cut*
    ``g·x >= h - margin`` is added, where ``g·x <= h`` is a nonnegative combination of the
    tight rows (tight at ``x0``); the feasible set is a sliver of width ``margin`` in
    [1e-9, 1e-3].
``infeasible_cut``
    the same cut shifted the other way, ``g·x >= h + gap`` with ``gap`` in [1e-4, 1/4]:
    infeasible, with the Farkas multipliers of the combination (and 1 on the cut).
``single_point``
    ``n`` generic rows tight at ``x0`` plus the row ``-(Σ μ_i a_i)`` (μ > 0), also tight:
    the feasible set is ``{x0}``.
``lower_dimensional``
    implicit equalities (a row and its negation, or three rows summing to zero, all tight)
    and ``x0`` on some box faces: feasible, of lower dimension than ``n - m_eq``.
``infeasible_hair``
    a shifted cut with ``gap`` in [1e-13, 1e-7]: infeasible by less than float tolerances.

Exactness by construction: every coefficient is a dyadic rational small enough that the float64
data *is* the intended rational data (matrix entries ``k / 2^(8+s)`` with ``|a| <= 1``, ``x0``
entries ``k / 2^10`` (box faces ``k / 8``), slacks, margins and gaps multiples of ``2^-46``,
``|b| < 64``), and every product and partial sum in ``A @ x0`` is exactly representable, so
float arithmetic computes ``b`` exactly.  The construction point and the Farkas multipliers are
returned too; the tests check them with Fractions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmkernel.lp import Farkas, LPProblem

__all__ = [
    "CATEGORIES",
    "DEFAULT_COUNT",
    "DEFAULT_SEED",
    "SuiteProblem",
    "make_problem",
    "make_suite",
]

CATEGORIES = ("interior", "near_feasible", "infeasible_cut", "single_point",
              "lower_dimensional", "infeasible_hair")
DEFAULT_SEED = 20261212
DEFAULT_COUNT = 2000

_ROW_BITS = 8         # generic matrix entries k / 2^8, |k| <= 2^8
_X_BITS = 10          # construction point entries k / 2^10, |x0_j| <= 1/2
_RHS_BITS = 46        # slacks, margins, gaps: multiples of 2^-46


@dataclass(frozen=True, eq=False)
class SuiteProblem:
    """One suite problem and what its construction proves.

    Attributes
    ----------
    index : int
    category : str
        One of :data:`CATEGORIES`.
    problem : LPProblem
        Float problem (``c = None``) whose float data equals the constructed rationals.
    feasible : bool
        The answer by construction.
    gap : float
        Margin by construction: the smallest slack at ``x0`` (``interior``), the sliver width
        (``near_feasible``), the infeasibility gap of the shifted cut (the infeasible
        categories), 0 for the degenerate sets (``single_point``, ``lower_dimensional``).
    witness : ndarray of shape (n,) or None
        The construction point ``x0`` (feasible problems).
    farkas : Farkas or None
        Construction multipliers (infeasible problems), float values that are exact dyadics.
    """

    index: int
    category: str
    problem: LPProblem
    feasible: bool
    gap: float
    witness: np.ndarray | None
    farkas: Farkas | None


def _dyadic(value: float, bits: int = _RHS_BITS) -> float:
    """``value`` rounded to a multiple of ``2^-bits`` (at least one unit)."""
    return max(1.0, round(value * 2.0**bits)) / 2.0**bits


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _generic_rows(rng: np.random.Generator, k: int, n: int) -> np.ndarray:
    return rng.integers(-2**_ROW_BITS, 2**_ROW_BITS + 1, size=(k, n)) / 2.0**_ROW_BITS


def _normalized(row: np.ndarray) -> tuple[np.ndarray, float]:
    """``row / 2^s`` with the least ``s >= 0`` making ``max |entry| <= 1`` (exact)."""
    s = max(0, math.ceil(math.log2(float(np.abs(row).max())))) if np.any(row) else 0
    return row / 2.0**s, 2.0**-s


def _slacks(rng: np.random.Generator, k: int) -> np.ndarray:
    return np.array([_dyadic(v) for v in rng.uniform(1 / 16, 1, size=k)])


def make_problem(index: int, seed: int = DEFAULT_SEED) -> SuiteProblem:
    """Problem ``index`` of the suite with ``seed`` (independent of every other index).

    Parameters
    ----------
    index : int
        Position in the suite; the category is ``CATEGORIES[index % 6]``.
    seed : int

    Returns
    -------
    SuiteProblem
    """
    category = CATEGORIES[index % len(CATEGORIES)]
    rng = np.random.default_rng([seed, index])
    n = int(rng.integers(12, 19))
    m_eq = int(rng.integers(1, 5))
    k_min = {"single_point": n + 1 + 3, "lower_dimensional": 8}.get(category, 6)
    total = int(rng.integers(max(26, 2 * n + k_min), 61))  # inequalities including the box
    k = total - 2 * n                                       # general inequality rows
    B = rng.integers(5, 17, size=n) / 8.0                   # box half-widths in [5/8, 2]
    x0 = rng.integers(-2**(_X_BITS - 1), 2**(_X_BITS - 1) + 1, size=n) / 2.0**_X_BITS
    A_eq = _generic_rows(rng, m_eq, n)
    lower = -B
    upper = B.copy()
    A = _generic_rows(rng, k, n)
    slack = _slacks(rng, k)
    y_ub = np.zeros(k)
    y_eq = np.zeros(m_eq)
    gap = 0.0
    feasible = True

    if category == "interior":
        gap = float(slack.min())
    elif category in ("near_feasible", "infeasible_cut", "infeasible_hair"):
        # Rows S tight at x0; the cut row (last) is -g·x <= -(h ± gap), g = Σ λ_i a_i + μ A_eq.
        size = int(rng.integers(2, 6))
        S = rng.choice(k - 1, size=size, replace=False)
        slack[S] = 0.0
        lam = rng.integers(1, 4, size=size).astype(float)
        mu = rng.integers(-1, 2, size=m_eq).astype(float)
        g, scale = _normalized(lam @ A[S] + mu @ A_eq)
        A[k - 1] = -g
        if category == "near_feasible":
            gap = _dyadic(_log_uniform(rng, 1e-9, 1e-3))
            slack[k - 1] = gap                 # -g·x0 = -h <= -(h - gap) + ... : slack gap
        else:
            lo_gap, hi_gap = (1e-4, 0.25) if category == "infeasible_cut" else (1e-13, 1e-7)
            gap = _dyadic(_log_uniform(rng, lo_gap, hi_gap))
            feasible = False
            slack[k - 1] = -gap                # violated by gap at x0, and everywhere else
            y_ub[S] = lam * scale
            y_ub[k - 1] = 1.0
            y_eq = mu * scale
    elif category == "single_point":
        # rows 0..n-1 generic and tight; row n = -(Σ μ_i a_i)/2^s, tight: the set is {x0}.
        slack[: n + 1] = 0.0
        mu = rng.integers(1, 4, size=n).astype(float)
        A[n], _ = _normalized(-(mu @ A[:n]))
    elif category == "lower_dimensional":
        # implicit equalities: (a, -a) and (a1, a2, -(a1 + a2)/2^s), tight; x0 on box faces.
        slack[:5] = 0.0
        A[1] = -A[0]
        A[4], _ = _normalized(-(A[2] + A[3]))
        faces = rng.choice(n, size=int(rng.integers(1, 3)), replace=False)
        x0[faces] = upper[faces]
    else:  # pragma: no cover
        raise ValueError(category)

    b_eq = A_eq @ x0
    b_ub = A @ x0 + slack
    # Shuffle the inequality rows so that the special rows are not always first or last.
    perm = rng.permutation(k)
    A, b_ub, y_ub = A[perm], b_ub[perm], y_ub[perm]
    problem = LPProblem.build(
        [f"x{j}" for j in range(n)], A_eq=A_eq, b_eq=b_eq, A_ub=A, b_ub=b_ub,
        bounds=[[float(lo), float(hi)] for lo, hi in zip(lower, upper, strict=True)])
    farkas = None
    if not feasible:
        farkas = Farkas(eq=y_eq, ub=y_ub, lower=np.zeros(n), upper=np.zeros(n))
    return SuiteProblem(index, category, problem, feasible, gap,
                        x0 if feasible else None, farkas)


def make_suite(count: int = DEFAULT_COUNT, seed: int = DEFAULT_SEED) -> list[SuiteProblem]:
    """The first ``count`` problems of the suite (a prefix of any longer suite)."""
    return [make_problem(i, seed) for i in range(count)]
