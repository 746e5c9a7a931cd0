"""A folder that pericem writes: the checks before any work, the marker, and its atomic
replacement.

Every output folder pericem creates (``pericem run column --out DIR``, a deck's
``[output].directory``, ``pericem reproduce --out DIR``) holds a marker file
``.pericem-output``: JSON with the writer, the pericem version, the time, the process
and host, and every path the writer put in the folder. pericem never deletes or
overwrites anything it did not write, so a folder is refused, with a one-line
``OutputDirectoryError`` (a ``ValueError``: exit 2 on the command line) that names the
path and the flag, when it is

* ``/``, the home folder or a folder that contains it, or one that contains (or is) the
  working directory (so ``.`` and ``..``) or the deck file;
* an existing file, or a symbolic link (its target is the folder to name);
* an existing non-empty folder without the marker (a user's folder), one whose marker
  does not list all of its contents (files added by hand since), or an earlier pericem
  output when ``--overwrite`` is not given;
* below a folder that is not writable.

Which folder: ``--out`` is resolved against the working directory; a deck's relative
``[output].directory`` against the deck's folder (not the working directory), so a deck
writes to the same place wherever it is run from. When both are given and differ,
``--out`` wins and the command says so on stderr (``cli.py``).

Replacement: the result is written into a fresh hidden sibling
``.pericem-tmp-<pid>-<token>``; an old output is then renamed aside to
``.pericem-old-<pid>-<token>-<name>``, the new one renamed into place, and the old one
deleted. DIR is therefore never partial: it holds the complete old result, or (for the
instant between the two renames) nothing, or the complete new one. A failure removes
the temporary and leaves the old result untouched.

Leftovers: a run killed before it finished leaves its hidden sibling behind. Each later
write in the same parent folder removes the siblings that carry pericem's name and its
marker (or are empty) and whose creating process is no longer running on this host, or
that are older than ``STALE_AGE_S``; an old output left aside by a run killed between its
two renames is renamed back into place when that place is still empty. ``study create``
uses the same temporaries with its own prefix (``studies/study.py``).
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import socket
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, TypeVar

from .file_modes import as_if_created

__all__ = [
    "MARKER",
    "TEMP_PREFIX",
    "ASIDE_PREFIX",
    "STALE_AGE_S",
    "OutputDirectoryError",
    "OutputDirectory",
    "resolve",
    "read_marker",
    "write_marker",
    "make_temporary",
    "remove_stale",
    "restore_stale_asides",
]

MARKER = ".pericem-output"
TEMP_PREFIX = ".pericem-tmp-"
ASIDE_PREFIX = ".pericem-old-"
STALE_AGE_S = 7 * 24 * 3600.0  # a temporary this old is stale even if its PID runs again

T = TypeVar("T")


class OutputDirectoryError(ValueError):
    """An output folder pericem refuses to write (the message names the path and flag)."""


def resolve(raw: str | os.PathLike[str], base: Path | None = None) -> Path:
    """The absolute, normalised path of `raw` (a leading ``~`` is the home folder, as in
    a shell), a relative one taken against `base` (the working directory by default).
    Symbolic links are kept (they are checked apart)."""
    p = Path(raw).expanduser()
    if not p.is_absolute():
        p = (base if base is not None else Path.cwd()) / p
    return Path(os.path.abspath(p))


def _within(inner: Path, outer: Path) -> bool:
    """Whether `inner` is `outer` or lies below it (both real paths)."""
    return inner == outer or outer in inner.parents


def _real(p: Path | str) -> Path:
    """`p` with every symbolic link resolved (what two paths are compared by)."""
    return Path(os.path.realpath(p))


def _protected_reason(path: Path, deck: Path | None) -> str | None:
    """Why `path` may never be an output folder (None: it may)."""
    real = _real(path)
    home, cwd = _real(Path.home()), _real(os.getcwd())
    if real.parent == real:
        return "is the root folder"
    if _within(cwd, real):
        return "is the working directory" if real == cwd else "contains the working directory"
    if _within(home, real):
        return "is the home folder" if real == home else "contains the home folder"
    if deck is not None and _within(_real(deck), real):
        return f"contains the deck {deck}"
    return None


def read_marker(folder: Path) -> dict | None:
    """The marker of `folder` (None when it has none, or it is not pericem's JSON)."""
    try:
        data = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("written_by") == "pericem" else None


def _contents(folder: Path) -> set[str]:
    """Every path below `folder` (files and folders, relative, '/'-separated), the
    marker excepted."""
    out = set()
    for dirpath, dirnames, filenames in os.walk(folder):
        rel = Path(dirpath).relative_to(folder)
        out.update((rel / n).as_posix() for n in dirnames + filenames)
    out.discard(MARKER)
    return out


def _existing_reason(path: Path, overwrite: bool) -> str | None:
    """Why the existing entry at `path` may not be replaced (None: absent, empty, or an
    earlier pericem output with every file its own and `overwrite` given)."""
    if path.is_symlink():
        return f"is a symbolic link (to {os.readlink(path)}); give the folder itself"
    if not path.exists():
        return None
    if not path.is_dir():
        return "is an existing file; give a folder"
    try:
        if not any(path.iterdir()):
            return None
    except OSError as e:
        return f"cannot be read ({e.strerror})"
    marker = read_marker(path)
    if marker is None:
        return f"is a non-empty folder that pericem did not write (no {MARKER}); give a new or empty folder"
    foreign = sorted(_contents(path) - set(marker.get("entries", [])))
    if foreign:
        shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        return f"holds files pericem did not write ({shown}); move them or give another folder"
    if not overwrite:
        return "holds an earlier pericem output; give --overwrite to replace it"
    return None


def _unwritable_reason(path: Path) -> str | None:
    """Why pericem could not create `path` and its temporary sibling (None: it can)."""
    above = path.parent
    while not above.exists() and above.parent != above:
        above = above.parent
    if not above.is_dir():
        return f"lies below {above}, which is a file"
    if not os.access(above, os.W_OK | os.X_OK):
        return f"lies in {above}, which is not writable"
    return None


def _pid_running(pid: int) -> bool:
    """Whether a process `pid` runs on this host (one of another user's counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _marker_record(writer: str, entries: list[str]) -> dict:
    from . import __version__

    return {
        "written_by": "pericem",
        "writer": writer,
        "version": __version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "entries": entries,
    }


def write_marker(folder: Path, writer: str, entries: list[str] = ()) -> None:
    """Write `folder`'s marker: who wrote it, when, and the paths it holds."""
    path = folder / MARKER
    path.write_text(json.dumps(_marker_record(writer, sorted(entries)), indent=1) + "\n")


def make_temporary(parent: Path, prefix: str = TEMP_PREFIX, writer: str = "pericem") -> Path:
    """A fresh hidden folder `<prefix><pid>-<token>` in `parent`, with the umask's mode
    and a marker, so that a later `remove_stale` recognises it once this process is
    gone."""
    tmp = Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-", dir=parent))
    as_if_created(tmp, directory=True)
    write_marker(tmp, writer)
    return tmp


def _creator_pid(name: str, prefix: str) -> int | None:
    """The PID in a name `<prefix><pid>-...` (None: not such a name)."""
    if not name.startswith(prefix):
        return None
    pid = name[len(prefix) :].split("-", 1)[0]
    return int(pid) if pid.isdigit() else None


def _is_stale(entry: Path, pid: int) -> bool:
    """Whether the hidden sibling `entry`, made by process `pid`, is pericem's and
    abandoned: it holds pericem's marker (or nothing), and its process no longer runs
    on this host or its last change (creation, or the rename that put it aside) is older
    than STALE_AGE_S."""
    marker = read_marker(entry)
    try:
        empty = not any(entry.iterdir())
        age = time.time() - entry.lstat().st_ctime
    except OSError:
        return False
    if marker is None and not empty:
        return False
    here = marker is None or marker.get("host") == socket.gethostname()
    return age > STALE_AGE_S or (here and not _pid_running(pid))


def _stale_siblings(parent: Path, prefix: str) -> list[Path]:
    """The abandoned pericem folders `<prefix><pid>-*` in `parent`."""
    try:
        entries = sorted(parent.iterdir())
    except OSError:
        return []
    found = []
    for entry in entries:
        pid = _creator_pid(entry.name, prefix)
        if pid is not None and not entry.is_symlink() and entry.is_dir() and _is_stale(entry, pid):
            found.append(entry)
    return found


def remove_stale(parent: Path, prefix: str = TEMP_PREFIX) -> list[Path]:
    """Delete the abandoned temporaries `<prefix><pid>-*` in `parent`; returns them.
    Anything that is not pericem's, or whose process still runs, is left alone."""
    done = []
    for entry in _stale_siblings(parent, prefix):
        shutil.rmtree(entry, ignore_errors=True)
        if not entry.exists():
            done.append(entry)
    return done


def restore_stale_asides(parent: Path) -> list[Path]:
    """Settle the old outputs that a killed run left aside in `parent`
    (`.pericem-old-<pid>-<token>-<name>`): put one back at `<name>` when that place is
    still free (the run died between its two renames), delete it otherwise (the new
    output is in place). Returns the entries settled."""
    done = []
    for entry in _stale_siblings(parent, ASIDE_PREFIX):
        parts = entry.name[len(ASIDE_PREFIX) :].split("-", 2)
        target = parent / parts[-1]
        try:
            if len(parts) == 3 and not target.exists() and not target.is_symlink():
                os.rename(entry, target)
            else:
                shutil.rmtree(entry)
        except OSError:
            continue
        done.append(entry)
    return done


@dataclass(frozen=True)
class OutputDirectory:
    """An output folder that passed the checks (`checked`), written by `write`."""

    path: Path
    flag: str
    overwrite: bool = False
    given: str | None = None

    @classmethod
    def checked(
        cls,
        raw: str | os.PathLike[str],
        *,
        flag: str,
        overwrite: bool = False,
        base: Path | None = None,
        deck: str | os.PathLike[str] | None = None,
    ) -> "OutputDirectory":
        """The folder `raw` (given with `flag`; relative to `base`, default the working
        directory) after every check; raises OutputDirectoryError before anything is
        written."""
        given = os.fspath(raw)
        if not given.strip():
            raise OutputDirectoryError(f"{flag} {given!r}: is empty; give a folder")
        out = cls(resolve(given, base), flag, overwrite, given)
        out.check(None if deck is None else Path(deck))
        return out

    def _refuse(self, reason: str) -> OutputDirectoryError:
        shown = str(self.path) if self.given in (None, str(self.path)) else f"{self.given} ({self.path})"
        return OutputDirectoryError(f"{self.flag} {shown}: refused: it {reason}")

    def check(self, deck: Path | None = None) -> None:
        """Raise OutputDirectoryError if this folder may not be written (now)."""
        for reason in (
            _protected_reason(self.path, deck),
            _existing_reason(self.path, self.overwrite),
            _unwritable_reason(self.path),
        ):
            if reason is not None:
                raise self._refuse(reason)

    def _temporary(self, writer: str) -> Path:
        parent = self.path.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            cleaned = restore_stale_asides(parent) + remove_stale(parent)
            tmp = make_temporary(parent, TEMP_PREFIX, writer)
        except OSError as e:
            raise self._refuse(f"cannot be created in {parent} ({e.strerror})") from None
        if cleaned:
            print(
                f"pericem: cleaned up {len(cleaned)} leftover folder(s) of interrupted runs in {parent}",
                file=sys.stderr,
            )
        return tmp

    def write(self, fill: Callable[[Path], T], writer: str) -> T:
        """Call `fill(tmp)` on a fresh temporary sibling, mark it, and move it into place
        (an earlier output aside first, deleted last). Returns what `fill` returns; on
        any exception the temporary is removed and an old output is untouched."""
        tmp = self._temporary(writer)
        try:
            result = fill(tmp)
            write_marker(tmp, writer, _contents(tmp))
            self.check()  # the folder may have changed during the run
            self._swap_in(tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return result

    def _swap_in(self, tmp: Path) -> None:
        if not self.path.exists():
            os.rename(tmp, self.path)
            return
        aside = self.path.with_name(f"{ASIDE_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{self.path.name}")
        os.rename(self.path, aside)
        try:
            os.rename(tmp, self.path)
        except BaseException:
            os.rename(aside, self.path)
            raise
        shutil.rmtree(aside)
