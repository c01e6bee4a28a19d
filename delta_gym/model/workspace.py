"""Numerical workspace of the delta (paper Section 4), its volume, inscribed shapes and conditioning.

Two discretisations, each used for what it does best:

- a **joint sweep**: alpha on a regular grid over the joint limits, pushed through the FK. It gives the
  point cloud of the paper's Fig. 4 (reachable handle positions), but its points are not uniform in
  space, so it is not used for volumes;
- a **Cartesian grid** of handle positions over the sweep's bounding box, pushed through the IK. A cell
  counts as usable when its IK is reachable, on the working branch, within the joint limits and not
  near a singularity. Counting cells gives the volume directly, and the same test decides whether a
  cube or sphere centred on the home pose lies inside the workspace.

A pose is *usable* when (i) the limbs close (FK/IK reachable), (ii) it is on the working branch: all
v_i . w_i > 0 and det(V) of the same sign as at the home pose alpha = 0, (iii) alpha lies within
``[alpha_min_rad, alpha_max_rad]`` and (iv) it is not near a singularity (``near_singularity``: the
paper's conditions (15)-(17) within 5 deg, or cond(J) >= 1e3). Stamper's well-conditioned workspace is
reported as the volume fraction with cond(J) below a few thresholds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError, MotionGenerationError, as_vec3
from delta_gym.model.kinematics import (
    SINGULAR_CONDITION,
    forward_kinematics,
    forward_kinematics_masked,
    inverse_kinematics,
    inverse_kinematics_masked,
    near_singularity,
    singularity_measures,
)
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.progress import ProgressHook, report

#: Joint-grid points per joint of the default sweep (64^3 = 262k poses).
DEFAULT_JOINT_RESOLUTION = 64
#: Cartesian cells per axis of the default volume grid (72^3 = 373k cells).
DEFAULT_GRID_RESOLUTION = 72
#: cond(J) thresholds for the well-conditioned volume fractions.
DEFAULT_CONDITION_THRESHOLDS = (2.0, 3.0)
#: Poses per vectorised chunk: keeps peak memory to a few hundred MB.
CHUNK_SIZE = 100_000
#: Tolerance of the paper's angle conditions (15)-(17), as in ``near_singularity``.
ANGLE_TOL_RAD = math.radians(5.0)
#: FK(IK(P)) must land back on P within this distance (m) for P to count as reached.
ROUNDTRIP_TOL_M = 1e-9
#: Slack on the joint limits for IK round-off (the joint sweep samples the limits themselves).
LIMIT_TOL_RAD = 1e-9
#: Default margin kept from the joint limits by the points a motion may visit (rad).
DEFAULT_MARGIN_RAD = math.radians(5.0)


@dataclass(frozen=True)
class WorkspaceResult:
    """Everything the workspace analysis measures; lengths in m, volumes in cm^3.

    ``points_m``/``alpha_rad``/``condition``: usable poses of the joint sweep (N, 3), (N, 3), (N,).
    ``grid_axes_m``: the x, y, z coordinates of the Cartesian grid; ``grid_usable`` (nx, ny, nz) bool and
    ``grid_condition`` (NaN where unusable) hold the IK test of each cell centre.
    ``well_conditioned_fraction``: threshold -> fraction of the usable volume with cond(J) below it.
    ``cube_edge_m``/``sphere_radius_m``: largest cube / ball centred on the home pose inside the usable
    workspace; ``axis_cube_*``/``axis_sphere_*``: the same with the centre free to move along the X axis.
    """

    params: DeltaParams
    joint_resolution: int
    grid_resolution: int
    points_m: np.ndarray
    alpha_rad: np.ndarray
    condition: np.ndarray
    home_m: np.ndarray
    home_condition: float
    bbox_min_m: np.ndarray
    bbox_max_m: np.ndarray
    cell_size_m: float
    volume_cm3: float
    cube_edge_m: float
    sphere_radius_m: float
    condition_min: float
    condition_median: float
    condition_max: float
    well_conditioned_fraction: dict[float, float]
    axis_cube_center_m: np.ndarray
    axis_cube_edge_m: float
    axis_sphere_center_m: np.ndarray
    axis_sphere_radius_m: float
    grid_axes_m: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False)
    grid_usable: np.ndarray = field(repr=False)
    grid_condition: np.ndarray = field(repr=False)
    sweep_fraction_usable: float = 1.0

    def summary(self) -> dict[str, float]:
        """The headline numbers in report units (mm, cm^3), for tables and JSON."""
        out = {
            "volume_cm3": self.volume_cm3,
            "cube_edge_mm": 1e3 * self.cube_edge_m,
            "sphere_radius_mm": 1e3 * self.sphere_radius_m,
            "axis_cube_edge_mm": 1e3 * self.axis_cube_edge_m,
            "axis_cube_center_x_mm": 1e3 * float(self.axis_cube_center_m[0]),
            "axis_sphere_radius_mm": 1e3 * self.axis_sphere_radius_m,
            "axis_sphere_center_x_mm": 1e3 * float(self.axis_sphere_center_m[0]),
            "home_x_mm": 1e3 * float(self.home_m[0]),
            "home_condition": self.home_condition,
            "condition_min": self.condition_min,
            "condition_median": self.condition_median,
            "condition_max": self.condition_max,
            "cell_size_mm": 1e3 * self.cell_size_m,
            "sweep_poses_usable_fraction": self.sweep_fraction_usable,
            "sweep_points": float(len(self.points_m)),
        }
        for axis, lo, hi in zip("xyz", self.bbox_min_m, self.bbox_max_m, strict=True):
            out[f"bbox_{axis}_min_mm"] = 1e3 * float(lo)
            out[f"bbox_{axis}_max_mm"] = 1e3 * float(hi)
        for thr, frac in self.well_conditioned_fraction.items():
            out[f"fraction_cond_below_{thr:g}"] = frac
        return out


def _chunks(n: int, size: int) -> Iterator[slice]:
    for start in range(0, n, size):
        yield slice(start, min(start + size, n))


def home_position(params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """Handle position (m) at the home pose alpha = 0: on the X axis."""
    return forward_kinematics(np.zeros(3), params)


def _usable_from_alpha(
    alpha: np.ndarray, params: DeltaParams, paper_conditions: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(usable, cond(J)) for joint vectors (n, 3) already known to be reachable and within limits.

    Computes ``singularity_measures`` once and applies the same test as ``near_singularity`` to it
    (calling both would compute the measures twice). ``paper_conditions=False`` drops the paper's
    angle conditions (15)-(17) and keeps only the working-branch and cond(J) tests.
    """
    m = singularity_measures(alpha, params)
    home_sign = np.sign(singularity_measures(np.zeros(3), params)["det_v"])
    cond = m["condition"]
    ok = (m["vw"] > 0).all(axis=-1) & (np.sign(m["det_v"]) == home_sign) & (cond < SINGULAR_CONDITION)
    if paper_conditions:
        angles = np.concatenate([m["alpha_minus_beta"], m["beta"], m["gamma"]], axis=-1)
        wrapped = np.mod(angles, np.pi)
        ok &= ~(np.minimum(wrapped, np.pi - wrapped) < ANGLE_TOL_RAD).any(axis=-1)
    return ok, np.where(ok, cond, np.nan)


def usable_alpha(
    alpha: np.ndarray, params: DeltaParams = DEFAULT_PARAMS, paper_conditions: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Test joint vectors (..., 3): returns (usable, handle position m or NaN, cond(J) or NaN)."""
    alpha = np.asarray(alpha, dtype=float)
    shape = alpha.shape[:-1]
    flat = alpha.reshape(-1, 3)
    pos, ok = forward_kinematics_masked(flat, params)
    ok &= ((flat >= params.alpha_min_rad) & (flat <= params.alpha_max_rad)).all(axis=-1)
    cond = np.full(len(flat), np.nan)
    if ok.any():
        sub_ok, sub_cond = _usable_from_alpha(flat[ok], params, paper_conditions)
        idx = np.flatnonzero(ok)
        ok[idx[~sub_ok]] = False
        cond[idx] = sub_cond
    pos = np.where(ok[:, None], pos, np.nan)
    return ok.reshape(shape), pos.reshape(shape + (3,)), cond.reshape(shape)


def usable_positions(
    position: np.ndarray, params: DeltaParams = DEFAULT_PARAMS, paper_conditions: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Test handle positions (..., 3) m: returns (usable, alpha rad or NaN, cond(J) or NaN).

    A position is usable when its working-branch IK exists, lies within the joint limits, maps back
    onto the same position through the FK (so it is the FK's x > 0 root) and passes the branch and
    singularity tests of ``usable_alpha``.
    """
    position = np.asarray(position, dtype=float)
    shape = position.shape[:-1]
    flat = position.reshape(-1, 3)
    alpha, ok = inverse_kinematics_masked(flat, params)
    lo, hi = params.alpha_min_rad - LIMIT_TOL_RAD, params.alpha_max_rad + LIMIT_TOL_RAD
    ok &= ((alpha >= lo) & (alpha <= hi)).all(axis=-1)
    cond = np.full(len(flat), np.nan)
    if ok.any():
        idx = np.flatnonzero(ok)
        back, reached = forward_kinematics_masked(alpha[idx], params)
        reached &= np.linalg.norm(back - flat[idx], axis=-1) < ROUNDTRIP_TOL_M
        sub_ok = np.zeros(len(idx), dtype=bool)
        sub_cond = np.full(len(idx), np.nan)
        if reached.any():
            sub_ok[reached], sub_cond[reached] = _usable_from_alpha(alpha[idx[reached]], params, paper_conditions)
        ok[idx[~sub_ok]] = False
        cond[idx] = sub_cond
    alpha = np.where(ok[:, None], alpha, np.nan)
    return ok.reshape(shape), alpha.reshape(shape + (3,)), cond.reshape(shape)


def _chunked(
    func: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    inputs: np.ndarray,
    advance: Callable[[int], None],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Apply ``func`` to (n, 3) inputs in chunks, calling ``advance(rows)`` after each."""
    n = len(inputs)
    ok = np.empty(n, dtype=bool)
    vec = np.empty((n, 3))
    cond = np.empty(n)
    for sl in _chunks(n, CHUNK_SIZE):
        ok[sl], vec[sl], cond[sl] = func(inputs[sl])
        advance(sl.stop - sl.start)
    return ok, vec, cond


def _cube_points(center: np.ndarray, half: float, n_face: int = 41, n_inner: int = 13) -> np.ndarray:
    """Test points of the cube |p - center|_inf <= half: a dense lattice on each face plus an inner lattice."""
    u = np.linspace(-half, half, n_face)
    a, b = (g.ravel() for g in np.meshgrid(u, u, indexing="ij"))
    faces = []
    for axis in range(3):
        for side in (-half, half):
            pts = np.empty((a.size, 3))
            others = [k for k in range(3) if k != axis]
            pts[:, axis], pts[:, others[0]], pts[:, others[1]] = side, a, b
            faces.append(pts)
    v = np.linspace(-half, half, n_inner)
    inner = np.stack(np.meshgrid(v, v, v, indexing="ij"), axis=-1).reshape(-1, 3)
    return center + np.concatenate(faces + [inner])


def _sphere_points(center: np.ndarray, radius: float, n_surface: int = 3000, n_shells: int = 4) -> np.ndarray:
    """Test points of the ball |p - center| <= radius: Fibonacci points on the sphere and on inner shells."""
    k = np.arange(n_surface) + 0.5
    polar = np.arccos(1.0 - 2.0 * k / n_surface)
    azim = np.pi * (1.0 + 5.0**0.5) * k
    unit = np.stack([np.cos(polar), np.sin(polar) * np.cos(azim), np.sin(polar) * np.sin(azim)], axis=-1)
    shells = np.linspace(radius / n_shells, radius, n_shells)
    return center + (shells[:, None, None] * unit[None]).reshape(-1, 3)


def _largest_inside(
    sampler: Callable[[float], np.ndarray],
    upper_m: float,
    guess_m: float,
    params: DeltaParams,
    paper_conditions: bool,
    tol_m: float,
) -> float:
    """Largest size s in [0, upper_m) whose test points ``sampler(s)`` are all usable (bisection).

    ``upper_m`` is known to be too large (the shape of that size reaches an unusable grid cell);
    ``guess_m`` (a size the grid suggests is inside) narrows the bracket when it passes the test.
    """

    def inside(size: float) -> bool:
        return bool(usable_positions(sampler(size), params, paper_conditions)[0].all())

    lo, hi = 0.0, upper_m
    if 0.0 < guess_m < upper_m and inside(guess_m):
        lo = guess_m
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid) else (lo, mid)
    return lo


def _best_center_on_x_axis(bad: np.ndarray, xs: np.ndarray, norm: float) -> tuple[float, float]:
    """Centre (x, 0, 0) among ``xs`` farthest (``norm`` = inf or 2) from every unusable cell ``bad``.

    Returns (x, distance). The loop runs over the few candidate centres, each step vectorised over cells.
    """
    radial = np.abs(bad[:, 1:]).max(axis=-1) if norm == np.inf else np.hypot(bad[:, 1], bad[:, 2])
    dists = np.array(
        [
            (np.maximum(np.abs(bad[:, 0] - x), radial) if norm == np.inf else np.hypot(bad[:, 0] - x, radial)).min()
            for x in xs
        ]
    )
    k = int(np.argmax(dists))
    return float(xs[k]), float(dists[k])


def compute_workspace(
    params: DeltaParams = DEFAULT_PARAMS,
    joint_resolution: int = DEFAULT_JOINT_RESOLUTION,
    grid_resolution: int = DEFAULT_GRID_RESOLUTION,
    condition_thresholds: Sequence[float] = DEFAULT_CONDITION_THRESHOLDS,
    paper_conditions: bool = True,
    progress: ProgressHook | None = None,
) -> WorkspaceResult:
    """Sweep the joints, grid the Cartesian space and measure the usable workspace.

    ``joint_resolution`` points per joint over the joint limits give the point cloud; the volume comes
    from ``grid_resolution`` cells per axis over the point cloud's bounding box (padded by two cells):
    volume = (usable cells) * h^3. The inscribed cube and sphere centred on the home pose start from
    the nearest unusable cell of the grid and are refined by bisection to 0.1 mm on dense test points
    of their surface and interior. ``progress`` is told how far the sweep and the grid are.
    """
    if joint_resolution < 4 or grid_resolution < 4:
        raise DeltaInputError(
            f"joint_resolution and grid_resolution must be >= 4, got {joint_resolution} and {grid_resolution}"
        )

    g = np.linspace(params.alpha_min_rad, params.alpha_max_rad, joint_resolution)
    alpha_grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    n_sweep = len(alpha_grid)
    home = home_position(params)

    ok, pos, cond = _chunked(
        lambda a: usable_alpha(a, params, paper_conditions), alpha_grid, _stage(progress, "joint sweep (FK)", n_sweep)
    )
    points, alphas, conds = pos[ok], alpha_grid[ok], cond[ok]
    if len(points) == 0:
        raise ValueError("no usable pose in the joint sweep")

    lo, hi = points.min(axis=0), points.max(axis=0)
    cell = float((hi - lo).max()) / (grid_resolution - 4)
    # Cell centres on a lattice through the home pose (so the slices of the condition map pass
    # through it), covering the cloud with two spare cells on each side.
    axes = tuple(
        h + cell * np.arange(np.floor((a - h) / cell) - 2, np.ceil((b - h) / cell) + 3)
        for a, b, h in zip(lo, hi, home, strict=True)
    )
    cart = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    g_ok, _, g_cond = _chunked(
        lambda p: usable_positions(p, params, paper_conditions),
        cart,
        _stage(progress, "Cartesian grid (IK)", len(cart)),
    )

    volume_cm3 = float(g_ok.sum()) * cell**3 * 1e6
    bad = cart[~g_ok] - home
    upper_cube = float(np.abs(bad).max(axis=-1).min()) if len(bad) else float((hi - lo).max())
    upper_sphere = float(np.linalg.norm(bad, axis=-1).min()) if len(bad) else float((hi - lo).max())
    tol, margin = 1e-4, 2.0 * cell

    def fit(sampler: Callable[[float], np.ndarray], upper: float) -> float:
        return _largest_inside(sampler, upper, upper - margin, params, paper_conditions, tol)

    half_edge = fit(lambda s: _cube_points(home, s), upper_cube)
    radius = fit(lambda s: _sphere_points(home, s), upper_sphere)
    xs = axes[0][(axes[0] >= lo[0]) & (axes[0] <= hi[0])]
    cx, up = _best_center_on_x_axis(bad + home, xs, np.inf)
    axis_cube_c = np.array([cx, 0.0, 0.0])
    axis_half = fit(lambda s: _cube_points(axis_cube_c, s), up)
    sx, up = _best_center_on_x_axis(bad + home, xs, 2.0)
    axis_sphere_c = np.array([sx, 0.0, 0.0])
    axis_rad = fit(lambda s: _sphere_points(axis_sphere_c, s), up)

    usable_cond = g_cond[g_ok]
    fractions = {float(t): float(np.mean(usable_cond < t)) for t in condition_thresholds}
    shape = tuple(len(a) for a in axes)
    return WorkspaceResult(
        params=params,
        joint_resolution=joint_resolution,
        grid_resolution=grid_resolution,
        points_m=points,
        alpha_rad=alphas,
        condition=conds,
        home_m=home,
        home_condition=float(singularity_measures(np.zeros(3), params)["condition"]),
        bbox_min_m=lo,
        bbox_max_m=hi,
        cell_size_m=cell,
        volume_cm3=volume_cm3,
        cube_edge_m=2.0 * half_edge,
        sphere_radius_m=radius,
        axis_cube_center_m=axis_cube_c,
        axis_cube_edge_m=2.0 * axis_half,
        axis_sphere_center_m=axis_sphere_c,
        axis_sphere_radius_m=axis_rad,
        condition_min=float(usable_cond.min()),
        condition_median=float(np.median(usable_cond)),
        condition_max=float(usable_cond.max()),
        well_conditioned_fraction=fractions,
        grid_axes_m=axes,
        grid_usable=g_ok.reshape(shape),
        grid_condition=np.where(g_ok, g_cond, np.nan).reshape(shape),
        sweep_fraction_usable=float(ok.mean()),
    )


def _stage(progress: ProgressHook | None, stage: str, total: int) -> Callable[[int], None]:
    """An ``advance(k)`` callback that reports a running count of ``stage`` to ``progress``."""
    done = [0]
    report(progress, stage, 0, total)

    def advance(k: int) -> None:
        done[0] += k
        report(progress, stage, done[0], total)

    return advance


# ----------------------------------------------------------------------------------------------
# Points a motion may visit: the usable workspace with a margin from the joint limits


def safe_positions(
    positions: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, margin_rad: float = DEFAULT_MARGIN_RAD
) -> np.ndarray:
    """Mask (...) of handle positions (..., 3) a motion may visit: reachable by the IK, every disk
    angle inside [alpha_min + margin, alpha_max - margin], and not near a singularity
    (``kinematics.near_singularity`` with its default tolerances). Never raises on bad positions
    (only on bad shapes / NaN)."""
    pos = as_vec3(positions, "positions")
    with np.errstate(divide="ignore", invalid="ignore"):  # the IK divides by zero at x = 0 (masked out)
        alpha, ok = inverse_kinematics_masked(pos, params)
    safe = np.where(ok[..., None], alpha, 0.0)
    ok &= (safe >= params.alpha_min_rad + margin_rad).all(axis=-1) & (safe <= params.alpha_max_rad - margin_rad).all(
        axis=-1
    )
    safe = np.where(ok[..., None], safe, 0.0)
    _, fk_ok = forward_kinematics_masked(safe, params)  # guards near_singularity, which needs a valid FK
    ok &= fk_ok
    safe = np.where(ok[..., None], safe, 0.0)
    return ok & ~near_singularity(safe, params)


def safe_points_in_ball(
    rng: np.random.Generator,
    centre_m: ArrayLike,
    radius_m: float,
    n: int,
    params: DeltaParams = DEFAULT_PARAMS,
    margin_rad: float = DEFAULT_MARGIN_RAD,
    batch: int = 32,
    max_batches: int = 1000,
) -> np.ndarray:
    """``n`` points (n, 3) drawn uniformly in the ball of ``radius_m`` around ``centre_m`` and kept
    where ``safe_positions``; candidates come in batches of ``batch`` (rejection sampling)."""
    centre = as_vec3(centre_m, "centre_m").reshape(3)
    out: list[np.ndarray] = []
    for _ in range(max_batches):
        d = rng.normal(size=(batch, 3))
        d *= radius_m * rng.uniform(size=(batch, 1)) ** (1 / 3) / np.linalg.norm(d, axis=1, keepdims=True)
        pts = centre + d
        out.extend(pts[safe_positions(pts, params, margin_rad)])
        if len(out) >= n:
            return np.array(out[:n])
    raise MotionGenerationError(f"fewer than {n} usable points in {max_batches} batches around {centre}")


def random_workspace_poses(
    n: int, seed: int, params: DeltaParams = DEFAULT_PARAMS, radius_m: float = 0.06
) -> np.ndarray:
    """``n`` joint vectors of handle positions drawn uniformly in a ball around the home pose
    (inside the usable workspace), through the IK."""
    rng = np.random.default_rng(seed)
    home = forward_kinematics(np.zeros(3), params)
    pts = safe_points_in_ball(rng, home, radius_m, n, params, batch=4 * n)
    return inverse_kinematics(pts, params)


def safe_segments(
    start_m: ArrayLike,
    ends_m: ArrayLike,
    params: DeltaParams = DEFAULT_PARAMS,
    margin_rad: float = DEFAULT_MARGIN_RAD,
    n_checks: int = 8,
) -> np.ndarray:
    """Mask (...) of straight segments from ``start_m`` (broadcast against ``ends_m`` (..., 3)) whose
    end and ``n_checks`` evenly spaced interior points are all ``safe_positions``. A minimum-jerk
    reach stays on its straight segment, so this covers the whole reach."""
    start = as_vec3(start_m, "start_m")
    ends = as_vec3(ends_m, "ends_m")
    frac = np.linspace(0.0, 1.0, n_checks + 2)[1:]  # interior points and the end
    pts = start[..., None, :] + frac[:, None] * (ends - start)[..., None, :]
    return safe_positions(pts, params, margin_rad).all(axis=-1)
