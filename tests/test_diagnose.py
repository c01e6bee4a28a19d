"""training/diagnose.py: the benchmark's sections on training seeds, never the held-out ones."""

import json

import pytest

from delta_gym.errors import DeltaInputError
from tests.scripts import training_script


def _module():
    return training_script("diagnose")


def _slow(capsys, *argv: str) -> float:
    """What the exact statics feel on one slow reach, with more options."""
    assert _module().main(["exact", "--sections", "slow", "--episodes", "1", *argv]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    return json.loads(line[line.index("{") : line.index("}") + 1])["slow"]


def test_diagnose_a_baseline_on_training_seeds(capsys):
    from delta_gym.bench.config import BENCH_SEED_BASE

    mod = _module()
    assert mod.DIAGNOSE_SEED_BASE < BENCH_SEED_BASE
    assert mod.main(["exact", "--sections", "drift", "--episodes", "1"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    drift = json.loads(line[line.index("{") : line.index("}") + 1])["drift"]
    assert 0.0 <= drift < 1.0  # the exact statics leave a released handle where it is
    with pytest.raises(DeltaInputError, match="unknown sections"):
        mod.main(["exact", "--sections", "slow,bogus"])


def test_diagnose_with_another_operator(capsys):
    """A heavy arm with a firm grip is felt through a static compensator: slow reaches feel
    different from the default operator's, on the same seeds."""
    mod = _module()
    felt = {}
    for arm in (None, "firm"):
        argv = ["exact", "--sections", "slow", "--episodes", "1"] + ([] if arm is None else ["--arm", arm])
        assert mod.main(argv) == 0
        line = capsys.readouterr().out.strip().splitlines()[-1]
        felt[arm] = json.loads(line[line.index("{") : line.index("}") + 1])["slow"]
    assert felt["firm"] != felt[None] and felt["firm"] > 0
    with pytest.raises(DeltaInputError, match="mass_kg"):
        mod.main(["exact", "--sections", "slow", "--arm", "{mass_kg: -1}"])


def test_diagnose_a_baseline_with_more_device_options(capsys):
    """``--gated`` reaches a baseline too: dither changes what the exact statics feel on slow reaches."""
    dithered = _slow(capsys, "--gated", "{dither: {amplitude_nm: 0.04}}")
    assert dithered != _slow(capsys) and dithered > 0


def test_diagnose_on_another_drive(capsys):
    """``--drive`` puts every section on another drive: less friction, a lighter slow reach."""
    assert 0 < _slow(capsys, "--drive", "{motor_coulomb_nm: 0.002, bearing_coulomb_nm: 0.0025}") < _slow(capsys)
    with pytest.raises(DeltaInputError, match="motor_coulomb_nm"):
        _module().main(["exact", "--sections", "slow", "--drive", "{motor_coulomb_nm: -1}"])


def test_felt_force_by_speed_splits_the_error():
    """The bands partition the control steps and the squared error; each band's RMS is its own."""
    import numpy as np

    from delta_gym.bench.sections import felt_force_by_speed

    still = {"force_error_rms_n": np.array([0.3, 0.4]), "handle_vel_mps": np.zeros((2, 3))}
    fast_mps = np.array([[0.2, 0.0, 0.0], [0.0, -0.3, 0.0]])
    moving = {"force_error_rms_n": np.array([1.0, 1.0]), "handle_vel_mps": fast_mps}
    bands = felt_force_by_speed([still, moving], (0.0, 0.005, 0.1, float("inf")))
    assert [b["time_share"] for b in bands] == [0.5, 0.0, 0.5]
    assert bands[0]["rms_n"] == pytest.approx(np.sqrt((0.09 + 0.16) / 2))
    assert np.isnan(bands[1]["rms_n"]) and bands[1]["error_share"] == 0.0
    assert bands[0]["error_share"] + bands[2]["error_share"] == pytest.approx(1.0)
    assert bands[2]["error_share"] == pytest.approx(2.0 / 2.25)


def test_diagnose_by_speed_prints_the_bands(capsys):
    mod = _module()
    assert mod.main(["exact", "--sections", "slow", "--episodes", "1", "--by-speed"]) == 0
    out = capsys.readouterr().out
    assert "by handle speed" in out and out.count("% of the squared error") == 5
