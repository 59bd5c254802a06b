"""The one protocol every result a user gets follows (minimum time, comparison, surfaces,
simulation, tuning, validation).

A :class:`JobResult` carries

- ``data``: what ``slewopt COMMAND --json`` prints, as plain JSON values in the problem's display
  units (``data["units"]`` names the unit of every dimensional key; keys ending in ``_deg``,
  ``_s`` or ``_hz`` carry their unit in the name);
- ``arrays``: the histories and per-draw or per-point tables, in SI;
- the live objects that produced it (the library's own result, the modal model), kept for
  :meth:`JobResult.plot` and for further work in Python; they are not saved.

Every result has ``summary()`` (the text the command prints), ``to_dict()`` (what ``--json``
prints), ``units``, ``save(stem)`` (``stem.json`` and ``stem.npz``, each written atomically),
``load(stem)`` (the round trip: the loaded result has the same ``to_dict()``, ``summary()`` and
arrays), ``plot(file=None)`` (a Matplotlib figure, also written to ``file`` when given) and,
where the result is a table, ``to_pandas()`` (pandas is the optional ``slewopt[pandas]`` extra).
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from slewopt import __version__
from slewopt._io import atomic_write

__all__ = ["JobResult", "load_result", "plain", "text_table"]

FORMAT = "slewopt-result/1"
META = "slewopt_result"  # the key of the saved JSON that says what it holds
_REGISTRY: dict[str, type[JobResult]] = {}


def plain(value: Any) -> Any:
    """``value`` as plain JSON values: numpy scalars and arrays to Python numbers and lists,
    tuples to lists, non-finite floats to ``None``."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def text_table(headers: list[str], rows: list[list[str]]) -> str:
    """A plain-text table with right-aligned columns."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(headers)]
    line = "  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(out)


def _stem(stem: str | Path) -> Path:
    p = Path(stem)
    return p.with_suffix("") if p.suffix in (".json", ".npz") else p


@dataclass(frozen=True)
class JobResult:
    """Base of every front-door result: the shared protocol.

    Attributes
    ----------
    data : dict
        What the command prints with ``--json`` (display units, plain JSON values).
    arrays : dict of str to ndarray
        Histories and tables in SI, saved to the NPZ file.
    live : object or None
        The library result that produced it (``None`` after :meth:`load`); not saved.
    """

    data: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    live: Any = field(default=None, compare=False, repr=False)

    kind: ClassVar[str] = "result"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _REGISTRY[cls.kind] = cls

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", plain(self.data))
        object.__setattr__(self, "arrays", {k: np.asarray(v) for k, v in self.arrays.items()})

    # ------------------------------------------------------------------ the protocol
    def to_dict(self) -> dict[str, Any]:
        """What ``--json`` prints (a deep copy: plain JSON values, display units)."""
        return copy.deepcopy(self.data)

    @property
    def units(self) -> dict[str, str]:
        """Unit of every dimensional key of :meth:`to_dict` (the problem's display units)."""
        return dict(self.data.get("units", {}))

    def summary(self) -> str:
        """The text the command prints."""
        raise NotImplementedError

    def table(self) -> dict[str, np.ndarray] | None:
        """Columns of the result's table (``None`` if it is not a table)."""
        return None

    def to_pandas(self):
        """The result's table as a :class:`pandas.DataFrame` (needs ``slewopt[pandas]``)."""
        cols = self.table()
        if cols is None:
            raise TypeError(f"{type(self).__name__} is not a table (no to_pandas); use "
                            "to_dict() or arrays")
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the installation
            raise ImportError("to_pandas() needs pandas: pip install 'slewopt[pandas]'") from None
        return pd.DataFrame({k: np.asarray(v) for k, v in cols.items()})

    def figure(self, file: str | Path | None = None):
        """Draw the result (subclasses); ``file`` is written when given."""
        raise NotImplementedError

    def plot(self, file: str | Path | None = None):
        """A Matplotlib figure of the result, also saved to ``file`` (PNG, PDF, SVG) if given.

        Needs the live result (a result from :meth:`load` has only its numbers).
        """
        if self.live is None:
            raise ValueError(f"{type(self).__name__}.plot: this result was loaded from a file "
                             "and has no histories to draw; plot the result of the job itself")
        return self.figure(file)

    def save(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``stem.json`` (:meth:`to_dict`, plus a ``"slewopt_result"`` entry naming the
        result's kind, format and version) and ``stem.npz``
        (:attr:`arrays`), each atomically; returns the two paths."""
        base = _stem(stem)
        doc = {**self.data, META: {"format": FORMAT, "kind": self.kind,
                                   "version": __version__}}
        text = json.dumps(doc, indent=2, allow_nan=False)
        jpath = atomic_write(base.with_name(base.name + ".json"),
                             lambda tmp: tmp.write_text(text, encoding="utf-8"))

        def write_npz(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **self.arrays)

        npath = atomic_write(base.with_name(base.name + ".npz"), write_npz)
        return jpath, npath

    @classmethod
    def load(cls, stem: str | Path) -> JobResult:
        """Read a result written by :meth:`save` (its numbers and arrays, no live objects).

        Raises
        ------
        ValueError
            One line naming the file: missing, not UTF-8 JSON, nested too deeply, not a
            slewopt result, a result of another kind, an NPZ that cannot be read (damaged,
            a folder, or holding pickled objects), or fields its :meth:`summary` cannot use.
        """
        base = _stem(stem)
        jpath = base.with_name(base.name + ".json")
        try:
            if jpath.exists() and not jpath.is_file():
                raise ValueError("not a regular file")
            doc = json.loads(jpath.read_text(encoding="utf-8"))
        except OSError as exc:
            raise ValueError(f"{jpath}: not a readable slewopt result ({exc.strerror})"
                             ) from None
        except UnicodeDecodeError as exc:
            raise ValueError(f"{jpath}: not a slewopt result (not UTF-8 text: byte "
                             f"{exc.start})") from None
        except RecursionError:
            raise ValueError(f"{jpath}: not a slewopt result (JSON nested too deeply)") from None
        except ValueError as exc:  # json.JSONDecodeError and the folder case
            raise ValueError(f"{jpath}: not a readable slewopt result ({exc})") from None
        meta = doc.pop(META, None) if isinstance(doc, dict) else None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError(f"{jpath}: not a slewopt result file (no {META!r} entry of "
                             f"format {FORMAT!r})")
        kind = meta.get("kind")
        if not isinstance(kind, str):
            raise ValueError(f"{jpath}: not a slewopt result file ({META}.kind = {kind!r}: "
                             "must be the name of a result kind)")
        if kind not in _REGISTRY:
            _import_job_modules()  # they define (register) every result kind

        target = _REGISTRY.get(kind) if cls is JobResult else cls
        if target is None or target.kind != kind:
            known = ", ".join(sorted(k for k in _REGISTRY if k != "result"))
            raise ValueError(f"{jpath}: holds a {kind!r} result, not a "
                             + (f"{cls.kind!r} one" if cls is not JobResult
                                else f"known kind ({known})"))
        npath = base.with_name(base.name + ".npz")
        arrays: dict[str, np.ndarray] = {}
        if npath.exists() or npath.is_symlink():
            try:
                with np.load(npath, allow_pickle=False) as z:
                    arrays = {k: z[k] for k in z.files}
            except Exception as exc:  # numpy's, zipfile's and zlib's errors: name the file
                why = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
                raise ValueError(f"{npath}: not a readable slewopt result NPZ "
                                 f"({type(exc).__name__}: {why})") from None
        try:
            result = target(doc, arrays)
            result.summary()
            result.table()
        except Exception as exc:  # a forged or damaged file: its fields are not the kind's
            raise ValueError(f"{jpath}: not a valid {kind!r} result (its fields do not "
                             f"make one: {type(exc).__name__}: {exc})") from None
        return result


def _import_job_modules() -> None:
    """Import every module of :mod:`slewopt.jobs` (the package itself exports lazily), so that
    each result type they define is registered under its ``kind``."""
    import importlib
    import pkgutil

    import slewopt.jobs

    for info in pkgutil.iter_modules(slewopt.jobs.__path__):
        importlib.import_module(f"slewopt.jobs.{info.name}")


def load_result(stem: str | Path) -> JobResult:
    """Read any result written by ``result.save(stem)``; returns the right result type."""
    return JobResult.load(stem)
