"""The real `autopilot` process at --speedup 20 and a pymavlink connection to it
(``Vehicle``), the MAVLink command and mode numbers the process tests send, and the
square mission as MAVLink items.

``MAVLINK20`` is set before pymavlink's ``mavutil`` is imported, so that ``mavutil``
speaks MAVLink 2; tests that use it import it from here.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from autopilot.mission.codec import mission_to_mav_items  # noqa: E402
from autopilot.mission.mav_item import MavItem  # noqa: E402
from autopilot.mission.model import Home  # noqa: E402
from autopilot.mission.yaml_file import load_mission  # noqa: E402
from gcs.cli.launch import stop as stop_process  # noqa: E402
from tests.support.gcs_vehicle import free_udp_port  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SPEEDUP = 20.0
HOME = Home()
ARM, TAKEOFF, SET_MODE = 400, 22, 176
GUIDED, AUTO, LAND = 4, 3, 9


class Vehicle:
    """A running autopilot process and a pymavlink connection to it.

    Its stderr goes to ``tmp_path / "autopilot.err"`` (``stderr_text()``), so that a
    chatty process never blocks on a full pipe.
    """

    def __init__(self, tmp_path: Path, *extra: str, speedup: float = SPEEDUP) -> None:
        self.port = free_udp_port()
        self.speedup = speedup
        self.params_file = tmp_path / "params.yaml"
        self.stderr_path = tmp_path / "autopilot.err"
        env = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1")
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}",
                                               source_system=255, source_component=190,
                                               dialect="ardupilotmega")
        # A busy test process reads in bursts: a big buffer keeps the 20x telemetry
        # stream from crowding out the replies it waits for (capped at rmem_max).
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        err = self.stderr_path.open("w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "autopilot.cli", "--speedup", str(speedup), "--out",
             f"udpout:127.0.0.1:{self.port}", "--params", str(self.params_file), *extra],
            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=err, text=True)
        err.close()  # the child has its own copy
        self.texts: list[str] = []
        self.reached: list[int] = []
        self.last: dict[str, object] = {}
        # It heartbeats BOOT while its kernels load (tests/test_first_start.py); 120 s
        # covers a compile on an empty cache.
        self.hb = self.wait("HEARTBEAT", 120.0,
                            lambda m: m.system_status != mavutil.mavlink.MAV_STATE_BOOT)
        self.wait("LOCAL_POSITION_NED", 10.0, lambda m: m.time_boot_ms >= 200)

    # -- receiving ------------------------------------------------------------------

    def _note(self, msg) -> None:
        kind = msg.get_type()
        self.last[kind] = msg
        if kind == "STATUSTEXT":
            self.texts.append(msg.text)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append(msg.seq)

    def recv(self, timeout: float = 0.1):
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is not None and msg.get_srcSystem() == 1:
            self._note(msg)
            return msg
        return None

    def wait(self, kind: str | tuple[str, ...], timeout: float = 10.0, cond=lambda m: True):
        kinds = (kind,) if isinstance(kind, str) else kind
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.recv(0.2)
            if msg is not None and msg.get_type() in kinds and cond(msg):
                return msg
            assert self.proc.poll() is None, self.stderr_text()
        raise AssertionError(f"no {kinds} within {timeout} s")

    def sim_s(self) -> float:
        return self.last["LOCAL_POSITION_NED"].time_boot_ms / 1000.0

    def wait_sim(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass, reading telemetry meanwhile."""
        end = self.sim_s() + seconds
        # A hang bound, not a pace check: a loaded machine may run the loop far below
        # its speedup, and the test waits for simulated time, however long it takes.
        self.wait("LOCAL_POSITION_NED", seconds / self.speedup * 10 + 30,
                  lambda m: m.time_boot_ms / 1000.0 >= end)

    # -- sending --------------------------------------------------------------------

    def resend_until(self, send, kind: str | tuple[str, ...], cond=lambda m: True):
        """``resend_until`` for a ``kind`` message meeting ``cond`` from this vehicle."""
        return resend_until(send, lambda t: self.wait(kind, t, cond))

    def command(self, command: int, *params: float) -> int:
        """COMMAND_LONG, resent with a rising ``confirmation`` until acknowledged (the
        vehicle answers a retransmission without executing it twice)."""
        p = list(params) + [0.0] * (7 - len(params))
        ack = self.resend_until(
            lambda n: self.conn.mav.command_long_send(1, 1, command, min(n, 255), *p),
            "COMMAND_ACK", lambda m: m.command == command)
        return ack.result

    def takeoff(self, alt: float) -> None:
        assert self.command(SET_MODE, 1, GUIDED) == 0
        assert self.command(ARM, 1) == 0
        assert self.command(TAKEOFF, 0, 0, 0, math.nan, 0, 0, alt) == 0
        self.wait("LOCAL_POSITION_NED", 30.0, lambda m: abs(-m.z - alt) < 0.05)
        self.wait_sim(2.0)

    def upload(self, items: list[MavItem]) -> int:
        mav = self.conn.mav
        mav.mission_count_send(1, 1, len(items), 0)
        while True:
            # the vehicle asks again for an item whose request or reply was lost
            msg = self.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 30.0)
            if msg.get_type() == "MISSION_ACK":
                return msg.type
            it = items[msg.seq]
            mav.mission_item_int_send(1, 1, it.seq, it.frame, it.command, it.current,
                                      it.autocontinue, it.param1, it.param2, it.param3,
                                      it.param4, it.x, it.y, it.z, 0)

    def download(self) -> list:
        mav = self.conn.mav
        count = self.resend_until(lambda _n: mav.mission_request_list_send(1, 1, 0),
                                  "MISSION_COUNT").count
        out = []
        for seq in range(count):
            out.append(self.resend_until(
                lambda _n, s=seq: mav.mission_request_int_send(1, 1, s, 0),
                "MISSION_ITEM_INT", lambda m, s=seq: m.seq == s))
        mav.mission_ack_send(1, 1, 0, 0)
        return out

    def param_set(self, name: str, value: float) -> float:
        return self.resend_until(
            lambda _n: self.conn.mav.param_set_send(1, 1, name.encode(), value,
                                                    mavutil.mavlink.MAV_PARAM_TYPE_REAL32),
            "PARAM_VALUE", lambda m: m.param_id == name).param_value

    def stderr_text(self) -> str:
        return self.stderr_path.read_text() if self.stderr_path.exists() else ""

    def stop(self) -> int:
        stop_process(self.proc, 10.0)
        self.conn.close()
        return self.proc.returncode


def resend_until(send, wait, every_s: float = 1.5, timeout_s: float = 30.0):
    """``send(attempt)``, then ``wait(seconds)`` for the reply (AssertionError if none),
    sending again every ``every_s`` (wall) as a ground station retries a lost request or
    reply; the reply, or AssertionError after ``timeout_s``."""
    end = time.monotonic() + timeout_s
    attempt = 0
    while True:
        send(attempt)
        try:
            return wait(min(every_s, max(0.1, end - time.monotonic())))
        except AssertionError:
            if time.monotonic() >= end:
                raise
        attempt += 1


def square_items() -> list[MavItem]:
    return mission_to_mav_items(load_mission(ROOT / "missions" / "square.yaml"), HOME)
