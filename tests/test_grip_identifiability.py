"""training/grip_identifiability.py: it tells an identifiable target when there is one, and runs."""

import numpy as np

from tests.scripts import training_script


def _module():
    return training_script("grip_identifiability")


def test_windows_hold_the_last_observations_oldest_first_with_zeros_before_the_first():
    obs = np.arange(8, dtype=np.float32).reshape(4, 2)
    w = _module().windows(obs, 3)
    assert w.shape == (4, 6)
    np.testing.assert_array_equal(w[0], [0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(w[3], [2, 3, 4, 5, 6, 7])


def test_the_regressions_find_a_target_that_the_inputs_carry_and_not_one_they_do_not():
    mod = _module()
    rng = np.random.default_rng(0)
    x = [rng.normal(size=(400, 5)) for _ in range(3)]
    carried = [(xi, xi @ np.array([1.0, -2.0, 0.5, 0.0, 0.0]) + 0.05 * rng.normal(size=400)) for xi in x]
    assert mod.ridge_r2(*carried) > 0.95
    assert mod.network_r2(*carried, iters=300) > 0.8
    noise = [(xi, rng.normal(size=400)) for xi in x]
    assert mod.ridge_r2(*noise) < 0.05


def test_it_runs_on_a_few_short_episodes(capsys):
    assert _module().main(["--episodes", "10", "--episode-s", "0.1", "--histories", "1,2", "--force-sensor"]) == 0
    out = capsys.readouterr().out
    assert "10 episodes of 0.1 s" in out and "with a force sensor" in out and "nan" not in out
    assert out.count("grip_stiffness_npm") == 2 and out.count("mass_kg") == 2  # each target at each history
