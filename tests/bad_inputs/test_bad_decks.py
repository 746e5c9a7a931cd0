"""Bad decks: a file that is not a deck (binary, not UTF-8, a directory, a device, too
large, missing, not TOML), a spacing that does not divide the body, a material whose
degraded properties are not positive, a lattice that would not fit the machine, an
unknown key. Each is refused with exit 2 and one line naming the file or the field,
before any work, with nothing written (python/pericem/deck.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from bad_input_harness import refused
from pericem.deck import MAX_DECK_BYTES


def _one_line(stderr: str) -> None:
    assert len(stderr.strip().splitlines()) == 1, stderr


def _write(workdir: Path, name: str, body: str | bytes) -> Path:
    p = workdir / name
    (p.write_bytes if isinstance(body, bytes) else p.write_text)(body)
    return p


@pytest.mark.parametrize(
    "name,body,words",
    [
        ("binary.toml", b"\x7fELF\x02\x01\x01\x00\x00\x00", ("binary.toml", "binary data", "NUL byte")),
        ("latin1.toml", 'scenario = "column"\n# b\xe9ton\n'.encode("latin-1"), ("latin1.toml", "not UTF-8", "0xe9")),
        ("utf16.toml", 'scenario = "column"\n'.encode("utf-16"), ("utf16.toml", "not UTF-8")),
        ("broken.toml", 'scenario = "column"\n[column\n', ("broken.toml", "not valid TOML")),
    ],
)
def test_a_file_that_is_not_a_text_deck_is_named(workdir, name, body, words):
    deck = _write(workdir, name, body)
    _one_line(refused(["run", deck.name], workdir, says=words).stderr)


def test_a_directory_given_as_a_deck_is_named(workdir):
    (workdir / "decks").mkdir()
    _one_line(refused(["run", "decks"], workdir, says=("deck 'decks'", "is a directory")).stderr)


def test_a_device_given_as_a_deck_is_refused(workdir):
    _one_line(refused(["run", "/dev/null"], workdir, says=("/dev/null", "not a regular file")).stderr)


def test_a_missing_deck_is_named(workdir):
    _one_line(refused(["run", "nowhere.toml"], workdir, says=("nowhere.toml", "not found")).stderr)


def test_a_huge_file_is_not_read_as_a_deck(workdir):
    deck = _write(workdir, "huge.toml", "# " + "x" * MAX_DECK_BYTES + "\n")
    _one_line(refused(["run", deck.name], workdir, says=("huge.toml", "at most")).stderr)


@pytest.mark.parametrize(
    "scenario,spacing,words",
    [
        (
            "column",
            "0.7",
            (
                "lattice.spacing: 0.7 cm does not divide the 4 x 24 cm column",
                "0.8 (= 4/5)",
                "0.6666666666666666 (= 4/6)",
            ),
        ),
        ("column", "0.3", ("does not divide the 4 x 24 cm column", "0.3076923076923077 (= 4/13)")),
        ("tension", "0.7", ("does not divide the 4 x 8 cm tension specimen", "0.8 (= 4/5)")),
        ("bending", "0.3", ("does not divide the 80 x 10 cm beam", "0.30303030303030304 (= 10/33)")),
        ("shrinkage_cylinder", "0.3", ("rotation roller", "would hold no point", "0.3333333333333333 (= 2/6)")),
    ],
)
def test_a_spacing_that_does_not_divide_the_body_is_refused_with_the_nearest(workdir, scenario, spacing, words):
    deck = _write(workdir, "d.toml", f'scenario = "{scenario}"\n[lattice]\nspacing = {spacing}\n')
    _one_line(refused(["run", deck.name], workdir, says=words).stderr)


@pytest.mark.parametrize(
    "material,words",
    [
        ("dE = -35.0", ("material.dE: -35 with E = 30 gives a degraded E of -5 GPa; allowed: dE > -E = -30",)),
        ("E = 10.0", ("material.E: 10 with dE = -19", "E > -dE = 19")),
        ("K_Ic = 0.5", ("material.K_Ic", "MPa cm^1/2", "K_Ic > -dK_Ic = 0.75")),
        ("K_Ic = 1.0\ndK_Ic = -1.5", ("material.dK_Ic: -1.5 with K_Ic = 1", "dK_Ic > -K_Ic = -1")),
        ("sigma_c = 5.0", ("material.sigma_c: 5 with dsigma_c = -8.5", "MPa", "sigma_c > -dsigma_c = 8.5")),
        ("dsigma_c = -150.0", ("material.dsigma_c", "degraded sigma_c of -115 MPa")),
        ("dE = -120.0", ("material.dE", "out of range", "[-99, 0] GPa and dE > -E = -30")),
        ("toughness = 2.0", ("material.toughness", "unknown key", "K_Ic")),
    ],
)
def test_a_column_decks_material_is_checked_with_its_degradation(workdir, material, words):
    deck = _write(workdir, "m.toml", f'scenario = "column"\n[material]\n{material}\n')
    r = refused(["run", deck.name], workdir, says=words)
    assert "youngs_modulus" not in r.stderr and "GPa cm^1/2" not in r.stderr
    _one_line(r.stderr)


def test_a_lattice_beyond_the_machines_memory_is_refused_with_its_estimate(workdir):
    deck = _write(workdir, "big.toml", 'scenario = "bending"\n[lattice]\nspacing = 0.05\nneighbours = 120\n')
    _one_line(
        refused(
            ["run", deck.name],
            workdir,
            env={"PERICEM_MEMORY_BUDGET_MB": "2000"},
            says=("lattice: the bending run needs about", "GB of memory", "points", "factor entries"),
        ).stderr
    )


def test_a_column_deck_beyond_the_memory_budget_is_refused(workdir):
    deck = _write(workdir, "c.toml", 'scenario = "column"\n[lattice]\nspacing = 0.125\n')
    _one_line(
        refused(
            ["run", deck.name],
            workdir,
            env={"PERICEM_MEMORY_BUDGET_MB": "50"},
            says=("column run", "needs about", "PERICEM_MEMORY_BUDGET_MB = 50 MB"),
        ).stderr
    )


@pytest.mark.parametrize(
    "body,words",
    [
        ('scenario = "column"\n[lattice]\nspacings = 0.5\n', ("lattice.spacings", "unknown key", "spacing")),
        ('scenario = "column"\n[column]\nflaw_selection = "Area"\n', ("column.flaw_selection", "not allowed")),
        ('scenario = "column"\nmaterial = 3\n', ("material", "expected a table")),
        ("[column]\nt_max = 1.0\n", ("scenario: required",)),
    ],
)
def test_a_deck_with_a_bad_key_is_refused(workdir, body, words):
    deck = _write(workdir, "k.toml", body)
    _one_line(refused(["run", deck.name], workdir, says=words).stderr)


@pytest.mark.parametrize(
    "scenario, table, key, value",
    [
        ("bending", "material", "E", "30.0"),
        ("tension", "material", "K_Ic", "1.0"),
        ("shrinkage_cylinder", "material", "E", "20.0"),
        ("shrinkage_cylinder", "solver", "penalty_beta", "100.0"),
        ("bending", "solver", "rtol", "1e-9"),
    ],
)
def test_a_verification_deck_refuses_a_key_it_would_not_read(workdir, scenario, table, key, value):
    deck = workdir / "d.toml"
    deck.write_text(f'scenario = "{scenario}"\n[{table}]\n{key} = {value}\n')
    refused(["run", deck], workdir, says=(f"{table}.{key}",))
