"""Taking a controller out of the simulator: ``export``."""

from __future__ import annotations

import argparse
from pathlib import Path

from delta_gym.errors import DeltaInputError


def _resolve(name: str):
    """A benchmark controller by name, or a policy zip or run folder."""
    from delta_gym.bench.compensation import default_controllers
    from delta_gym.control import ResidualPolicyController

    path = Path(name)
    if path.exists():
        return ResidualPolicyController.load(path)
    known = {c.name: c for c in default_controllers()}
    if name not in known:
        choices = "; ".join(sorted(known))
        raise DeltaInputError(f"CONTROLLER {name!r}: neither a policy file or folder nor a benchmark name ({choices})")
    return known[name]


def cmd_export(args: argparse.Namespace) -> int:
    """A controller as a folder that runs on numpy (and ONNX runtimes), without torch."""
    from delta_gym.control.export import export_controller

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise DeltaInputError(f"--out {out}: exists and is not a folder")
    files = export_controller(_resolve(args.controller), out, onnx=not args.no_onnx)
    print(f"wrote {', '.join(str(f) for f in files)}")
    return 0


def add_export(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="a controller as a folder that runs without torch (numpy arrays, ONNX, JSON)")
    p.add_argument(
        "controller",
        metavar="CONTROLLER",
        help="a benchmark controller name (e.g. 'analytic+fitted law (1 kHz, observer)'), a policy zip or a run folder",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write")
    p.add_argument("--no-onnx", action="store_true", help="skip network.onnx (written when onnx is installed)")
    p.set_defaults(func=cmd_export)
