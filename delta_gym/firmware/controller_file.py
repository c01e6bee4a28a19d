"""The exported controller folder: a learned or structured residual that runs without torch.

A folder written by ``delta-gym export`` (``control.export``) holds:

- ``controller.json``: the format and version, the controller's name and kind (``network``, ``law``
  or ``static``), its base compensator, force sensor and device-controller options (the gates, the
  soft boundary, the observer: ``env_kwargs``), the observation layout it reads (each field's
  slice, unit, scale and bound, and ``frame_stack``: how many of the last observations the network
  reads, oldest first, zeros before an episode's first), the action's scale (``residual_limit_nm``),
  the rates, and its 1 kHz law if it has one (``law``: ``IdentifiedDynamicsLaw``'s dynamics and gains,
  or ``ForceFeedbackLaw``'s gain; a network may run over a law), for
  a ``feedforward`` (a practitioner's friction and inertia feed-forward at the control rate) its model;
- ``network.npz`` (a ``network``): the observation normalisation (``obs_mean``, ``obs_std``) and
  each layer's ``w<k>`` (in x out) and ``b<k>``, float32 but the normalisation's float64; loads with
  ``allow_pickle=False``;
- ``network.onnx`` (a ``network``, when onnx was installed at export): the same computation,
  normalisation and torque scale included, for ONNX runtimes.

``load_controller`` reads a folder into a ``FirmwareController`` on numpy alone (or onnxruntime):
``reset()``, and ``act(observation) -> residual torque (N m)`` at the control rate (a stacked network's
history is kept inside). A network whose ``env_kwargs`` say ``action_mode: law-gain`` schedules its 1 kHz
law's gains instead (``firmware.force_feedback.law_gain_scales``), and its residual torque is zero.
Nothing here imports torch, and no file is unpickled.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.firmware.dynamics_law import make_residual_law
from delta_gym.firmware.force_feedback import check_action_mode, law_gain_scales
from delta_gym.firmware.history import ObservationStack

FORMAT = "delta_gym.controller"
VERSION = 1
SPEC_FILE = "controller.json"
ARRAYS_FILE = "network.npz"
ONNX_FILE = "network.onnx"
KINDS = ("network", "feedforward", "law", "static")
ACTIVATIONS = ("relu", "tanh", "none")
#: Added to the variance before its square root, as SB3's VecNormalize does.
NORM_EPS = 1e-8


@dataclass
class Network:
    """An MLP policy with its observation normalisation: clip((obs - mean) / std, +-clip), then
    ``hidden`` after every layer but the last, ``output`` after the last; ``weights`` as (in, out)."""

    obs_mean: np.ndarray | None
    obs_std: np.ndarray | None
    clip_obs: float
    weights: list[np.ndarray]
    biases: list[np.ndarray]
    hidden: str = "relu"
    output: str = "tanh"

    def __post_init__(self) -> None:
        if self.hidden not in ACTIVATIONS or self.output not in ACTIVATIONS:
            raise DeltaInputError(f"activations must be among {ACTIVATIONS}, got {self.hidden!r}, {self.output!r}")
        if not self.weights or len(self.weights) != len(self.biases):
            raise DeltaInputError("a network needs as many bias vectors as weight matrices, at least one")
        n = self.weights[0].shape[0]
        for w, b in zip(self.weights, self.biases, strict=True):
            if w.ndim != 2 or w.shape[0] != n or b.shape != (w.shape[1],):
                raise DeltaInputError(f"layer shapes do not chain: {w.shape} after {n} inputs, bias {b.shape}")
            n = w.shape[1]
        for name in ("obs_mean", "obs_std"):
            v = getattr(self, name)
            if v is not None and v.shape != (self.weights[0].shape[0],):
                raise DeltaInputError(f"{name} has shape {v.shape}, the first layer takes {self.weights[0].shape[0]}")
        self.weights = [np.ascontiguousarray(w, dtype=np.float32) for w in self.weights]
        self.biases = [np.ascontiguousarray(b, dtype=np.float32) for b in self.biases]

    @property
    def input_size(self) -> int:
        return self.weights[0].shape[0]

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        if self.obs_mean is None:
            return obs
        return np.clip((obs - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs).astype(np.float32)

    def forward(self, observation: np.ndarray) -> np.ndarray:
        """The action in [-1, 1]^3 (float32) for one observation or a batch."""
        x = self.normalize(observation)
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ w + b
            act = self.output if k == last else self.hidden
            if act == "relu":
                x = np.maximum(x, np.float32(0.0))
            elif act == "tanh":
                x = np.tanh(x)
        return np.clip(x, np.float32(-1.0), np.float32(1.0))

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        if self.obs_mean is not None:
            out["obs_mean"], out["obs_std"] = self.obs_mean, self.obs_std
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            out[f"w{k}"], out[f"b{k}"] = w, b
        return out


class FirmwareController:
    """An exported controller: ``act(observation)`` is the residual torque (N m, float32, (3,)) of one
    control step; its 1 kHz law (``residual_law``, for a ``law``) runs in the servo loop."""

    def __init__(self, spec: dict, network: Network | None = None, backend: str = "numpy", folder: Path | None = None):
        self.spec = spec
        self.network = network
        self.backend = backend
        self.name = str(spec["name"])
        self.kind = str(spec["kind"])
        self.compensator = str(spec["compensator"])
        self.force_sensor = bool(spec.get("force_sensor", False))
        self.env_kwargs = dict(spec.get("env_kwargs") or {})
        self.residual_limit_nm = float(spec["action"]["residual_limit_nm"])
        self.observation_size = int(spec["observation"]["size"])
        self.frame_stack = _check_network_input(spec, network)
        self._history = ObservationStack(self.frame_stack)
        self.residual_law = _law(spec.get("law"))
        self.action_mode = check_action_mode(self.env_kwargs.get("action_mode", "torque"), self.residual_law)
        self._feedforward = _Feedforward(spec) if self.kind == "feedforward" else None
        self._session = None
        if backend == "onnxruntime":
            self._session = _onnx_session(folder, self.kind)
        elif backend != "numpy":
            raise DeltaInputError(f"unknown backend {backend!r}; choose numpy or onnxruntime")
        self._zero = np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        """A new episode: the law's state and the observation history start afresh."""
        self._history.reset()
        if self.residual_law is not None:
            self.residual_law.reset()

    def action(self, observation: np.ndarray) -> np.ndarray:
        """The residual as an action in [-1, 1]^3 (what an env's ``step`` takes); one call per control
        step (a stacked network's history advances)."""
        if self._feedforward is not None:
            return self._feedforward.action(observation)
        if self.network is None:
            return self._zero.copy()
        if self._session is not None:
            return (self._onnx_torque(observation) / np.float32(self.residual_limit_nm)).astype(np.float32)
        return self.network.forward(self._history.push(observation))

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The residual torque (N m) of one control step (law-gain: zero, the law's gains scheduled)."""
        if self.action_mode == "law-gain":
            self.residual_law.schedule(law_gain_scales(self.action(observation)))
            return self._zero.copy()
        if self._session is not None:
            return self._onnx_torque(observation)
        return self.action(observation) * np.float32(self.residual_limit_nm)

    def _onnx_torque(self, observation: np.ndarray) -> np.ndarray:
        obs = self._history.push(observation).reshape(1, -1)
        return self._session.run(None, {"observation": obs})[0][0]


def _check_network_input(spec: dict, network: Network | None) -> int:
    """The spec's ``frame_stack`` (default 1), checked against the network's input size."""
    size = int(spec["observation"]["size"])
    frame_stack = int(spec["observation"].get("frame_stack", 1))
    if frame_stack < 1:
        raise DeltaInputError(f"frame_stack must be at least 1, got {frame_stack}")
    if network is not None and network.input_size != size * frame_stack:
        raise DeltaInputError(
            f"the network takes {network.input_size} inputs, its observation history has {frame_stack} x {size}"
        )
    return frame_stack


class _Feedforward:
    """Coulomb and viscous friction on the joint-speed estimate plus ``inertia_gain`` of a lumped
    inertia J^T m J + I_d on the joint-acceleration estimate (``control.FeedforwardController``)."""

    def __init__(self, spec: dict) -> None:
        from delta_gym.model.params import DEFAULT_PARAMS

        self.p = dict(spec["feedforward"])
        self.params = DEFAULT_PARAMS
        fields = {f["name"]: f for f in spec["observation"]["fields"]}
        self.fields = [(slice(fields[n]["start"], fields[n]["stop"]), float(fields[n]["scale"])) for n in _FF_FIELDS]

    def action(self, observation: np.ndarray) -> np.ndarray:
        from delta_gym.model.kinematics import jacobian

        obs = np.asarray(observation, dtype=float)
        alpha, alpha_dot, alpha_ddot = (obs[..., s] / c if c != 1.0 else obs[..., s] for s, c in self.fields)
        p = self.p
        tau = p["coulomb_nm"] * np.tanh(alpha_dot / p["stiction_speed_radps"]) + p["viscous_nms"] * alpha_dot
        jac = jacobian(alpha, self.params)
        inertia = p["moving_mass_kg"] * jac.T @ jac + p["disk_inertia_kgm2"] * np.eye(3)
        tau = tau + p["inertia_gain"] * inertia @ alpha_ddot
        return np.clip(tau / p["residual_limit_nm"], -1.0, 1.0).astype(np.float32)


_FF_FIELDS = ("alpha_rad", "alpha_dot_radps", "alpha_ddot_radps2")


def _law(spec: dict | None):
    return make_residual_law(spec) if spec else None


def _onnx_session(folder: Path | None, kind: str):
    try:
        import onnxruntime
    except ImportError as exc:
        raise DeltaInputError("the onnxruntime backend needs onnxruntime: pip install 'delta-gym[export]'") from exc
    if kind != "network":
        return None
    path = None if folder is None else folder / ONNX_FILE
    if path is None or not path.is_file():
        raise DeltaInputError(f"no {ONNX_FILE} in {folder}: export with onnx installed")
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def write_controller(folder: str | Path, spec: dict, network: Network | None = None, onnx: bool = True) -> list[Path]:
    """Write a controller folder (module docstring); ``onnx`` also writes ``network.onnx`` when the
    onnx package is installed. Returns the files written."""
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise DeltaInputError(f"--out {out}: exists and is not a folder")
    if spec.get("kind") not in KINDS:
        raise DeltaInputError(f"controller kind must be one of {KINDS}, got {spec.get('kind')!r}")
    _check_network_input(spec, network)
    out.mkdir(parents=True, exist_ok=True)
    spec = {"format": FORMAT, "version": VERSION, **spec}
    files = [out / SPEC_FILE]
    if network is not None:
        spec["network"] = {
            "layers": [list(w.shape) for w in network.weights],
            "hidden_activation": network.hidden,
            "output_activation": network.output,
            "normalized": network.obs_mean is not None,
            "clip_obs": network.clip_obs,
            "arrays": ARRAYS_FILE,
        }
        np.savez(out / ARRAYS_FILE, **network.arrays())
        files.append(out / ARRAYS_FILE)
        if onnx:
            try:
                from delta_gym.firmware.onnx_graph import network_onnx
            except ImportError:
                onnx = False
            else:
                (out / ONNX_FILE).write_bytes(network_onnx(network, float(spec["action"]["residual_limit_nm"])))
                files.append(out / ONNX_FILE)
        spec["network"]["onnx"] = ONNX_FILE if onnx else None
    (out / SPEC_FILE).write_text(json.dumps(spec, indent=2) + "\n")
    return files


def is_controller_folder(path: str | Path) -> bool:
    """True for a folder with a ``controller.json``."""
    return (Path(path) / SPEC_FILE).is_file()


def load_controller(folder: str | Path, backend: str = "numpy") -> FirmwareController:
    """A controller folder as a ``FirmwareController`` (numpy, or ``backend="onnxruntime"``)."""
    path = Path(folder)
    spec_file = path / SPEC_FILE
    try:
        spec = json.loads(spec_file.read_text())
    except FileNotFoundError:
        raise DeltaInputError(f"not a controller folder: {path} (no {SPEC_FILE})") from None
    except (OSError, ValueError) as exc:
        raise DeltaInputError(f"not a controller folder: {spec_file} ({exc})") from None
    if not isinstance(spec, dict) or spec.get("format") != FORMAT:
        raise DeltaInputError(f"not a controller folder: {spec_file} (format is not {FORMAT!r})")
    if spec.get("version") != VERSION:
        raise DeltaInputError(f"{spec_file}: version {spec.get('version')!r}, this delta_gym reads {VERSION}")
    try:
        network = _read_network(path, spec) if spec["kind"] == "network" else None
        return FirmwareController(spec, network, backend, path)
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, DeltaInputError):
            raise
        raise DeltaInputError(f"{spec_file}: incomplete or malformed ({type(exc).__name__}: {exc})") from None


def _read_network(folder: Path, spec: dict) -> Network:
    meta = spec["network"]
    try:
        with np.load(folder / meta["arrays"], allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise DeltaInputError(f"{folder / meta['arrays']}: not readable as plain arrays ({exc})") from None
    n = len(meta["layers"])
    clip = float(meta["clip_obs"])
    if not math.isfinite(clip) or clip <= 0:
        raise DeltaInputError(f"{folder / SPEC_FILE}: clip_obs must be positive, got {clip}")
    return Network(
        arrays.get("obs_mean") if meta["normalized"] else None,
        arrays.get("obs_std") if meta["normalized"] else None,
        clip,
        [arrays[f"w{k}"] for k in range(n)],
        [arrays[f"b{k}"] for k in range(n)],
        meta["hidden_activation"],
        meta["output_activation"],
    )
