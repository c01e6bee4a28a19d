"""Learning: ``train``, ``hyperparams``, ``sweep`` and ``fit-law``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from delta_gym.cli.args import (
    check_output_dir,
    check_output_file,
    env_id,
    finite_float,
    int_at_least,
    nonnegative_int,
    positive_int,
)
from delta_gym.cli.common import (
    DEFAULT_OUT_ROOT,
    add_params,
    params_of,
)
from delta_gym.errors import DeltaInputError
from delta_gym.training.hyperparams_file import ALGORITHMS, RECIPES

# --- train ---------------------------------------------------------------------------------------


def _yaml_overrides(items: Sequence[str], flag: str = "--set") -> dict:
    """``KEY=VALUE`` pairs with YAML values (``--set``, ``--env-kwargs``); the numeric
    hyperparameters are checked (``1e-4``, a string in YAML, counts as the number)."""
    import yaml

    from delta_gym.training.hyperparams_file import NUMERIC_KEYS, check_hyperparam

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise DeltaInputError(f"{flag} expects KEY=VALUE, got {item!r}")
        try:
            parsed = yaml.safe_load(value)
        except (yaml.YAMLError, ValueError):  # ValueError: an integer of thousands of digits
            raise DeltaInputError(f"{flag} {key}=...: the value is not valid YAML (or too large)") from None
        if flag == "--set":
            if key in NUMERIC_KEYS and isinstance(parsed, str):
                try:
                    parsed = float(parsed) if NUMERIC_KEYS[key][0] is False else parsed
                except ValueError:
                    pass
            try:
                check_hyperparam(key, parsed)
            except DeltaInputError as exc:
                raise DeltaInputError(f"--set {item}: {exc}") from None
            if key == "env_kwargs" and parsed is not None and not isinstance(parsed, dict):
                raise DeltaInputError(f"--set {item}: env_kwargs must be a mapping, e.g. env_kwargs={{a: 1}}")
        out[key] = parsed
    return out


def _flagged(flag: str, path: str, exc: DeltaInputError) -> DeltaInputError:
    """``exc`` prefixed with the flag (and the file unless the message starts with it)."""
    text = str(exc)
    return DeltaInputError(f"{flag} {text}" if text.startswith(str(path)) else f"{flag} {path}: {text}")


def check_params_file(args: argparse.Namespace) -> str | None:
    """``--params`` read now (in this process, before any worker); its absolute path, or None."""
    if not args.params:
        return None
    try:
        params_of(args)
    except DeltaInputError as exc:
        raise _flagged("--params", args.params, exc) from None
    return str(Path(args.params).resolve())


def cmd_train(args: argparse.Namespace) -> int:
    """Train a residual policy with stable-baselines3 from a zoo-format hyperparameter file."""
    from delta_gym.training.hyperparams_file import load_hyperparams
    from delta_gym.training.train import train

    out_dir = check_output_dir(args.out or Path("runs") / f"{args.env}_{args.algo}_seed{args.seed}")
    overrides = _yaml_overrides(args.set)
    if args.max_minutes is not None and args.max_minutes <= 0:
        raise DeltaInputError(f"--max-minutes must be > 0, got {args.max_minutes!r}")
    hyperparams = args.hyperparams
    if args.recipe:
        if hyperparams:
            raise DeltaInputError("give --recipe or --hyperparams, not both")
        from delta_gym.training.hyperparams_file import hyperparams_path

        hyperparams = hyperparams_path(args.algo, args.recipe)
    params = check_params_file(args)
    if params:  # a path: JSON-ready in the metadata, read by every env (also subprocess workers)
        overrides["env_kwargs"] = {**(overrides.get("env_kwargs") or {}), "params": params}
    if args.hyperparams is not None:
        try:
            load_hyperparams(args.algo, args.env, args.hyperparams)
        except DeltaInputError as exc:
            raise _flagged("--hyperparams", args.hyperparams, exc) from None
    out = train(
        args.env,
        args.algo,
        args.timesteps,
        args.seed,
        out_dir,
        args.n_envs,
        args.eval_freq,
        args.eval_episodes,
        args.checkpoint_freq,
        not args.no_progress,
        overrides,
        hyperparams,
        None if args.max_minutes is None else 60.0 * args.max_minutes,
    )
    print(f"saved to {out} (policy.zip, policy.json, vecnormalize.pkl, best_model.zip; TensorBoard: {out / 'tb'})")
    return 0


def add_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a residual policy (SAC/TD3, zoo-format hyperparameters; [train] extra)")
    p.add_argument(
        "--env", type=env_id, default="DeltaHaptic-v0", help="registered id (with or without the delta_gym: prefix)"
    )
    p.add_argument("--algo", default="sac", choices=list(ALGORITHMS))
    p.add_argument("--timesteps", type=positive_int, default=None, help="override n_timesteps of the hyperparameters")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--n-envs", type=positive_int, default=None, help="override n_envs (>1: subprocess workers)")
    p.add_argument("--out", default=None, help="run folder (default runs/<env>_<algo>_seed<seed>)")
    p.add_argument("--hyperparams", default=None, metavar="YML", help="zoo-format file (default: the shipped one)")
    p.add_argument(
        "--recipe", default=None, choices=list(RECIPES), help="a shipped recipe (asymmetric: SAC, privileged critic)"
    )
    p.add_argument(
        "--max-minutes",
        type=finite_float,
        default=None,
        help="stop learning after this wall time (the policy is saved)",
    )
    p.add_argument("--eval-freq", type=positive_int, default=10_000, help="steps between held-out evaluations")
    p.add_argument("--eval-episodes", type=positive_int, default=4)
    p.add_argument("--checkpoint-freq", type=positive_int, default=50_000)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides (YAML values)")
    add_params(p)
    p.set_defaults(func=cmd_train)


# --- hyperparams ---------------------------------------------------------------------------------


def cmd_hyperparams(args: argparse.Namespace) -> int:
    """Print the shipped zoo-format hyperparameter file (or its path, for ``rl_zoo3 ... -conf``)."""
    from delta_gym.training.hyperparams_file import hyperparams_path

    path = hyperparams_path(args.algo, args.recipe)
    print(path if args.path else path.read_text(), end="\n" if args.path else "")
    return 0


def add_hyperparams(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hyperparams", help="the shipped rl-zoo3-format hyperparameters (--path: the file's path)")
    p.add_argument("--algo", default="sac", choices=list(ALGORITHMS))
    p.add_argument("--recipe", default=None, choices=list(RECIPES), help="a shipped recipe's file")
    p.add_argument("--path", action="store_true", help="print the file's path instead of its contents")
    p.set_defaults(func=cmd_hyperparams)


# --- sweep ---------------------------------------------------------------------------------------


def cmd_sweep(args: argparse.Namespace) -> int:
    """One Optuna worker: run trials of a study in a shared storage (SQLite or PostgreSQL)."""
    import optuna

    from delta_gym.training.sweep import SweepConfig, best_policy_path, check_config, check_storage, run_sweep

    check_output_dir(args.out)
    env_kwargs = _yaml_overrides(args.env_kwargs, "--env-kwargs")
    params = check_params_file(args)
    if params:
        env_kwargs["params"] = params
    cfg = SweepConfig(
        env_id=args.env,
        algo=args.algo,
        timesteps=args.timesteps,
        n_evaluations=args.n_evaluations,
        eval_episodes=args.eval_episodes,
        seed_base=args.seed,
        out=Path(args.out),
        env_kwargs=env_kwargs or None,
        overrides=_yaml_overrides(args.set) or None,
    )
    check_config(cfg)  # in this process: a bad env or hyperparameter is one line, not a failed trial
    try:
        check_storage(args.storage)
    except DeltaInputError as exc:
        raise DeltaInputError(f"--{exc}") from None  # "--storage <url, password redacted>: ..."

    def report_trial(study, trial) -> None:  # one line per finished trial of this worker
        value = "" if trial.value is None else f", value {trial.value:.3f}"
        seconds = trial.duration.total_seconds() if trial.duration else float("nan")
        steps = len(trial.intermediate_values)
        print(
            f"trial {trial.number}: {trial.state.name.lower()}{value}, {steps} evaluations, {seconds:.1f} s", flush=True
        )

    study = run_sweep(
        args.study, args.storage, args.n_trials, cfg, args.pruner, args.total_trials, callbacks=[report_trial]
    )
    states = [t.state for t in study.trials]
    done = sum(s == optuna.trial.TrialState.COMPLETE for s in states)
    pruned = sum(s == optuna.trial.TrialState.PRUNED for s in states)
    print(f"study {study.study_name}: {len(states)} trials ({done} complete, {pruned} pruned)")
    if done:
        best = study.best_trial
        print(f"best trial {best.number}: value {best.value:.3f}, params {best.params}")
        print(f"best policy: {best_policy_path(study)}")
    return 0


def add_sweep(sub: argparse._SubParsersAction) -> None:
    from delta_gym.training.sweep import DEFAULT_STORAGE, PRUNERS

    p = sub.add_parser("sweep", help="Optuna sweep worker (SQLite or a shared PostgreSQL URL; [sweep] extra)")
    p.add_argument("--study", default="delta_gym", help="study name (workers of one sweep share it)")
    p.add_argument("--storage", default=DEFAULT_STORAGE, help=f"Optuna storage URL (default {DEFAULT_STORAGE})")
    p.add_argument("--n-trials", type=positive_int, default=10, help="trials this worker runs")
    p.add_argument(
        "--total-trials", type=positive_int, default=None, help="stop all workers at this many finished trials"
    )
    p.add_argument("--env", type=env_id, default="DeltaHaptic-v0")
    p.add_argument("--algo", default="sac", choices=list(ALGORITHMS))
    p.add_argument("--timesteps", type=positive_int, default=20_000, help="env steps per trial")
    p.add_argument("--n-evaluations", type=positive_int, default=4, help="intermediate evaluations per trial (pruning)")
    p.add_argument("--eval-episodes", type=positive_int, default=2)
    p.add_argument("--pruner", default="median", choices=PRUNERS)
    p.add_argument("--seed", type=nonnegative_int, default=0, help="trial n trains with seed SEED + n")
    p.add_argument("--out", default="runs/sweeps", help="folder of the trials' policies (<out>/<study>/trial_<n>/)")
    p.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE", help="env arguments (YAML values)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides (YAML values)")
    add_params(p)
    p.set_defaults(func=cmd_sweep)


# --- fit-law -------------------------------------------------------------------------------------


def cmd_fit_law(args: argparse.Namespace) -> int:
    """Fit the structured residual law's parameters on Mix training episodes (Optuna TPE)."""
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.fit_law import fit_history_png, fitted_law_table
    from delta_gym.training.fit_law import fit_law

    out = check_output_file(args.out or DEFAULT_OUT_ROOT / "fit-law" / "fitted_law.json", "--out")
    with rich_progress(not args.no_progress) as progress:
        result = fit_law(trials=args.trials, episodes=args.episodes, seed=args.seed, progress=progress)
    path = result.write(out)
    png = fit_history_png(result, out.with_name("fit_history.png"))
    con = console()
    con.print(fitted_law_table(result))
    con.print(f"wrote {path} and {png} (ship it as delta_gym/data/fitted_law.json: residual_law='fitted')")
    return 0


def add_fit_law(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit-law", help="fit the structured residual law on Mix training episodes (Optuna)")
    p.add_argument("--out", metavar="FILE", default=None, help="law JSON (default out/fit-law/fitted_law.json)")
    p.add_argument("--trials", type=int_at_least(1), default=80)
    p.add_argument("--episodes", type=int_at_least(1), default=24, help="Mix training episodes per trial")
    p.add_argument("--seed", type=int, default=0, help="seed of the TPE sampler")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_fit_law)
