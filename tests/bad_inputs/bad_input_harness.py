"""The bad-input suite's harness: every bad input is refused before any work.

Test files import it by name (`from bad_input_harness import refused`): pytest puts
this folder on sys.path for them, and the name is unique in the tree, unlike
`conftest`, which names a different module in each test folder.

`refused(args, cwd, ...)` runs ``python -m pericem.cli ARGS`` in a subprocess (so an
abort of the process would show as a signal, not pass unseen) and asserts the three
things every case must show: the exit code, words of the message (on one stderr
line, no traceback), and that nothing under `cwd` (and any `watch` folders) was
written, changed or deleted.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def tree_state(*roots: Path) -> dict[str, tuple]:
    """Every path under `roots` with its kind, size, mtime and mode (a change to any
    file, a new file or a removed one changes the state)."""
    out: dict[str, tuple] = {}
    for root in roots:
        root = Path(root)
        if not root.exists():
            out[str(root)] = ("absent",)
            continue
        for dirpath, dirnames, filenames in os.walk(root):
            for name in dirnames + filenames:
                p = Path(dirpath) / name
                st = p.lstat()
                out[str(p)] = (p.is_dir(), st.st_size, st.st_mtime_ns, st.st_mode)
    return out


@dataclass
class Refusal:
    returncode: int
    stdout: str
    stderr: str


def _env(extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "python"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(extra or {})
    return env


def run_cli(args, cwd: Path, env: dict | None = None, stdin: str | None = None, timeout: float = 120):
    return subprocess.run(
        [sys.executable, "-m", "pericem.cli", *map(str, args)],
        cwd=cwd,
        env=_env(env),
        capture_output=True,
        text=True,
        input=stdin,
        timeout=timeout,
    )


def refused(
    args,
    cwd: Path,
    *,
    code: int = 2,
    says: tuple[str, ...] = (),
    watch: tuple[Path, ...] = (),
    env: dict | None = None,
    stdin: str | None = None,
) -> Refusal:
    """Run the CLI and assert a clean refusal: exit `code`, every string of `says` in
    stderr (case-insensitive), no traceback, and no change under `cwd` and `watch`."""
    before = tree_state(cwd, *watch)
    p = run_cli(args, cwd, env, stdin)
    after = tree_state(cwd, *watch)
    assert p.returncode == code, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    err = p.stderr.lower()
    for s in says:
        assert s.lower() in err, (s, p.stderr)
    assert before == after, sorted(set(before.items()) ^ set(after.items()))
    return Refusal(p.returncode, p.stdout, p.stderr)
