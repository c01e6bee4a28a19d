"""Property-based tests (hypothesis) of issue 12's rule: every input gives either a correct result
or a ``delta_gym.errors`` error.

Random shapes, dtypes, NaN and infinities, ranges and geometries go into the public API
(kinematics, statics, params, world, hand), the env constructor and the CLI's argument parsers.
Each case either returns finite results consistent with the model or raises DeltaInputError; any
other exception fails. Example counts: see ``conftest.py`` (``DELTA_GYM_HYPOTHESIS_EXAMPLES``).
"""

import contextlib
import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from delta_gym.cli import build_parser
from delta_gym.errors import DeltaInputError
from delta_gym.model.kinematics import (
    elbow_points,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    singularity_measures,
)
from delta_gym.model.params import DEFAULT_PARAMS, MAX_HOME_CONDITION, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses
from delta_gym.model.trajectory import MinimumJerkPath
from delta_gym.operator.hand import ArmParams, OperatorHand
from delta_gym.operator.world import VirtualWall

# --- strategies ------------------------------------------------------------------------------------

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
#: Scalars of every kind a user may pass for a number.
scalars = st.one_of(
    any_float,
    st.floats(min_value=-1.0, max_value=1.0),
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.text(max_size=4),
    st.none(),
    st.complex_numbers(max_magnitude=10.0),
)


def arrays(last: int | None = 3, angles: bool = True):
    """Arrays of many dtypes and shapes, the last axis often 3; elements small, huge, NaN or inf."""
    finite = st.floats(-4.0, 4.0) if angles else st.floats(-0.6, 0.6)
    elements = st.one_of(finite, finite, finite, any_float)

    def shapes(draw_last):
        return hnp.array_shapes(min_dims=0, max_dims=3, max_side=4).map(
            lambda s: s if draw_last is None or not s else s[:-1] + (draw_last,)
        )

    floats = hnp.arrays(np.float64, shapes(last), elements=elements)
    others = hnp.arrays(
        st.sampled_from([np.float32, np.int64, np.int8, np.bool_, np.complex128, np.uint16]), shapes(last)
    )
    ragged = st.lists(st.lists(st.floats(-1, 1), min_size=1, max_size=4), min_size=1, max_size=3)
    return st.one_of(floats, floats, others, ragged, st.text(max_size=5), scalars)


def delta_or(call):
    """The call's result, or None if it raised a delta_gym error (anything else propagates)."""
    try:
        return call()
    except DeltaInputError:
        return None


# --- kinematics and statics ---------------------------------------------------------------------


@given(arrays())
def test_forward_kinematics_is_exact_or_a_delta_error(alpha):
    pos = delta_or(lambda: forward_kinematics(alpha))
    if pos is None:
        return
    a = np.asarray(alpha, dtype=float)
    assert pos.shape == a.shape and np.isfinite(pos).all()
    dist = np.linalg.norm(pos[..., None, :] - elbow_points(a), axis=-1)
    assert np.abs(dist - DEFAULT_PARAMS.bar_length_m).max(initial=0.0) < 1e-9


@given(arrays(angles=False))
def test_inverse_kinematics_puts_every_bar_at_length_l_or_raises(position):
    alpha = delta_or(lambda: inverse_kinematics(position))
    if alpha is None:
        return
    p = np.asarray(position, dtype=float)
    assert alpha.shape == p.shape and np.isfinite(alpha).all()
    dist = np.linalg.norm(p[..., None, :] - elbow_points(alpha), axis=-1)
    assert np.abs(dist - DEFAULT_PARAMS.bar_length_m).max(initial=0.0) < 1e-9


@given(arrays())
def test_jacobian_and_measures_are_finite_or_raise(alpha):
    jac = delta_or(lambda: jacobian(alpha))
    if jac is not None:
        assert jac.shape == np.shape(alpha) + (3,) and np.isfinite(jac).all()
    m = delta_or(lambda: singularity_measures(alpha))
    if m is not None:
        assert np.isfinite(m["det_v"]).all() and not np.isnan(m["condition"]).any()


@given(arrays(), st.one_of(st.none(), arrays(angles=False)))
def test_torque_is_eq19_or_a_delta_error(alpha, force):
    comp = GravityCompensator()
    tau = delta_or(lambda: comp.torque(alpha, force))
    if tau is None:
        return
    assert np.isfinite(tau).all() and tau.shape[-1] == 3
    if force is not None:  # linear in the force: T(F) - T(0) = J^T F
        a = np.broadcast_to(np.asarray(alpha, dtype=float), tau.shape)
        f = np.broadcast_to(np.asarray(force, dtype=float), tau.shape)
        jt_f = np.einsum("...ji,...j->...i", jacobian(a), f)
        scale = 1.0 + np.abs(f).max(initial=0.0) * np.abs(jacobian(a)).max(initial=0.0)
        assert np.allclose(tau - comp.torque(a), jt_f, atol=1e-8 * scale)


@given(scalars, scalars, scalars)
def test_lumped_masses_are_finite_nonnegative_or_raise(a, b, c):
    masses = delta_or(lambda: LumpedMasses(a, b, c))
    if masses is not None:
        assert np.isfinite(masses.as_array()).all() and (masses.as_array() >= 0).all()
        if masses.as_array().max() < 1e300:  # beyond, float64 itself overflows
            assert np.isfinite(GravityCompensator(masses=masses).torque(np.zeros(3))).all()


# --- geometry -------------------------------------------------------------------------------------

lengths = st.one_of(st.floats(0.0, 0.5), st.floats(0.0, 0.5), scalars)


@given(
    st.fixed_dictionaries(
        {},
        optional={
            "disk_radius_m": lengths,
            "base_radius_m": lengths,
            "bar_length_m": lengths,
            "platform_radius_m": lengths,
            "parallelogram_width_m": lengths,
            "disk_mass_kg": lengths,
            "platform_mass_kg": lengths,
            "gravity_mps2": st.one_of(st.floats(0, 20), scalars),
            "disk_centroid_m": st.one_of(st.none(), lengths),
            "alpha_min_rad": st.one_of(st.floats(-4, 0.1), scalars),
            "alpha_max_rad": st.one_of(st.floats(-0.1, 4), scalars),
        },
    )
)
def test_params_are_a_usable_device_or_a_delta_error(changes):
    p = delta_or(lambda: DeltaParams(**changes))
    if p is None:
        return
    home = forward_kinematics(np.zeros(3), p)
    assert home[0] == pytest.approx(p.home_x_m, rel=1e-9, abs=1e-12)
    cond = float(singularity_measures(np.zeros(3), p)["condition"])
    assert cond == pytest.approx(p.home_condition, rel=1e-6) and cond <= MAX_HOME_CONDITION * (1 + 1e-9)
    assert -math.pi < p.alpha_min_rad < 0 < p.alpha_max_rad < math.pi
    assert np.isfinite(GravityCompensator(p).torque(np.zeros(3))).all()


# --- the operator: world and hand ---------------------------------------------------------------


@given(arrays(last=3, angles=False), arrays(last=3), scalars, scalars, arrays(angles=False), arrays())
def test_wall_forces_push_out_or_raise(point, normal, k, b, pos, vel):
    wall = delta_or(lambda: VirtualWall(point, normal, k, b))
    if wall is None:
        return
    assert abs(np.linalg.norm(wall.normal) - 1.0) < 1e-12
    f = delta_or(lambda: wall.force(pos, vel))
    if f is not None:
        assert np.isfinite(f).all()
        assert (f @ wall.normal >= -1e-12).all()  # never pulls into the wall


ARM_FIELDS = ("mass_kg", "stiffness_npm", "grip_damping_nspm")


@given(
    st.fixed_dictionaries(
        {},
        optional={k: st.one_of(st.floats(0.0, 1e4), scalars) for k in ARM_FIELDS},
    ),
    arrays(angles=False),
    arrays(),
    st.one_of(st.floats(-1e-3, 1e-2), scalars),
)
def test_hand_steps_finitely_or_raises(arm, handle_pos, handle_vel, dt_s):
    params = delta_or(lambda: ArmParams(**arm))
    if params is None:
        return
    hand = OperatorHand(params)
    hand.reset(MinimumJerkPath.hold(np.array([0.2, 0.0, 0.0]), 1.0))
    f = delta_or(lambda: hand.step(dt_s, handle_pos, handle_vel))
    if f is not None:
        assert f.shape == (3,) and np.isfinite(f).all()


# --- the env constructor ------------------------------------------------------------------------


def mostly(valid, invalid):
    """Valid values four times as often as invalid ones, so that some envs get built."""
    return st.one_of(valid, valid, valid, valid, invalid)


env_values = {
    "task": mostly(st.sampled_from(["free", "hold", "wall"]), st.sampled_from(["bogus", 3, None])),
    "compensator": mostly(st.sampled_from(["analytic", "none", "exact", "calibrated"]), st.sampled_from(["x", 1.0])),
    "physics_hz": mostly(st.sampled_from([1000.0, 500]), st.sampled_from([0.0, -1.0, math.nan, "1000", 333.0])),
    "control_hz": mostly(st.sampled_from([100.0, 50]), st.sampled_from([0, math.inf, 300.0])),
    "episode_s": mostly(st.floats(0.02, 0.2), scalars),
    "residual_limit_nm": mostly(st.floats(0.0, 2.0), scalars),
    "force_scale_n": mostly(st.floats(0.01, 10.0), scalars),
    "action_penalty": mostly(st.floats(0.0, 1.0), scalars),
    "failure_penalty": mostly(st.floats(0.0, 1e3), scalars),
    "max_step_cost": mostly(st.floats(0.01, 20.0), scalars),
    "velocity_cutoff_hz": mostly(st.floats(1.0, 200.0), scalars),
    "accel_cutoff_hz": mostly(st.floats(1.0, 200.0), scalars),
    "randomize": mostly(
        st.booleans() | st.just({"motor_coulomb_nm": (0.7, 1.0)}),
        st.sampled_from(["yes", 0, {"friction": (0.5, 1.0)}, {"motor_coulomb_nm": (1.0, 0.7)}]),
    ),
    "force_sensor": mostly(st.booleans(), st.sampled_from([None, 1])),
    "render_size": mostly(st.tuples(st.integers(1, 64), st.integers(1, 64)), st.sampled_from([(0, 10), "big"])),
}


@settings(max_examples=max(3, settings().max_examples // 3))
@given(st.fixed_dictionaries({}, optional=env_values))
def test_env_constructor_builds_a_working_env_or_raises(kwargs):
    from delta_gym.envs.haptic_env import DeltaHapticEnv

    kwargs.setdefault("episode_s", 0.05)
    env = delta_or(lambda: DeltaHapticEnv(**kwargs))
    if env is None:
        return
    try:
        obs, _ = env.reset(seed=0)
        assert np.isfinite(obs).all()
        obs, reward, *_ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and math.isfinite(reward)
    finally:
        env.close()


# --- the CLI's argument parsers -----------------------------------------------------------------

flag_values = st.one_of(
    st.sampled_from(["0", "-5", "1", "4", "64", "nan", "inf", "1e3", "0.26", "x", "", "DeltaHaptic-v0", "nope.zip"]),
    st.integers(-10, 10**6).map(str),
    st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=6),
)
commands = {
    "bench": ["--episodes", "--policy", "--calibration", "--out"],
    "workspace": ["--resolution", "--grid-resolution"],
    "bench-env": ["--steps"],
    "record": ["--env", "--steps", "--every", "--seed"],
    "calibrate": ["--poses", "--seed"],
    "urdf": ["--bar-length-m", "--disk-radius-m", "--platform-radius-m"],
    "soak": ["--steps", "--env", "--seed", "--samples"],
}


@given(
    st.sampled_from(sorted(commands)).flatmap(
        lambda cmd: st.lists(st.tuples(st.sampled_from(commands[cmd]), flag_values), max_size=3).map(
            lambda pairs: [cmd] + [x for pair in pairs for x in pair]
        )
    )
)
def test_cli_parsers_accept_or_print_one_line(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 2
            lines = err.getvalue().splitlines()
            assert len(lines) == 1 and lines[0].startswith(f"delta-gym {argv[0]}: error: "), lines
            return
    for name in ("episodes", "steps", "every", "resolution", "grid_resolution", "poses", "samples"):
        value = getattr(args, name, None)
        assert value is None or (isinstance(value, int) and value >= 1)
    for name in ("seed",):
        assert getattr(args, name, 0) >= 0
    for name in ("bar_length_m", "disk_radius_m", "platform_radius_m"):
        value = getattr(args, name, None)
        assert value is None or math.isfinite(value)
