"""Atomic file output: write to a temporary file beside the target, then rename.

A reader never sees a half-written file, and an error leaves the previous file (or none)
in place.  Every file the harness writes goes through here.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path, *, suffix: str = ".tmp"):
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    Parameters
    ----------
    path : str or pathlib.Path
        Final file name; its directory is created if missing.
    suffix : str
        Suffix of the temporary file (some writers, e.g. ``numpy.savez``, add their own
        unless it is already there).

    Yields
    ------
    pathlib.Path
        Where to write.  Removed if the block raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (``newline=""``: line ends as given)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)
