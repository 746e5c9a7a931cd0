"""Permissions of files and directories written atomically.

``tempfile.mkstemp`` and ``mkdtemp`` create their entries readable by the owner only
(0600 and 0700), whatever the umask, because a temporary file may hold secrets. pericem
renames such temporaries onto its outputs (run directories, CSV tables, studies, the
coefficient file), so without a correction those outputs were private while the files
written directly beside them were not (a run directory held a 0600 ``snapshots.csv``
next to a 0644 ``summary.json``). A group-shared results directory, or Dask workers that
run as another user, need the modes that ``open`` and ``mkdir`` would have given.
"""

from __future__ import annotations

import os

__all__ = ["umask", "as_if_created"]


def umask() -> int:
    """The process umask (read by setting and restoring it; the GIL is held throughout)."""
    old = os.umask(0o022)
    os.umask(old)
    return old


def as_if_created(path: str | os.PathLike[str], *, directory: bool = False) -> None:
    """Give ``path`` the mode ``open`` (0666) or ``mkdir`` (0777) would give under the
    current umask."""
    os.chmod(path, (0o777 if directory else 0o666) & ~umask())
