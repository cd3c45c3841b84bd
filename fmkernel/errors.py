"""Exception types.

Every error a user can cause by bad input is an :class:`InputError`: it names the source (file or
problem index), the field, what is wrong and how to fix it.  The CLI turns it into a message on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

__all__ = ["BackendUnavailableError", "FmkernelError", "InputError"]


class FmkernelError(Exception):
    """Base class of every error fmkernel raises on purpose."""


class InputError(FmkernelError):
    """Bad input: malformed file, unknown name, NaN, inconsistent data, missing backend.

    Parameters
    ----------
    message : str
        What is wrong.
    source : str, optional
        The file (or other source, such as ``"problem 3"``) the bad value came from.
    field : str, optional
        The field path inside the source, such as ``"parts.peg.size"`` or ``"A_ub[2]"``.
    fix : str, optional
        What the user should do about it.

    Examples
    --------
    >>> str(InputError("must be a number", source="plan.toml", field="mu", fix="write mu = 0.3"))
    'plan.toml: field mu: must be a number (fix: write mu = 0.3)'
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        field: str | None = None,
        fix: str | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.field = field
        self.fix = fix
        super().__init__(self.__str__())

    def __str__(self) -> str:
        parts = []
        if self.source:
            parts.append(f"{self.source}:")
        if self.field:
            parts.append(f"field {self.field}:")
        parts.append(self.message)
        text = " ".join(parts)
        if self.fix:
            text += f" (fix: {self.fix})"
        return text

    def with_context(
        self, *, source: str | None = None, field_prefix: str | None = None
    ) -> InputError:
        """Return a copy with a source filled in and/or a prefix put before the field."""
        field = self.field
        if field_prefix:
            field = f"{field_prefix}.{field}" if field else field_prefix
        return InputError(self.message, source=self.source or source, field=field, fix=self.fix)


class BackendUnavailableError(InputError):
    """An LP backend (or other plugin) was asked for but is not installed or not registered."""
