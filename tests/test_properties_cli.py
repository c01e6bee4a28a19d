"""Property-based tests (hypothesis) of the newer commands' argument parsing: strings and numbers at
the edges for ``train``, ``sweep``, ``bench --jobs``, ``bench-compare`` and ``curves``. Whatever the
arguments, ``delta-gym`` exits 0 or 2, with one error line for 2, and never prints a traceback. The
commands' work (training, the study, the benchmark, the figure) is replaced by stubs: what is tested
is everything the command checks before it."""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
import types
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import given
from hypothesis import strategies as st

from delta_gym import cli

#: Numbers as a user may type them: integers around the edges, floats, words, unicode digits.
numbers = st.one_of(
    st.integers(-(10**20), 10**20).map(str),
    st.sampled_from(["0", "-0", "1", "-1", "2", "nan", "inf", "-inf", "1e309", "0x10", "1.5", "1e3", "", " 3 "]),
    st.sampled_from(["\u0661", "\u00b2", "9" * 5000, "--", "-", "+1", "1_000", "null", "true"]),
    st.text(max_size=6),
)
#: Paths: existing files and folders of the fixture, and arbitrary text.
paths = st.one_of(
    st.sampled_from(["blocker.txt", "corrupt.json", "corrupt_run", "corrupt_run/curve.csv", "good", "good/curve.csv"]),
    st.sampled_from(["missing", "", ".", "/", "good/benchmark.json", "nul\x00l", "a" * 300]),
    st.text(max_size=12),
)
keys = st.one_of(
    st.sampled_from(["learning_rate", "gamma", "tau", "batch_size", "buffer_size", "train_freq", "ent_coef"]),
    st.sampled_from(["gradient_steps", "learning_starts", "n_envs", "n_timesteps", "env_kwargs", "policy_kwargs"]),
    st.text(max_size=8),
)
values = st.one_of(numbers, st.sampled_from(["lin_1e-3", "lin_x", "auto", "auto_0.1", "auto_x", "[1, step]", "{a: 1}"]))
values = st.one_of(values, st.sampled_from(["[", "{", "!!python/name:os.system", "*x", "&a [*a]", "'"]))


@contextlib.contextmanager
def workspace():
    """A fresh working folder with the fixtures, and the commands' work stubbed out."""
    import delta_gym.bench.compensation as compensation
    import delta_gym.report.curves as curves
    import delta_gym.training.sweep as sweep
    import delta_gym.training.train as train

    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "blocker.txt").write_text("a regular file\n")
        (root / "corrupt.json").write_text("{ this is not json")
        (root / "corrupt_run").mkdir()
        (root / "corrupt_run" / "curve.csv").write_text("garbage\n")
        (root / "good").mkdir()
        (root / "good" / "curve.csv").write_text("timesteps,wall_s,eval_mean_return\n100,1.0,-3\n")
        (root / "good" / "benchmark.json").write_text('{"results": {}}')
        os.chdir(root)
        try:
            with (
                mock.patch.object(train, "train", lambda *a, **k: Path("tr")),
                mock.patch.object(sweep, "run_sweep", lambda *a, **k: types.SimpleNamespace(trials=[], study_name="s")),
                mock.patch.object(compensation, "run_compensation_benchmark", lambda *a, **k: {}),
                mock.patch.object(curves, "learning_curves_png", lambda *a, **k: Path("c.png")),
                mock.patch("delta_gym.report.benchmark.write_benchmark", lambda *a, **k: None),
                mock.patch("delta_gym.report.benchmark.benchmark_tables", lambda *a, **k: []),
            ):
                yield root
        finally:
            os.chdir(old)


def exits_0_or_2(argv: list[str]) -> None:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code
    lines = err.getvalue().splitlines()
    assert code in (0, 2), (argv, code, lines)
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith(f"delta-gym {argv[0]}: error: "), (argv, lines)
    assert not any("Traceback" in line or "--debug" in line for line in lines), (argv, lines)


TRAIN_FLAGS = ["--timesteps", "--n-envs", "--eval-freq", "--eval-episodes", "--checkpoint-freq", "--seed"]


@given(st.lists(st.tuples(st.sampled_from(TRAIN_FLAGS), numbers), max_size=3))
def test_train_numbers(flags):
    with workspace():
        exits_0_or_2(["train", "--no-progress", "--out", "tr", *[x for pair in flags for x in pair]])


@given(st.lists(st.tuples(keys, values), min_size=1, max_size=3))
def test_train_set_key_value(pairs):
    with workspace():
        exits_0_or_2(["train", "--no-progress", "--out", "tr", "--set", *[f"{k}={v}" for k, v in pairs]])


@given(st.sampled_from(["--hyperparams", "--params", "--out"]), paths)
def test_train_paths(flag, path):
    with workspace():
        exits_0_or_2(["train", "--no-progress", flag, path])


SWEEP_FLAGS = ["--timesteps", "--n-trials", "--total-trials", "--n-evaluations", "--eval-episodes", "--seed"]


@given(st.lists(st.tuples(st.sampled_from(SWEEP_FLAGS), numbers), min_size=1, max_size=3))
def test_sweep_numbers(flags):
    with workspace():
        exits_0_or_2(["sweep", "--storage", "sqlite:///s.db", *[x for pair in flags for x in pair]])


@given(st.one_of(st.text(max_size=20), st.sampled_from(["sqlite://", "sqlite:///", "sqlite:///good", "x.log"])))
def test_sweep_storage(storage):
    with workspace():
        exits_0_or_2(["sweep", "--n-trials", "1", f"--storage={storage}"])


@given(numbers)
def test_bench_jobs(jobs):
    with workspace():
        exits_0_or_2(["bench", "--quick", "--no-progress", "--policy-only", f"--jobs={jobs}"])


@given(paths, paths)
def test_bench_compare_paths(a, b):
    with workspace():
        exits_0_or_2(["bench-compare", "--", a, b])


@given(
    st.lists(st.tuples(st.text(max_size=5), paths), min_size=1, max_size=2),
    st.lists(st.tuples(st.text(max_size=5), numbers), max_size=2),
)
def test_curves_label_run(runs, baselines):
    argv = ["curves", "--out", "c.png", "--", *[f"{label}={run}" for label, run in runs]]
    if baselines:
        argv[3:3] = ["--baseline", *[f"{label}={value}" for label, value in baselines]]
    with workspace():
        exits_0_or_2(argv)


def test_the_stubs_let_good_arguments_through():
    with workspace():
        exits_0_or_2(["curves", "a=good", "--out", "c.png"])
        exits_0_or_2(["train", "--no-progress", "--timesteps", "50", "--set", "learning_rate=1e-4"])


@pytest.mark.parametrize("argv", [["bench-compare", "good", "good"]])
def test_bench_compare_of_two_empty_results(argv):
    with workspace():
        exits_0_or_2(argv)
