"""Workspace sweep: volume, home pose, 120 deg symmetry, inscribed shapes, figures."""

import math

import numpy as np
import pytest

from delta_gym.model.kinematics import near_singularity, singularity_measures
from delta_gym.model.params import DeltaParams
from delta_gym.model.workspace import (
    WorkspaceResult,
    compute_workspace,
    home_position,
    usable_alpha,
    usable_positions,
)
from delta_gym.report.workspace import save_workspace_figures


@pytest.fixture(scope="module")
def result() -> WorkspaceResult:
    return compute_workspace(joint_resolution=24, grid_resolution=32)


def rot_x(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_volume_positive_and_finite(result):
    assert math.isfinite(result.volume_cm3) and result.volume_cm3 > 0
    box_cm3 = float(np.prod(result.bbox_max_m - result.bbox_min_m)) * 1e6
    assert result.volume_cm3 < box_cm3
    # A coarse grid already lands within a few percent of the default resolution's ~13,500 cm^3.
    assert 12_000 < result.volume_cm3 < 15_000


def test_home_inside(result):
    home = home_position()
    assert home[0] > 0 and abs(home[1]) < 1e-12 and abs(home[2]) < 1e-12
    ok, alpha, cond = usable_positions(home)
    assert ok and np.allclose(alpha, 0.0, atol=1e-9)
    assert np.all(result.bbox_min_m <= home) and np.all(home <= result.bbox_max_m)
    assert result.condition_min <= result.home_condition + 1e-6


def test_usable_mask_agrees_with_near_singularity():
    rng = np.random.default_rng(3)
    p = DeltaParams()
    alpha = rng.uniform(p.alpha_min_rad, p.alpha_max_rad, size=(5000, 3))
    ok, _, _ = usable_alpha(alpha)
    m = singularity_measures(alpha)
    expected = ~near_singularity(alpha) & (m["vw"] > 0).all(axis=-1) & (m["det_v"] > 0)
    assert np.array_equal(ok, expected)


def test_symmetry_120_deg_about_x(result):
    pts = result.points_m
    for angle in (2 * math.pi / 3, 4 * math.pi / 3):
        rotated = pts @ rot_x(angle).T
        ok, _, cond = usable_positions(rotated)
        assert ok.mean() > 0.999
        assert np.allclose(cond[ok], result.condition[ok], rtol=1e-6)
    # Volume statistics of the Cartesian grid: centroid on the X axis, isotropic in Y-Z.
    cells = np.stack(np.meshgrid(*result.grid_axes_m, indexing="ij"), axis=-1)[result.grid_usable]
    centroid = cells.mean(axis=0)
    assert abs(centroid[1]) < result.cell_size_m and abs(centroid[2]) < result.cell_size_m
    yz = cells[:, 1:] - centroid[1:]
    cov = yz.T @ yz / len(yz)
    assert cov[0, 0] == pytest.approx(cov[1, 1], rel=0.03)
    assert abs(cov[0, 1]) < 0.03 * cov[0, 0]


def test_inscribed_cube_and_sphere(result):
    home = result.home_m
    assert 0 < result.cube_edge_m < 0.5 and 0 < result.sphere_radius_m < 0.5
    # The cube fits in the sphere's circumscribing ball and vice versa only within limits.
    assert result.sphere_radius_m >= 0.5 * result.cube_edge_m - 1e-4
    rng = np.random.default_rng(0)
    half = 0.5 * result.cube_edge_m
    inside_cube = home + rng.uniform(-half, half, size=(20_000, 3))
    ok, _, _ = usable_positions(inside_cube)
    assert ok.all()
    d = rng.normal(size=(20_000, 3))
    d *= (result.sphere_radius_m * rng.uniform(0, 1, size=(20_000, 1)) ** (1 / 3)) / np.linalg.norm(d, axis=-1)[:, None]
    assert usable_positions(home + d)[0].all()
    # Slightly larger shapes must leave the workspace somewhere.
    grow = 1.15
    big = home + grow * half * np.sign(rng.normal(size=(4000, 3))) * rng.uniform(0.9, 1.0, size=(4000, 3))
    big_sphere = home + grow * result.sphere_radius_m * d / np.linalg.norm(d, axis=-1)[:, None]
    assert not usable_positions(big)[0].all() or not usable_positions(big_sphere)[0].all()
    # The X-axis optimum is at least as large as the home-centred shape.
    assert result.axis_cube_edge_m >= result.cube_edge_m - 1e-4
    assert result.axis_sphere_radius_m >= result.sphere_radius_m - 1e-4


def test_condition_fractions(result):
    fr = result.well_conditioned_fraction
    assert set(fr) == {2.0, 3.0}
    assert 0 < fr[2.0] <= fr[3.0] <= 1
    assert 1 <= result.condition_min <= result.condition_median <= result.condition_max


def test_figures_written(result, tmp_path):
    paths = save_workspace_figures(result, tmp_path)
    for path in paths.values():
        assert path.exists() and 5_000 < path.stat().st_size < 300_000
