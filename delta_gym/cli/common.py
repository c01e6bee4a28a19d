"""What the commands share: the output folder, ``--out`` and ``--params``, and the ``--json`` file."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from delta_gym.cli.args import check_output_dir, check_output_file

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
