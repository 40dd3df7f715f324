"""FleetLink: several real vehicles (in-process, distinct sysids) on one GCS port over a
fake transport, on fake time or the wall clock: the link, the app and the headless
`gcs vehicles`, `--sysid` and `gcs fly FLEET.yaml`."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from textual.widgets import Label

from autopilot.mission.interchange import load_any_mission
from gcs.cli.main import main
from gcs.files.flight_log import load_tlog_track
from gcs.link.events import FleetEvent, LogEvent, SnapshotEvent
from gcs.link.fleet_link import FleetLink
from gcs.ui.app import GcsApp
from tests.support.gcs_app_pilot import MISSIONS, SIZE, press, text_of, wait_until
from tests.support.gcs_fake_links import FakeTransport, FleetTransport
from tests.support.gcs_real_vehicle import LinkVehicle, ideal_vehicle

R = mavlink2
SQUARE = "missions/square.yaml"
FLY_SPEEDUP = 10.0
"""Simulated seconds per wall second of the vehicles `gcs fly` flies (the square ~45 s)."""


def vehicle_at(sysid: int, north_m: float = 0.0, east_m: float = 0.0, alt_m: float = 0.0,
               speedup: float = 1.0) -> LinkVehicle:
    """The real vehicle ``sysid`` at rest at (``north_m``, ``east_m``), ``alt_m`` up."""
    return LinkVehicle(ideal_vehicle(north_m, east_m, alt_m), speedup, sysid)


class FleetRig:
    """A FleetLink and real vehicles (sysids ``ids``, at ``at[sysid]`` = (north, east,
    alt) m, else at home) on one fake clock."""

    def __init__(self, ids=(1, 2, 3), tmp_path=None, at=None) -> None:
        self.vehicles = {i: vehicle_at(i, *(at or {}).get(i, ())) for i in ids}
        self.transport = FleetTransport(list(self.vehicles.values()))
        self.now = 0.0
        tlog = tmp_path / "fleet.tlog" if tmp_path is not None else None
        self.fleet = FleetLink(transport=self.transport, tlog_path=tlog,
                               clock=lambda: self.now, wall_clock=lambda: 1.7e9 + self.now)
        self.events: list = []
        self.fleet.subscribe(self.events.append)

    def run(self, seconds: float, dt: float = 0.01) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + dt, 9)
            self.transport.now = self.now
            for v in list(self.transport.vehicles.values()):
                v.step(self.now)
            self.fleet.step()

    def until(self, predicate, limit_s: float = 20.0) -> None:
        """Run (fake time) until ``predicate()``; fail after ``limit_s`` of it."""
        end = self.now + limit_s
        while not predicate():
            assert self.now < end, "never happened"
            self.run(0.01)

    def armed(self) -> list[bool]:
        return [v.vehicle.armed for v in self.vehicles.values()]

    def commands_to(self, sysid: int, command: int) -> list:
        return [m for m in self.vehicles[sysid].commands if m.command == command]


@pytest.fixture
def rig() -> FleetRig:
    r = FleetRig()
    r.run(0.3)
    return r


def test_every_vehicle_is_seen_and_the_first_is_active(rig):
    assert rig.fleet.vehicles == (1, 2, 3)
    assert rig.fleet.active_sysid == 1
    snaps = rig.fleet.snapshots()
    assert sorted(snaps) == [1, 2, 3]
    assert all(s.connected and s.sysid == k for k, s in snaps.items())
    assert rig.fleet.snapshot().sysid == 1  # the VehicleLink surface is the active one's
    fleet_events = [e for e in rig.events if isinstance(e, FleetEvent)]
    assert fleet_events and [s.sysid for s in fleet_events[-1].snapshots] == [1, 2, 3]
    assert all(e.snapshot.sysid in (None, 1) for e in rig.events
               if isinstance(e, SnapshotEvent))


def test_each_vehicle_gets_its_own_gcs_heartbeat(rig):
    rig.run(2.0)
    for sysid in (1, 2, 3):
        hbs = [m for m in rig.vehicles[sysid].received if m.get_type() == "HEARTBEAT"]
        assert len(hbs) >= 2 and hbs[0].type == R.MAV_TYPE_GCS


def test_commands_go_to_the_active_vehicle_only(rig):
    h = rig.fleet.arm()
    rig.until(lambda: h.done)  # vehicle 1's ACK: after a stray ARM would have come
    assert h.accepted and rig.armed() == [True, False, False]
    arm = R.MAV_CMD_COMPONENT_ARM_DISARM
    assert [m.target_system for m in rig.commands_to(1, arm)] == [1]
    rig.fleet.select(3)
    assert rig.fleet.active_sysid == 3
    h = rig.fleet.arm()
    rig.until(lambda: h.done)
    assert h.accepted and rig.armed() == [True, False, True]
    assert not rig.commands_to(2, arm)
    assert [m.target_system for m in rig.commands_to(3, arm)] == [3]
    assert any(isinstance(e, LogEvent) and e.text == "active vehicle: 3" for e in rig.events)


def test_upload_goes_to_the_chosen_vehicle_only(rig):
    rig.fleet.select(2)
    handle = rig.fleet.upload_mission(load_any_mission(SQUARE))
    rig.until(lambda: handle.done)  # after a stray upload to another would have begun
    assert handle.ok, handle.error
    assert [bool(v.missions.items) for v in rig.vehicles.values()] == [False, True, False]
    assert rig.fleet.plan is not None and rig.fleet.vehicle(1).plan is None
    counts = [m for v in (1, 3) for m in rig.vehicles[v].received
              if m.get_type() == "MISSION_COUNT"]
    assert not counts


def test_to_all_sends_each_vehicle_its_own_command(rig):
    results = rig.fleet.for_all(lambda link: link.arm())
    rig.until(lambda: all(h.done for h in results.values()))
    assert sorted(results) == [1, 2, 3] and all(h.accepted for h in results.values())
    assert rig.armed() == [True, True, True]
    arm = R.MAV_CMD_COMPONENT_ARM_DISARM
    for sysid in (1, 2, 3):
        assert [m.target_system for m in rig.commands_to(sysid, arm)] == [sysid]
    logs = [e.text for e in rig.events if isinstance(e, LogEvent)]
    assert any(t.startswith("[2] ") and "arm" in t for t in logs)


def test_a_late_vehicle_joins_and_gcs_heartbeats_do_not_count():
    r = FleetRig(ids=(7,))
    r.run(0.3)
    other_gcs = R.MAVLink(None, srcSystem=250, srcComponent=190)
    v = r.vehicles[7]
    sent_at = r.now
    v.outbox.append(v.parser.parse_buffer(other_gcs.heartbeat_encode(
        R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(other_gcs))[0])
    seven = r.fleet.vehicle(7)  # vehicle 7's next heartbeat comes after that one:
    r.until(lambda: seven.state.last_heartbeat_s > sent_at)
    assert r.fleet.vehicles == (7,)
    late = vehicle_at(9)
    r.vehicles[9] = late
    r.transport.add(late)
    r.run(0.3)
    assert r.fleet.vehicles == (7, 9) and r.fleet.active_sysid == 7
    assert r.fleet.select_next() == 9
    assert r.fleet.select_next() == 7


def test_one_vehicle_behaves_as_a_lone_link():
    vehicle = LinkVehicle()
    transport = FakeTransport(vehicle)
    now = [0.0]
    fleet = FleetLink(transport=transport, clock=lambda: now[0])
    for _ in range(30):
        now[0] += 0.01
        transport.now = now[0]
        vehicle.step(now[0])
        fleet.step()
    snap = fleet.fresh_snapshot()
    assert snap.connected and snap.sysid == 1
    assert fleet.vehicles == (1,)
    assert any(m.get_type() == "HEARTBEAT" for m in vehicle.received)


def test_tlog_holds_every_vehicle_and_tracks_split_by_sysid(tmp_path):
    r = FleetRig(ids=(1, 2), tmp_path=tmp_path, at={2: (5.0, 0.0)})
    r.run(0.5)
    r.fleet.stop()
    one = load_tlog_track(tmp_path / "fleet.tlog", sysid=1)
    two = load_tlog_track(tmp_path / "fleet.tlog", sysid=2)
    assert len(one.t_s) and len(two.t_s)
    assert one.pos_ned[:, 0].max() == 0.0 and two.pos_ned[:, 0].min() == 5.0


# ---- the app: the vehicle list, the active vehicle, uploads to it only ---------------


@pytest.fixture
def live_fleet():
    """A started FleetLink over three real vehicles (sysids 1-3, sysid m north) it
    steps on the wall clock, as three vehicles streaming to one GCS port."""
    vehicles = [vehicle_at(i, float(i)) for i in (1, 2, 3)]
    fleet = FleetLink(transport=FleetTransport(vehicles, clock=time.monotonic))
    fleet.start()
    yield {v.sysid: v for v in vehicles}, fleet
    fleet.stop()


async def test_app_lists_three_vehicles_switches_and_uploads_to_the_chosen_one(live_fleet):
    vehicles, fleet = live_fleet
    app = GcsApp(fleet, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        panel = f.fleet_panel
        await wait_until(pilot, lambda: panel.display and panel.sysids == [1, 2, 3],
                         "three vehicles listed", detail=lambda: panel.sysids)
        rows = text_of(panel).splitlines()
        assert rows[1].startswith("▶   1 ") and rows[2].startswith("    2 ")
        assert "STABILIZE" in rows[3] and "disarm" in rows[3]
        await wait_until(pilot, lambda: len(f.plot.others) == 2, "two others on the plot")
        assert sorted(f.plot.others) == [2, 3]
        await press(app, pilot, "v")
        await wait_until(pilot, lambda: fleet.active_sysid == 2
                         and f.link_panel.snapshot.sysid == 2
                         and text_of(panel).splitlines()[2].startswith("▶   2 "),
                         "vehicle 2 active", detail=lambda: text_of(panel))
        await wait_until(pilot, lambda: sorted(f.plot.others) == [1, 3], "1 and 3 the others")
        missions = f.mission_panel
        missions.query_one("#mission-files").highlighted = [
            p.name for p in missions.files].index("square.yaml")
        await wait_until(pilot, lambda: missions.selected_path is not None
                         and missions.selected_path.name == "square.yaml", "square selected")
        await press(app, pilot, "u")
        status = missions.query_one("#mission-status", Label)
        await wait_until(pilot, lambda: "upload done" in text_of(status),
                         "the upload done", detail=lambda: text_of(status))
        assert [bool(v.missions.items) for v in vehicles.values()] == [False, True, False]
        assert fleet.vehicle(2).plan is not None and fleet.vehicle(1).plan is None
        await press(app, pilot, "a")
        await wait_until(pilot, lambda: vehicles[2].vehicle.armed, "vehicle 2 armed")
        assert not vehicles[1].vehicle.armed and not vehicles[3].vehicle.armed
        await press(app, pilot, "L")  # land all: each vehicle gets its own NAV_LAND
        land = R.MAV_CMD_NAV_LAND
        await wait_until(pilot, lambda: all(
            any(m.command == land for m in v.commands) for v in vehicles.values()),
            "NAV_LAND to every vehicle")
        for sysid, v in vehicles.items():
            assert {m.target_system for m in v.commands if m.command == land} == {sysid}
        assert "fleet_square.yaml" not in [p.name for p in missions.files]


async def test_one_vehicle_shows_no_vehicle_list():
    vehicle = LinkVehicle()
    fleet = FleetLink(transport=FleetTransport([vehicle], clock=time.monotonic))
    fleet.start()
    try:
        app = GcsApp(fleet, MISSIONS)
        async with app.run_test(size=SIZE) as pilot:
            f = app.flight
            await wait_until(pilot, lambda: "CONNECTED" in text_of(f.link_panel), "CONNECTED")
            await wait_until(pilot, lambda: "1/1" in text_of(f.link_panel), "one vehicle")
            assert not f.fleet_panel.display
            await press(app, pilot, "A")      # the fleet keys act only with several vehicles
            await press(app, pilot, "d")      # a marker: disarm, sent after anything "A" sent
            disarm = R.MAV_CMD_COMPONENT_ARM_DISARM
            await wait_until(pilot, lambda: any(
                m.command == disarm and m.param1 == 0 for m in vehicle.commands), "disarm")
            assert not any(m.command == disarm and m.param1 == 1 for m in vehicle.commands)
            assert not vehicle.vehicle.armed
    finally:
        fleet.stop()


# ---- headless: `gcs vehicles`, `--sysid`, `gcs fly FLEET.yaml` -----------------------


@pytest.fixture
def fake_port(monkeypatch):
    """`gcs` commands open a FleetLink over these real vehicles (wall clock), not UDP."""
    vehicles: list[LinkVehicle] = []

    def open_fake(url, tlog, key):
        link = FleetLink(url, transport=FleetTransport(vehicles, clock=time.monotonic),
                         tlog_path=tlog)
        link.start()
        return link

    import gcs.cli.headless
    import gcs.cli.headless_fleet

    monkeypatch.setattr(gcs.cli.headless, "open_fleet_link", open_fake)
    monkeypatch.setattr(gcs.cli.headless_fleet, "open_fleet_link", open_fake)
    return vehicles


def test_gcs_vehicles_lists_what_it_hears(fake_port, capsys):
    fake_port += [vehicle_at(i, float(i), 2.0, 1.0) for i in (3, 1, 2)]  # on 1 m stands
    assert main(["vehicles", "--listen-s", "1.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["vehicles"]
    assert [r["sysid"] for r in rows] == [1, 2, 3]
    assert all(r["mode"] == "STABILIZE" and r["armed"] is False for r in rows)
    assert rows[1]["pos_ned"] == [2.0, 2.0, -1.0] and rows[1]["alt_m"] == 1.0
    fake_port[:] = [vehicle_at(i) for i in (3, 1, 2)]
    assert main(["vehicles", "--listen-s", "1.5"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split()[:3] == ["sysid", "mode", "armed"] and len(table) == 4
    assert table[2].split()[:3] == ["2", "STABILIZE", "disarmed"]


def test_gcs_vehicles_without_any_is_an_error(fake_port, capsys):
    assert main(["vehicles", "--listen-s", "0.2"]) == 2
    assert "no vehicle heartbeat" in capsys.readouterr().err


def test_upload_with_sysid_goes_to_that_vehicle(fake_port, capsys):
    fake_port += [vehicle_at(i) for i in (1, 2, 3)]
    assert main(["upload", SQUARE, "--sysid", "3"]) == 0, capsys.readouterr().err
    assert [bool(v.missions.items) for v in fake_port] == [False, False, True]
    fake_port[:] = [vehicle_at(i) for i in (1, 2, 3)]
    assert main(["upload", SQUARE, "--sysid", "9", "--connect-timeout", "1.5"]) == 2
    err = capsys.readouterr().err
    assert "no heartbeat from vehicle sysid 9" in err and "vehicles heard: 1, 2, 3" in err


def fleet_file(tmp_path, offsets=(0.0, 0.5, 1.0)) -> str:
    lines = ["version: 1", "name: three", "vehicles:"]
    for sysid, offset in zip((1, 2, 3), offsets, strict=True):
        lines.append(f"  - {{sysid: {sysid}, mission: {Path(SQUARE).resolve()}, "
                     f"start_offset_s: {offset}}}")
    path = tmp_path / "three.yaml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_gcs_fly_flies_a_fleet_file(fake_port, tmp_path, capsys):
    fake_port += [vehicle_at(i, speedup=FLY_SPEEDUP) for i in (1, 2, 3)]
    tlog = tmp_path / "fleet.tlog"
    code = main(["fly", fleet_file(tmp_path), "--json", "--tlog", str(tlog)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    out = json.loads(captured.out)
    assert out["fleet"] == "three" and out["completed"] is True
    assert [v["sysid"] for v in out["vehicles"]] == [1, 2, 3]
    assert all(v["completed"] and v["mission"] == "square" for v in out["vehicles"])
    assert [v["start_offset_s"] for v in out["vehicles"]] == [0.0, 0.5, 1.0]
    assert all(len(v.missions.items) == 7 for v in fake_port)
    # Each starts its offset of vehicle seconds after the first start, not before (less
    # 0.05 s for the GCS's estimate of the vehicles' clocks); later by the GCS's polling
    # (0.02 s of wall time, 0.2 s of vehicle time here) and the machine's load: up to one
    # wall second allowed.
    starts = [v.mission_starts[0] for v in fake_port]
    for start, offset in zip(starts[1:], (0.5, 1.0), strict=True):
        assert offset - 0.05 <= start - starts[0] <= offset + FLY_SPEEDUP * 1.0, starts


def test_fleet_errors_before_anything_is_sent(fake_port, tmp_path, capsys):
    fake_port += [vehicle_at(i) for i in (1, 2)]
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicles:\n  - {sysid: 1, mission: missing.yaml}\n")
    assert main(["fly", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"gcs: {bad}: vehicle 1: key 'mission': ") and "file not found" in err
    assert all(not v.received for v in fake_port)
    assert main(["fly", fleet_file(tmp_path), "--connect-timeout", "0.5"]) == 2
    assert "no heartbeat from vehicle sysid 3" in capsys.readouterr().err
    assert all(not v.missions.items for v in fake_port)


def test_plot_places_other_vehicles_by_their_homes():
    from autopilot.mission.geo import local_to_global
    from autopilot.mission.model import Home
    from gcs.protocol.vehicle_state import Snapshot
    from gcs.ui.widgets.track_plot import TrackPlot

    home = (47.397742, 8.545594, 488.0)
    lat, lon = local_to_global(0.0, 10.0, Home(*home))  # 10 m east of vehicle 1's home
    snaps = (Snapshot(sysid=1, home=home, pos_ned=(1.0, 0.0, -2.0)),
             Snapshot(sysid=2, home=(lat, lon, 488.0), pos_ned=(2.0, 1.0, -3.0)),
             Snapshot(sysid=3, home=None, pos_ned=(-4.0, 0.0, 0.0)))
    plot = TrackPlot()
    plot.on_track_plot_fleet(TrackPlot.Fleet(FleetEvent(snaps, active=1)))
    assert sorted(plot.others) == [2, 3]
    east, north = plot.others[2][-1]
    assert east == pytest.approx(11.0, abs=1e-3) and north == pytest.approx(2.0, abs=1e-3)
    assert plot.others[3][-1] == (0.0, -4.0)  # no home known: its own local frame
    plot.on_track_plot_fleet(TrackPlot.Fleet(FleetEvent(snaps, active=2)))
    assert sorted(plot.others) == [1, 3]
    assert plot.others[1][-1][0] == pytest.approx(-10.0, abs=1e-3)
