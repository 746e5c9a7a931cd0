"""Every `pericem ...` command written in the README and the docs parses with the CLI
as it is now: a renamed flag, subcommand or figure kind fails here, not for a reader.
(Parsing only; what the commands compute is tested elsewhere. Placeholders such as DIR,
FILE, `...` or `[--opt]` mark a template, not a command, and are skipped, as is an inline
mention of a command's name without arguments.)"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from pericem.cli import build_parser

REPO = Path(__file__).resolve().parents[1]
FILES = ["README.md", "BENCHMARKS.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
TEMPLATE = re.compile(r"\.\.\.|\[|\||<|\bDIR\b|\bFILE\b|\bKIND\b|\bDECK\b|\bN\b|\bQ\b|\bX\b|\bT\b")


def documented_commands():
    for name in FILES:
        for ln, line in enumerate((REPO / name).read_text().splitlines(), 1):
            found = []
            m = re.match(r"^\s{4,}(pericem\s.*)$", line)
            if m:
                found.append(m.group(1))
            # inline: a command with arguments (`pericem study extend` alone names one)
            found += [c for c in re.findall(r"`(pericem [^`]+)`", line) if len(c.split()) > 3]
            for cmd in found:
                cmd = re.split(r"\s+#|\s+>\s", cmd)[0].strip()
                if TEMPLATE.search(cmd):
                    continue
                yield pytest.param(cmd, id=f"{name}:{ln}")


COMMANDS = list(documented_commands())


def test_the_docs_show_commands():
    assert len(COMMANDS) >= 40  # the scan finds them (a broken scan would pass vacuously)


@pytest.mark.parametrize("cmd", COMMANDS)
def test_documented_command_parses(cmd):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            build_parser().parse_args(shlex.split(cmd)[1:])
    except SystemExit as e:
        pytest.fail(f"{cmd!r} does not parse (exit {e.code}): {err.getvalue().strip()}")
