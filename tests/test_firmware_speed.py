"""``bench-firmware``: the replay device, the timing harness and the command's table and JSON."""

import json

import numpy as np
import pytest

from delta_gym.bench.firmware_speed import (
    MlpStandIn,
    ReplayDevice,
    build_replay_servo,
    run_firmware_bench,
    summarise,
    time_ticks,
)
from delta_gym.cli import main
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.protocol import DeviceProtocol
from delta_gym.model.params import DEFAULT_PARAMS


def test_replay_device_plays_back_its_readings_cyclically():
    rows = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    dev = ReplayDevice(rows, DEFAULT_PARAMS, 1e-3, 0.2)
    assert isinstance(dev, DeviceProtocol)
    seen = []
    for _ in range(3):
        seen.append(dev.read_encoders())
        dev.command_torques((1.0, 2.0, 3.0))
        dev.advance()
    assert seen == [(0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.1, 0.2, 0.3)]
    assert dev.time_s == pytest.approx(3e-3)
    assert dev.last_command == (1.0, 2.0, 3.0)
    with pytest.raises(DeltaInputError):
        ReplayDevice(np.zeros((0, 3)), DEFAULT_PARAMS, 1e-3, 0.2)


@pytest.fixture(scope="module")
def replay():
    return build_replay_servo(record_ticks=300)


def test_replay_servo_runs_the_fitted_laws_parts(replay):
    loop, layout, limit = replay
    assert loop.observer is not None and loop.contact_gate is not None
    assert loop.soft_boundary is not None and loop.hand_gate is not None and loop.residual_law is not None
    readings = loop.device._readings
    assert len(readings) == 300 and len(set(readings)) >= 3  # a moving handle, not one pose
    ns = time_ticks(loop, 500)
    assert ns.dtype == np.int64 and ns.shape == (500,) and (ns > 0).all()
    assert np.isfinite(loop.state.command_torque_nm).all()
    assert limit > 0 and layout.size > 3


def test_stand_in_mlp_has_the_shipped_size_and_is_timed_every_tenth_tick(replay):
    loop, layout, limit = replay
    mlp = MlpStandIn(layout.size, residual_limit_nm=limit)
    assert [w.shape for w in mlp.weights] == [(layout.size, 256), (256, 256), (256, 3)]
    calls, outs = [], []

    class Counting:
        def reset(self):
            calls.append("reset")

        def act(self, obs):
            assert obs.shape == (layout.size,) and obs.dtype == np.float32
            calls.append("act")
            outs.append(mlp.act(obs))
            return outs[-1]

    time_ticks(loop, 95, Counting(), layout, control_every=10)
    assert calls == ["reset"] + ["act"] * 10
    tau = mlp.act(np.ones(layout.size, dtype=np.float32))
    assert tau.shape == (3,) and np.all(np.abs(tau) <= limit)
    assert np.allclose(loop.state.residual_torque_nm, outs[-1])  # the last act() is the held residual
    with pytest.raises(DeltaInputError):
        time_ticks(loop, 10, mlp)  # a controller needs the layout


def test_summary_percentiles_are_numpys():
    ns = np.arange(1, 1001, dtype=np.int64) * 1000  # 1 .. 1000 us
    s = summarise("x", ns, control_every=10)
    assert s.p50_us == pytest.approx(500.5) and s.max_us == 1000.0
    assert s.p99_us == pytest.approx(np.percentile(np.arange(1, 1001), 99))
    assert s.control_ticks_p99_us == pytest.approx(np.percentile(np.arange(1, 1001)[::10], 99))
    assert not s.within_target


def test_bench_firmware_command_prints_and_writes_json(tmp_path, capsys):
    out = tmp_path / "bf.json"
    assert main(["bench-firmware", "--ticks", "300", "--no-progress", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "p99 us" in text and "stand-in" in text
    data = json.loads(out.read_text())
    assert [c["ticks"] for c in data["cases"]] == [300, 300]
    for c in data["cases"]:
        assert 0 < c["p50_us"] <= c["p99_us"] <= c["max_us"]
    assert data["target_p99_us"] == 100.0


def test_bench_firmware_controller_needs_load_controller_or_a_folder(tmp_path, capsys):
    code = main(["bench-firmware", "--ticks", "10", "--controller", str(tmp_path / "missing")])
    assert code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_run_firmware_bench_times_each_controller(replay):
    _, layout, limit = replay
    res = run_firmware_bench(
        200, [("mine", MlpStandIn(layout.size, residual_limit_nm=limit))], stand_in=False, record_ticks=100
    )
    assert [c.name.split(" + ")[-1] for c in res.cases][1] == "mine every 10th"
    assert res.cases[1].control_ticks_p99_us is not None and res.cases[0].control_ticks_p99_us is None


def test_bench_firmware_times_an_exported_controller_folder(tmp_path, capsys):
    from delta_gym.control.dynamics_ff import FittedLawController
    from delta_gym.control.export import export_controller

    folder = tmp_path / "fitted"
    export_controller(FittedLawController(), folder)
    out = tmp_path / "bf.json"
    args = ["bench-firmware", "--ticks", "200", "--no-progress", "--no-stand-in", "--controller", str(folder)]
    assert main([*args, "--json", str(out)]) == 0
    cases = json.loads(out.read_text())["cases"]
    assert len(cases) == 2 and "fitted (numpy)" in cases[1]["name"]
    assert cases[1]["control_ticks_p99_us"] > 0
