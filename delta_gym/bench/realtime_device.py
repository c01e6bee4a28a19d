"""The simulated device behind the link (``firmware.link``): ``DeltaSim`` and the operator's hand,
one physics tick per torque command, served on a Unix socket to one client.

The server binds ``SOCK_SEQPACKET`` in a private directory (mode 0700, the socket 0600), accepts one
client of the same user (``SO_PEERCRED``) and then closes and unlinks the listening socket, so a
second connection is refused. Per ``TORQUE`` command it steps the hand (free-space reaches of
``operator.tasks.FreeSpaceTask``, holding the handle as the env does), applies the torques (clipped
to the drive's limit, counted) and runs one tick. A malformed command (``firmware.link.unpack_command``)
zeroes the torques and is answered ``REJECTED`` without a tick; ``max_rejects`` in a row end the link.
Silence longer than ``watchdog_s``, a closed link or ``STOP`` zero the torques and end it.
"""

from __future__ import annotations

import gc
import math
import os
import socket
import struct
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from delta_gym.device.sim import DeltaSim
from delta_gym.errors import SimulationError
from delta_gym.firmware import link
from delta_gym.model.kinematics import inverse_kinematics
from delta_gym.operator.hand import OperatorHand
from delta_gym.operator.tasks import FreeSpaceTask

_ZERO = (0.0, 0.0, 0.0)


@dataclass
class DeviceReport:
    """What the device saw: ticks run, torques clipped, commands rejected, the last torque applied
    (N m), why the link ended."""

    ticks: int = 0
    clipped: int = 0
    rejected: int = 0
    last_torque_nm: tuple[float, float, float] = _ZERO
    reason: str = ""
    peer_refused: int = 0
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


class DeviceServer:
    """``DeltaSim`` and the hand behind a listening socket at ``path`` (see the module docstring)."""

    def __init__(
        self,
        path: str,
        seconds: float = 10.0,
        seed: int = 0,
        watchdog_s: float = 0.5,
        accept_timeout_s: float = 30.0,
        max_rejects: int = 10,
    ) -> None:
        self.path = path
        self.watchdog_s, self.accept_timeout_s, self.max_rejects = watchdog_s, accept_timeout_s, max_rejects
        self.report = DeviceReport()
        self.sim = DeltaSim()
        task = FreeSpaceTask(self.sim.params)
        episode = task.sample(np.random.default_rng(seed), float(seconds) + 2.0)
        self.sim.reset(inverse_kinematics(episode.start_m, self.sim.params))
        self.hand = OperatorHand()
        self.hand.reset(episode.motion, position_m=self.sim.handle_pos_m)
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self._listener.bind(path)
        os.chmod(path, 0o600)
        self._listener.listen(1)
        self._listener.settimeout(accept_timeout_s)

    def _apply(self, torque) -> None:
        self.sim.command_torques(torque)
        self.report.last_torque_nm = tuple(float(t) for t in torque)

    def _accept(self) -> socket.socket | None:
        try:
            conn, _ = self._listener.accept()
        except TimeoutError:
            self.report.reason = "no client"
            return None
        finally:
            # One client: no one else can connect once it is taken.
            self._listener.close()
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
        uid = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i")))[1]
        if uid != os.getuid():
            self.report.peer_refused += 1
            self.report.reason = f"client of another user (uid {uid}) refused"
            conn.close()
            return None
        conn.settimeout(self.watchdog_s)
        return conn

    def serve(self) -> DeviceReport:
        """Serve one client until it stops, goes silent or breaks the protocol; torques end at zero."""
        conn = self._accept()
        gc.disable()
        try:
            if conn is not None:
                self._serve(conn)
        finally:
            self._apply(_ZERO)
            if conn is not None:
                conn.close()
            self.sim.close()
            gc.enable()
        return self.report

    def _serve(self, conn: socket.socket) -> None:
        sim, hand, rep, dt = self.sim, self.hand, self.report, self.sim.dt_s
        limit = sim.torque_limit_nm
        clock = time.perf_counter_ns
        read_ns = clock()
        rejects_in_row = 0
        while True:
            try:
                data = conn.recv(link.COMMAND_SIZE + 1)
            except TimeoutError:
                rep.reason = f"client silent for {self.watchdog_s:g} s"
                return
            except OSError as exc:
                rep.reason = f"link error: {exc}"
                return
            if not data:
                rep.reason = "client closed the link"
                return
            cmd = link.unpack_command(data)
            status, latency_ns, seq = 0, -1, 0
            if cmd is None:
                self._apply(_ZERO)
                rep.rejected += 1
                rejects_in_row += 1
                status = link.REJECTED
            else:
                rejects_in_row = 0
                kind, seq, reading_ns, tau = cmd
                if kind == link.STOP:
                    self._apply(_ZERO)
                    rep.reason = "stopped by the firmware"
                    self._send(conn, link.STOPPED, seq, 0, read_ns, -1)
                    return
                if kind == link.TORQUE:
                    if max(abs(tau[0]), abs(tau[1]), abs(tau[2])) > limit:
                        tau = tuple(math.copysign(min(abs(t), limit), t) for t in tau)
                        rep.clipped += 1
                        status = link.CLIPPED
                    f = hand.step_floats(dt, sim.handle_pos_floats, sim.handle_vel_floats)
                    sim.apply_handle_force_floats(f[0], f[1], f[2])
                    self._apply(tau)
                    latency_ns = clock() - reading_ns if reading_ns > 0 else -1
                    try:
                        sim.advance()
                    except SimulationError as exc:
                        rep.reason = f"simulation: {exc}"
                        return
                    rep.ticks += 1
                    read_ns = clock()
            if not self._send(conn, link.STATE, seq, status, read_ns, latency_ns):
                return
            if rejects_in_row >= self.max_rejects:
                rep.reason = f"{rejects_in_row} malformed commands in a row"
                return

    def _send(self, conn, kind: int, seq: int, status: int, read_ns: int, latency_ns: int) -> bool:
        sim = self.sim
        msg = link.pack_state(
            kind, seq, status, self.report.rejected, read_ns, latency_ns, sim.time_s, sim.dt_s,
            sim.torque_limit_nm, sim.read_encoders(),
        )  # fmt: skip
        try:
            conn.send(msg)
        except OSError as exc:
            self.report.reason = f"link error: {exc}"
            return False
        return True


def serve_device(path: str, options: dict, pipe) -> None:
    """The device process's entry: ignore SIGINT (the firmware stops the device), serve, send the
    report (a dict) through ``pipe``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        server = DeviceServer(path, **options)
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises it
        pipe.send({"error": f"{type(exc).__name__}: {exc}"})
        return
    pipe.send({"ready": True})
    pipe.send(server.serve().to_dict())
