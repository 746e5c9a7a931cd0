"""Bad `--set` values are refused alike by `pericem study create --set`, `pericem run
column --set` and a column deck: one check (the deck's fields, `pericem.deck`), exit 2,
one line naming the option and what is allowed, nothing written (issue 28, "Inputs").

The 18 values are the issue's: before, `study create` accepted 16 of them and then
failed every sample, ran for hours, or exhausted memory."""

from __future__ import annotations

import pytest

from bad_input_harness import refused

#: (option, --set text, TOML value, words of the message)
BAD = [
    ("spacing", "0.01", "0.01", ("spacing", "out of range", "[0.05, 2] cm")),
    ("spacing", "5", "5.0", ("spacing", "out of range", "[0.05, 2] cm")),
    ("dt", "10", "10.0", ("dt", "out of range", "[1e-05, 0.05] yr")),
    ("dt", "1e-12", "1e-12", ("dt", "out of range")),
    ("half_steps", "0", "0", ("half_steps", "out of range", "[1, 1000]")),
    ("half_steps", "-3", "-3", ("half_steps", "out of range")),
    ("half_steps", "2.5", "2.5", ("half_steps", "expected int")),
    ("no_fail_radius", "-1", "-1.0", ("no_fail_radius", "out of range", "[0, 12] cm")),
    ("no_fail_radius", "100", "100.0", ("no_fail_radius", "out of range")),
    ("t_max", "1e9", "1e9", ("t_max", "out of range", "[0.001, 1000] yr")),
    ("load_scale", "1e6", "1e6", ("load_scale", "out of range")),
    ("flaw_radius", "100", "100.0", ("flaw_radius", "out of range", "[0.05, 2] cm")),
    ("slider_bound", "1e9", "1e9", ("slider_bound", "out of range")),
    ("water_source", "1", "1", ("water_source", "true or false")),
    ("subcycle", '"yes"', '"yes"', ("subcycle", "true or false")),
    ("spacing", "0.7", "0.7", ("spacing", "does not divide", "0.8 (= 4/5)", "0.6666666666666666 (= 4/6)")),
    ("neighbours", "21", "21", ("neighbours", "not allowed", "20, 36")),
    ("flaw_selection", "nearest", '"nearest"', ("flaw_selection", "not allowed", "radius, area")),
]
IDS = [f"{name}={text}" for name, text, _, _ in BAD]

LATTICE = {"spacing", "neighbours"}


def _one_line(stderr: str) -> None:
    assert len(stderr.strip().splitlines()) == 1, stderr


@pytest.mark.parametrize("name,text,toml,words", BAD, ids=IDS)
def test_study_create_refuses_what_run_refuses(workdir, name, text, toml, words):
    r = refused(
        ["study", "create", "s", "--model", "column", "--sampler", "lhs", "--n", "4", "--set", f"{name}={text}"],
        workdir,
        says=("--set", *words),
    )
    _one_line(r.stderr)


@pytest.mark.parametrize("name,text,toml,words", BAD, ids=IDS)
def test_run_column_set_refuses_the_same_values(workdir, name, text, toml, words):
    r = refused(["run", "column", "--set", f"{name}={text}"], workdir, says=words)
    _one_line(r.stderr)


@pytest.mark.parametrize("name,text,toml,words", BAD, ids=IDS)
def test_a_column_deck_refuses_the_same_values(workdir, name, text, toml, words):
    table = "lattice" if name in LATTICE else "column"
    deck = workdir / "bad.toml"
    deck.write_text(f'scenario = "column"\n[{table}]\n{name} = {toml}\n')
    r = refused(["run", str(deck)], workdir, says=(f"{table}.{name}", *words[1:]))
    _one_line(r.stderr)


@pytest.mark.parametrize(
    "sets,words",
    [
        (("dE=-35",), ("--set dE: -35 with E = 30 gives a degraded E of -5 GPa", "allowed: dE > -E = -30")),
        (("dK_Ic=-3",), ("--set dK_Ic", "degraded K_Ic of -0.2 MPa cm^1/2", "dK_Ic > -K_Ic = -2.8")),
        (("dsigma_c=-40",), ("--set dsigma_c", "degraded sigma_c of -5 MPa", "dsigma_c > -sigma_c = -35")),
        (("K_Ic=0.5",), ("--set K_Ic: 0.5 with dK_Ic = -0.75", "MPa cm^1/2", "K_Ic > -dK_Ic = 0.75")),
        (("E=10",), ("--set E: 10 with dE = -19", "E > -dE = 19")),
        (("E=10", "dE=-12"), ("--set dE: -12 with E = 10", "dE > -E = -10")),
        (("dE=-120",), ("--set dE", "out of range", "[-99, 0] GPa", "dE > -E = -30")),
        (("K_Ic=50",), ("--set K_Ic", "out of range", "[0.1, 20] MPa cm^1/2")),
    ],
)
def test_run_column_names_the_users_material_field_in_table_units(workdir, sets, words):
    args = [a for s in sets for a in ("--set", s)]
    r = refused(["run", "column", *args], workdir, says=words)
    assert "toughness" not in r.stderr and "youngs_modulus" not in r.stderr and "compressive_strength" not in r.stderr
    _one_line(r.stderr)


def test_a_run_beyond_the_memory_budget_is_refused_with_its_estimate(workdir):
    r = refused(
        ["run", "column", "--set", "spacing=0.25"],
        workdir,
        env={"PERICEM_MEMORY_BUDGET_MB": "5"},
        says=("needs about", "MB of memory", "PERICEM_MEMORY_BUDGET_MB = 5 MB", "3,185 points", "bonds"),
    )
    _one_line(r.stderr)


def test_a_run_beyond_the_time_budget_is_refused_with_its_estimate(workdir):
    refused(
        ["run", "column", "--set", "spacing=0.25", "--set", "neighbours=80"],
        workdir,
        env={"PERICEM_TIME_BUDGET_S": "1"},
        says=("would take about", "PERICEM_TIME_BUDGET_S = 1 s", "min"),
    )


def test_study_create_refuses_a_run_beyond_the_time_budget(workdir):
    refused(
        [
            "study",
            "create",
            "s",
            "--model",
            "column",
            "--sampler",
            "lhs",
            "--n",
            "4",
            "--set",
            "spacing=0.25",
            "--set",
            "neighbours=80",
        ],
        workdir,
        env={"PERICEM_TIME_BUDGET_S": "1"},
        says=("would take about",),
    )


def test_a_bad_budget_is_refused_by_name(workdir):
    refused(
        ["run", "column"],
        workdir,
        env={"PERICEM_TIME_BUDGET_S": "soon"},
        says=("$PERICEM_TIME_BUDGET_S", "'soon' is not a positive number"),
    )
