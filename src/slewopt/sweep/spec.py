"""Sweep specifications: a TOML file naming a base problem, a job, its options and the axes.

A spec is validated like a problem file: every unknown key, wrong type, empty axis, bad unit
or impossible value is a :class:`SweepSpecError` naming the key, the value and what is allowed.
Each grid value is checked by overriding the base problem's raw TOML value and re-running the
problem loader's own validation, so a unit mismatch is reported with the loader's message.

Notes
-----
The format::

    problem = "../tamu1991.toml"      # required: base problem file, relative to the spec
    job = "mintime"                   # required: one of JOBS
    description = "..."               # optional
    histories = true                  # optional (default false): also store each task's time
                                      # histories as NPZ (jobs mintime, simulate, validate)

    [options]                         # optional: the job's options (see jobs.OPTIONS)
    modes = 1

    [axes]                            # optional: grids over named problem fields
    "hub.inertia" = ["4 ozf*in*s^2", "8 ozf*in*s^2"]          # a list of values
    "beams.modulus" = { linspace = ["130e6 ozf/in^2", "190e6 ozf/in^2"], num = 10 }
    "beams.tip_mass" = { logspace = ["0.1 ozf*s^2/in", "1 ozf*s^2/in"], num = 5 }
    # (unquoted dotted keys, hub.inertia = [...], mean the same)

    [draws]                           # job = "validate" only: Monte Carlo plant draws from
    count = 100000                    # the problem's [uncertainty]; integer >= 1
    seed = 0                          # integer >= 0
    chunk = 500                       # draws per task (integer >= 1; default DEFAULT_CHUNK)

Tasks are the Cartesian product of the axes (the first axis varies slowest) and, for
``validate``, the chunks of draws of each grid point. Each task is keyed by the SHA-256 of its
full inputs (the overridden problem data, the job, its options and its draws).
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slewopt.problem.errors import ProblemError
from slewopt.problem.load import parse_problem, read_text_file
from slewopt.problem.units import split_quantity
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.jobs import JOBS, check_options

__all__ = ["DEFAULT_CHUNK", "FORMAT", "HISTORY_JOBS", "MAX_AXIS_VALUES", "MAX_CHUNK",
           "MAX_TASKS", "Axis", "Draws", "SweepSpec",
           "SweepSpecError", "Task", "canonical_hash", "load_sweep", "parse_sweep"]

#: Version of the task-key recipe; bump when a job's meaning changes.
FORMAT = 2
#: Draws per validation task unless the spec says otherwise (a batched loop of this size
#: costs seconds, so the per-task overhead of any engine is small against it).
DEFAULT_CHUNK = 250
_TOP = ("problem", "job", "description", "histories", "options", "axes", "draws")
#: Jobs whose tasks have time histories to store (``histories = true``).
HISTORY_JOBS = ("mintime", "simulate", "validate")
_DRAWS = ("count", "seed", "chunk")
_FORMS = ("linspace", "logspace")
#: Most values one axis may have (each is checked by the problem loader when the spec is read).
MAX_AXIS_VALUES = 10_000
#: Most tasks one sweep may have: the folder holds one part per task.
MAX_TASKS = 1_000_000
#: Most draws one validation task flies (one batch in memory, as ``slewopt validate``).
MAX_CHUNK = 10_000


def canonical_hash(obj: Any) -> str:
    """SHA-256 of the canonical JSON of ``obj`` (sorted keys, exact float reprs)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Axis:
    """One grid axis over a problem field.

    Attributes
    ----------
    field : str
        Dotted problem field, e.g. ``"hub.inertia"``.
    values : tuple
        The raw TOML values put in the problem file (strings with units, or numbers).
    numbers : tuple of float
        Each value's number in ``unit`` (the unit the spec wrote), for tables and plots.
    unit : str
        The unit of ``numbers`` (``""`` for dimensionless fields).
    """

    field: str
    values: tuple
    numbers: tuple[float, ...]
    unit: str

    @property
    def column(self) -> str:
        """Column name in the result table."""
        return self.field


@dataclass(frozen=True)
class Draws:
    """Monte Carlo plant draws of a ``validate`` sweep: ``count`` draws, ``chunk`` per task."""

    count: int
    seed: int
    chunk: int


@dataclass(frozen=True)
class Task:
    """One unit of work: a grid point (and a range of draws), keyed by its inputs' hash.

    Attributes
    ----------
    index : int
        Position in the spec's task order.
    key : str
        SHA-256 of the task's full inputs.
    job : str
        The job name.
    options : dict
        The job's options.
    problem : dict
        The raw problem data with the grid point's overrides.
    source : str
        The base problem file (named in errors).
    point : dict
        Axis field -> number in the axis unit (the grid point).
    draws : tuple of int or None
        ``(start, stop, seed)`` of the draws this task flies (validate), else ``None``.
    histories : bool
        Also return the task's time histories (they do not change its results, so they are
        not part of its key).
    """

    index: int
    key: str
    job: str
    options: dict
    problem: dict
    source: str
    point: dict
    draws: tuple[int, int, int] | None = None
    histories: bool = False


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec (see the module docstring).

    Attributes
    ----------
    path : Path or None
        The spec file.
    problem_path : Path
        The base problem file.
    problem_data : dict
        Its raw TOML data.
    job : str
    options : dict
        The job's options, defaults filled in.
    axes : tuple of Axis
    draws : Draws or None
    description : str
    histories : bool
        Store each task's time histories as NPZ beside its part.
    """

    path: Path | None
    problem_path: Path
    problem_data: dict
    job: str
    options: dict
    axes: tuple[Axis, ...]
    draws: Draws | None
    description: str = ""
    histories: bool = False

    @property
    def digest(self) -> str:
        """Hash of everything that defines the results (not the file's comments or paths)."""
        return canonical_hash({
            "format": FORMAT, "job": self.job, "options": self.options,
            "problem": self.problem_data,
            "axes": [[a.field, list(a.values)] for a in self.axes],
            "draws": None if self.draws is None else [self.draws.count, self.draws.seed,
                                                      self.draws.chunk],
            **({"histories": True} if self.histories else {}),
        })

    @property
    def n_points(self) -> int:
        """Grid points (1 without axes)."""
        return math.prod(len(a.values) for a in self.axes)

    @property
    def n_tasks(self) -> int:
        """Tasks in the sweep."""
        per = 1 if self.draws is None else math.ceil(self.draws.count / self.draws.chunk)
        return self.n_points * per

    @property
    def _chunks(self) -> int:
        return 1 if self.draws is None else math.ceil(self.draws.count / self.draws.chunk)

    def task(self, index: int) -> Task:
        """Task ``index`` of the spec's task order (computed alone, without the others)."""
        if not 0 <= index < self.n_tasks:
            raise IndexError(f"task {index}: the spec has {self.n_tasks} tasks")
        point_index, chunk_index = divmod(index, self._chunks)
        combo = []
        for axis in reversed(self.axes):  # the first axis varies slowest
            point_index, i = divmod(point_index, len(axis.values))
            combo.append(i)
        return self._make(index, tuple(reversed(combo)), chunk_index)

    def _make(self, index: int, combo: tuple[int, ...], chunk_index: int) -> Task:
        data = self.problem_data
        point: dict[str, float] = {}
        for axis, i in zip(self.axes, combo, strict=True):
            data = override(data, axis.field, axis.values[i])
            point[axis.column] = axis.numbers[i]
        chunk = None
        if self.draws is not None:
            d = self.draws
            s = chunk_index * d.chunk
            chunk = (s, min(s + d.chunk, d.count), d.seed)
        key = canonical_hash({"format": FORMAT, "job": self.job, "options": self.options,
                              "problem": data, "draws": chunk})
        return Task(index, key, self.job, self.options, data, str(self.problem_path), point,
                    chunk, self.histories)

    def iter_tasks(self, limit: int | None = None) -> Iterator[Task]:
        """The tasks in order (at most ``limit``), each made when it is asked for: a sweep of
        many tasks starts at once and holds one task at a time."""
        n = self.n_tasks if limit is None else min(limit, self.n_tasks)
        index = 0
        for combo in itertools.product(*(range(len(a.values)) for a in self.axes)):
            for chunk_index in range(self._chunks):
                if index >= n:
                    return
                yield self._make(index, combo, chunk_index)
                index += 1

    def tasks(self, limit: int | None = None) -> list[Task]:
        """The tasks in order (at most ``limit``), as a list (:meth:`iter_tasks` makes them
        one at a time)."""
        return list(self.iter_tasks(limit))


def override(data: Mapping[str, Any], field: str, value: Any) -> dict:
    """A deep copy of problem ``data`` with the dotted ``field`` set to ``value``."""
    out = json.loads(json.dumps(data, default=str))
    parts = field.split(".")
    node = out
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise SweepSpecError(f"axes.{field!r}", None, f"{part!r} is not a table of the "
                                 "problem file")
    node[parts[-1]] = value
    return out


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _flatten_axes(table: Mapping[str, Any], prefix: str = "",
                  out: dict[str, Any] | None = None) -> dict[str, Any]:
    """``{"hub": {"inertia": [...]}}`` and ``{"hub.inertia": [...]}`` alike -> dotted keys;
    a field given twice (once quoted, once dotted) is refused."""
    out = {} if out is None else out
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and not any(k in value for k in (*_FORMS, "num")):
            _flatten_axes(value, f"{name}.", out)
            continue
        if name in out:
            raise SweepSpecError(f"axes.{name!r}", None, "given twice (as a quoted key "
                                 f"\"{name}\" and as a dotted key {name}): give each axis once")
        out[name] = value
    return out


def _distinct(key: str, spec: Any, numbers: tuple[float, ...], ranged: bool) -> None:
    """Refuse an axis with two equal values: they are one task key, one part, one row."""
    seen: dict[float, int] = {}
    for i, x in enumerate(numbers):
        if x in seen:
            if ranged:
                raise SweepSpecError(key, dict(spec), f"points {seen[x]} and {i} are equal "
                                     f"(to 12 digits: {x:.12g}); a range's points must be "
                                     "distinct: use fewer points or wider ends")
            raise SweepSpecError(key, spec, f"values {seen[x]} and {i} are equal ({x:.12g} "
                                 "to 12 digits); give each grid value once")
        seen[x] = i


def _axis_values(field: str, spec: Any) -> tuple[tuple, tuple[float, ...], str]:
    """The raw values, their numbers and their unit, from a list or a linspace/logspace."""
    key = f"axes.{field!r}"
    if isinstance(spec, list):
        if not spec:
            raise SweepSpecError(key, spec, "empty axis: give at least one value")
        if len(spec) > MAX_AXIS_VALUES:
            raise SweepSpecError(key, f"<list of {len(spec)} values>", f"at most "
                                 f"{MAX_AXIS_VALUES} values per axis")
        numbers, units = [], set()
        for i, v in enumerate(spec):
            if _is_number(v):
                numbers.append(float(v))
                units.add("")
            elif isinstance(v, str):
                try:
                    number, unit = split_quantity(v, f"{key}[{i}]")
                except ProblemError as exc:
                    raise SweepSpecError(f"{key}[{i}]", v, exc.allowed) from None
                numbers.append(number)
                units.add(unit)
            else:
                raise SweepSpecError(f"{key}[{i}]", v, "must be a number or a '<number> <unit>' "
                                     "string")
        if len(units) > 1:
            raise SweepSpecError(key, spec, f"write every value in one unit (found "
                                 f"{', '.join(sorted(map(repr, units)))})")
        rounded = tuple(float(f"{x:.12g}") for x in numbers)
        _distinct(key, spec, rounded, ranged=False)
        return tuple(spec), tuple(numbers), units.pop()
    if not isinstance(spec, Mapping):
        raise SweepSpecError(key, spec, "must be a list of values or a table {linspace = "
                             "[start, stop], num = N} (or logspace)")
    forms = [f for f in _FORMS if f in spec]
    unknown = [k for k in spec if k not in (*_FORMS, "num")]
    if unknown or len(forms) != 1:
        raise SweepSpecError(key, dict(spec), "a range is {linspace = [start, stop], num = N} "
                             "or {logspace = [start, stop], num = N}")
    form = forms[0]
    num = spec.get("num")
    if not _is_int(num) or num < 1:
        raise SweepSpecError(f"{key}.num", num, "empty axis: num must be an integer >= 1")
    if num > MAX_AXIS_VALUES:
        raise SweepSpecError(f"{key}.num", num, f"at most {MAX_AXIS_VALUES} points per axis "
                             "(each is a problem the spec checks and a task per point of the "
                             "other axes): use fewer points, or split the range into specs")
    ends = spec[form]
    if not isinstance(ends, list) or len(ends) != 2:
        raise SweepSpecError(f"{key}.{form}", ends, "must be [start, stop]")
    parsed = []
    for i, v in enumerate(ends):
        if _is_number(v):
            parsed.append((float(v), ""))
        else:
            try:
                parsed.append(split_quantity(v, f"{key}.{form}[{i}]"))
            except ProblemError as exc:
                raise SweepSpecError(f"{key}.{form}[{i}]", v, exc.allowed) from None
    (a, ua), (b, ub) = parsed
    if ua != ub:
        raise SweepSpecError(f"{key}.{form}", ends, f"both ends need the same unit ({ua!r} and "
                             f"{ub!r})")
    if form == "logspace":
        if not (a > 0 and b > 0):
            raise SweepSpecError(f"{key}.logspace", ends, "both ends must be > 0")
        numbers = np.geomspace(a, b, num)
    else:
        numbers = np.linspace(a, b, num)
    nums = tuple(float(f"{x:.12g}") for x in numbers)
    _distinct(key, spec, nums, ranged=True)
    values = tuple((f"{x:.12g} {ua}" if ua else x) for x in nums)
    return values, nums, ua


def _check_value(data: Mapping[str, Any], field: str, value: Any, source: Path) -> None:
    """Re-run the problem loader on the base problem with ``field = value``."""
    try:
        parse_problem(override(data, field, value), source)
    except ProblemError as exc:
        raise SweepSpecError(f"axes.{field!r}", value, f"problem field {exc.field or field}: "
                             f"{exc.allowed}") from None


def _field_exists(data: Mapping[str, Any], field: str) -> bool:
    node: Any = data
    for part in field.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return not isinstance(node, Mapping)


def parse_sweep(data: Mapping[str, Any], path: str | Path | None = None) -> SweepSpec:
    """Validate a parsed spec (``path``: the spec file; the problem is relative to it)."""
    src = None if path is None else Path(path)
    try:
        return _parse(data, src)
    except SweepSpecError as exc:
        if exc.source is None and src is not None:
            raise SweepSpecError(exc.key, exc.value, exc.allowed, src) from None
        raise


def _parse(data: Mapping[str, Any], src: Path | None) -> SweepSpec:
    for key in data:
        if key not in _TOP:
            close = difflib.get_close_matches(key, _TOP, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SweepSpecError(key, None, f"unknown key; allowed: {', '.join(_TOP)}{hint}")
    for key in ("problem", "job"):
        if key not in data:
            raise SweepSpecError(key, None, "missing required key")
    prob = data["problem"]
    if not isinstance(prob, str) or not prob.strip():
        raise SweepSpecError("problem", prob, "must be a problem file path (a string)")
    problem_path = Path(prob) if src is None else (src.parent / prob)
    try:
        problem_data = tomllib.loads(read_text_file(problem_path, "problem file"))
    except ProblemError as exc:
        raise SweepSpecError("problem", prob, f"{problem_path}: {exc.allowed}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError("problem", prob, f"{problem_path}: TOML syntax error: {exc}"
                             ) from None
    except RecursionError:
        raise SweepSpecError("problem", prob, f"{problem_path}: TOML nested too deeply"
                             ) from None
    try:
        parse_problem(problem_data, problem_path)
    except ProblemError as exc:
        raise SweepSpecError("problem", prob, f"invalid problem file: {exc}") from None
    job = data["job"]
    if job not in JOBS:
        raise SweepSpecError("job", job, f"must be one of {', '.join(map(repr, JOBS))}")
    options = data.get("options", {})
    if not isinstance(options, Mapping):
        raise SweepSpecError("options", options, "must be a table [options]")
    options = check_options(job, dict(options))
    axes_table = data.get("axes", {})
    if not isinstance(axes_table, Mapping):
        raise SweepSpecError("axes", axes_table, "must be a table [axes]")
    axes = []
    for field, spec in _flatten_axes(axes_table).items():
        values, numbers, unit = _axis_values(field, spec)
        if not _field_exists(problem_data, field):
            # a field the base file leaves out: the loader decides whether it exists
            _check_value(problem_data, field, values[0], problem_path)
        for v in values:
            _check_value(problem_data, field, v, problem_path)
        axes.append(Axis(field, values, numbers, unit))
    draws = None
    if "draws" in data:
        draws = _draws(data["draws"], job)
    elif job == "validate":
        raise SweepSpecError("draws", None, "missing table [draws] (count, seed): job = "
                             "'validate' flies Monte Carlo plant draws")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SweepSpecError("description", description, "must be a string")
    histories = data.get("histories", False)
    if not isinstance(histories, bool):
        raise SweepSpecError("histories", histories, "must be true or false")
    if histories and job not in HISTORY_JOBS:
        raise SweepSpecError("histories", histories, f"job = {job!r} has no time histories; "
                             f"only {', '.join(map(repr, HISTORY_JOBS))} do")
    spec = SweepSpec(src, problem_path, problem_data, job, options, tuple(axes), draws,
                     description, histories)
    if spec.n_tasks > MAX_TASKS:
        sizes = " x ".join(str(len(a.values)) for a in spec.axes) or "1"
        per = "" if draws is None else f" x {spec._chunks} chunks of draws"
        raise SweepSpecError("", None, f"{spec.n_tasks} tasks ({sizes} grid points{per}); at "
                             f"most {MAX_TASKS} (one part file each): use fewer grid points"
                             + ("" if draws is None else " or a larger draws.chunk")
                             + ", or split the sweep into specs")
    return spec


def _draws(table: Any, job: str) -> Draws:
    if job != "validate":
        raise SweepSpecError("draws", None, f"only for job = 'validate' (job is {job!r})")
    if not isinstance(table, Mapping):
        raise SweepSpecError("draws", table, "must be a table [draws]")
    for key in table:
        if key not in _DRAWS:
            raise SweepSpecError(f"draws.{key}", None, f"unknown key; allowed: "
                                 f"{', '.join(_DRAWS)}")
    if "count" not in table:
        raise SweepSpecError("draws.count", None, "missing required key (an integer >= 1)")
    count, seed = table["count"], table.get("seed", 0)
    chunk = table.get("chunk", DEFAULT_CHUNK)
    if not _is_int(count) or count < 1:
        raise SweepSpecError("draws.count", count, "must be an integer >= 1")
    if not _is_int(seed) or seed < 0:
        raise SweepSpecError("draws.seed", seed, "must be an integer >= 0")
    if not _is_int(chunk) or chunk < 1:
        raise SweepSpecError("draws.chunk", chunk, "must be an integer >= 1")
    if chunk > MAX_CHUNK:
        raise SweepSpecError("draws.chunk", chunk, f"at most {MAX_CHUNK} draws per task (one "
                             "task flies its draws in one batch, in memory)")
    return Draws(count, seed, min(chunk, count))


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file.

    Raises
    ------
    SweepSpecError
        If the file is missing, not a regular file, larger than 1 MiB, not UTF-8 (a leading
        byte-order mark is accepted), not TOML, or any key is invalid (named in the message).
    """
    path = Path(path)
    try:
        data = tomllib.loads(read_text_file(path, "sweep spec"))
    except ProblemError as exc:
        raise SweepSpecError("", None, exc.allowed, path) from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError("", None, f"TOML syntax error: {exc}", path) from None
    except RecursionError:
        raise SweepSpecError("", None, "TOML nested too deeply", path) from None
    return parse_sweep(data, path)
