"""training/grip_identifiability.py: it tells an identifiable target when there is one, and runs."""

import numpy as np
import pytest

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


class _State:
    """The few ``ServoState`` fields the probe reads, with a handle velocity the test sets."""

    def __init__(self) -> None:
        self.time_s = 0.0
        self.hand_gate_weight = 1.0
        self.vel = (0.0, 0.0, 0.0)

    def floats(self, name: str):
        if name == "handle_vel_mps":
            return self.vel
        if name == "alpha_rad":
            return (0.3, 0.3, 0.3)
        if name == "handle_pos_m":
            from delta_gym.model.kinematics import forward_kinematics

            return tuple(forward_kinematics(np.array([0.3, 0.3, 0.3])))
        return (0.0, 0.0, 0.0)


def test_the_probe_pushes_and_its_lock_in_reads_amplitude_and_phase():
    import math

    mod = _module()
    probe = mod.ProbedLaw(0.5, (11.0, 13.0, 17.0), 0.2)
    state = _State()
    for k in range(3000):  # 3 s at 1 kHz; along y the velocity answers at 2 mm/s, a quarter period late
        state.time_s = k * 1e-3
        state.vel = (0.0, 0.002 * math.sin(2 * math.pi * 13.0 * state.time_s - math.pi / 2), 0.0)
        torque = probe.torque(state)
    f = probe.features
    assert f[4] == pytest.approx(0.0, abs=1e-4) and f[5] == pytest.approx(-0.002, rel=0.05)  # in phase, quadrature
    assert max(abs(v) for v in f[0:4] + f[8:]) < 1e-4  # no answer along x and z, no force estimate
    assert np.abs(torque).max() > 0.0  # the probe pushes, the law (no estimate) does not
    probe.reset()
    assert probe.features == [0.0] * 12


def test_it_runs_with_a_probe(capsys):
    mod = _module()
    args = ["--episodes", "10", "--episode-s", "0.2", "--histories", "1", "--probe-n", "0.3", "--skip-s", "0.1"]
    assert mod.main(args) == 0
    out = capsys.readouterr().out
    assert "probed with 0.3 N at 11,13,17 Hz" in out and "felt force error" in out and "nan" not in out
    for bad in (["--probe-hz", "11,13"], ["--probe-n", "-1"], ["--skip-s", "5"]):
        with pytest.raises(SystemExit):
            mod.main(["--episodes", "10", *bad])
