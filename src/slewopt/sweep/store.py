"""The results folder of a sweep: a manifest, one Parquet part per finished task, one table.

Layout of ``DIR``::

    manifest.json            the spec's digest and text, the job, the axes and their units
    parts/<task key>.parquet one per finished task (ok, uncertified or failed), written
                             atomically (temporary file + rename) as the task finishes
    histories/<task key>.npz the task's time histories (SI; only with ``histories = true``),
                             written atomically before its part (a failed task: an empty one)
    table.parquet            every part in task order, rewritten atomically after each run

A part exists completely or not at all, and is named by its task key, so a rerun after a kill
(of the driver or of a worker) computes exactly the tasks without a part (with histories: the
tasks without both a part and its NPZ), and no task is ever stored twice. A folder made for
another spec is refused.

Each part carries, in its Parquet metadata, the spec's digest and its task's key and index, and
is checked against them (and against its file name) when a run opens the folder: a part that
cannot be read (truncated, empty, overwritten) or that holds another task of the same spec
(copied over another part, or renamed) is moved to ``DIR/rejected/`` with a message naming it,
and its task is computed again; a part of another spec (copied in from another folder) is
refused, naming the file. A histories NPZ that cannot be read is rejected the same way.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from slewopt._io import atomic_write
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.spec import SweepSpec

__all__ = ["MANIFEST", "Store"]

MANIFEST = "manifest.json"
_META = ("task", "key", "status", "reason")
#: The Parquet metadata key of a part's identity (spec digest, task key and index).
PART_META = b"slewopt_sweep_part"


class Store:
    """The results folder ``root`` of ``spec`` (created, or checked against its manifest)."""

    def __init__(self, root: str | Path, spec: SweepSpec) -> None:
        if not str(root).strip():
            raise SweepSpecError("--out", str(root), "must be a folder name (an empty name "
                                 "would write into the current folder)")
        self.root = Path(root)
        self.parts = self.root / "parts"
        self.spec = spec
        manifest = self.root / MANIFEST
        if self.root.exists() and not self.root.is_dir():
            raise SweepSpecError("--out", str(self.root), "exists and is not a folder")
        if manifest.exists():
            self._check_manifest(manifest)
        elif self.root.exists() and any(self.root.iterdir()):
            raise SweepSpecError("--out", str(self.root), "exists, is not empty and has no "
                                 f"{MANIFEST}: not a sweep folder (use a new or empty one)")
        else:
            self._write_manifest()
        self.histories = self.root / "histories" if spec.histories else None
        for folder in (self.parts, self.histories):
            if folder is None:
                continue
            folder.mkdir(parents=True, exist_ok=True)
            for stale in folder.glob(".*"):  # a write cut short by a kill (never a result)
                stale.unlink(missing_ok=True)
        self.rejected: list[tuple[Path, str]] = []
        self._done: set[str] | None = None

    def _check_manifest(self, manifest: Path) -> None:
        spec = self.spec
        what = ("use a new --out folder (or remove this one to start it over)")
        try:
            if not manifest.is_file():
                raise ValueError("not a regular file")
            old = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as exc:
            why = exc.strerror if isinstance(exc, OSError) else str(exc) or type(exc).__name__
            raise SweepSpecError("--out", str(self.root), f"{manifest}: unreadable sweep "
                                 f"manifest ({why}): {what}") from None
        if not isinstance(old, dict) or not isinstance(old.get("spec_digest"), str):
            raise SweepSpecError("--out", str(self.root), f"{manifest}: not a sweep manifest "
                                 f"(it holds {type(old).__name__} {str(old)[:40]!r}, not an "
                                 f"object with a spec_digest): {what}")
        if old["spec_digest"] != spec.digest:
            raise SweepSpecError("--out", str(self.root), (
                f"this folder holds the results of another spec (digest "
                f"{old['spec_digest'][:12]}, made from {old.get('spec_path')}); "
                f"this spec's digest is {spec.digest[:12]}: use a new --out folder, or "
                "rerun the spec that made it"))

    def _write_manifest(self) -> None:
        s = self.spec
        text = s.path.read_text(encoding="utf-8") if s.path is not None else ""
        d = {"spec_digest": s.digest, "spec_path": None if s.path is None else str(s.path),
             "spec_text": text, "problem": str(s.problem_path), "job": s.job,
             "options": s.options, "tasks": s.n_tasks,
             "axes": [{"field": a.field, "unit": a.unit, "values": list(a.numbers)}
                      for a in s.axes],
             "draws": None if s.draws is None else {"count": s.draws.count,
                                                    "seed": s.draws.seed,
                                                    "chunk": s.draws.chunk}}

        def write(tmp: Path) -> None:
            tmp.write_text(json.dumps(d, indent=2, default=str), encoding="utf-8")

        atomic_write(self.root / MANIFEST, write)

    def _reject(self, path: Path, why: str) -> None:
        """Move a damaged or misplaced file to ``DIR/rejected/`` (its task is recomputed)."""
        folder = self.root / "rejected"
        folder.mkdir(exist_ok=True)
        target = folder / path.name
        n = 1
        while target.exists():
            target = folder / f"{path.stem}.{n}{path.suffix}"
            n += 1
        os.replace(path, target)
        self.rejected.append((path, f"{path}: {why}; moved to {target}, its task is computed "
                                    "again"))

    def _part_identity(self, path: Path) -> dict[str, Any] | str:
        """A part's metadata (spec digest, key, task), or why it cannot be read."""
        import pyarrow.parquet as pq

        try:
            meta = pq.read_schema(path).metadata or {}
        except Exception as exc:  # pyarrow's errors for a truncated, empty or garbage file
            return f"not a readable Parquet part ({type(exc).__name__}: {exc})"
        try:
            ident = json.loads(meta[PART_META])
        except (KeyError, ValueError):
            return "a Parquet file without a sweep part's identity (not written by slewopt sweep)"
        if not isinstance(ident, dict) or not {"spec_digest", "key", "task"} <= set(ident):
            return "a Parquet file whose sweep part identity is damaged"
        return ident

    def check_parts(self) -> set[str]:
        """Check every part (and histories NPZ) against the spec; returns the keys of the good
        ones. A damaged part or one under another task's name is moved to ``DIR/rejected/``
        (see :attr:`rejected`); a part of another spec is refused.

        Raises
        ------
        SweepSpecError
            Naming a part made by another spec, and what to do.
        """
        digest = self.spec.digest
        good: set[str] = set()
        for p in sorted(self.parts.glob("*.parquet")):
            if p.name.startswith("."):
                continue
            ident = self._part_identity(p)
            if isinstance(ident, str):
                self._reject(p, ident)
            elif ident["spec_digest"] != digest:
                raise SweepSpecError("--out", str(self.root), (
                    f"{p}: a part of another sweep (spec digest {str(ident['spec_digest'])[:12]}"
                    f"; this spec's is {digest[:12]}), copied in? Move it out of {self.parts}, "
                    "then rerun"))
            elif ident["key"] != p.stem:
                self._reject(p, f"holds task {ident['task']} (key {str(ident['key'])[:12]}) "
                             "under another name (copied or renamed)")
            else:
                good.add(p.stem)
        if self.histories is not None:
            npz = set()
            for p in sorted(self.histories.glob("*.npz")):
                if p.name.startswith("."):
                    continue
                try:
                    with zipfile.ZipFile(p) as z:
                        z.namelist()
                except (OSError, zipfile.BadZipFile, ValueError) as exc:
                    self._reject(p, f"not a readable histories NPZ ({exc})")
                    continue
                npz.add(p.stem)
            good &= npz
        self._done = good
        return good

    def done_keys(self) -> set[str]:
        """Keys of the tasks with a good part, and with its histories when the spec stores
        them (checked by :meth:`check_parts` on the first call)."""
        if self._done is None:
            self.check_parts()
        return set(self._done or ())

    def history_path(self, key: str) -> Path:
        """``DIR/histories/<key>.npz`` (a spec with ``histories = true``)."""
        if self.histories is None:
            raise ValueError("this sweep stores no histories (histories = true in the spec)")
        return self.histories / f"{key}.npz"

    def write(self, record: dict[str, Any]) -> Path:
        """Store one task's record as its part, atomically (its histories first, when the
        spec stores them)."""
        import pandas as pd

        if self.histories is not None:
            arrays = {k: np.asarray(v) for k, v in (record.get("histories") or {}).items()}

            def write_npz(tmp: Path) -> None:
                with open(tmp, "wb") as fh:  # a file object: numpy adds no suffix
                    np.savez(fh, **arrays)

            atomic_write(self.history_path(record["key"]), write_npz)

        n = int(record["rows"])
        data: dict[str, Any] = {"task": np.full(n, record["task"], dtype=np.int64),
                                "key": [record["key"]] * n, "status": [record["status"]] * n,
                                "reason": [record["reason"]] * n}
        for k, v in record["columns"].items():
            arr = np.asarray(v)
            data[k] = np.broadcast_to(arr, (n,)).copy() if arr.ndim == 0 else arr
        data["task_seconds"] = np.full(n, float(record["seconds"]))
        frame = pd.DataFrame(data)
        ident = json.dumps({"spec_digest": self.spec.digest, "key": record["key"],
                            "task": int(record["task"])}).encode()

        def write(tmp: Path) -> None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(frame, preserve_index=False)
            table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                                   PART_META: ident})
            pq.write_table(table, tmp)

        return atomic_write(self.parts / f"{record['key']}.parquet", write)

    def read(self):
        """Every stored part, in task order (pandas DataFrame; empty without parts)."""
        import pandas as pd

        files = sorted(p for p in self.parts.glob("*.parquet") if not p.name.startswith("."))
        if not files:
            return pd.DataFrame({k: [] for k in _META})
        frames = []
        for f in files:
            try:
                frames.append(pd.read_parquet(f))
            except Exception as exc:  # pyarrow's errors: name the file, say what to do
                raise SweepSpecError("--out", str(self.root), f"{f}: unreadable part "
                                     f"({type(exc).__name__}: {exc}); rerun the same command "
                                     "to check the folder and recompute it") from None
        frames = [f for f in frames if len(f)]
        table = pd.concat(frames, ignore_index=True, sort=False)
        order = ["task", "draw"] if "draw" in table.columns else ["task"]
        table = table.sort_values(order, kind="stable").reset_index(drop=True)
        lead = [c for c in _META if c in table.columns]
        return table[lead + [c for c in table.columns if c not in lead]]

    def write_table(self):
        """Write ``table.parquet`` (every part, task order) atomically; returns the table."""
        table = self.read()

        def write(tmp: Path) -> None:
            table.to_parquet(tmp, index=False)

        atomic_write(self.root / "table.parquet", write)
        return table

    @property
    def table_path(self) -> Path:
        """``DIR/table.parquet``."""
        return self.root / "table.parquet"
