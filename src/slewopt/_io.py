"""Output files that are never left half-written: write to a temporary sibling, then rename."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["FIGURE_FORMATS", "atomic_write", "check_output_path"]

#: File extensions a figure may be saved as (what Matplotlib's Agg, PDF and SVG backends write).
FIGURE_FORMATS = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_path(path: str, flag: str, formats: tuple[str, ...] | None = None) -> Path:
    """Refuse an output path that could not be written, before any computation.

    Parameters
    ----------
    path : str
        The path as given on the command line (a file, or a stem when ``formats`` is None).
    flag : str
        The flag that gave it (``"--plot"``), for the message.
    formats : tuple of str, optional
        Allowed file extensions (without the dot); ``None``: any name (a stem).

    Returns
    -------
    Path
        The path.

    Raises
    ------
    ValueError
        If the path is empty, names a folder, has no or an unknown extension, or its folder
        cannot be created or written.
    """
    if not str(path).strip():
        raise ValueError(f"{flag} = {path!r}: must be a file name")
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{flag} = {path!r}: is a folder; give a file name")
    if formats is not None:
        ext = p.suffix.lower().lstrip(".")
        if ext not in formats:
            shown = f"extension {p.suffix!r}" if ext else "no extension"
            raise ValueError(f"{flag} = {path!r}: {shown}; allowed: "
                             f"{', '.join('.' + f for f in formats)}")
    folder = p.parent
    existing = next((d for d in (folder, *folder.parents) if d.exists()), Path("."))
    if not existing.is_dir():
        raise ValueError(f"{flag} = {path!r}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK) or str(existing.resolve()).startswith("/proc"):
        raise ValueError(f"{flag} = {path!r}: cannot write in {existing}")
    return p


def atomic_write(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then move it into place.

    An interrupted or failing ``write`` leaves any existing ``path`` untouched. The file gets
    the permissions of the user's umask (``mkstemp`` alone would make it private).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())  # as a plain open() would create it
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
    return path
