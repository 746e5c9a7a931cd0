"""The breakage schedule's prediction between breaks on the column (DECISIONS.md,
"Linear prediction between breaks"): the options reach the schedule, and a prediction
iterated to equilibrium (`converged_prediction`) takes the exact path's decisions where
the one-step prediction does not."""

import pytest

from pericem.coupled import run_coupled
from pericem.deck import parse
from pericem.scenarios import column

#: An S2 input (sample 53 of data/studies/s2_sobol, to 4 digits) where the one-step
#: prediction fails 21 % before the exact path.
CASCADE = {
    "E": 32.67,
    "dE": -18.07,
    "K_Ic": 2.92,
    "dK_Ic": -0.7684,
    "sigma_c": 32.33,
    "dsigma_c": -8.382,
    "D": 3.001,
    "dD": 20.84,
    "K": 18.5,
    "dK": 32.35,
    "d_alpha": 0.001987,
}


def test_converged_prediction_reaches_the_schedule_and_the_default_leaves_it_alone():
    assert column.spec()["problem"]["breakage"] == {}
    assert column.spec(converged_prediction=True)["problem"]["breakage"] == {"converged_prediction": True}
    deck = parse('scenario = "column"\n[column]\nconverged_prediction = true\n')
    assert column.spec(deck.material, **deck.column_options())["problem"]["breakage"] == {"converged_prediction": True}


def test_converged_prediction_refuses_what_it_cannot_mean():
    with pytest.raises(ValueError, match="converged_prediction: .*needs linear_prediction = true"):
        column.spec(linear_prediction=False, converged_prediction=True)
    with pytest.raises(ValueError, match="converged_prediction: must be true or false"):
        column.spec(converged_prediction=1)


def test_the_converged_prediction_fails_where_the_exact_path_fails():
    exact = column.run_qois(CASCADE, {"linear_prediction": False})
    converged = column.run_qois(CASCADE, {"converged_prediction": True})
    one_step = column.run_qois(CASCADE, {})
    assert (converged["t_f"], converged["t_F"]) == (exact["t_f"], exact["t_F"])
    # what makes this input a test: the one-step prediction breaks other bonds in a
    # cascade and fails earlier
    assert one_step["t_F"] < 0.9 * exact["t_F"]
    # and the chord steps replace most of the exact path's Newton work
    assert converged["newton_iterations"] < 0.6 * exact["newton_iterations"]
    # its own tolerance test: chord steps to a thousandth of Newton's target change nothing
    tight = column.spec(column.NOMINAL.with_(**CASCADE), converged_prediction=True)
    tight["problem"]["breakage"].update(prediction_tolerance=1e-3, max_prediction_steps=16)
    assert run_coupled(tight).t_F == converged["t_F"]


@pytest.mark.parametrize(
    "field,value,message",
    [
        ("max_prediction_steps", 0, r"breakage\.max_prediction_steps: must be in \[1, 100\]"),
        ("max_prediction_steps", 101, r"breakage\.max_prediction_steps: must be in \[1, 100\]"),
        ("prediction_tolerance", 0.0, r"breakage\.prediction_tolerance: must be in \(0, 1\]"),
        ("prediction_tolerance", 2.0, r"breakage\.prediction_tolerance: must be in \(0, 1\]"),
    ],
)
def test_a_bad_chord_setting_names_the_field_and_its_range(field, value, message):
    sp = column.spec(converged_prediction=True)
    sp["problem"]["breakage"][field] = value
    with pytest.raises(ValueError, match=message):
        run_coupled(sp)
