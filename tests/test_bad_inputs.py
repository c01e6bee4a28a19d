"""The second round of bad inputs: the commands added since the first round (policy files, curves,
train, identify, sweep), each user mistake ending with exit status 2 and one line that names the
argument, the file and what is wrong, before any work (or worker process) starts."""

from __future__ import annotations

import zipfile

import pytest

from delta_gym.errors import DeltaInputError
from tests.test_cli_errors import assert_one_line, run


@pytest.fixture
def fixtures(tmp_path, monkeypatch):
    """An empty working folder with the fixtures of the probes: a regular file, a corrupt JSON, a
    corrupt zip (with the JSON beside it as its metadata) and a run folder of garbage."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "blocker.txt").write_text("a regular file\n")
    (tmp_path / "corrupt.json").write_text("{ this is not json")
    (tmp_path / "corrupt.zip").write_text("not a zip file")
    (tmp_path / "corrupt_run").mkdir()
    (tmp_path / "corrupt_run" / "curve.csv").write_bytes(b"garbage\n\x00\x01zz\n")
    return tmp_path


def _replace(monkeypatch, targets, error: Exception) -> None:
    """Replace each ``(module, name)`` of ``targets`` by a function that raises ``error``."""

    def replacement(*args, **kwargs):
        raise error

    for module, name in targets:
        monkeypatch.setattr(module, name, replacement)


@pytest.fixture
def no_training(monkeypatch):
    """Fail the test if ``delta-gym train`` or ``sweep`` gets as far as training."""
    import delta_gym.training.sweep as sweep
    import delta_gym.training.train as train

    targets = [(train, "train"), (train, "build"), (sweep, "objective")]
    _replace(monkeypatch, targets, AssertionError("the command started training before checking its arguments"))


@pytest.fixture
def no_bench(monkeypatch):
    import delta_gym.bench.compensation as compensation

    error = AssertionError("the benchmark started before checking its arguments")
    _replace(monkeypatch, [(compensation, "run_compensation_benchmark")], error)


# --- policy files ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "--quick", "--no-progress", "--policy", "corrupt.zip"],
        ["record", "--steps", "3", "--policy", "corrupt.zip", "--out", "r.gif"],
    ],
)
def test_a_corrupt_policy_zip_is_one_line(argv, fixtures, no_bench, capsys):
    code, lines = run(argv, capsys)
    assert_one_line(code, lines, argv[0], "--policy", "not a delta_gym policy: corrupt.zip (not a zip file)")


def test_the_policy_loader_raises_delta_input_error(fixtures):
    from delta_gym.control.policy_file import load_policy

    with pytest.raises(DeltaInputError, match=r"not a delta_gym policy: corrupt.zip \(not a zip file\)"):
        load_policy("corrupt.zip")
    with zipfile.ZipFile("empty.zip", "w") as zf:
        zf.writestr("data", "{}")
    (fixtures / "empty.json").write_text("{ nope")
    with pytest.raises(DeltaInputError, match="empty.json is not valid JSON at line 1"):
        load_policy("empty.zip")
    (fixtures / "empty.json").write_text("[1, 2]")
    with pytest.raises(DeltaInputError, match="not a JSON object"):
        load_policy("empty.zip")


def test_a_corrupt_vecnormalize_pickle_is_a_delta_input_error(fixtures):
    import shutil
    from importlib import resources

    from delta_gym.control.policy_file import load_policy

    shipped = resources.files("delta_gym") / "policies"
    for name in ("residual_td3.zip", "residual_td3.json"):
        shutil.copy(str(shipped / name), fixtures / name)
    (fixtures / "residual_td3_vecnormalize.pkl").write_bytes(b"not a pickle")
    with pytest.raises(DeltaInputError, match="residual_td3_vecnormalize.pkl"):
        load_policy("residual_td3.zip")


# --- curves ------------------------------------------------------------------------------------


def test_curves_of_a_corrupt_run_is_one_line(fixtures, capsys):
    code, lines = run(["curves", "a=corrupt_run", "--out", "c.png"], capsys)
    assert_one_line(code, lines, "curves", "corrupt_run/curve.csv", "not a curve.csv")


def test_curves_with_a_bad_row_names_the_line(fixtures, capsys):
    (fixtures / "run").mkdir()
    (fixtures / "run" / "curve.csv").write_text("timesteps,wall_s,eval_mean_return\n100,1.0,-3\n200,x,-2\n")
    code, lines = run(["curves", "a=run", "--out", "c.png"], capsys)
    assert_one_line(code, lines, "curves", "run/curve.csv", "line 3")


def test_curves_with_a_bad_baseline_exits_2(fixtures, capsys):
    (fixtures / "run").mkdir()
    (fixtures / "run" / "curve.csv").write_text("timesteps,wall_s,eval_mean_return\n100,1.0,-3\n")
    code, lines = run(["curves", "a=run", "--baseline", "zero=abc", "--out", "c.png"], capsys)
    assert_one_line(code, lines, "curves", "--baseline", "zero=abc")
    assert not (fixtures / "c.png").exists()


# --- train -------------------------------------------------------------------------------------

TRAIN = ["train", "--no-progress", "--timesteps", "50", "--out", "tr"]


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--hyperparams", "corrupt.json"], ["--hyperparams corrupt.json: not valid YAML at line 1"]),
        (["--hyperparams", "missing.yml"], ["--hyperparams missing.yml", "no such file"]),
        (["--hyperparams", "corrupt_run"], ["--hyperparams corrupt_run", "directory"]),
        (["--params", "missing.json"], ["--params missing.json", "does not exist"]),
        (["--params", "missing.json", "--n-envs", "2"], ["--params missing.json"]),
        (["--params", "corrupt.json"], ["--params corrupt.json", "not valid JSON"]),
        (["--set", "learning_rate=abc"], ["--set learning_rate=abc", "learning_rate must be"]),
        (["--set", "gamma=2"], ["--set gamma=2", "gamma"]),
        (["--set", "batch_size=0.5"], ["--set batch_size=0.5", "batch_size must be an integer"]),
        (["--set", "=3"], ["--set", "KEY=VALUE"]),
        (["--set", "env_kwargs=3"], ["--set env_kwargs=3", "mapping"]),
        (["--env", "Nope-v0"], ["--env", "unknown env 'Nope-v0'"]),
        (["--n-envs", "0"], ["--n-envs", "must be an integer >= 1, got 0"]),
        (["--eval-freq", "-5"], ["--eval-freq", "must be an integer >= 1, got -5"]),
        (["--eval-freq", "0"], ["--eval-freq"]),
        (["--eval-episodes", "0"], ["--eval-episodes"]),
        (["--checkpoint-freq", "0"], ["--checkpoint-freq"]),
        (["--timesteps", "0"], ["--timesteps"]),
        (["--seed", "-1"], ["--seed"]),
    ],
)
def test_train_bad_inputs_are_one_line_before_training(extra, fragments, fixtures, no_training, capsys):
    code, lines = run([*TRAIN, *extra], capsys)
    assert_one_line(code, lines, "train", *fragments)


def test_train_out_under_a_regular_file_is_one_line(fixtures, no_training, capsys):
    code, lines = run([*TRAIN[:-2], "--out", "blocker.txt/run"], capsys)
    assert_one_line(code, lines, "train", "--out", "blocker.txt/run")


def test_train_api_checks_in_the_parent_process(fixtures):
    """Bad env arguments for subprocess workers fail in this process, as one DeltaInputError."""
    from delta_gym.training.train import train

    with pytest.raises(DeltaInputError, match="bogus"):
        train(timesteps=50, out="tr", n_envs=2, progress=False, overrides={"env_kwargs": {"bogus": 1}})
    with pytest.raises(DeltaInputError, match="learning_rate"):
        train(timesteps=50, out="tr", progress=False, overrides={"learning_rate": "abc"})
    with pytest.raises(DeltaInputError, match="eval_freq"):
        train(timesteps=50, out="tr", progress=False, eval_freq=-1)
    with pytest.raises(DeltaInputError, match="blocker.txt"):
        train(timesteps=50, out="blocker.txt/run", progress=False)


# --- identify ----------------------------------------------------------------------------------


def test_identify_out_under_a_regular_file_is_one_line(fixtures, monkeypatch, capsys):
    import delta_gym.firmware.identification as identification

    def forbidden(*args, **kwargs):
        raise AssertionError("identify started before checking --out")

    monkeypatch.setattr(identification, "identify", forbidden)
    code, lines = run(["identify", "--no-progress", "--duration", "1", "--out", "blocker.txt/id.json"], capsys)
    assert_one_line(code, lines, "identify", "--out", "blocker.txt")
    code, lines = run(["identify", "--duration", "-1"], capsys)
    assert_one_line(code, lines, "identify", "--duration")
    code, lines = run(["identify", "--calibration", "corrupt.json"], capsys)
    assert_one_line(code, lines, "identify", "--calibration")


# --- a closed simulator ------------------------------------------------------------------------


STATE_PROPERTIES = (
    "state", "time_s", "alpha_rad", "alpha_dot_radps", "handle_pos_m", "handle_vel_mps", "alpha_floats",
    "alpha_dot_floats", "handle_pos_floats", "handle_vel_floats", "saturated", "any_saturated",
)  # fmt: skip
STATE_METHODS = ("encoder_alpha_rad", "encoder_floats", "read_encoders", "closure_error_m", "advance")


@pytest.mark.parametrize("cable", [None, 500.0], ids=["rigid", "cable"])
def test_every_state_read_of_a_closed_sim_raises(cable):
    from delta_gym.device.drive import DriveParams
    from delta_gym.device.sim import DeltaSim
    from delta_gym.errors import ClosedError

    sim = DeltaSim(drive=DriveParams(cable_stiffness_nm_per_rad=cable))
    sim.step_fast((0.0, 0.0, 0.0))
    sim.close()
    for name in STATE_PROPERTIES:
        with pytest.raises(ClosedError, match="closed"):
            getattr(sim, name)
    for name in STATE_METHODS:
        with pytest.raises(ClosedError, match="closed"):
            getattr(sim, name)()
    assert sim.closed
    with pytest.raises(AttributeError):
        sim.no_such_attribute  # noqa: B018


# --- untrusted policy files --------------------------------------------------------------------


def _copy_shipped_policy(folder):
    import shutil
    from importlib import resources

    folder.mkdir(parents=True, exist_ok=True)
    shipped = resources.files("delta_gym") / "policies"
    for name in ("residual_td3.zip", "residual_td3.json", "residual_td3_vecnormalize.pkl"):
        shutil.copy(str(shipped / name), folder / name)
    return folder / "residual_td3.zip"


@pytest.fixture
def stop_at_load(monkeypatch):
    """The benchmark and the recorder stop (exit 2) where they would load the policy."""
    import delta_gym.bench.compensation as compensation
    from delta_gym.control import ResidualPolicyController

    targets = [(compensation, "run_compensation_benchmark"), (ResidualPolicyController, "load")]
    _replace(monkeypatch, targets, DeltaInputError("stopped where the policy loads"))


@pytest.mark.parametrize("command", [["bench", "--quick", "--no-progress"], ["record", "--steps", "3"]])
def test_a_policy_from_elsewhere_warns_once(command, fixtures, stop_at_load, capsys):
    from delta_gym.cli.common import trusted_policy_folders

    elsewhere = _copy_shipped_policy(fixtures / "downloads")
    code, lines = run([*command, "--policy", str(elsewhere)], capsys)
    assert code == 2 and len(lines) == 2, lines
    assert lines[0].startswith(f"delta-gym {command[0]}: warning: --policy {elsewhere}"), lines[0]
    assert "can run code" in lines[0] and "--trust" in lines[0]
    assert "stopped where the policy loads" in lines[1]
    code, lines = run([*command, "--policy", str(elsewhere), "--trust"], capsys)
    assert code == 2 and len(lines) == 1 and "warning" not in lines[0], lines
    for trusted in (_copy_shipped_policy(fixtures / "runs" / "mine"), _copy_shipped_policy(fixtures / "logs" / "sac")):
        code, lines = run([*command, "--policy", str(trusted)], capsys)
        assert code == 2 and len(lines) == 1 and "warning" not in lines[0], lines
    shipped = trusted_policy_folders()[0] / "residual_td3.zip"
    code, lines = run([*command, "--policy", str(shipped)], capsys)
    assert code == 2 and len(lines) == 1 and "warning" not in lines[0], lines


def test_the_docs_say_policy_files_can_run_code():
    from pathlib import Path

    docs = Path(__file__).resolve().parents[1] / "docs"
    for page in ("training.md", "benchmark.md"):
        text = " ".join((docs / page).read_text().split())
        assert "can run code" in text and "--trust" in text, page


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["realtime", "--reply-timeout", "0", "--seconds", "0.1"], "--reply-timeout"),
        (["realtime", "--watchdog", "-1", "--seconds", "0.1"], "--watchdog"),
        (["export", "no such controller", "--out", "exported"], "CONTROLLER"),
        (["bench-firmware", "--ticks", "10", "--controller", "."], "controller folder"),
    ],
)
def test_the_firmware_commands_name_the_bad_argument(argv, fragment, tmp_path, monkeypatch, capsys):
    from delta_gym.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err
