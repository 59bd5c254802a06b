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
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from slewopt._io import atomic_write
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.spec import SweepSpec

__all__ = ["MANIFEST", "Store"]

MANIFEST = "manifest.json"
_META = ("task", "key", "status", "reason")


class Store:
    """The results folder ``root`` of ``spec`` (created, or checked against its manifest)."""

    def __init__(self, root: str | Path, spec: SweepSpec) -> None:
        self.root = Path(root)
        self.parts = self.root / "parts"
        self.spec = spec
        manifest = self.root / MANIFEST
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise SweepSpecError("--out", str(self.root), f"unreadable {MANIFEST}: {exc}"
                                     ) from None
            if old.get("spec_digest") != spec.digest:
                raise SweepSpecError("--out", str(self.root), (
                    f"this folder holds the results of another spec (digest "
                    f"{str(old.get('spec_digest'))[:12]}, made from {old.get('spec_path')}); "
                    f"this spec's digest is {spec.digest[:12]}: use a new --out folder, or "
                    "rerun the spec that made it"))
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

    def done_keys(self) -> set[str]:
        """Keys of the tasks with a part, and with its histories when the spec stores them
        (temporary files of a killed write are ignored)."""
        done = {p.stem for p in self.parts.glob("*.parquet") if not p.name.startswith(".")}
        if self.histories is not None:
            done &= {p.stem for p in self.histories.glob("*.npz") if not p.name.startswith(".")}
        return done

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

        def write(tmp: Path) -> None:
            frame.to_parquet(tmp, index=False)

        return atomic_write(self.parts / f"{record['key']}.parquet", write)

    def read(self):
        """Every stored part, in task order (pandas DataFrame; empty without parts)."""
        import pandas as pd

        files = sorted(p for p in self.parts.glob("*.parquet") if not p.name.startswith("."))
        if not files:
            return pd.DataFrame({k: [] for k in _META})
        frames = [pd.read_parquet(f) for f in files]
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
