"""Diagnose a controller on training seeds: the benchmark's free-space, drift and let-go sections on
seeds from 50,000, never the held-out ones, so that choices made on what it prints do not tune on the
benchmark.

    python training/diagnose.py runs/freecal_asym_seed0 [--sections slow,fast,long,flick,drift,letgo]
    python training/diagnose.py fitted          # or exact, analytic, calibrated: a baseline of the benchmark
    python training/diagnose.py delta_gym/policies/residual_sac_forcesensor.zip \\
        --gated "{contact_gate: {observe: false}, hand_gate: true, soft_boundary: true}"
    python training/diagnose.py fitted --arm firm      # free space with another operator
    python training/diagnose.py exact --sections slow --by-speed    # where the force error is felt
    python training/diagnose.py force-feedback:8 --arm firm     # force feedback at another gain
    python training/diagnose.py fitted --drive "{motor_coulomb_nm: 0.003}"    # a device with less friction

A run folder means its final policy; ``force-feedback:G`` the benchmark's force feedback at gain G,
``force-feedback-observer:G`` the same on the virtual force sensor (with the sensorless residuals' gates).
``--gated`` adds device-controller options to the controller's own (a policy's or a baseline's);
``--compensator`` replaces its static compensator; ``--arm`` runs the free-space classes with another
operator: ``firm`` or ``relaxed`` (the corners of the Mix world's operator ranges, ``ARMS``) or a YAML
mapping of ``ArmParams`` fields; ``--drive`` runs every section on another drive (a YAML mapping of
``DriveParams`` fields; the controller's models stay the nominal device's); ``--by-speed`` splits each
free-space class's force error by the handle's speed (``bench.sections.felt_force_by_speed``). 4
episodes per free-space class, 8 let-go episodes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from delta_gym.bench.config import DIAGNOSE_SEED_BASE  # training seeds, never the held-out ones

BASELINES = {
    "fitted": "analytic+fitted law",
    "exact": "exact-statics",
    "analytic": "analytic",
    "calibrated": "calibrated",
}
SECTIONS = ("slow", "fast", "long", "flick", "drift", "letgo", "wall")
#: Operators at the corners of the Mix world's ranges (``operator.hand.ARM_RANGES``): a heavy arm
#: with a firm grip (every upper end), and a light one with a relaxed grip (every lower end).
ARMS = {"firm": 1, "relaxed": 0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "what", help=f"a policy zip or run folder, force-feedback[-observer]:GAIN, or one of {tuple(BASELINES)}"
    )
    parser.add_argument("--sections", default="slow,fast,long,flick,drift,letgo", help=f"some of {SECTIONS}")
    parser.add_argument("--gated", default="", metavar="YAML", help="device-controller options to add")
    parser.add_argument("--compensator", default=None, help="the policy's static compensator instead of its own")
    parser.add_argument("--episodes", type=int, default=4, help="episodes per free-space class")
    parser.add_argument("--arm", default=None, help=f"the free-space operator: one of {tuple(ARMS)} or a YAML mapping")
    parser.add_argument("--drive", default=None, help="the device's drive: a YAML mapping of DriveParams fields")
    parser.add_argument("--by-speed", action="store_true", help="split free space's force error by handle speed")
    args = parser.parse_args(argv)

    import yaml

    from delta_gym.bench import sections as S
    from delta_gym.bench.compensation import default_controllers
    from delta_gym.bench.config import BenchConfig
    from delta_gym.control.force_feedback import ForceFeedbackController
    from delta_gym.control.residual import ResidualPolicyController
    from delta_gym.device.drive import DriveParams
    from delta_gym.errors import DeltaInputError
    from delta_gym.firmware.force_feedback import FEEDBACK_LAWS
    from delta_gym.model.config import as_config
    from delta_gym.operator.hand import ARM_RANGES, ArmParams

    unknown = set(args.sections.split(",")) - set(SECTIONS)
    if unknown:
        raise DeltaInputError(f"unknown sections {sorted(unknown)}; choose from {SECTIONS}")
    arm = None
    if args.arm is not None:
        corner = ARMS.get(args.arm)
        spec = yaml.safe_load(args.arm) if corner is None else {k: r[corner] for k, r in ARM_RANGES.items()}
        arm = as_config(spec if isinstance(spec, dict) else args.arm, ArmParams, "arm")  # else a file
    drive = None if args.drive is None else as_config(yaml.safe_load(args.drive), DriveParams, "drive")
    cfg = BenchConfig(seed_base=DIAGNOSE_SEED_BASE, letgo_episodes=8, episodes=args.episodes, wall_episodes=2)
    if args.what in BASELINES:
        ctrl = next(c for c in default_controllers() if c.name.startswith(BASELINES[args.what]))
    elif args.what.partition(":")[0] in FEEDBACK_LAWS:
        kind, _, gain = args.what.partition(":")
        try:
            ctrl = ForceFeedbackController(gain=float(gain), source=FEEDBACK_LAWS[kind])
        except ValueError as exc:
            raise DeltaInputError(f"{kind}:GAIN takes a number, got {gain!r}") from exc
    else:
        path = Path(args.what)
        ctrl = ResidualPolicyController.load(path, compensator=args.compensator)
    gated = yaml.safe_load(args.gated) if args.gated else {}
    if gated and isinstance(ctrl, ResidualPolicyController):
        ctrl = ctrl.with_env_kwargs(gated, f"{ctrl.name}, gated")
    elif gated:  # a baseline, with more device-controller options
        ctrl.env_kwargs = {**(getattr(ctrl, "env_kwargs", None) or {}), **gated}
    out: dict[str, float] = {}
    t0 = time.perf_counter()
    for name in args.sections.split(","):
        if name in ("slow", "fast", "long", "flick"):
            rolls = S.free_rollouts(ctrl, cfg, kind=name, arm=arm, drive=drive)
            if args.by_speed:
                print(f"{name}, by handle speed:")
                for b in S.felt_force_by_speed(rolls):
                    band = f"{1e3 * b['lo_mps']:5.0f}-{1e3 * b['hi_mps']:<5.0f} mm/s"
                    print(
                        f"  {band}: {100 * b['time_share']:5.1f} % of the time, RMS {b['rms_n']:.3f} N,"
                        f" {100 * b['error_share']:5.1f} % of the squared error"
                    )
            result, key = S.free_scores(rolls, name), f"free_{name}_rms_n"
        elif name == "drift":
            result, key = S.drift_section(ctrl, cfg, drive=drive), "drift_mmps"
        elif name == "letgo":
            result, key = S.letgo_section(ctrl, cfg, drive=drive), "letgo_drift_mmps"
        else:
            result, key = S.wall_section(ctrl, cfg, drive=drive), "wall_rms_n"
        out[name] = round(result["values"][key], 3)
        print(f"{name}: {out[name]} (95 % interval {result['ci95'].get(key)})", flush=True)
    print(args.what, json.dumps(out), f"{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
