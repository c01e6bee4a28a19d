"""``delta-gym realtime``: the link's message checks, one client, the device's torque limit, and a
safe stop (torques to zero, both processes out) on a missed-deadline streak, a lost device and Ctrl-C."""

import json
import math
import os
import signal
import socket
import stat
import struct
import subprocess
import sys
import threading
import time

import pytest

from delta_gym.bench.realtime import run_realtime
from delta_gym.bench.realtime_device import DeviceServer
from delta_gym.firmware import link
from delta_gym.firmware.link import LinkDevice, LinkLost
from delta_gym.firmware.pacing import run_paced
from delta_gym.firmware.protocol import DeviceProtocol
from delta_gym.model.params import DEFAULT_PARAMS


@pytest.fixture
def server(tmp_path):
    d = tmp_path / "private"
    d.mkdir(mode=0o700)
    path = str(d / "dev.sock")
    srv = DeviceServer(path, seconds=2.0, watchdog_s=1.0, accept_timeout_s=5.0, max_rejects=3)
    thread = threading.Thread(target=srv.serve, daemon=True)
    thread.start()
    yield srv, path, thread
    thread.join(5.0)


def _raw(path):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    s.settimeout(2.0)
    s.connect(path)
    return s


def _ask(s, data):
    s.send(data)
    return link.unpack_state(s.recv(link.STATE_SIZE + 1))


def test_message_sizes_are_fixed_and_round_trip():
    assert link.COMMAND_SIZE == 48 and link.STATE_SIZE == 88
    msg = link.pack_command(link.TORQUE, 7, 123, (0.1, -0.2, 0.3))
    assert len(msg) == link.COMMAND_SIZE
    assert link.unpack_command(msg) == (link.TORQUE, 7, 123, (0.1, -0.2, 0.3))
    assert link.unpack_command(msg[:-1]) is None
    assert link.unpack_command(b"XXXX" + msg[4:]) is None
    assert link.unpack_command(msg[:4] + struct.pack("<H", 99) + msg[6:]) is None  # version
    assert link.unpack_command(link.pack_command(9, 1, 0, (0, 0, 0))) is None  # kind
    for bad in (math.nan, math.inf, -math.inf):
        assert link.unpack_command(link.pack_command(link.TORQUE, 1, 0, (0.0, bad, 0.0))) is None


def test_socket_is_private_and_takes_one_client(server):
    srv, path, thread = server
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    dev = LinkDevice(path, DEFAULT_PARAMS, timeout_s=2.0)
    assert isinstance(dev, DeviceProtocol) and dev.dt_s == pytest.approx(1e-3)
    with pytest.raises(OSError):  # the listener is gone: refused (or no such file)
        _raw(path)
    t0 = dev.time_s
    dev.command_torques((0.0, 0.0, 0.0))
    dev.advance()
    assert dev.time_s == pytest.approx(t0 + 1e-3) and dev.latency_ns > 0
    assert dev.stop() is True
    thread.join(5.0)
    assert srv.report.reason == "stopped by the firmware" and srv.report.last_torque_nm == (0.0, 0.0, 0.0)


def test_device_clips_out_of_range_torques_and_counts_them(server):
    srv, path, thread = server
    s = _raw(path)
    _ask(s, link.pack_command(link.HELLO, 1, 0, (0, 0, 0)))
    limit = srv.sim.torque_limit_nm
    fields = _ask(s, link.pack_command(link.TORQUE, 2, 0, (10 * limit, -10 * limit, 0.01)))
    assert fields[2] & link.CLIPPED and fields[1] == 2
    assert srv.report.clipped == 1 and srv.report.ticks == 1
    assert srv.report.last_torque_nm == pytest.approx((limit, -limit, 0.01))
    fields = _ask(s, link.pack_command(link.TORQUE, 3, 0, (0.01, 0.0, 0.0)))
    assert not fields[2] & link.CLIPPED and srv.report.clipped == 1
    s.close()
    thread.join(5.0)
    assert srv.report.reason == "client closed the link" and srv.report.last_torque_nm == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "bad",
    [
        b"short",
        link.pack_command(link.TORQUE, 2, 0, (0.01, 0, 0)) + b"x",  # wrong size
        b"EVIL" + link.pack_command(link.TORQUE, 2, 0, (0.01, 0, 0))[4:],  # wrong magic
        link.pack_command(link.TORQUE, 2, 0, (0.01, 0, 0))[:4] + struct.pack("<H", 2) + bytes(42),  # wrong version
        link.pack_command(link.TORQUE, 2, 0, (math.nan, 0, 0)),
        link.pack_command(link.TORQUE, 2, 0, (0, math.inf, 0)),
    ],
)
def test_malformed_commands_zero_the_torque_without_a_tick(server, bad):
    srv, path, thread = server
    s = _raw(path)
    _ask(s, link.pack_command(link.HELLO, 1, 0, (0, 0, 0)))
    _ask(s, link.pack_command(link.TORQUE, 2, 0, (0.05, 0.05, 0.05)))
    assert srv.report.last_torque_nm == (0.05, 0.05, 0.05)
    fields = _ask(s, bad)
    assert fields[2] & link.REJECTED and fields[3] == 1
    assert srv.report.last_torque_nm == (0.0, 0.0, 0.0) and srv.report.ticks == 1
    for _ in range(2):  # max_rejects = 3 in a row end the link
        s.send(bad)
        s.recv(link.STATE_SIZE)
    assert s.recv(link.STATE_SIZE) == b""
    thread.join(5.0)
    assert "malformed" in srv.report.reason


def test_device_watchdog_zeroes_torque_on_a_silent_client(tmp_path):
    path = str(tmp_path / "dev.sock")
    srv = DeviceServer(path, seconds=1.0, watchdog_s=0.2, accept_timeout_s=5.0)
    thread = threading.Thread(target=srv.serve, daemon=True)
    thread.start()
    s = _raw(path)
    _ask(s, link.pack_command(link.TORQUE, 1, 0, (0.05, 0.0, 0.0)))
    assert srv.report.last_torque_nm == (0.05, 0.0, 0.0)
    thread.join(3.0)  # silence
    assert not thread.is_alive()
    assert "silent" in srv.report.reason and srv.report.last_torque_nm == (0.0, 0.0, 0.0)
    s.close()


def test_client_reports_a_rejected_command_as_link_lost(server):
    srv, path, _ = server
    dev = LinkDevice(path, DEFAULT_PARAMS, timeout_s=2.0)
    dev.command_torques((math.nan, 0.0, 0.0))  # the device refuses it
    with pytest.raises(LinkLost, match="rejected"):
        dev.advance()
    dev.stop()


def test_paced_loop_keeps_the_rate_and_stops_on_a_streak():
    ticks = []
    run = run_paced(lambda: ticks.append(time.perf_counter()), 200, 1e-3, miss_streak=5)
    assert run.reason == "done" and run.ticks == 200
    assert 0.1985 < ticks[-1] - ticks[0] < 2.0  # never faster than 199 periods of 1 ms
    # From tick 50 every tick overruns: the loop stops on the fifth miss in a row. A busy machine can
    # miss five ticks before that on its own, so the streak is measured up to three times.
    for _ in range(3):
        run = run_paced(lambda: None, 1000, 1e-3, miss_streak=5, on_tick=lambda k: k >= 50 and time.sleep(0.003))
        assert run.reason == "deadline misses" and run.longest_streak == 5
        if 55 <= run.ticks <= 60:
            break
    assert 55 <= run.ticks <= 60


def test_realtime_runs_two_seconds_and_stops_with_zero_torque():
    r = run_realtime(2.0, miss_streak=1_000_000)
    assert r.ticks == r.ticks_asked == 2000 and r.reason == "done"
    assert r.device["ticks"] == 2000 and r.device["rejected"] == 0
    assert r.stop_confirmed and r.device["reason"] == "stopped by the firmware"
    assert tuple(r.device["last_torque_nm"]) == (0.0, 0.0, 0.0) and r.device_exitcode == 0
    assert r.latency_us["p50"] > 0 and r.jitter_us["p50"] >= 0
    assert 0 <= r.miss_percent <= 100


def test_missed_deadline_streak_stops_safely():
    r = run_realtime(5.0, miss_streak=10, on_tick=lambda k: k >= 100 and time.sleep(0.004))
    assert r.reason == "deadline misses" and r.longest_streak == 10 and r.ticks < 200
    assert r.stop_confirmed and tuple(r.device["last_torque_nm"]) == (0.0, 0.0, 0.0) and r.device_exitcode == 0


def test_lost_device_process_stops_the_firmware():
    procs = []

    def kill_later(k):
        if k == 300:
            os.kill(procs[0].pid, signal.SIGKILL)

    r = run_realtime(5.0, miss_streak=1_000_000, on_ready=procs.append, on_tick=kill_later)
    assert r.reason == "device lost" and 300 <= r.ticks < 400
    assert not r.stop_confirmed and r.device_exitcode == -signal.SIGKILL and not procs[0].is_alive()


def test_ctrl_c_stops_both_processes_with_zero_torque(tmp_path):
    out = tmp_path / "rt.json"
    # 60 s asked, Ctrl-C after 1: the stop's own timeouts (reply, report, join, terminate) can add up to
    # 13 s on a loaded machine, so the harness waits up to 45 s in all before calling it a hang.
    cmd = [sys.executable, "-m", "delta_gym.cli", "realtime", "--seconds", "60", "--miss-streak", "1000000"]
    proc = subprocess.Popen(
        [*cmd, "--json", str(out)],
        start_new_session=True,
        # Ctrl-C's default action, even under a shell that ran the tests in the background (which
        # ignores SIGINT for its children, and Python then installs no KeyboardInterrupt)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 45
    assert "device process up" in proc.stderr.readline()  # the loop runs from here on
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group, device process included
    stdout, stderr = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
    assert proc.returncode == 130, stdout + stderr
    data = json.loads(out.read_text())
    assert data["reason"] == "interrupted" and 0 < data["ticks"] < 45_000
    assert data["stop_confirmed"] and data["device"]["last_torque_nm"] == [0.0, 0.0, 0.0]
    assert data["device_exitcode"] == 0
    for _ in range(50):  # nothing of the group is left (multiprocessing's helper exits just after)
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a process of the run outlived it")
