"""Bad targets of `pericem calibrate`: each is refused with exit 2 and a one-line message
naming the path, before any calibration run, and nothing is written or changed (under the
working folder, the per-user data folder it points at, and the installed package)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from bad_input_harness import refused
from pericem import coefficients

PACKAGE_DATA = coefficients.DEFAULT_PATH.parent


def _env(workdir: Path, data_dir: Path | None = None) -> dict:
    """A per-user data folder inside the watched working folder, and no env file."""
    return {"PERICEM_DATA_DIR": str(data_dir or workdir / "user-data"), "PERICEM_COEFFICIENTS": ""}


def test_calibrate_refuses_a_folder_as_file(workdir):
    refused(["calibrate", "--file", "."], workdir, says=("--file", str(workdir), "is a folder"), env=_env(workdir))


def test_calibrate_refuses_an_empty_file_name(workdir):
    refused(["calibrate", "--file", ""], workdir, says=("--file: empty path",), env=_env(workdir))


def test_calibrate_refuses_to_write_into_the_package(workdir):
    refused(
        ["calibrate", "--file", coefficients.DEFAULT_PATH],
        workdir,
        watch=(PACKAGE_DATA,),
        says=("installed pericem package", str(coefficients.DEFAULT_PATH)),
        env=_env(workdir),
    )
    refused(
        ["calibrate", "--file", PACKAGE_DATA / "coefficients_n36.toml", "--neighbours", "36"],
        workdir,
        watch=(PACKAGE_DATA,),
        says=("installed pericem package",),
        env=_env(workdir),
    )


def test_calibrate_refuses_a_link_into_the_package(workdir):
    (workdir / "link.toml").symlink_to(coefficients.DEFAULT_PATH)
    refused(
        ["calibrate", "--file", "link.toml"],
        workdir,
        watch=(PACKAGE_DATA,),
        says=("link.toml", "installed pericem package"),
        env=_env(workdir),
    )


def test_calibrate_refuses_a_data_dir_inside_the_package(workdir):
    refused(
        ["calibrate"],
        workdir,
        watch=(PACKAGE_DATA,),
        says=("per-user data folder", "installed pericem package"),
        env=_env(workdir, PACKAGE_DATA),
    )


def test_calibrate_never_overwrites_a_file_it_did_not_write(workdir):
    notes = workdir / "notes.txt"
    notes.write_text("a user's notes, not coefficients\n")
    refused(
        ["calibrate", "--file", "notes.txt"],
        workdir,
        says=("notes.txt", "not a pericem coefficient file"),
        env=_env(workdir),
    )
    assert notes.read_text() == "a user's notes, not coefficients\n"


def test_calibrate_refuses_a_file_under_a_file(workdir):
    (workdir / "plain").write_text("x")
    refused(
        ["calibrate", "--file", "plain/c.toml"], workdir, says=("plain/c.toml", "is not a folder"), env=_env(workdir)
    )


def test_calibrate_refuses_a_data_dir_that_is_a_file(workdir):
    (workdir / "data-file").write_text("x")
    refused(
        ["calibrate"],
        workdir,
        says=("per-user data folder's file", "data-file", "is not a folder"),
        env=_env(workdir, workdir / "data-file"),
    )


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_calibrate_refuses_a_read_only_folder(workdir):
    ro = workdir / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        refused(["calibrate", "--file", "ro/c.toml"], workdir, says=("ro/c.toml", "is not writable"), env=_env(workdir))
    finally:
        ro.chmod(0o755)


def test_calibrate_refuses_a_bad_spacing_before_any_work(workdir):
    refused(["calibrate", "--spacing", "0"], workdir, says=("argument --spacing",), env=_env(workdir))
