"""Progress on stderr: one line per stage and, on a terminal, tqdm bars with rate and ETA.

A job takes ``progress``, a callable given one line per stage; a :class:`Reporter` (what the
command line passes) also draws a bar for each long loop (:func:`bar`). Bars go to stderr, never
to stdout, and show only when stderr is a terminal, unless the environment variable
``SLEWOPT_PROGRESS`` asks otherwise (``bars``/``1``: always; ``lines``/``0``: never).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import TextIO

from tqdm import tqdm

__all__ = ["ENV", "Reporter", "bar", "bars_wanted"]

ENV = "SLEWOPT_PROGRESS"
"""Environment variable overriding whether bars are drawn (``bars``/``1`` or ``lines``/``0``)."""


def bars_wanted(stream: TextIO | None = None) -> bool:
    """Whether to draw bars on ``stream`` (default stderr): ``SLEWOPT_PROGRESS`` if set, else
    whether the stream is a terminal."""
    value = os.environ.get(ENV, "").strip().lower()
    if value in ("1", "bars", "on", "yes", "true"):
        return True
    if value in ("0", "lines", "off", "no", "false"):
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class Reporter:
    """Stage lines ``[tag] message`` and bars on stderr for the jobs' ``progress``.

    Parameters
    ----------
    tag : str
        The command's name, at the start of every line and bar.
    bars : bool, optional
        Draw bars (default: :func:`bars_wanted`).
    stream : file, optional
        Where to write (default: ``sys.stderr`` at each call).
    """

    def __init__(self, tag: str, *, bars: bool | None = None, stream: TextIO | None = None):
        self.tag = tag
        self._stream = stream
        self.bars = bars_wanted(self.stream) if bars is None else bool(bars)

    @property
    def stream(self) -> TextIO:
        """The stream written to."""
        return sys.stderr if self._stream is None else self._stream

    def __call__(self, message: str) -> None:
        """One stage line (above any bar being drawn)."""
        tqdm.write(f"[{self.tag}] {message}", file=self.stream)
        self.stream.flush()

    def bar(self, total: int, desc: str, unit: str = "it") -> tqdm:
        """A bar of ``total`` steps (disabled when bars are not wanted)."""
        return tqdm(total=total, desc=f"[{self.tag}] {desc}", unit=unit, file=self.stream,
                    disable=not self.bars, leave=True, dynamic_ncols=True, mininterval=0.2)


def bar(progress: Callable[[str], None] | None, total: int, desc: str,
        unit: str = "it") -> tqdm:
    """The bar of a job's loop: drawn by a :class:`Reporter` ``progress``, else a silent one
    (``update()`` and ``with`` work either way)."""
    make = getattr(progress, "bar", None)
    if callable(make):
        return make(total, desc, unit)
    return tqdm(total=total, disable=True)
