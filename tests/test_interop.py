"""Third-party clients fly the real `autopilot` process: MAVSDK (4.x) and MAVProxy.

Each test is skipped, with the reason, when its client is not installed
(``pip install -e '.[interop]'``).  The vehicle runs on free loopback ports
(``--out udpout:127.0.0.1:PORT``) so that tests never meet a vehicle on the default ports.
"""

from __future__ import annotations

import asyncio
import math
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.geo import global_to_local, local_to_global
from autopilot.mission.wpl_file import write_wpl
from autopilot.mission.yaml_file import load_mission
from gcs.cli.launch import stop as stop_process
from tests.support.gcs_vehicle import free_udp_port
from tests.support.interop import (
    HOME,
    ROOT,
    arm_when_ready,
    require_mavproxy,
    require_mavsdk,
    start_autopilot,
    stop,
)

pytestmark = pytest.mark.interop


async def test_mavsdk_uploads_arms_flies_and_finishes_a_mission():
    require_mavsdk()
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    port = free_udp_port()
    proc = start_autopilot(port)
    try:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(timeout_s=60.0)
            assert system is not None, "MAVSDK found no autopilot"
            mission, action = MissionAsync(system), ActionAsync(system)
            telemetry = TelemetryAsync(system)
            points = [(0.0, 0.0, 3.0), (4.0, 0.0, 3.0), (4.0, 4.0, 3.0), (0.0, 4.0, 3.0)]
            items = []
            for n, e, alt in points:
                lat, lon = local_to_global(n, e, HOME)
                items.append(MissionItem(latitude_deg=lat, longitude_deg=lon,
                                         relative_altitude_m=alt, speed_m_s=1.0,
                                         is_fly_through=False, acceptance_radius_m=0.3))
            await mission.upload_mission(MissionPlan(items))
            await mission.set_return_to_launch_after_mission(False)
            await arm_when_ready(action)
            await mission.start_mission()
            track = []
            end = time.monotonic() + 60.0
            finished = False
            while time.monotonic() < end and not finished:
                finished = await mission.is_mission_finished()
                pos = await telemetry.position()
                if math.isfinite(pos.latitude_deg):  # NaN until the first position
                    track.append(global_to_local(pos.latitude_deg, pos.longitude_deg, HOME)
                                 + (pos.relative_altitude_m,))
                await asyncio.sleep(0.05)
            assert finished, "is_mission_finished() never became true"
            progress = await mission.mission_progress()
            assert progress.current == progress.total == len(items)
            pos = await telemetry.position()
            n, e = global_to_local(pos.latitude_deg, pos.longitude_deg, HOME)
            assert math.dist((n, e, pos.relative_altitude_m), points[-1]) < 0.35
            # the track passed every waypoint
            for p in points[1:]:
                assert min(math.dist(q, p) for q in track) < 0.6, p
            assert await telemetry.armed()
    finally:
        assert stop(proc) == 0


class MavProxy:
    """mavproxy.py on a pipe: commands in, output lines out."""

    def __init__(self, port: int, workdir: Path) -> None:
        exe = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
        env = dict(os.environ, MAVLINK20="1")
        self.proc = subprocess.Popen(
            [sys.executable, exe, f"--master=udpin:127.0.0.1:{port}", "--no-state",
             "--default-modules=wp,mode,param,cmdlong,arm,misc,fence", "--mav20"],
            cwd=workdir, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip())

    def send(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, text: str, timeout: float = 30.0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            self.seen.append(line)
            if text in line:
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; output:\n" +
                             "\n".join(self.seen[-40:]))

    def close(self) -> None:
        stop_process(self.proc, 10.0)


def test_mavproxy_loads_lists_a_wpl_file_sets_a_mode_and_enables_the_fence(tmp_path):
    require_mavproxy()
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    items = mission_to_mav_items(load_mission(ROOT / "missions" / "square.yaml"), HOME,
                                 with_home_item=True)
    wpl = tmp_path / "square.waypoints"
    write_wpl(wpl, items, HOME)
    mp_port, check_port = free_udp_port(), free_udp_port()
    check = mavutil.mavlink_connection(f"udpin:127.0.0.1:{check_port}", source_system=254,
                                       dialect="ardupilotmega")
    proc = start_autopilot(mp_port, check_port, speedup=1.0)
    mp = MavProxy(mp_port, tmp_path)
    try:
        mp.expect("online system 1", 60.0)
        mp.expect("parameters", 30.0)  # "Received N parameters": the list protocol works
        mp.send(f"wp load {wpl}")
        mp.expect(f"Loaded {len(items)} waypoints")
        mp.expect("MISSION_ACK: TYPE_MISSION: ACCEPTED")
        mp.send("wp list")
        mp.expect(f"Requesting {len(items)} waypoints")
        listed = []
        while len(listed) < len(items):
            line = mp.expect(" auto=1")
            listed.append(line.split())
        commands = [int(parts[0]) for parts in listed]
        assert commands == [it.command for it in items]
        for parts, it in zip(listed[1:], items[1:], strict=True):
            assert int(parts[1]) == it.frame
            assert float(parts[4]) == pytest.approx(it.z, abs=1e-4)
        mp.send("mode GUIDED")
        mp.expect("Mode GUIDED")
        hb = check.recv_match(type="HEARTBEAT", blocking=True, timeout=30,
                              condition="HEARTBEAT.custom_mode == 4")
        assert hb is not None and hb.custom_mode == 4
        # `fence enable` is MAV_CMD_DO_FENCE_ENABLE: the vehicle sets FENCE_ENABLE and,
        # with its fence on, streams FENCE_STATUS (seen on the other link)
        check.recv_match(type="HEARTBEAT", blocking=True, timeout=30)
        assert check.recv_match(type="FENCE_STATUS", blocking=True, timeout=3) is None
        mp.send("fence enable")
        assert check.recv_match(type="FENCE_STATUS", blocking=True, timeout=30) is not None
    finally:
        mp.close()
        check.close()
        assert stop(proc) == 0
