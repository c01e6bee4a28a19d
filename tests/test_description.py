"""The device description: committed URDF and closures, Table 2 masses, tree kinematics, packaging."""

import math
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from delta_gym.device.description import (
    CLOSURES_NAME,
    FILE_NAMES,
    MECHANISMS,
    SLIDER_MASS_KG,
    URDF_NAME,
    build_mechanism,
    closures_json,
    gravity_torque_truth,
    joint_positions,
    link_frames,
    packaged_description,
    tree_frames,
    urdf_text,
    write_description,
)
from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.model.kinematics import forward_kinematics
from delta_gym.model.params import DEFAULT_PARAMS
from delta_gym.model.workspace import random_workspace_poses

REPO = Path(__file__).resolve().parents[1]
TABLE2 = {"disk": 0.255, "long": 0.0338, "short": 0.0085, "platform": 0.7688}


def _urdf_masses(text: str) -> dict[str, float]:
    root = ET.fromstring(text)
    out = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        out[link.get("name")] = 0.0 if mass is None else float(mass.get("value"))
    return out


def _urdf_coms(text: str) -> dict[str, np.ndarray]:
    root = ET.fromstring(text)
    return {
        link.get("name"): np.array([float(v) for v in link.find("inertial/origin").get("xyz").split()])
        for link in root.iter("link")
        if link.find("inertial") is not None
    }


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_committed_files_are_the_generated_defaults(mechanism):
    urdf_name, closures_name = FILE_NAMES[mechanism]
    assert (REPO / "urdf" / urdf_name).read_text() == urdf_text(mechanism=mechanism)
    assert (REPO / "urdf" / closures_name).read_text() == closures_json(mechanism=mechanism)
    assert FILE_NAMES["full"] == (URDF_NAME, CLOSURES_NAME)


def test_write_description_writes_the_generated_files(tmp_path):
    files = write_description(tmp_path)
    assert len(files) == 4
    for mech in ("reduced", "full"):
        urdf, clos = write_description(tmp_path / mech, mechanism=mech)
        assert urdf.read_text() == urdf_text(mechanism=mech) and clos.read_text() == closures_json(mechanism=mech)
        assert (tmp_path / urdf.name).read_text() == urdf.read_text()


def test_urdf_masses_match_table_2():
    masses = _urdf_masses((REPO / "urdf" / URDF_NAME).read_text())
    for i in (1, 2, 3):
        assert masses[f"disk_{i}"] == pytest.approx(TABLE2["disk"], abs=1e-12)
        assert masses[f"longa_{i}"] == masses[f"longb_{i}"] == pytest.approx(TABLE2["long"], abs=1e-12)
        assert masses[f"upper_{i}"] == masses[f"lower_{i}"] == pytest.approx(TABLE2["short"], abs=1e-12)
    assert masses["platform"] == pytest.approx(TABLE2["platform"], abs=1e-12)
    assert masses["base"] == 0.0
    sliders = {"slider_x", "slider_y"}
    assert all(masses[s] == pytest.approx(SLIDER_MASS_KG) for s in sliders)
    device = sum(m for name, m in masses.items() if name not in sliders)
    expected = 3 * (TABLE2["disk"] + 2 * TABLE2["long"] + 2 * TABLE2["short"]) + TABLE2["platform"]
    assert device == pytest.approx(expected, abs=1e-12)
    assert device == pytest.approx(DEFAULT_PARAMS.total_mass_kg, abs=1e-12)
    assert len(masses) == 19  # base + 18 moving links


def test_reduced_urdf_masses_sum_the_parts():
    masses = _urdf_masses((REPO / "urdf" / FILE_NAMES["reduced"][0]).read_text())
    for i in (1, 2, 3):
        assert masses[f"disk_{i}"] == pytest.approx(TABLE2["disk"], abs=1e-12)
        assert masses[f"bars_{i}"] == pytest.approx(2 * TABLE2["long"], abs=1e-12)  # both bars
        assert masses[f"upper_{i}"] == pytest.approx(TABLE2["short"], abs=1e-12)
    assert masses["platform"] == pytest.approx(TABLE2["platform"] + 3 * TABLE2["short"], abs=1e-12)
    device = sum(m for name, m in masses.items() if not name.startswith("slider"))
    assert device == pytest.approx(DEFAULT_PARAMS.total_mass_kg, abs=1e-12)
    assert len(masses) == 13  # base + 12 moving links: 12 DOF
    links, joints, closures = build_mechanism(mechanism="reduced")
    assert len(joints) == 12 and len(closures) == 3 and all(c.kind == "point" for c in closures)
    coms = _urdf_coms((REPO / "urdf" / FILE_NAMES["reduced"][0]).read_text())
    for i in (1, 2, 3):  # the bar pair's centre of mass is the middle of the centre line B_i C_i
        assert np.allclose(coms[f"bars_{i}"], [0, 0, DEFAULT_PARAMS.bar_length_m / 2], atol=1e-12)


def test_disk_centroid_at_4r_over_3pi():
    coms = _urdf_coms((REPO / "urdf" / URDF_NAME).read_text())
    r = 4 * DEFAULT_PARAMS.disk_radius_m / (3 * math.pi)
    assert r == pytest.approx(0.0509, abs=1e-4)
    for i in (1, 2, 3):
        assert np.linalg.norm(coms[f"disk_{i}"]) == pytest.approx(r, abs=1e-9)
        # perpendicular to AB (the link's z axis), on the disk's plane (y = 0): E = A + [-r, 0, 0]
        assert np.allclose(coms[f"disk_{i}"], [-r, 0.0, 0.0], atol=1e-9)
        # uniform bars have their COM at the middle
        assert np.allclose(coms[f"longa_{i}"], [0, 0, DEFAULT_PARAMS.bar_length_m / 2], atol=1e-12)


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_generic_truth_equals_closed_form_of_the_sim(mechanism):
    """Statics: the link table's dU/dalpha equals the closed form the simulation uses, to 1e-8 N m."""
    poses = np.vstack([np.zeros(3), np.deg2rad([10.0, 10.0, 10.0]), random_workspace_poses(40, seed=5)])
    sim = DeltaSim(drive=DriveParams().ideal(), mechanism=mechanism)
    try:
        closed = np.array([sim.gravity_torque_truth(a) for a in poses])
    finally:
        sim.close()
    generic = gravity_torque_truth(poses, mechanism=mechanism)
    assert generic.shape == (len(poses), 3)
    assert np.abs(generic - closed).max() < 1e-8
    assert np.abs(generic).max() > 0.1  # not trivially zero


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_link_frames_platform_and_closures(mechanism):
    rng = np.random.default_rng(3)
    poses = np.vstack([np.zeros(3), random_workspace_poses(30, seed=int(rng.integers(1000)))])
    links, joints, closures = build_mechanism(mechanism=mechanism)
    frames = link_frames(poses, mechanism=mechanism)
    pos, rot = frames["platform"]
    assert np.abs(pos - forward_kinematics(poses)).max() < 1e-12
    assert np.abs(rot - np.eye(3)).max() < 1e-12  # the platform only translates
    inboard = {j.child: j.name for j in joints}
    q = joint_positions(poses, mechanism=mechanism)
    n_point = n_gear = 0
    for c in closures:
        if c.kind == "point":
            pa = frames[c.link_a][0] + np.einsum("nij,j->ni", frames[c.link_a][1], np.asarray(c.point_a_m))
            pb = frames[c.link_b][0] + np.einsum("nij,j->ni", frames[c.link_b][1], np.asarray(c.point_b_m))
            assert np.abs(pa - pb).max() < 1e-12, c.name
            n_point += 1
        else:
            qa, qb = q[inboard[c.link_a]], q[inboard[c.link_b]]
            assert np.abs(qa + c.ratio * qb).max() < 1e-12, c.name
            n_gear += 1
    assert (n_point, n_gear) == ((3, 6) if mechanism == "full" else (3, 0))
    if mechanism == "reduced":
        return
    # The gears do close each parallelogram: the free end of bar b meets the far end of the lower link.
    w, l = DEFAULT_PARAMS.parallelogram_width_m, DEFAULT_PARAMS.bar_length_m
    for i in (1, 2, 3):
        end_b = frames[f"longb_{i}"][0] + np.einsum("nij,j->ni", frames[f"longb_{i}"][1], np.array([0, 0, l]))
        far_lower = frames[f"lower_{i}"][0] + np.einsum("nij,j->ni", frames[f"lower_{i}"][1], np.array([0, w, 0]))
        assert np.abs(end_b - far_lower).max() < 1e-12


def test_packaged_description_is_the_committed_file():
    path, closures = packaged_description()
    assert path.read_text() == urdf_text() == urdf_text(mechanism="reduced")
    assert len(closures) == 3
    path, closures = packaged_description("full")
    assert path.read_text() == urdf_text(mechanism="full")
    assert len(closures) == 9


def _closure_rows(q: dict, mechanism: str) -> np.ndarray:
    """The closure residuals at joint positions ``q``: 3 rows per point, 1 per gear."""
    _, joints, closures = build_mechanism(mechanism=mechanism)
    frames = tree_frames(q, mechanism=mechanism)
    inboard = {j.child: j.name for j in joints}
    rows = []
    for c in closures:
        if c.kind == "point":
            pa = frames[c.link_a][0] + frames[c.link_a][1] @ np.asarray(c.point_a_m)
            pb = frames[c.link_b][0] + frames[c.link_b][1] @ np.asarray(c.point_b_m)
            rows += list(pa - pb)
        else:
            rows.append(q[inboard[c.link_a]] + c.ratio * q[inboard[c.link_b]])
    return np.array(rows)


@pytest.mark.parametrize("mechanism, n_dof, n_rows", [("reduced", 12, 9), ("full", 18, 15)])
def test_closures_are_independent_rows(mechanism, n_dof, n_rows):
    """The closure Jacobian (rows by joint) has full row rank at workspace poses: no redundant rows,
    and exactly the mechanism's 3 degrees of freedom are left."""
    _, joints, _ = build_mechanism(mechanism=mechanism)
    assert len(joints) == n_dof
    for alpha in [np.zeros(3), *random_workspace_poses(5, seed=11)]:
        q0 = {k: float(v) for k, v in joint_positions(alpha, mechanism=mechanism).items()}
        assert np.abs(_closure_rows(q0, mechanism)).max() < 1e-12
        h = 1e-6
        jac = []
        for j in joints:
            qp, qm = dict(q0), dict(q0)
            qp[j.name] += h
            qm[j.name] -= h
            jac.append((_closure_rows(qp, mechanism) - _closure_rows(qm, mechanism)) / (2 * h))
        jac = np.array(jac).T  # (rows, dof)
        assert jac.shape == (n_rows, n_dof)
        sv = np.linalg.svd(jac, compute_uv=False)
        assert sv[-1] > 1e-3 * sv[0], sv  # full row rank, well conditioned
        assert np.linalg.matrix_rank(jac, tol=1e-6 * sv[0]) == n_rows == n_dof - 3


def test_installed_wheel_finds_its_urdf(tmp_path):
    """Build a wheel from a copy of the sources, install it into a fresh venv, import from elsewhere."""
    src = tmp_path / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, src / name)
    for name in ("delta_gym", "urdf"):
        shutil.copytree(REPO / name, src / name, ignore=ignore)
    dist = tmp_path / "dist"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)} | {"PIP_NO_INDEX": "1"}
    run = dict(check=True, capture_output=True, text=True, env=env, timeout=120)
    try:
        subprocess.run(
            [
                sys.executable,
                "-m",
                "build",
                "--wheel",
                "--no-isolation",
                "--skip-dependency-check",
                "--outdir",
                str(dist),
                str(src),
            ],
            **run,
        )
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"wheel build failed:\n{exc.stdout}\n{exc.stderr}")
    (wheel,) = dist.glob("delta_gym-*.whl")
    import zipfile

    names = zipfile.ZipFile(wheel).namelist()
    for urdf_name, closures_name in FILE_NAMES.values():
        assert f"delta_gym/urdf/{urdf_name}" in names and f"delta_gym/urdf/{closures_name}" in names
    assert "delta_gym/data/calibration.json" in names
    assert "delta_gym/urdf/delta_params.json" in names and "delta_gym/py.typed" in names
    assert "delta_gym/training/hyperparams/sac.yml" in names and "delta_gym/training/hyperparams/td3.yml" in names
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "Classifier: Typing :: Typed" in meta  # no Project-URL until the project has a public home
    assert "Provides-Extra: sweep" in meta and "Provides-Extra: video" in meta

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], **run)
    py = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], **run
        ).stdout.strip()
    )
    # /work/venv-style test environments are not system site-packages: expose their packages (numpy,
    # pybullet, ...) to the fresh venv as a plain path entry. Their .pth files (among them the editable
    # install of this repo) are not processed from there, so delta_gym must come from the wheel.
    (site / "outer_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", str(wheel)], **run)

    snippet = textwrap.dedent(
        """
        import sys
        from pathlib import Path
        import delta_gym
        from delta_gym.device.description import packaged_description
        from delta_gym.device.sim import DeltaSim
        site = Path(sys.argv[1]).resolve()
        assert site in Path(delta_gym.__file__).resolve().parents, delta_gym.__file__
        path, closures = packaged_description()
        assert site in path.resolve().parents and path.is_file(), path
        assert len(closures) == 3
        sim = DeltaSim()
        sim.step([0.0, 0.0, 0.0])
        assert sim.closure_error_m() < 1e-4
        sim.close()
        print("OK", path)
        """
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = subprocess.run([str(py), "-c", snippet, str(site)], cwd=elsewhere, **run)
    assert "OK" in out.stdout

    # Training from the wheel, without the source tree: the shipped zoo-format hyperparameters,
    # a tiny run, the policy loaded back with its normalisation and filmed; stdout stays clean (D9).
    cli = [str(py), "-m", "delta_gym.cli"]
    train = cli + ["train", "--timesteps", "120", "--n-envs", "1", "--eval-freq", "60", "--eval-episodes", "1"]
    train += ["--no-progress", "--out", "run", "--set", "learning_starts=40", "buffer_size=1000", "batch_size=32"]
    train += ["env_kwargs={episode_s: 0.3}"]
    try:
        done = subprocess.run(train, cwd=elsewhere, **(run | {"timeout": 300}))
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"delta-gym train from the wheel failed:\n{exc.stdout[-2000:]}\n{exc.stderr[-3000:]}")
    assert "saved to run" in done.stdout and "pybullet build time" not in done.stdout + done.stderr
    check = textwrap.dedent(
        """
        import sys
        from pathlib import Path
        import delta_gym
        from delta_gym.control import ResidualPolicyController
        from delta_gym.training import hyperparams_path
        site = Path(sys.argv[1]).resolve()
        assert site in hyperparams_path("sac").resolve().parents
        ctrl = ResidualPolicyController.load("run")
        assert ctrl.obs_mean is not None and ctrl.obs_mean.shape == (24,)
        print("LOADED", ctrl.name)
        """
    )
    assert (
        "LOADED analytic+SAC residual" in subprocess.run([str(py), "-c", check, str(site)], cwd=elsewhere, **run).stdout
    )
    rec = subprocess.run(cli + ["record", "--policy", "run", "--steps", "4", "--out", "r.gif"], cwd=elsewhere, **run)
    assert rec.stdout.startswith("wrote r.gif") and (elsewhere / "r.gif").is_file()
    bench = cli + ["bench", "--quick", "--no-progress", "--policy", "run", "--policy-only", "--out", "bench"]
    scored = subprocess.run(bench, cwd=elsewhere, **(run | {"timeout": 600}))
    assert "analytic+SAC residual" in scored.stdout and (elsewhere / "bench" / "benchmark.json").is_file()
