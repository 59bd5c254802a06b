"""The error of an invalid sweep spec: the key, the value and what is allowed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["SweepSpecError"]


class SweepSpecError(ValueError):
    """A sweep spec is invalid; printed ``source: key = value: what is allowed``.

    Parameters
    ----------
    key : str
        Dotted key of the spec, e.g. ``"draws.count"`` (``""`` for the file as a whole).
    value : object or None
        The offending value as written (``None``: none, e.g. a missing key).
    allowed : str
        What is wrong and what is allowed.
    source : str or Path, optional
        The spec file.
    """

    def __init__(self, key: str, value: Any, allowed: str,
                 source: str | Path | None = None) -> None:
        super().__init__(key, value, allowed, source)
        self.key, self.value, self.allowed, self.source = key, value, allowed, source

    def __str__(self) -> str:
        prefix = f"{self.source}: " if self.source is not None else ""
        head = ""
        if self.key:
            head = f"{self.key} = {self.value!r}: " if self.value is not None else f"{self.key}: "
        return f"{prefix}{head}{self.allowed}"
