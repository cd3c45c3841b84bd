"""The ``fmkernel`` command line (click).  The CLI only parses, calls and prints.

Exit codes: 0 ok, 1 the plan (or certificate) fails, 2 usage or input error.  Bad input never
produces a traceback: :class:`~fmkernel.errors.InputError` becomes a one-line message on stderr.
"""

from __future__ import annotations

import sys
from typing import Any

import click

from ..errors import InputError

__all__ = ["main"]


class FmkernelGroup(click.Group):
    """A click group that turns input errors into a clean message and exit code 2."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except InputError as exc:
            click.echo(f"fmkernel: error: {exc}", err=True)
            ctx.exit(2)
        except (click.ClickException, click.exceptions.Exit, click.exceptions.Abort):
            raise
        except KeyboardInterrupt:
            click.echo("fmkernel: interrupted", err=True)
            ctx.exit(130)


@click.group(cls=FmkernelGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="fmkernel")
def main() -> None:
    """fmkernel: fine-motion assembly planning under uncertainty.

    Linearized C-surfaces in a generalized C-space of pose and model-error variables,
    contact-state lattices by linear programming, forward projection of uncertainty regions,
    applied-wrench constraints, and exact certificates a third party can check.
    """


def _register_commands() -> None:
    from . import plugins_cmd

    plugins_cmd.register(main)
    # Further stages register here (each module exposes register(group)).
    import importlib

    for mod in ("polytope_cmd", "certificate_cmd", "wrench_cmd", "contacts_cmd", "states_cmd",
                "verify_cmd", "plan_cmd", "demo_cmd"):
        try:
            m = importlib.import_module(f"{__name__}.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{mod}":
                raise
            continue
        m.register(main)


_register_commands()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
