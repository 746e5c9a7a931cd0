"""Bad output folders on the command line: each is refused with exit 2 and a one-line
message naming the path and the flag, before any work, with nothing written or deleted
(python/pericem/output_directory.py)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from bad_input_harness import refused
from pericem.output_directory import OutputDirectory

TINY = ("--set", "t_max=0.01")


def _column_deck(folder: Path, directory: str | None = None, scenario: str = "column") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    deck = folder / "d.toml"
    body = f'scenario = "{scenario}"\n' + ("[column]\nt_max = 0.01\n" if scenario == "column" else "")
    if directory is not None:
        body += f'[output]\ndirectory = "{directory}"\n'
    deck.write_text(body)
    return deck


def _pericem_output(folder: Path) -> Path:
    OutputDirectory.checked(folder, flag="--out").write(lambda tmp: (tmp / "summary.json").write_text("{}"), "test")
    return folder


@pytest.mark.parametrize(
    "out,words",
    [
        (".", ("--out .", "is the working directory")),
        ("..", ("--out ..", "contains the working directory")),
        ("/", ("--out /", "root folder")),
        ("", ("--out ''", "is empty")),
    ],
)
def test_run_column_refuses_the_working_directory_its_parent_the_root_and_nothing(workdir, out, words):
    refused(["run", "column", *TINY, "--out", out], workdir, says=words, watch=(workdir.parent,))


@pytest.mark.parametrize("out", ["~", "HOME"])
def test_run_column_refuses_the_home_folder(workdir, out):
    home = workdir.parent / "users" / "me"
    home.mkdir(parents=True)
    (home / "thesis.tex").write_text("mine")
    out = str(home) if out == "HOME" else out
    refused(
        ["run", "column", *TINY, "--out", out, "--overwrite"],
        workdir,
        says=("--out", "home folder"),
        watch=(home,),
        env={"HOME": str(home)},
    )


def test_run_column_refuses_a_users_folder_even_with_overwrite(workdir):
    (workdir / "mine").mkdir()
    (workdir / "mine" / "notes.txt").write_text("mine")
    refused(
        ["run", "column", *TINY, "--out", "mine", "--overwrite"],
        workdir,
        says=("--out mine", "pericem did not write", ".pericem-output"),
    )


def test_run_column_refuses_an_existing_file_as_out(workdir):
    (workdir / "o").write_text("mine")
    refused(["run", "column", *TINY, "--out", "o"], workdir, says=("--out o", "existing file"))


def test_run_column_refuses_a_folder_below_a_file(workdir):
    (workdir / "f.txt").write_text("mine")
    refused(["run", "column", *TINY, "--out", "f.txt/o"], workdir, says=("--out f.txt/o", "which is a file"))


def test_run_column_refuses_a_symbolic_link(workdir):
    (workdir / "target").mkdir()
    (workdir / "link").symlink_to(workdir / "target")
    refused(["run", "column", *TINY, "--out", "link"], workdir, says=("--out link", "symbolic link"))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_run_column_refuses_a_read_only_parent(workdir):
    ro = workdir / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        refused(["run", "column", *TINY, "--out", "ro/o"], workdir, says=("--out ro/o", "not writable"))
    finally:
        ro.chmod(0o755)


def test_run_column_refuses_an_earlier_output_without_overwrite(workdir):
    _pericem_output(workdir / "o")
    refused(["run", "column", *TINY, "--out", "o"], workdir, says=("--out o", "earlier pericem output", "--overwrite"))


def test_run_column_refuses_an_earlier_output_with_a_hand_added_file(workdir):
    (_pericem_output(workdir / "o") / "my_plot.png").write_text("mine")
    refused(
        ["run", "column", *TINY, "--out", "o", "--overwrite"], workdir, says=("--out o", "did not write (my_plot.png)")
    )


def test_run_deck_refuses_an_out_that_holds_the_deck(workdir):
    _column_deck(workdir / "decks")
    refused(["run", "decks/d.toml", "--out", "decks"], workdir, says=("--out decks", "contains the deck"))


@pytest.mark.parametrize(
    "directory,words",
    [
        ("", ("[output].directory", "contains the deck")),
        (".", ("[output].directory", "contains the deck")),
        ("..", ("[output].directory ..", "is the working directory")),
        ("/", ("[output].directory", "root folder")),
    ],
)
def test_run_deck_refuses_a_directory_that_holds_the_deck_or_the_working_directory(workdir, directory, words):
    _column_deck(workdir / "decks", directory)
    refused(["run", "decks/d.toml"], workdir, says=words)


def test_run_deck_refuses_an_earlier_output_named_by_the_deck_without_overwrite(workdir):
    _column_deck(workdir / "decks", "out")
    _pericem_output(workdir / "decks" / "out")
    refused(["run", "decks/d.toml"], workdir, says=("[output].directory out", "--overwrite"))


def test_run_verification_deck_refuses_a_users_folder(workdir):
    (workdir / "mine").mkdir()
    (workdir / "mine" / "data.csv").write_text("1,2\n")
    _column_deck(workdir, "mine", scenario="bending")
    refused(["run", "d.toml"], workdir, says=("[output].directory mine", "pericem did not write"))


@pytest.mark.parametrize(
    "out,words", [(".", ("--out .", "working directory")), ("mine", ("--out mine", "pericem did not write"))]
)
def test_reproduce_refuses_before_any_work(workdir, out, words):
    (workdir / "mine").mkdir()
    (workdir / "mine" / "report.md").write_text("mine")
    refused(["reproduce", "--quick", "--out", out, "--overwrite"], workdir, says=words)


def test_reproduce_refuses_an_earlier_output_without_overwrite(workdir):
    _pericem_output(workdir / "results")
    refused(["reproduce", "--quick", "--out", "results"], workdir, says=("--out results", "--overwrite"))
