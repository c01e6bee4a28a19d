"""``delta-gym fit-law``: the structured law fitted by Optuna on Mix training episodes."""

import json

import pytest

from delta_gym.cli import main
from delta_gym.firmware.dynamics_law import FEEDFORWARD_GAINS, IdentifiedDynamicsLaw, load_law_file
from delta_gym.model.dynamics import load_dynamics

pytest.importorskip("optuna")


def test_fit_starts_at_the_hand_chosen_law_and_never_reports_worse(tmp_path):
    from delta_gym.training.fit_law import fit_law, mean_return

    result = fit_law(trials=3, episodes=1, seed=0)
    hand = mean_return(IdentifiedDynamicsLaw(load_dynamics(), **FEEDFORWARD_GAINS), episodes=1)
    assert result.first_return == pytest.approx(hand, rel=1e-12)  # trial 0 is the hand-chosen law
    assert result.best_return >= result.first_return and result.trials == 3 and len(result.history) == 3
    law = load_law_file(result.write(tmp_path / "law.json"))
    assert mean_return(IdentifiedDynamicsLaw(load_dynamics(), **law), episodes=1) == pytest.approx(
        result.best_return, rel=1e-12
    )  # the file reproduces the best trial


def test_cli_fit_law_writes_the_law_and_its_curve(tmp_path, capsys):
    out = tmp_path / "law.json"
    assert main(["fit-law", "--trials", "2", "--episodes", "1", "--out", str(out), "--no-progress"]) == 0
    data = json.loads(out.read_text())
    assert set(data["law"]) >= {"inertia_gain", "gravity_delta"} and data["fit"]["trials"] == 2
    assert (tmp_path / "fit_history.png").stat().st_size > 1000
    assert "Fitted law" in capsys.readouterr().out


def test_learning_curves_are_read_and_plotted(tmp_path):
    from delta_gym.report.curves import learning_curves_png, read_curve

    run = tmp_path / "run"
    run.mkdir()
    (run / "curve.csv").write_text("timesteps,wall_s,eval_mean_return\n10000,30.5,-900.0\n20000,61.0,-450.5\n")
    assert read_curve(run) == ([10000, 20000], [30.5, 61.0], [-900.0, -450.5])
    png = learning_curves_png({"a run": run}, {"zero residual": -500.0}, tmp_path / "c.png")
    assert png.stat().st_size > 1000


def test_the_shipped_fitted_law_runs_with_what_it_was_fitted_with():
    from delta_gym.control import FittedLawController
    from delta_gym.firmware.dynamics_law import law_file_data, make_residual_law

    data = law_file_data()
    ctrl = FittedLawController()
    assert ctrl.env_kwargs == {"observer": True, "contact_gate": {"off_m": 0.03, "on_m": 0.08}, "soft_boundary": True}
    assert ctrl.compensator == "analytic" and ctrl.residual_law.gravity_delta == tuple(data["law"]["gravity_delta"])
    assert (
        ctrl.residual_law.friction_gain == data["law"]["friction_gain"] == data["refinement"]["chosen"]["friction_gain"]
    )
    assert data["fit"]["best_return"] > data["fit"]["first_return"]  # the fit improved on the hand-chosen law
    assert make_residual_law("fitted").inertia_gain == data["law"]["inertia_gain"]
