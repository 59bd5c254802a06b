"""The single error type raised for an invalid problem file or problem dictionary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["ProblemError"]

_MAX_SHOWN = 80


def _show(value: Any) -> str:
    """Short ``repr`` of a value as the user wrote it (tables elided, long values cut)."""
    if isinstance(value, dict):
        return "{...}"
    if hasattr(value, "item") and getattr(value, "shape", None) == ():  # numpy scalar
        value = value.item()  # 'inf', not 'np.float64(inf)'
    text = repr(value)
    if len(text) > _MAX_SHOWN:
        text = text[: _MAX_SHOWN - 3] + "..."
    return text


class ProblemError(ValueError):
    """A problem file (or dictionary) is invalid.

    Parameters
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"beams.EI"``; ``""`` for the file as a whole.
    value : object or None
        The offending value as written in the file; ``None`` when there is none (a missing
        field, an unreadable file).
    allowed : str
        What is wrong / what is allowed, e.g. ``"must be positive"``.
    source : str or Path or None
        The file the problem came from, if any.

    Examples
    --------
    >>> str(ProblemError("beams.EI", "-3 ozf*in^2", "must be positive", "problems/x.toml"))
    "problems/x.toml: beams.EI = '-3 ozf*in^2': must be positive"
    """

    def __init__(
        self,
        field: str,
        value: Any,
        allowed: str,
        source: str | Path | None = None,
    ) -> None:
        super().__init__(field, value, allowed, source)
        self.field = field
        self.value = value
        self.allowed = allowed
        self.source = source

    def with_source(self, source: str | Path | None) -> ProblemError:
        """Return a copy of this error naming ``source`` as the file."""
        return ProblemError(self.field, self.value, self.allowed, source)

    def __str__(self) -> str:
        prefix = f"{self.source}: " if self.source is not None else ""
        if self.field and self.value is not None:
            head = f"{self.field} = {_show(self.value)}: "
        elif self.field:
            head = f"{self.field}: "
        else:
            head = ""
        return f"{prefix}{head}{self.allowed}"
