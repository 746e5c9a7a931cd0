"""The output folder rules (python/pericem/output_directory.py): what is refused before
any work, the marker, atomic replacement (also under kill -9 mid-write), and the
removal of the hidden siblings that killed runs leave behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pericem import cli, output_directory
from pericem.output_directory import MARKER, OutputDirectory, OutputDirectoryError

PYTHON_DIR = Path(__file__).resolve().parents[1] / "python"


@pytest.fixture()
def work(tmp_path, monkeypatch):
    """A working directory of its own, with HOME elsewhere."""
    d = tmp_path / "work"
    d.mkdir()
    home = tmp_path / "users" / "me"
    home.mkdir(parents=True)
    monkeypatch.chdir(d)
    monkeypatch.setenv("HOME", str(home))
    return d


def _output(parent: Path, name: str = "o", text: str = "old") -> Path:
    """An earlier pericem output `parent/name` holding result.txt = `text`."""
    OutputDirectory.checked(parent / name, flag="--out", overwrite=True).write(
        lambda tmp: (tmp / "result.txt").write_text(text), "test"
    )
    return parent / name


def _refusal(raw, *words, flag="--out", **kw) -> str:
    with pytest.raises(OutputDirectoryError) as e:
        OutputDirectory.checked(raw, flag=flag, **kw)
    msg = str(e.value)
    assert isinstance(e.value, ValueError) and "\n" not in msg
    assert msg.startswith(f"{flag} {raw}"), msg
    for w in words:
        assert w in msg, msg
    return msg


def test_a_new_folder_gets_the_result_and_a_marker_listing_it(work):
    out = OutputDirectory.checked("a/b", flag="--out")
    got = out.write(lambda tmp: ((tmp / "f").mkdir(), (tmp / "f" / "x.txt").write_text("x"), 7)[-1], "pericem test")
    assert got == 7 and (work / "a/b/f/x.txt").read_text() == "x"
    marker = json.loads((work / "a/b" / MARKER).read_text())
    assert marker["written_by"] == "pericem" and marker["writer"] == "pericem test"
    assert marker["entries"] == ["f", "f/x.txt"] and marker["pid"] == os.getpid() and marker["version"]
    assert sorted(p.name for p in (work / "a").iterdir()) == ["b"]  # no temporary left


@pytest.mark.parametrize(
    "raw,words",
    [
        (".", ("is the working directory",)),
        ("..", ("contains the working directory",)),
        ("/", ("root folder",)),
        ("", ("is empty",)),
    ],
)
def test_the_working_directory_its_parents_the_root_and_nothing_are_refused(work, raw, words):
    _refusal(raw, *words)


def test_the_home_folder_and_its_parents_are_refused(work):
    home = Path(os.environ["HOME"])
    _refusal(str(home), "is the home folder")
    _refusal(str(home.parent), "contains the home folder")


def test_a_folder_that_holds_the_deck_is_refused(work):
    deck = work / "decks" / "d.toml"
    deck.parent.mkdir()
    deck.write_text("")
    _refusal("decks", "contains the deck", deck=deck)
    _refusal(".", "contains the deck", flag="[output].directory", base=deck.parent, deck=deck)


def test_a_file_a_link_and_a_users_folder_are_refused_even_with_overwrite(work):
    (work / "f.txt").write_text("mine")
    _refusal("f.txt", "existing file", overwrite=True)
    (work / "mine").mkdir()
    (work / "mine" / "notes.txt").write_text("mine")
    _refusal("mine", "did not write", MARKER, overwrite=True)
    (work / "link").symlink_to(work / "mine")
    _refusal("link", "symbolic link", overwrite=True)
    assert (work / "f.txt").read_text() == "mine" and (work / "mine" / "notes.txt").read_text() == "mine"


def test_an_earlier_output_needs_overwrite_and_a_hand_added_file_blocks_it(work):
    out = _output(work)
    _refusal("o", "earlier pericem output", "--overwrite")
    OutputDirectory.checked("o", flag="--out", overwrite=True)
    (out / "my_notes.txt").write_text("mine")
    _refusal("o", "did not write (my_notes.txt)", overwrite=True)


def test_a_folder_below_a_file_or_a_read_only_folder_is_refused(work, monkeypatch):
    (work / "f.txt").write_text("")
    _refusal("f.txt/o", "which is a file")
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == work / "ro" else real_access(p, mode))
    (work / "ro").mkdir()
    _refusal("ro/new/o", "not writable")


def test_an_empty_folder_is_accepted_and_becomes_the_output(work):
    (work / "empty").mkdir()
    OutputDirectory.checked("empty", flag="--out").write(lambda tmp: (tmp / "r").write_text("new"), "test")
    assert (work / "empty" / "r").read_text() == "new"


def test_replacement_swaps_the_whole_folder_and_a_failed_write_keeps_the_old(work):
    out = _output(work, text="old")
    (out.parent / "keep.txt").write_text("beside")

    def fail(tmp):
        (tmp / "result.txt").write_text("half")
        raise RuntimeError("numerical failure")

    with pytest.raises(RuntimeError):
        OutputDirectory.checked("o", flag="--out", overwrite=True).write(fail, "test")
    assert (out / "result.txt").read_text() == "old"
    OutputDirectory.checked("o", flag="--out", overwrite=True).write(
        lambda tmp: (tmp / "other.txt").write_text("new"), "t"
    )
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "other.txt"]
    assert sorted(p.name for p in work.iterdir()) == ["keep.txt", "o"]


def test_a_failed_rename_into_place_puts_the_old_output_back(work, monkeypatch):
    out = _output(work, text="old")
    real_rename = os.rename

    def rename(src, dst):
        if Path(src).name.startswith(output_directory.TEMP_PREFIX):
            raise OSError(28, "No space left on device")
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OSError):
        OutputDirectory.checked("o", flag="--out", overwrite=True).write(lambda tmp: (tmp / "r").write_text("new"), "t")
    assert (out / "result.txt").read_text() == "old" and sorted(p.name for p in work.iterdir()) == ["o"]


def _killed_mid_write(parent: Path, script: str) -> None:
    """Run `script` (with `parent` and the module imported) in a process that kills
    itself with SIGKILL, as a user's kill -9 would."""
    code = textwrap.dedent(f"""
        import os, signal
        from pathlib import Path
        from pericem import output_directory as od
        parent = Path({str(parent)!r})
    """) + textwrap.dedent(script)
    env = {**os.environ, "PYTHONPATH": str(PYTHON_DIR)}
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert p.returncode == -9, p.stderr


def test_a_run_killed_mid_write_leaves_the_old_output_and_a_later_run_removes_its_temporary(work, capsys):
    out = _output(work, text="old")
    _killed_mid_write(
        work,
        """
        def fill(tmp):
            (tmp / "result.txt").write_text("half")
            os.kill(os.getpid(), signal.SIGKILL)
        od.OutputDirectory.checked(parent / "o", flag="--out", overwrite=True).write(fill, "test")
    """,
    )
    left = [p for p in work.iterdir() if p.name.startswith(output_directory.TEMP_PREFIX)]
    assert len(left) == 1 and (out / "result.txt").read_text() == "old"
    OutputDirectory.checked("other", flag="--out").write(lambda tmp: None, "test")
    assert sorted(p.name for p in work.iterdir()) == ["o", "other"]
    assert "cleaned up 1 leftover folder" in capsys.readouterr().err


def test_a_run_killed_between_its_two_renames_gets_its_old_output_back(work):
    out = _output(work, text="old")
    _killed_mid_write(
        work,
        """
        real = os.rename
        def rename(src, dst):
            real(src, dst)
            if Path(dst).name.startswith(od.ASIDE_PREFIX):
                os.kill(os.getpid(), signal.SIGKILL)
        os.rename = rename
        od.OutputDirectory.checked(parent / "o", flag="--out", overwrite=True).write(lambda t: None, "test")
    """,
    )
    assert not out.exists()
    OutputDirectory.checked("other", flag="--out").write(lambda tmp: None, "test")
    assert (out / "result.txt").read_text() == "old" and sorted(p.name for p in work.iterdir()) == ["o", "other"]


def test_only_pericems_abandoned_temporaries_are_removed(work):
    live = output_directory.make_temporary(work)  # this process still runs
    foreign = work / f"{output_directory.TEMP_PREFIX}1-users"  # the name, but not pericem's marker
    foreign.mkdir()
    (foreign / "data.txt").write_text("mine")
    _killed_mid_write(work, "od.make_temporary(parent); os.kill(os.getpid(), signal.SIGKILL)")
    assert len(list(work.iterdir())) == 3
    removed = output_directory.remove_stale(work)
    assert len(removed) == 1 and sorted(work.iterdir()) == sorted([live, foreign])


def test_an_old_temporary_is_stale_even_if_its_pid_runs_again(work, monkeypatch):
    tmp = output_directory.make_temporary(work)
    assert output_directory.remove_stale(work) == []
    monkeypatch.setattr(output_directory, "STALE_AGE_S", -1.0)
    assert output_directory.remove_stale(work) == [tmp]


def test_study_create_removes_the_leftover_of_a_killed_create(work):
    from pericem.studies.study import Study

    _killed_mid_write(
        work,
        """
        tmp = od.make_temporary(parent, ".s.creating-")
        (tmp / "samples.npy").write_bytes(b"half")
        os.kill(os.getpid(), signal.SIGKILL)
    """,
    )
    assert [p.name.startswith(".s.creating-") for p in work.iterdir()] == [True]
    st = Study.create(work / "s", model="ishigami", sampler="sobol", n=8, seed=1)
    assert sorted(p.name for p in work.iterdir()) == ["s"] and not (st.path / MARKER).exists()


def _column_deck(folder: Path, directory: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    deck = folder / "d.toml"
    deck.write_text(f'scenario = "column"\n[column]\nt_max = 0.01\n[output]\ndirectory = "{directory}"\n')
    return deck


def test_a_decks_relative_directory_is_resolved_against_the_decks_folder(work, capsys):
    deck = _column_deck(work / "decks", "out/col")
    assert cli.main(["run", str(deck)]) == 0
    assert (work / "decks" / "out" / "col" / "summary.json").is_file() and not (work / "out").exists()
    assert json.loads(capsys.readouterr().out)["directory"] == str(work / "decks" / "out" / "col")


def test_out_wins_over_the_decks_directory_and_says_so(work, capsys):
    deck = _column_deck(work / "decks", "out/col")
    assert cli.main(["run", str(deck), "--out", "mine"]) == 0
    assert (work / "mine" / "summary.json").is_file() and not (work / "decks" / "out").exists()
    assert "--out mine wins over the deck's [output].directory out/col" in capsys.readouterr().err
    assert cli.main(["run", str(deck), "--out", "decks/out/col"]) == 0  # the same folder: nothing to say
    assert "wins over" not in capsys.readouterr().err


def test_reproduce_writes_a_marked_folder_and_replaces_it_only_with_overwrite(work, monkeypatch):
    from pericem import reproduce

    monkeypatch.setattr(reproduce, "_write_report", lambda out, quick: (out / "report.md").write_text("report"))
    assert reproduce.reproduce(Path("results")) == 0
    assert json.loads((work / "results" / MARKER).read_text())["writer"] == "pericem reproduce"
    with pytest.raises(OutputDirectoryError, match="--overwrite"):
        reproduce.reproduce(Path("results"))
    assert reproduce.reproduce(Path("results"), overwrite=True) == 0
    assert sorted(p.name for p in work.iterdir()) == ["results"]
