"""The let-go guard by the device's friction: a released handle under observer feedback alone runs
on a device with less friction than its model holds, and stays put on the nominal device, and on the
device with a quarter less once that friction is identified on it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from delta_gym.bench.config import DIAGNOSE_SEED_BASE, BenchConfig
from delta_gym.bench.friction import (
    identified_friction_scale,
    letgo_by_friction,
    resolve_controller,
    scaled_coulomb,
    sensorless_controllers,
    with_identified_friction,
)
from delta_gym.control.base import controller_env_kwargs
from delta_gym.device.drive import DriveParams
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.identification import observer_friction_scale
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics

LAW = "calibrated+observer feedback (1 kHz, gain 2)"
FITTED = "analytic+fitted law (1 kHz, observer)"


def _strict_json(text: str) -> dict:
    def refuse(name: str):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_scaled_coulomb_scales_only_the_coulomb_friction():
    nominal = DriveParams()
    half = scaled_coulomb(nominal, 0.5)
    assert half.motor_coulomb_nm == 0.5 * nominal.motor_coulomb_nm
    assert half.bearing_coulomb_nm == 0.5 * nominal.bearing_coulomb_nm
    restored = half.replace(motor_coulomb_nm=nominal.motor_coulomb_nm, bearing_coulomb_nm=nominal.bearing_coulomb_nm)
    assert restored == nominal
    with pytest.raises(DeltaInputError, match="friction scale"):
        scaled_coulomb(nominal, 0.0)


def test_observer_feedback_lets_a_released_handle_run_with_half_the_friction():
    got = letgo_by_friction([LAW, LAW], [1.0, 0.5, 1.0], BenchConfig(seed_base=DIAGNOSE_SEED_BASE, letgo_episodes=2))
    assert list(got) == [LAW] and list(got[LAW]) == [0.5, 1.0]  # repeats run once, scales in order
    half, nominal = got[LAW][0.5], got[LAW][1.0]
    assert not half["failed"] and not nominal["failed"]
    assert nominal["letgo_mmps"] < 1.0 < half["letgo_mmps"]
    assert half["ci95"][0] <= half["letgo_mmps"] <= half["ci95"][1]


def test_identified_on_a_device_with_less_friction_observer_feedback_holds_a_released_handle():
    cfg = BenchConfig(seed_base=DIAGNOSE_SEED_BASE, letgo_episodes=3)  # the third runs away on the model
    plain = letgo_by_friction([LAW], [0.75], cfg)[LAW][0.75]
    found = letgo_by_friction([LAW], [0.75], cfg, identify=True)[LAW][0.75]
    assert plain["identified_friction_scale"] is None and plain["observer_friction_scale"] == 1.0
    assert 0.7 < found["identified_friction_scale"] < 0.76  # the identification finds about x0.75
    assert found["observer_friction_scale"] == found["identified_friction_scale"]  # no margin of its own
    assert not plain["failed"] and not found["failed"]
    assert found["letgo_mmps"] < 1.0 < plain["letgo_mmps"]


def test_the_identified_scale_is_the_coulomb_friction_over_the_models():
    shipped = load_dynamics()
    assert observer_friction_scale(shipped) == 1.0
    assert observer_friction_scale(LumpedDynamics(0.9, 4e-3, 0.03, 0.0), LumpedDynamics(0.9, 4e-3, 0.06, 0.0)) == 0.5
    with pytest.raises(DeltaInputError, match="Coulomb friction must be > 0"):
        observer_friction_scale(shipped, LumpedDynamics(0.9, 4e-3, 0.0, 0.0))
    assert identified_friction_scale(1.0) == pytest.approx(1.0, abs=0.01)  # the shipped file was identified so


def test_an_identified_friction_keeps_the_controllers_own_margin():
    law = resolve_controller(LAW)
    margined = with_identified_friction(law, 0.75)
    twice = with_identified_friction(margined, 0.5)
    assert controller_env_kwargs(margined)["observer_friction_scale"] == 0.75
    assert controller_env_kwargs(twice)["observer_friction_scale"] == 0.375
    assert controller_env_kwargs(law).get("observer_friction_scale", 1.0) == 1.0  # the cached one is untouched
    static = resolve_controller("calibrated")
    assert with_identified_friction(static, 0.5) is static  # no friction model, nothing to scale
    fitted = resolve_controller(FITTED)
    halved = with_identified_friction(fitted, 0.5)
    assert halved.residual_law.dynamics.coulomb_nm == 0.5 * fitted.residual_law.dynamics.coulomb_nm
    assert halved.residual_law.friction_gain == fitted.residual_law.friction_gain  # the fitted gains stay
    assert controller_env_kwargs(halved)["observer_friction_scale"] == 0.5


def test_the_default_controllers_are_the_benchmarks_sensorless_ones():
    names = sensorless_controllers()
    assert LAW in names and FITTED in names
    assert not any("force sensor" in n or "force feedback (1 kHz, gain 4)" in n for n in names)
    assert all(resolve_controller(n).name == n for n in names)


def test_bad_controllers_and_scales_are_refused(tmp_path):
    with pytest.raises(DeltaInputError, match="neither a benchmark controller"):
        resolve_controller(str(tmp_path / "no-such.zip"))
    for controllers, scales in (([], [1.0]), ([LAW], []), ([LAW], [-0.5]), ([LAW], [True])):
        with pytest.raises(DeltaInputError):
            letgo_by_friction(controllers, scales)


def test_letgo_friction_cli_writes_its_table_figure_and_json(tmp_path, capsys):
    from delta_gym.cli import main

    args = ["letgo-friction", "--controllers", LAW, "--scales", "1.0", "--episodes", "1", "--no-progress"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    assert "Coulomb friction" in " ".join(capsys.readouterr().out.split())
    data = _strict_json((tmp_path / "letgo_friction.json").read_text())
    got = data["controllers"][LAW]["1"]
    assert data["episodes"] == 1 and data["seed_base"] == DIAGNOSE_SEED_BASE
    assert not got["failed"] and 0.0 <= got["letgo_mmps"] < 1.0
    assert (tmp_path / "letgo_friction.png").stat().st_size > 0
    assert not data["identified"] and got["identified_friction_scale"] is None
    assert main(["letgo-friction", "--controllers", "no-such", "--out", str(tmp_path)]) == 2
    assert "neither a benchmark controller" in capsys.readouterr().err


def test_building_the_cli_parser_loads_no_simulator():
    code = "import sys; from delta_gym.cli import build_parser; build_parser(); print('pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_a_policy_from_elsewhere_warns(tmp_path, capsys, monkeypatch):
    import shutil
    from importlib import resources

    import delta_gym.bench.friction as friction
    from delta_gym.cli import main

    def stop(*args, **kwargs):
        raise DeltaInputError("stopped where the policies load")

    monkeypatch.setattr(friction, "letgo_by_friction", stop)
    elsewhere = tmp_path / "downloads" / "residual_td3.zip"
    elsewhere.parent.mkdir()
    shutil.copy(str(resources.files("delta_gym") / "policies" / "residual_td3.zip"), elsewhere)
    assert main(["letgo-friction", "--controllers", str(elsewhere), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"warning: the policy {elsewhere} is outside" in err and "stopped where the policies load" in err
    assert main(["letgo-friction", "--controllers", str(elsewhere), "--trust", "--out", str(tmp_path / "out")]) == 2
    assert "warning" not in capsys.readouterr().err


def test_identify_cli_prints_the_friction_scale_for_a_device_with_less_friction(tmp_path, capsys):
    from delta_gym.cli import main

    out = tmp_path / "dynamics.json"
    args = ["identify", "--duration", "3", "--coulomb-scale", "0.5", "--no-progress", "--out", str(out)]
    assert main(args) == 0
    text = " ".join(capsys.readouterr().out.split())
    scale = observer_friction_scale(load_dynamics(out))
    assert 0.35 < scale < 0.6 and f"observer_friction_scale {scale:.3f}" in text
    assert main(["identify", "--coulomb-scale", "0", "--out", str(out)]) == 2
    assert "friction scale" in capsys.readouterr().err


def test_an_identified_scale_the_env_would_refuse_is_refused_before_any_episode():
    with pytest.raises(DeltaInputError, match="observer_friction_scale on the identified device"):
        with_identified_friction(resolve_controller(LAW), 2.5)


def test_the_fitted_law_runs_on_the_dynamics_identified_on_its_device(tmp_path):
    from delta_gym.control.dynamics_ff import FittedLawController

    shipped = load_dynamics()
    less = LumpedDynamics(shipped.platform_mass_kg, shipped.disk_inertia_kgm2, 0.5 * shipped.coulomb_nm, 0.0)
    path = less.write(tmp_path / "dynamics.json", note="identified on a device with less friction")
    assert FittedLawController(dynamics=str(path)).residual_law.dynamics == less
    assert FittedLawController().residual_law.dynamics == shipped
    assert (
        FittedLawController(dynamics=less).residual_law.friction_gain
        == FittedLawController().residual_law.friction_gain
    )
