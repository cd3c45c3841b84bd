"""fmkernel: a kernel for fine-motion assembly planning under uncertainty.

Implements "Augmenting a Nominal Assembly Motion Plan with a Compliant Behavior": linearized
C-surfaces in a generalized C-space of pose twist plus model-error variables, contact polytopes,
LEGAL as a union of convex cells, the contact-state lattice, forward projection and
verification, applied-wrench constraints, and exact certification.
"""

from __future__ import annotations

from .errors import FmkernelError, InputError
from .lp import Farkas, LPProblem, LPResult, LPStatus, solve
from .numbers import Mode
from .polytope import HPolytope
from .space import Space, Variable

__all__ = [
    "Farkas",
    "FmkernelError",
    "HPolytope",
    "InputError",
    "LPProblem",
    "LPResult",
    "LPStatus",
    "Mode",
    "Space",
    "Variable",
    "solve",
]

__version__ = "0.1.0"
