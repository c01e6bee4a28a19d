"""Bad inputs of ``delta-gym sweep`` and the storage URL's password: a malformed or unreachable
storage, zero counts, a missing ``--params`` file and an unknown env end with one line and exit 2
within seconds; a password in the URL appears in no output of a sweep."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

pytest.importorskip("optuna")

from delta_gym.errors import DeltaInputError, redact_url  # noqa: E402
from delta_gym.training.sweep import SweepConfig, check_storage, make_storage, run_sweep  # noqa: E402
from tests.test_bad_inputs import fixtures, no_training  # noqa: E402, F401
from tests.test_cli_errors import assert_one_line, run  # noqa: E402
from tests.test_sweep import TINY, postgres_url  # noqa: E402, F401

SECRET = "Sw0rdfish-t3st"


@pytest.mark.parametrize(
    ("storage", "fragment"),
    [
        ("notaurl", "not a database URL"),
        ("foo://x", "unknown database or driver"),
        (f"nodb://u:{SECRET}@h/db", "unknown database or driver"),
        ("postgresql+nodriver://u@h/db", "unknown database or driver"),
        ("sqlite:///blocker.txt/x.db", "blocker.txt"),
        ("sqlite:///corrupt_run", "directory"),
    ],
)
def test_a_malformed_storage_is_one_line(storage, fragment, fixtures, no_training, capsys):  # noqa: F811
    code, lines = run(["sweep", "--storage", storage], capsys)
    assert_one_line(code, lines, "sweep", "--storage", fragment)
    assert SECRET not in lines[0]


def test_an_unreachable_storage_fails_within_seconds(fixtures, no_training, capsys):  # noqa: F811
    t0 = time.perf_counter()
    code, lines = run(["sweep", "--storage", f"postgresql://u:{SECRET}@127.0.0.1:1/db"], capsys)
    assert time.perf_counter() - t0 < 15.0
    assert_one_line(code, lines, "sweep", "--storage postgresql://u:***@127.0.0.1:1/db", "cannot connect")
    assert SECRET not in lines[0]


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--timesteps", "0"], ["--timesteps"]),
        (["--timesteps", "-3"], ["--timesteps"]),
        (["--n-trials", "0"], ["--n-trials"]),
        (["--total-trials", "0"], ["--total-trials"]),
        (["--n-evaluations", "0"], ["--n-evaluations"]),
        (["--eval-episodes", "-1"], ["--eval-episodes"]),
        (["--seed", "-1"], ["--seed"]),
        (["--params", "missing.json"], ["--params missing.json", "does not exist"]),
        (["--env", "Nope-v0"], ["--env", "unknown env 'Nope-v0'"]),
        (["--env-kwargs", "bogus=1"], ["bogus"]),
        (["--set", "learning_rate=abc"], ["--set learning_rate=abc"]),
        (["--out", "blocker.txt"], ["--out", "blocker.txt"]),
    ],
)
def test_sweep_bad_inputs_are_one_line(extra, fragments, fixtures, no_training, capsys):  # noqa: F811
    code, lines = run(["sweep", "--storage", "sqlite:///s.db", *extra], capsys)
    assert_one_line(code, lines, "sweep", *fragments)


def test_run_sweep_checks_its_config_before_the_study(fixtures, no_training):  # noqa: F811
    storage = "sqlite:///s.db"
    for cfg, match in (
        (SweepConfig(timesteps=0), "timesteps"),
        (SweepConfig(n_evaluations=-1), "n_evaluations"),
        (SweepConfig(env_id="Nope-v0"), "unknown env"),
        (SweepConfig(env_kwargs={"params": "missing.json"}), "missing.json"),
    ):
        with pytest.raises(DeltaInputError, match=match):
            run_sweep("s", storage, 1, cfg)
    with pytest.raises(DeltaInputError, match="n_trials"):
        run_sweep("s", storage, 0)
    with pytest.raises(DeltaInputError, match="127.0.0.1:1"):
        run_sweep("s", f"postgresql://u:{SECRET}@127.0.0.1:1/db", 1)


# --- the password ------------------------------------------------------------------------------


def test_redact_url():
    assert (
        redact_url(f"postgresql+psycopg://user:{SECRET}@host:5432/db") == "postgresql+psycopg://user:***@host:5432/db"
    )
    assert redact_url(f"x mysql://a:{SECRET}@h/db and postgresql://b:{SECRET}@h/db") == (
        "x mysql://a:***@h/db and postgresql://b:***@h/db"
    )
    for kept in ("sqlite:///a/b.db", "postgresql://user@host/db", "http://host:80/x", "no url"):
        assert redact_url(kept) == kept


def test_every_storage_error_redacts_the_password(fixtures, monkeypatch):  # noqa: F811
    """Each path that puts the URL in a message: check_storage (parse, driver, connect),
    make_storage's last retry, and the CLI's catch-all line."""
    import optuna

    from delta_gym.cli.args import one_line

    for url in (
        f"postgresql://u:{SECRET}@127.0.0.1:1/db",
        f"bogus://u:{SECRET}@h/db",
        f"postgresql+nodriver://u:{SECRET}@h/db",
    ):
        with pytest.raises(DeltaInputError) as info:
            check_storage(url)
        assert SECRET not in str(info.value) and "u:***@" in str(info.value)

    from sqlalchemy.exc import OperationalError

    def refuse(url, **kwargs):
        raise OperationalError(f"connect to {url}", None, Exception(f"failed for {url}"))

    monkeypatch.setattr("delta_gym.training.sweep.check_storage", lambda url: None)
    monkeypatch.setattr(optuna.storages, "RDBStorage", refuse)
    monkeypatch.setattr(time, "sleep", lambda s: None)
    with pytest.raises(DeltaInputError) as info:
        make_storage(f"postgresql://u:{SECRET}@127.0.0.1:1/db")
    assert SECRET not in str(info.value) and "u:***@" in str(info.value)
    assert SECRET not in one_line(RuntimeError(f"lost postgresql://u:{SECRET}@h/db"))


def test_a_password_in_the_storage_url_appears_in_no_output(postgres_url, tmp_path):  # noqa: F811
    """A real sweep on PostgreSQL (trust authentication: any password is accepted) with a password
    in the URL: not in stdout, stderr, or any file the sweep writes."""
    head, sep, tail = postgres_url.partition("@")
    assert sep and ":" not in head.split("://", 1)[1], postgres_url
    url = f"{head}:{SECRET}@{tail}"
    study = f"secret_{uuid.uuid4().hex[:8]}"
    cmd = [sys.executable, "-m", "delta_gym.cli", "sweep", "--study", study, "--storage", url]
    cmd += ["--n-trials", "1", "--out", str(tmp_path / "runs"), *TINY]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert "best policy:" in proc.stdout
    assert SECRET not in proc.stdout and SECRET not in proc.stderr
    files = [p for p in Path(tmp_path).rglob("*") if p.is_file()]
    assert any(p.name == "policy.zip" for p in files)
    for path in files:
        data = path.read_bytes()
        assert SECRET.encode() not in data, path
        if path.suffix == ".zip":
            import zipfile

            with zipfile.ZipFile(path) as zf:
                for name in zf.namelist():
                    assert SECRET.encode() not in zf.read(name), (path, name)
