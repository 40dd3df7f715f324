"""A running `autopilot --count N` process and one pymavlink connection on its shared
ground-station port, for the fleet's process tests.

The connection's ``udpin`` socket is the fleet's shared endpoint (``--out``); pymavlink
answers whichever vehicle it heard from last, so every command reaches some vehicle's
socket and the fleet routes it by target_system.  The SDK ports (``--sdk-out``) are a
free range; the listen ports are ephemeral.  ``Fleet(...)`` returns once every vehicle is
out of BOOT.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from autopilot.mission.geo import local_to_global  # noqa: E402
from autopilot.mission.model import Home  # noqa: E402
from gcs.cli.launch import stop as stop_process  # noqa: E402
from tests.support.autopilot_process import resend_until  # noqa: E402
from tests.support.gcs_vehicle import free_port_range, free_udp_port  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent.parent
SPEEDUP = 10.0
HOME = Home()
SPACING_M = 5.0
ARM, TAKEOFF, SET_MODE = 400, 22, 176
GUIDED, AUTO, LAND = 4, 3, 9
R = mavutil.mavlink


def vehicle_home(i: int) -> Home:
    lat, lon = local_to_global(0.0, i * SPACING_M, HOME)
    return Home(lat, lon, HOME.alt_m)


class Fleet:
    """A running ``autopilot --count N`` and one pymavlink connection on its shared port."""

    def __init__(self, tmp_path: Path, count: int = 3, *extra: str) -> None:
        self.port = free_udp_port()
        self.sdk_base = free_port_range(count)
        self.count = count
        self.params_file = tmp_path / "fleet.yaml"
        self.stderr_path = tmp_path / "fleet.err"
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}",
                                               source_system=255, source_component=190,
                                               dialect="ardupilotmega")
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 * 1024 * 1024)
        env = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1")
        err = self.stderr_path.open("w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "autopilot.cli", "--count", str(count), "--speedup",
             str(SPEEDUP), "--out", f"udpout:127.0.0.1:{self.port}", "--sdk-out",
             f"udpout:127.0.0.1:{self.sdk_base}", "--listen", "udpin:127.0.0.1:0",
             "--params", str(self.params_file), "--background-warmup", "none", *extra],
            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=err, text=True)
        err.close()
        self.sysids = list(range(1, count + 1))
        self.last: dict[int, dict[str, object]] = {s: {} for s in self.sysids}
        self.reached: dict[int, list[int]] = {s: [] for s in self.sysids}
        self.texts: dict[int, list[str]] = {s: [] for s in self.sysids}
        ready: set[int] = set()
        end = time.monotonic() + 120.0  # covers a compile on an empty cache
        while ready != set(self.sysids):
            assert time.monotonic() < end, f"not ready: {set(self.sysids) - ready}"
            msg = self.recv(0.5)
            if (msg is not None and msg.get_type() == "HEARTBEAT"
                    and msg.system_status != R.MAV_STATE_BOOT):
                ready.add(msg.get_srcSystem())
            assert self.proc.poll() is None, self.stderr_text()

    # -- receiving ------------------------------------------------------------------

    def recv(self, timeout: float = 0.1):
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is None or msg.get_srcSystem() not in self.last:
            return None
        sysid, kind = msg.get_srcSystem(), msg.get_type()
        self.last[sysid][kind] = msg
        if kind == "STATUSTEXT":
            self.texts[sysid].append(msg.text)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached[sysid].append(msg.seq)
        return msg

    def wait(self, sysid: int, kind, timeout: float = 10.0, cond=lambda m: True):
        kinds = (kind,) if isinstance(kind, str) else kind
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.recv(0.2)
            if (msg is not None and msg.get_srcSystem() == sysid and msg.get_type() in kinds
                    and cond(msg)):
                return msg
            assert self.proc.poll() is None, self.stderr_text()
        raise AssertionError(f"no {kinds} from sysid {sysid} within {timeout} s")

    def until(self, done, timeout: float, what: str) -> None:
        """Read telemetry until ``done()`` (a hang bound, not a pace check)."""
        end = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < end, what
            self.recv(0.2)
            assert self.proc.poll() is None, self.stderr_text()

    def read_from_all(self, name: str, timeout: float = 20.0) -> dict[int, float]:
        """A PARAM_REQUEST_READ of ``name`` to target 0 (sent once, to whichever vehicle's
        socket pymavlink answers): every vehicle's PARAM_VALUE, by sysid."""
        self.conn.mav.param_request_read_send(0, 0, name.encode(), -1)
        got: dict[int, float] = {}

        def all_answered() -> bool:
            for s in self.sysids:
                m = self.last[s].get("PARAM_VALUE")
                if m is not None and m.param_id == name:
                    got[s] = m.param_value
            return len(got) == len(self.sysids)
        self.until(all_answered, timeout, "not every vehicle answered the broadcast")
        return got

    def armed(self, sysid: int) -> bool:
        hb = self.last[sysid].get("HEARTBEAT")
        return bool(hb is not None and hb.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED)

    # -- sending --------------------------------------------------------------------

    def command(self, sysid: int, command: int, *params: float) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        ack = resend_until(  # a lost datagram: resend, as a ground station does
            lambda n: self.conn.mav.command_long_send(sysid, 1, command, min(n, 255), *p),
            lambda t: self.wait(sysid, "COMMAND_ACK", t, lambda m: m.command == command))
        return ack.result

    def upload(self, sysid: int, items) -> int:
        mav = self.conn.mav
        mav.mission_count_send(sysid, 1, len(items), 0)
        while True:
            # the vehicle asks again for an item whose request or reply was lost
            msg = self.wait(sysid, ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                            30.0, lambda m: m.target_system == 255)
            if msg.get_type() == "MISSION_ACK":
                return msg.type
            it = items[msg.seq]
            mav.mission_item_int_send(sysid, 1, it.seq, it.frame, it.command, it.current,
                                      it.autocontinue, it.param1, it.param2, it.param3,
                                      it.param4, it.x, it.y, it.z, 0)

    def stderr_text(self) -> str:
        return self.stderr_path.read_text() if self.stderr_path.exists() else ""

    def stop(self) -> int:
        stop_process(self.proc, 10.0)
        self.conn.close()
        return self.proc.returncode


