"""Analytic model: FK/IK, Jacobian, passive angles, singularities, bad input."""

import math

import numpy as np
import pytest

from delta_gym import DeltaInputError, DeltaParams, SingularPoseError, UnreachablePoseError
from delta_gym.model.kinematics import (
    forward_kinematics,
    forward_kinematics_masked,
    inverse_kinematics,
    jacobian,
    near_singularity,
    passive_angles,
    singularity_measures,
)


def random_working_poses(n: int, seed: int = 0) -> np.ndarray:
    """Joint vectors inside the joint limits, reachable and away from singularities."""
    p = DeltaParams()
    rng = np.random.default_rng(seed)
    alpha = rng.uniform(p.alpha_min_rad, p.alpha_max_rad, size=(4 * n, 3))
    _, ok = forward_kinematics_masked(alpha)
    alpha = alpha[ok]
    alpha = alpha[~near_singularity(alpha) & (singularity_measures(alpha)["vw"] > 0).all(axis=-1)]
    assert len(alpha) >= n
    return alpha[:n]


def test_home_pose_on_x_axis():
    pos = forward_kinematics([0.0, 0.0, 0.0])
    assert pos[0] > 0
    assert abs(pos[1]) < 1e-12 and abs(pos[2]) < 1e-12
    p = DeltaParams()
    expected_x = math.sqrt(p.bar_length_m**2 - (p.base_radius_m - p.platform_radius_m + p.disk_radius_m) ** 2)
    assert pos[0] == pytest.approx(expected_x, abs=1e-12)


def test_fk_ik_roundtrip_10000():
    alpha = random_working_poses(10_000)
    pos = forward_kinematics(alpha)
    back = inverse_kinematics(pos)
    assert np.max(np.abs(back - alpha)) < 1e-9
    assert np.max(np.linalg.norm(forward_kinematics(back) - pos, axis=-1)) < 1e-9


def test_fk_satisfies_limb_constraints():
    from delta_gym.model.kinematics import elbow_points

    alpha = random_working_poses(1000, seed=1)
    pos = forward_kinematics(alpha)
    dist = np.linalg.norm(pos[..., None, :] - elbow_points(alpha), axis=-1)
    assert np.max(np.abs(dist - DeltaParams().bar_length_m)) < 1e-12
    assert (pos[..., 0] > 0).all()


def test_vectorised_shapes():
    alpha = random_working_poses(24, seed=2).reshape(2, 4, 3, 3)
    assert forward_kinematics(alpha).shape == (2, 4, 3, 3)
    assert jacobian(alpha).shape == (2, 4, 3, 3, 3)
    beta, gamma = passive_angles(alpha)
    assert beta.shape == gamma.shape == (2, 4, 3, 3)


def test_jacobian_matches_finite_differences():
    alpha = random_working_poses(500, seed=3)
    jac = jacobian(alpha)
    h = 1e-6
    num = np.stack(
        [(forward_kinematics(alpha + h * e) - forward_kinematics(alpha - h * e)) / (2 * h) for e in np.eye(3)],
        axis=-1,
    )
    rel = np.linalg.norm(jac - num, axis=(-2, -1)) / np.linalg.norm(jac, axis=(-2, -1))
    assert rel.max() < 1e-6


def test_passive_angles_rebuild_the_bars():
    p = DeltaParams()
    alpha = random_working_poses(200, seed=4)
    beta, gamma = passive_angles(alpha)
    from delta_gym.model.kinematics import _to_world, elbow_points

    local = p.bar_length_m * np.stack([np.sin(beta) * np.sin(gamma), np.cos(gamma), np.cos(beta) * np.sin(gamma)], -1)
    rebuilt = elbow_points(alpha) + _to_world(local)
    pos = forward_kinematics(alpha)
    assert np.max(np.abs(rebuilt - pos[..., None, :])) < 1e-12


def test_singularity_measures_and_predicate():
    m = singularity_measures([0.0, 0.0, 0.0])
    assert m["condition"] < 10 and m["det_v"] > 0 and (m["vw"] > 0).all()
    assert not near_singularity([0.0, 0.0, 0.0])
    # Along alpha_1 = alpha_2 = alpha_3 the bars line up with AB (condition 15, v_i . w_i = 0)
    # near -56 deg: the predicate flags it and the diagonal term changes sign there.
    line = np.linspace(0.0, -1.2, 1201)
    vw = singularity_measures(np.repeat(line[:, None], 3, axis=1))["vw"][:, 0]
    k = int(np.argmax(vw < 0))
    assert 0 < k < len(line) - 1
    assert near_singularity([line[k]] * 3)
    assert np.rad2deg(line[k]) == pytest.approx(-56.3, abs=0.2)


@pytest.mark.parametrize(
    "func", [forward_kinematics, inverse_kinematics, jacobian, passive_angles, singularity_measures]
)
def test_bad_input_raises(func):
    with pytest.raises(DeltaInputError, match="shape"):
        func(np.zeros((4, 2)))
    with pytest.raises(DeltaInputError, match="NaN"):
        func([0.0, np.nan, 0.0])
    with pytest.raises(DeltaInputError, match="NaN"):
        func([[0.0, 0.0, 0.0], [np.inf, 0.0, 0.0]])


def test_unreachable_raises_with_index():
    with pytest.raises(UnreachablePoseError, match="index 1"):
        inverse_kinematics([[0.16, 0.0, 0.0], [1.0, 0.0, 0.0]])
    with pytest.raises(UnreachablePoseError):
        inverse_kinematics([-0.1, 0.0, 0.0])
    with pytest.raises(UnreachablePoseError):
        forward_kinematics([0.0, 0.0, np.pi])
    pos, ok = forward_kinematics_masked([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi]])
    assert ok.tolist() == [True, False] and np.isnan(pos[1]).all()


def test_singular_jacobian_raises():
    # Bisect along alpha_3 to the edge of the reachable set, where the two FK roots merge and
    # V = [v_1; v_2; v_3] loses rank (a forward singularity).
    lo, hi = 0.0, np.pi
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if forward_kinematics_masked([0.0, 0.0, mid])[1] else (lo, mid)
    with pytest.raises(SingularPoseError, match="singular"):
        jacobian([0.0, 0.0, lo])
    assert near_singularity([0.0, 0.0, lo])


@pytest.mark.parametrize(
    "changes",
    [
        {"bar_length_m": 0.0},
        {"bar_length_m": -1.0},
        {"bar_length_m": 0.15},
        {"disk_mass_kg": -1.0},
        {"disk_radius_m": float("nan")},
        {"disk_centroid_m": 0.5},
    ],
)
def test_params_validation(changes):
    with pytest.raises(DeltaInputError):
        DeltaParams(**changes)


def test_params_immutable_and_replace():
    p = DeltaParams()
    with pytest.raises(AttributeError):
        p.bar_length_m = 1.0  # type: ignore[misc]
    q = p.replace(platform_mass_kg=1.0)
    assert q.platform_mass_kg == 1.0 and p.platform_mass_kg == 0.7688
    assert p.r_m == pytest.approx(4 * 0.12 / (3 * math.pi))
