"""``fmkernel check-certificate``: re-verify a certificate with rational arithmetic only.

Exit 0 when every item holds, 1 when a well-formed certificate fails (the message names the
item and what failed), 2 when the file is not a certificate at all.
"""

from __future__ import annotations

from pathlib import Path

import click

from ..certificate import CertificateFormatError, check_certificate, load_certificate
from ..io import dumps_json

__all__ = ["register"]


def register(group: click.Group) -> None:
    @group.command("check-certificate")
    @click.argument("file", type=click.Path(dir_okay=False))
    @click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
    def check_certificate_cmd(file: str, as_json: bool) -> None:
        """Re-verify the certificate FILE (no LP solver; exact rationals only)."""
        try:
            text = Path(file).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise CertificateFormatError(f"cannot read the file ({exc})", source=file) from None
        report = check_certificate(load_certificate(text, source=file), source=file)
        if as_json:
            click.echo(dumps_json(report.to_json()), nl=False)
        else:
            for it in report.items:
                state = (("ok" + (f" ({it.reason})" if it.reason else "")) if it.ok
                         else f"FAILED at {it.failed}: {it.reason}")
                click.echo(f"item {it.index} ({it.id}, {it.kind}, {it.verdict}): {state}")
            n = len(report.items)
            if report.valid:
                click.echo(f"{file}: valid certificate ({n} item{'s' if n != 1 else ''})")
                click.echo(f"certificate proves: {report.proves}")
        if not report.valid:
            if report.claim_failure is not None:
                click.echo(f"fmkernel: certificate {file}: claim fails: {report.claim_failure}",
                           err=True)
            for it in report.failures:
                click.echo(f"fmkernel: certificate {file}: item {it.index} ({it.id}) fails: "
                           f"{it.failed}: {it.reason}", err=True)
            click.get_current_context().exit(1)
