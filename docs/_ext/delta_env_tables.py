"""Sphinx directive ``delta-env``: an env id's spaces, reward constants and arguments, read at build time.

Each table is read from an instance made by ``gymnasium.make`` (the observation layout's one home is
``ObservationLayout`` in ``delta_gym.envs.observation``), so the pages cannot drift from the code::

    ```{delta-env} DeltaHaptic-v0
    :part: observation
    ```

Parts: ``observation`` (the id's default fields), ``optional`` (the fields the env's switches add),
``action``, ``episode`` (rates, limits, reward constants) and ``arguments`` (the id's keyword
arguments with their defaults in this id).
"""

from __future__ import annotations

import dataclasses
import inspect
from functools import cache

import numpy as np
from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective

#: The switches that add observation fields, in the order the layout appends them: the layout's
#: arguments that turn each on (the friction model needs the virtual force sensor), and the env's.
OPTIONAL_FIELDS = (
    ({"force_sensor": True}, "force_sensor=True"),
    ({"observer": True}, "observer=True"),
    ({"contact_gate": True}, "contact_gate=True"),
    ({"observer": True, "friction": True}, "observe_friction=True"),
)


#: Columns of a field row: the stored value is the SI value times the scale, clipped to +-bound.
FIELD_HEADER = ["field", "index", "shape", "bound (stored)", "unit", "stored", "meaning"]


def _fmt(value: object) -> str:
    if dataclasses.is_dataclass(value) and not isinstance(value, type) and value == type(value)():
        return f"{type(value).__name__}()"
    if isinstance(value, float | np.floating):
        return f"{float(value):g}"
    return repr(value) if isinstance(value, str) else str(value)


def _arg_docs(cls) -> dict[str, str]:
    """The ``Args:`` entries of a class docstring by argument name (``a, b: text`` documents both)."""
    docs: dict[str, str] = {}
    names: list[str] = []
    in_args = False
    for line in inspect.getdoc(cls).splitlines():
        if line.strip() == "Args:":
            in_args = True
            continue
        if not in_args:
            continue
        if line.startswith("    ") and not line.startswith("     ") and ":" in line:
            head, text = line.strip().split(":", 1)
            names = [n.strip() for n in head.split(",")]
            for name in names:
                docs[name] = text.strip()
        elif line.startswith("        "):
            for name in names:
                docs[name] += " " + line.strip()
        elif line.strip():
            break
    return docs


def _field_rows(layout, first_index: int = 0) -> list[list[str]]:
    rows = []
    for field in layout.fields:
        sl = layout.slices[field.name]
        lo, hi = first_index + sl.start, first_index + sl.stop - 1
        stored = f"x {_fmt(field.scale)}" if field.scale != 1.0 else "as is"
        rows.append(
            [
                f"`{field.name}`",
                f"{lo}-{hi}",
                "(3,)",
                f"+-{_fmt(field.bound)}",
                field.unit or "-",
                stored,
                field.doc,
            ]
        )
    return rows


@cache
def env_facts(env_id: str) -> dict:
    """What the pages table about one id, from one instance made by ``gymnasium.make`` (then closed)."""
    import gymnasium as gym

    import delta_gym  # noqa: F401  (registers the ids)
    from delta_gym.envs.haptic_env import DeltaHapticEnv
    from delta_gym.envs.observation import ObservationLayout
    from delta_gym.envs.registration import ENV_IDS

    env = gym.make(env_id)
    try:
        base = env.unwrapped
        obs_space, act_space = env.observation_space, env.action_space
        torque_limit = float(base.layout.bound[base.layout.slices["compensator_torque_nm"]][0]) / 2.0
        signature = inspect.signature(DeltaHapticEnv.__init__)
        defaults = {n: p.default for n, p in signature.parameters.items() if n != "self"}
        defaults.update(ENV_IDS[env_id])
        arg_docs = _arg_docs(DeltaHapticEnv)
        facts = {
            "arg_docs": arg_docs,
            "obs_shape": tuple(obs_space.shape),
            "obs_dtype": str(obs_space.dtype),
            "obs_rows": _field_rows(base.layout),
            "act_shape": tuple(act_space.shape),
            "act_dtype": str(act_space.dtype),
            "act_low": float(np.min(act_space.low)),
            "act_high": float(np.max(act_space.high)),
            "residual_limit_nm": float(base.residual_limit_nm),
            "physics_hz": float(base.physics_hz),
            "control_hz": float(base.control_hz),
            "max_episode_steps": int(base.max_episode_steps),
            "episode_s": float(base.episode_s),
            "spec_max_episode_steps": env.spec.max_episode_steps,
            "render_fps": base.metadata["render_fps"],
            "render_modes": list(DeltaHapticEnv.metadata["render_modes"]),
            "reward": dataclasses.asdict(base.reward),
            "registered": dict(ENV_IDS[env_id]),
            "defaults": defaults,
        }
    finally:
        env.close()
    # The optional fields as the switches append them, after the id's own fields.
    optional_rows = []
    n_default = facts["obs_shape"][0]
    listed = {r[0].strip("`") for r in facts["obs_rows"]}
    for flags, label in OPTIONAL_FIELDS:
        layout = ObservationLayout(torque_limit, **flags)
        extra = [f for f in layout.fields if f.name not in listed]
        listed |= {f.name for f in extra}
        for field in extra:
            k = layout.names.index(field.name)
            optional_rows.append([label] + _field_rows(_OneField(field, k))[0])
    facts["optional_rows"] = optional_rows
    facts["n_default"] = n_default
    return facts


class _OneField:
    """A one-field stand-in of a layout, for the index range a field takes when its switch is the only one on."""

    def __init__(self, field, k: int) -> None:
        self.fields = (field,)
        self.slices = {field.name: slice(3 * k, 3 * k + 3)}


def _inline(text: str) -> list[nodes.Node]:
    """Text with `code` spans as literals."""
    parts = text.replace("``", "`").split("`")
    return [nodes.literal(p, p) if i % 2 else nodes.Text(p) for i, p in enumerate(parts) if p]


def _table(header: list[str], rows: list[list[str]], title: str | None = None) -> nodes.table:
    table = nodes.table(classes=["delta-env-table"])
    if title:
        table += nodes.title(title, title)
    group = nodes.tgroup(cols=len(header))
    table += group
    for _ in header:
        group += nodes.colspec(colwidth=1)
    thead, tbody = nodes.thead(), nodes.tbody()
    for target, cells in ((thead, [header]), (tbody, rows)):
        for cells_row in cells:
            row = nodes.row()
            for cell in cells_row:
                entry = nodes.entry()
                entry += nodes.paragraph("", "", *_inline(str(cell)))
                row += entry
            target += row
    group += thead
    group += tbody
    return table


def _para(text: str) -> nodes.paragraph:
    return nodes.paragraph("", "", *_inline(text))


def render_part(env_id: str, part: str) -> list[nodes.Node]:
    f = env_facts(env_id)
    if part == "observation":
        shape = f["obs_shape"]
        return [
            _para(
                f"`Box(-bound, bound, shape={shape}, dtype={f['obs_dtype']})`: {shape[0] // 3} fields of 3 values,"
                " in this order (`env.unwrapped.layout.decode(obs)` returns them by name, in SI units)."
            ),
            _table(FIELD_HEADER, f["obs_rows"]),
        ]
    if part == "optional":
        n = f["n_default"]
        return [
            _para(
                f"Each switch appends 3 values after the {n} above (force sensor, then virtual force sensor,"
                " then contact gate, then friction model, when several are on); the index range given is the"
                " field's with its switch alone on (the friction model's with the virtual force sensor, which it"
                " needs)."
            ),
            _table(["switch", *FIELD_HEADER], f["optional_rows"]),
        ]
    if part == "action":
        return [
            _table(
                ["space", "shape", "meaning", "unit"],
                [
                    [
                        f"`Box({_fmt(f['act_low'])}, {_fmt(f['act_high'])}, shape={f['act_shape']},"
                        f" dtype={f['act_dtype']})`",
                        str(f["act_shape"]),
                        "residual joint torque at disks 1, 2, 3, added to the static compensator's; clipped to"
                        f" [-1, 1] and scaled by `residual_limit_nm` = {_fmt(f['residual_limit_nm'])} N m,"
                        " held over the control step",
                        "N m / residual_limit_nm",
                    ]
                ],
            )
        ]
    if part == "episode":
        r = f["reward"]
        rows = [
            ["physics (servo) rate", f"{_fmt(f['physics_hz'])} Hz"],
            ["control rate (one `step`)", f"{_fmt(f['control_hz'])} Hz"],
            ["episode", f"{_fmt(f['episode_s'])} s"],
            ["truncation (`env.unwrapped.max_episode_steps`)", f"{f['max_episode_steps']} steps"],
            ["`gym.spec(id).max_episode_steps`", str(f["spec_max_episode_steps"])],
            ["`force_scale_n`", f"{_fmt(r['force_scale_n'])} N"],
            ["`max_step_cost` (cap of a step's force cost)", _fmt(r["max_step_cost"])],
            ["`action_penalty` (times the squared action)", _fmt(r["action_penalty"])],
            ["`failure_penalty` (once, on termination)", _fmt(r["failure_penalty"])],
            ["`release_speed_scale_mps` (after a let-go)", f"{_fmt(r['release_speed_scale_mps'])} m/s"],
            ["render modes / fps", f"{', '.join(f['render_modes'])} / {f['render_fps']}"],
        ]
        return [_table(["quantity", "value"], rows)]
    if part == "arguments":
        registered = f["registered"]
        rows = [
            [
                f"`{name}`",
                f"`{_fmt(value)}`" + (" (set by the id)" if name in registered else ""),
                f["arg_docs"].get(name, ""),
            ]
            for name, value in f["defaults"].items()
        ]
        return [
            _para(
                f'`gym.make("delta_gym:{env_id}", **kwargs)` takes every keyword of `DeltaHapticEnv`;'
                " their values in this id, and their meaning from its docstring:"
            ),
            _table(["argument", "value in this id", "meaning"], rows),
        ]
    raise ValueError(f"unknown part {part!r}")


class DeltaEnvDirective(SphinxDirective):
    required_arguments = 1
    option_spec = {
        "part": lambda arg: directives.choice(arg, ("observation", "optional", "action", "episode", "arguments"))
    }

    def run(self) -> list[nodes.Node]:
        env_id = self.arguments[0]
        self.env.note_dependency(__file__)
        return render_part(env_id, self.options.get("part", "observation"))


def setup(app):
    app.add_directive("delta-env", DeltaEnvDirective)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
