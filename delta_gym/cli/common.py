"""What the commands share: the output folder, ``--out`` and ``--params``, and the ``--json`` file."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from delta_gym.cli.args import check_output_dir, check_output_file, positive_int

DEFAULT_OUT_ROOT = Path("out")


def output_dir(args: argparse.Namespace) -> Path:
    """``--out`` if given, else ``out/<subcommand>``."""
    return Path(args.out) if args.out is not None else DEFAULT_OUT_ROOT / args.command


def check_outputs(args: argparse.Namespace, out_dir: bool = True) -> Path | None:
    """Check (and create) the output folder and the ``--json`` file's folder before the work starts."""
    if getattr(args, "json", None) is not None:
        check_output_file(args.json, "--json")
    return check_output_dir(output_dir(args)) if out_dir else None


def add_out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: out/<subcommand>)")


def add_params(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help="device geometry and masses: a JSON/YAML file of DeltaParams fields (e.g. from delta-gym urdf)",
    )


def params_of(args: argparse.Namespace):
    """The DeltaParams of ``--params`` (the paper's device without it)."""
    from delta_gym.model.config import as_config
    from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

    path = getattr(args, "params", None)
    return DEFAULT_PARAMS if path is None else as_config(path, DeltaParams, "params")


def write_json(data: dict, json_path: str | None, console) -> None:
    """Write ``data`` to ``json_path`` ('-': stdout), if given."""
    if json_path is None:
        return
    text = json.dumps(data, indent=2)
    if json_path == "-":
        sys.stdout.write(text + "\n")
        return
    path = Path(json_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text + "\n")
    console.print(f"wrote {path}")


def add_trust(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trust", action="store_true", help="the policy files given are trusted: no warning that loading can run code"
    )


def trusted_policy_folders() -> list[Path]:
    """Where policies need no warning: the package's own ``policies/``, and the current directory's
    ``runs/`` and ``logs/`` (the run folders of ``delta-gym train`` and ``rl_zoo3.train``)."""
    from importlib import resources

    package = Path(str(resources.files("delta_gym") / "policies"))
    return [package.resolve(), (Path.cwd() / "runs").resolve(), (Path.cwd() / "logs").resolve()]


def warn_untrusted_policy(args: argparse.Namespace, policy: str | None = None) -> bool:
    """One line on stderr when ``policy`` (default ``--policy``) is a file outside the trusted folders
    and ``--trust`` was not given: a stable-baselines3 zip and a VecNormalize pickle can run code when
    loaded. Returns whether it warned."""
    label = "--policy" if policy is None else "the policy"
    policy = getattr(args, "policy", None) if policy is None else policy
    if policy is None or getattr(args, "trust", False):
        return False
    path = Path(policy).resolve()
    if path.is_dir() and (path / "controller.json").is_file():  # an exported controller: arrays and JSON
        return False
    if any(path.is_relative_to(folder) for folder in trusted_policy_folders()):
        return False
    sys.stderr.write(
        f"delta-gym {args.command}: warning: {label} {policy} is outside the shipped policies and your runs/ "
        "and logs/; loading a policy (SB3 zip, VecNormalize pickle) can run code: use only files you trust "
        "(--trust silences this)\n"
    )
    return True


def add_jobs(p: argparse.ArgumentParser) -> None:
    from delta_gym.bench.parallel import default_jobs

    p.add_argument(
        "--jobs",
        type=positive_int,
        default=default_jobs(),
        help="worker processes (default: every core, here %(default)s); the results are the same for any count",
    )
