"""The ``slewopt`` command line: one subcommand per module, each argument parsing and printing
over the front door (:mod:`slewopt.jobs`)."""

from __future__ import annotations

from typing import Any

__all__ = ["main"]


def __getattr__(name: str) -> Any:
    if name == "main":
        from slewopt.cli.main import main

        return main
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
