"""Hook specifications of fmkernel's plugin system (pluggy, project name ``"fmkernel"``).

Every hook is register-style: fmkernel calls it with a ``register`` callable and the plugin
calls ``register(obj)`` once per thing it provides.  Built-in plugins (package
``fmkernel_plugins``, shipped from the top-level ``plugins/`` directory) are found through the
``fmkernel`` entry-point group exactly as third-party plugins are.

A minimal third-party plugin::

    # my_plugin.py  (entry point:  [project.entry-points.fmkernel] my = "my_plugin")
    from fmkernel.hookspecs import hookimpl

    @hookimpl
    def fmkernel_register_lp_backends(register):
        register(MyBackend())

Tests enforce that every hook below is documented here and exercised by a test.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

__all__ = ["PROJECT_NAME", "hookimpl", "hookspec"]

PROJECT_NAME = "fmkernel"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)


@hookspec
def fmkernel_register_lp_backends(register: Callable[[Any], None]) -> None:
    """Register LP backends.

    Parameters
    ----------
    register : callable
        Call ``register(backend)`` for each backend.  ``backend`` satisfies
        :class:`fmkernel.lp.LPBackend`: attributes ``name`` (str, unique) and ``exact`` (bool),
        methods ``available() -> (bool, str)`` and ``solve(LPProblem) -> LPResult``.  A backend
        may also provide ``solve_many(problems) -> list[LPResult]`` for batched use.
    """


@hookspec
def fmkernel_register_certifiers(register: Callable[[Any], None]) -> None:
    """Register exact verifiers used by certified mode.

    Parameters
    ----------
    register : callable
        Call ``register(certifier)``.  A certifier has ``name`` (str) and
        ``certify(problem: LPProblem, backend: str | None = None) -> LPResult``, which must
        return a verdict checked in exact arithmetic (``certified=True``) and never a float
        verdict.  The certifier named ``"flint"`` is the default.
    """


@hookspec
def fmkernel_register_contact_types(register: Callable[[Any], None]) -> None:
    """Register primitive contact types (vertex–face, edge–edge, ...).

    Parameters
    ----------
    register : callable
        Call ``register(contact_type)``.  A contact type has a unique ``name`` and defines its
        nonlinear gap function symbolically and its extent rule; see ``docs/plugins.md`` and
        :mod:`fmkernel.contacts` for the exact protocol.
    """
