"""MAVSDK flies a QGroundControl .plan with a geofence and rally points: its own importer
(``mission_raw.import_qgroundcontrol_mission``), then ``upload_mission``,
``upload_geofence`` and ``upload_rally_points`` against the real `autopilot` process.
Skipped without MAVSDK-Python 4.x, as the other interop tests."""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from autopilot.mission.areas import FenceCircle, FencePolygon, Geofence, RallyPoint
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.geo import global_to_local
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission
from autopilot.mission.plan_file import write_plan
from tests.support.gcs_vehicle import free_udp_port
from tests.support.interop import HOME, arm_when_ready, require_mavsdk, start_autopilot, stop

pytestmark = pytest.mark.interop


async def test_mavsdk_imports_a_plan_uploads_mission_fence_rally_and_flies_it(tmp_path):
    """MAVSDK's own .plan importer, then mission_raw's three uploads; the fence is on."""
    require_mavsdk()
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    plan_mission = Mission("fenced", (Takeoff(3.0), Waypoint(4.0, 0.0, 3.0),
                                      Waypoint(4.0, 4.0, 3.0), Land()), speed_m_s=1.0)
    fence = Geofence((FencePolygon(((-20.0, -20.0), (-20.0, 20.0), (20.0, 20.0),
                                    (20.0, -20.0))),),
                     (FenceCircle(-10.0, -10.0, 3.0, inclusion=False),))
    rally = (RallyPoint(2.0, 2.0, 5.0),)
    path = tmp_path / "fenced.plan"
    write_plan(path, mission_to_mav_items(plan_mission, HOME, with_home_item=True), HOME,
               fence=fence, rally=rally)
    port = free_udp_port()
    proc = start_autopilot(port)
    try:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(timeout_s=60.0)
            assert system is not None, "MAVSDK found no autopilot"
            raw, action = MissionRawAsync(system), ActionAsync(system)
            telemetry, param = TelemetryAsync(system), ParamAsync(system)
            data = await raw.import_qgroundcontrol_mission(str(path))
            assert len(data.geofence_items) == 5  # 4 vertices and a circle
            assert len(data.rally_items) == 1
            await raw.upload_mission(data.mission_items)
            await raw.upload_geofence(data.geofence_items)
            await raw.upload_rally_points(data.rally_items)
            fence_back = await raw.download_geofence()
            assert [i.command for i in fence_back] == [5001] * 4 + [5004]
            rally_back = await raw.download_rallypoints()
            assert [(i.command, round(i.z, 3)) for i in rally_back] == [(5100, 5.0)]
            await param.set_param_int("FENCE_ENABLE", 1)
            assert await param.get_param_int("FENCE_ENABLE") == 1
            await arm_when_ready(action)
            await raw.start_mission()
            end = time.monotonic() + 90.0
            landed = False
            while time.monotonic() < end and not landed:
                landed = await raw.is_mission_finished() and not await telemetry.armed()
                await asyncio.sleep(0.1)
            assert landed, "the mission did not end on the ground"
            pos = await telemetry.position()
            n, e = global_to_local(pos.latitude_deg, pos.longitude_deg, HOME)
            assert math.hypot(n - 4.0, e - 4.0) < 0.5  # landed at the last waypoint
    finally:
        assert stop(proc) == 0
