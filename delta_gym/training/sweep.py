"""``delta-gym sweep``: Optuna studies of hyperparameters and seeds, one machine or many.

Every worker process runs the same command against one storage: SQLite by default (one machine;
any number of processes), or a PostgreSQL URL shared by workers on any number of machines
(``postgresql+psycopg://user:password@host:5432/db``). Trials draw from the study's sampler,
evaluate the policy every ``eval_freq`` steps on fixed held-out episodes, report that mean return
to Optuna as an intermediate value, and stop early when the pruner says so. A complete trial saves
its policy (``delta_gym.control.policy_file``) to ``<out>/<study>/trial_<number>/policy.zip`` and
records the path (and the host) as trial user attributes: ``best_policy_path(study)`` names the
best trial's.
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from delta_gym.errors import DeltaInputError, check_int, redact_url
from delta_gym.training.hyperparams_file import EVAL_SEED_BASE, load_hyperparams

#: Default storage: a SQLite file in the working directory (one machine).
DEFAULT_STORAGE = "sqlite:///delta_gym_sweep.db"
PRUNERS = ("median", "halving", "none")


@dataclass
class SweepConfig:
    """What every trial shares."""

    env_id: str = "DeltaHaptic-v0"
    algo: str = "sac"
    timesteps: int = 20_000
    n_evaluations: int = 4
    eval_episodes: int = 2
    seed_base: int = 0
    out: Path = Path("runs/sweeps")
    env_kwargs: dict[str, Any] | None = None
    overrides: dict[str, Any] | None = None


def sample_hyperparams(trial: Any, algo: str) -> dict[str, Any]:
    """The searched space (around the shipped values); the seed is the trial's own."""
    hp: dict[str, Any] = {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 1e-3, log=True),
        "gamma": trial.suggest_categorical("gamma", [0.8, 0.9, 0.95, 0.98]),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 256]),
        "tau": trial.suggest_categorical("tau", [0.005, 0.01, 0.02]),
    }
    width = trial.suggest_categorical("net_width", [64, 128, 256])
    if algo == "sac":
        log_std = trial.suggest_float("log_std_init", -3.0, -1.0)
        hp["policy_kwargs"] = {"net_arch": [width, width], "log_std_init": log_std}
        hp["ent_coef"] = f"auto_{trial.suggest_float('ent_coef_init', 1e-3, 1e-1, log=True):.5g}"
    else:
        hp["policy_kwargs"] = {"net_arch": [width, width]}
        hp["noise_std"] = trial.suggest_float("noise_std", 0.01, 0.2, log=True)
    return hp


#: Seconds a worker waits for a PostgreSQL/MySQL server to answer before it gives up.
CONNECT_TIMEOUT_S = 5


def _one_line(exc: BaseException) -> str:
    return redact_url(" ".join(str(exc).split()) or type(exc).__name__)


def _engine_kwargs(url: str) -> dict[str, Any]:
    """Connection arguments: SQLite waits for its lock; a server gets a connect timeout."""
    if url.startswith("sqlite"):
        return {"connect_args": {"timeout": 60}}
    if url.startswith(("postgresql", "mysql")):
        return {"connect_args": {"connect_timeout": CONNECT_TIMEOUT_S}}
    return {}


def check_storage(url: str) -> None:
    """Parse ``url`` and open (and close) one connection to it, within ``CONNECT_TIMEOUT_S``: a
    malformed URL, a missing driver or a server that cannot be reached raise DeltaInputError, with
    the password redacted."""
    if not isinstance(url, str) or not url.strip():
        raise DeltaInputError(f"storage must be a database URL or a .log journal file, got {url!r}")
    if url.endswith(".log") and "://" not in url:
        return
    from sqlalchemy import create_engine
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError, SQLAlchemyError

    shown = redact_url(url)
    try:
        make_url(url).get_dialect()
    except NoSuchModuleError:
        raise DeltaInputError(f"storage {shown}: unknown database or driver (e.g. sqlite:///file.db)") from None
    except (ArgumentError, ValueError):
        raise DeltaInputError(f"storage {shown}: not a database URL (e.g. sqlite:///file.db)") from None
    except ImportError as exc:
        raise DeltaInputError(f"storage {shown}: its database driver is not installed ({exc.name})") from None
    if url.startswith("sqlite:///"):
        path = Path(url.removeprefix("sqlite:///"))
        if str(path) not in ("", ":memory:"):
            if path.is_dir():
                raise DeltaInputError(f"storage {shown}: {path} is a directory, not a database file")
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise DeltaInputError(f"storage {shown}: cannot create {path.parent} ({exc.strerror})") from None
    try:
        engine = create_engine(url, **_engine_kwargs(url))
        try:
            with engine.connect():
                pass
        finally:
            engine.dispose()
    except (SQLAlchemyError, ImportError, TypeError, ValueError, OSError) as exc:
        cause = getattr(exc, "orig", None) or exc
        raise DeltaInputError(f"storage {shown}: cannot connect ({_one_line(cause)})") from None


def make_storage(url: str):
    """An Optuna storage for ``url``: a SQLite file (its folder is created; workers wait for its
    lock instead of failing), a PostgreSQL/MySQL URL (with heartbeats, so that a dead worker's
    trial is failed, and a connect timeout), or a ``.log`` journal file. ``check_storage`` runs
    first. Workers started at once on a fresh database race to create Optuna's tables
    (PostgreSQL: a duplicate ``pg_type`` key; SQLite: a duplicate ``alembic_version``): the losers
    retry."""
    import optuna
    from sqlalchemy.exc import SQLAlchemyError

    check_storage(url)
    if url.endswith(".log") and "://" not in url:
        return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(url))
    kwargs: dict[str, Any] = {"engine_kwargs": _engine_kwargs(url)}
    if url.startswith(("postgresql", "mysql")):
        kwargs.update(heartbeat_interval=60, grace_period=180)
    for attempt in range(10):
        try:
            return optuna.storages.RDBStorage(url, **kwargs)
        except SQLAlchemyError as exc:
            if attempt == 9:
                raise DeltaInputError(f"storage {redact_url(url)}: {_one_line(exc)}") from None
            time.sleep(0.2 + 0.3 * attempt)
    raise AssertionError("unreachable")


def check_config(cfg: SweepConfig) -> None:
    """The trials' settings, checked in this process before a study is joined: the counts, the
    env id and its arguments (one env is made and closed), the hyperparameters."""
    from delta_gym.envs.registration import ENV_IDS
    from delta_gym.training.hyperparams_file import check_hyperparams
    from delta_gym.training.train import check_env

    for name in ("timesteps", "n_evaluations", "eval_episodes"):
        check_int(getattr(cfg, name), name, 1)
    check_int(cfg.seed_base, "seed_base", 0)
    env_id = cfg.env_id.removeprefix("delta_gym:")
    if env_id not in ENV_IDS:
        raise DeltaInputError(f"unknown env {cfg.env_id!r}; choose one of {', '.join(ENV_IDS)}")
    hp = load_hyperparams(cfg.algo, env_id)
    hp.update(cfg.overrides or {})
    check_hyperparams(hp)
    env_kwargs = {**(hp.get("env_kwargs") or {}), **(cfg.env_kwargs or {})}
    check_env(env_id, env_kwargs)


def make_pruner(name: str, n_evaluations: int):
    """``median`` (after 2 complete trials, from the second evaluation), ``halving`` or ``none``."""
    import optuna

    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=2, n_warmup_steps=max(0, n_evaluations // 3))
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=1, reduction_factor=3)
    if name == "none":
        return optuna.pruners.NopPruner()
    raise DeltaInputError(f"pruner must be one of {PRUNERS}, got {name!r}")


def objective(trial: Any, cfg: SweepConfig) -> float:
    """Train one trial, reporting intermediate evaluations; returns the last mean return."""
    import optuna
    from stable_baselines3.common.callbacks import EvalCallback

    from delta_gym.control.policy_file import save_policy
    from delta_gym.training.train import build

    hp = load_hyperparams(cfg.algo, cfg.env_id)
    hp.update(cfg.overrides or {})
    if cfg.env_kwargs:
        hp["env_kwargs"] = {**(hp.get("env_kwargs") or {}), **cfg.env_kwargs}
    hp.update(sample_hyperparams(trial, cfg.algo))
    hp["callback"] = [c for c in _as_list(hp.get("callback")) if "HapticMetrics" not in str(c)]
    seed = cfg.seed_base + trial.number
    trial.set_user_attr("seed", seed)
    trial.set_user_attr("host", socket.gethostname())
    trial.set_user_attr("pid", os.getpid())
    setup = build(cfg.env_id, cfg.algo, hp, seed=seed, n_envs=1, timesteps=cfg.timesteps, subproc=False)
    eval_seed = EVAL_SEED_BASE + cfg.seed_base
    eval_env = setup.make_eval_env(cfg.env_id, eval_seed)
    eval_freq = max(1, cfg.timesteps // max(1, cfg.n_evaluations))

    class TrialEval(EvalCallback):
        """Report every evaluation (same held-out seeds each time) and stop when pruned."""

        pruned = False
        step = 0

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                eval_env.seed(eval_seed)
                super()._on_step()
                self.step += 1
                trial.report(float(self.last_mean_reward), self.step)
                if trial.should_prune():
                    self.pruned = True
                    return False
            return True

    cb = TrialEval(eval_env, n_eval_episodes=cfg.eval_episodes, eval_freq=eval_freq, deterministic=True, verbose=0)
    try:
        setup.model.learn(total_timesteps=setup.timesteps, callback=[*setup.callbacks, cb])
        if cb.pruned:
            raise optuna.TrialPruned(f"pruned at evaluation {cb.step}")
        value = float(cb.last_mean_reward)
        if not math.isfinite(value):
            raise optuna.TrialPruned("no finite evaluation")
        path = Path(cfg.out) / trial.study.study_name / f"trial_{trial.number}" / "policy.zip"
        meta = {
            "env_id": cfg.env_id,
            "algo": cfg.algo,
            "timesteps": setup.timesteps,
            "seed": seed,
            "n_envs": 1,
            "compensator": setup.env_kwargs.get("compensator", "analytic"),
            "env_kwargs": setup.env_kwargs,
            "normalize_obs": setup.normalize,
            "hyperparams": setup.hyperparams,
            "study": trial.study.study_name,
            "trial": trial.number,
            "value": value,
        }
        save_policy(setup.model, path, meta, setup.venv if setup.normalize else None)
        trial.set_user_attr("policy_path", str(path.resolve()))
        return value
    finally:
        setup.venv.close()
        eval_env.close()


def _as_list(value: Any) -> list:
    return [] if value is None else (value if isinstance(value, list) else [value])


def run_sweep(
    study_name: str,
    storage: str = DEFAULT_STORAGE,
    n_trials: int = 10,
    cfg: SweepConfig | None = None,
    pruner: Any = "median",
    total_trials: int | None = None,
    sampler_seed: int | None = None,
    callbacks: list | None = None,
) -> Any:
    """Run ``n_trials`` trials of this worker in the study (created if missing, else joined);
    ``total_trials`` stops every worker once the study holds that many finished trials. ``pruner``:
    a name of ``PRUNERS`` or an Optuna pruner; ``callbacks``: Optuna's ``(study, trial)`` callbacks,
    called after each trial of this worker."""
    import optuna

    cfg = cfg or SweepConfig()
    check_int(n_trials, "n_trials", 1)
    if total_trials is not None:
        check_int(total_trials, "total_trials", 1)
    check_config(cfg)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=study_name,
        storage=make_storage(storage),
        direction="maximize",
        load_if_exists=True,
        sampler=optuna.samplers.TPESampler(n_startup_trials=4, seed=sampler_seed),
        pruner=make_pruner(pruner, cfg.n_evaluations) if isinstance(pruner, str) else pruner,
    )
    callbacks = list(callbacks or [])
    if total_trials is not None:
        states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
        callbacks.append(optuna.study.MaxTrialsCallback(total_trials, states=states))
    study.optimize(lambda t: objective(t, cfg), n_trials=n_trials, callbacks=callbacks, catch=())
    return study


def best_policy_path(study: Any) -> Path:
    """The saved policy of the study's best complete trial."""
    try:
        best = study.best_trial
    except ValueError as exc:
        raise DeltaInputError(f"study {study.study_name!r} has no complete trial yet") from exc
    return Path(best.user_attrs["policy_path"])
