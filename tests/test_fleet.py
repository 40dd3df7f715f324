"""A fleet in one process, state-machine level: ``FleetLoop`` with a fake clock and fake
links (routing by target_system, copies, one clock, bounded slices, shared readiness),
the fleet's options and endpoints, and its parameter file (one section per sysid)."""

from __future__ import annotations

import argparse
import math
import socket
from collections import Counter

import pytest
import yaml

from autopilot.cli.fleet import FleetLoop, sysids_text
from autopilot.cli.options import OptionError
from autopilot.cli.run_app import build_app
from autopilot.cli.run_endpoints import fleet_endpoints, sdk_ports_left_out
from autopilot.cli.run_options import build_parser
from autopilot.control.gains import default_gains
from autopilot.flight.flight import Flight
from autopilot.mavlink.param_file import ParamFileError, ParamSections, load_param_sections
from autopilot.mavlink.params_table import param_specs
from autopilot.mission.geo import global_to_local
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle
from tests.support.fleet_fakes import GCS_PEER, M, acks, arm, decoded, member
from tests.support.gcs_vehicle import free_port_range, free_udp_port
from tests.support.realtime_fakes import Clock, StandInReadiness


def fleet(n: int = 3, readiness=None, console=None):
    clock = Clock()
    pairs = [member(i + 1, clock, readiness) for i in range(n)]
    loop = FleetLoop([m for m, _ in pairs], 1.0, clock=clock, wait=lambda t: None,
                     readiness=readiness, console=console)
    return loop, [links for _, links in pairs], clock


# -- routing ----------------------------------------------------------------------------

def test_a_message_for_one_sysid_reaches_that_vehicle_only_whichever_socket_got_it():
    loop, links, clock = fleet()
    loop.run_pass()
    links[0].incoming.append((GCS_PEER, arm(2)))  # pymavlink answers the last sender
    clock.t += 0.1
    loop.run_pass()
    vehicles = [m.vehicle for m in loop.members]
    assert [v.armed for v in vehicles] == [False, True, False]
    assert [len(acks(lk)) for lk in links] == [0, 1, 0]  # answered by sysid 2 itself
    assert links[1].sent[-1][0] == GCS_PEER  # to the same peer key: the shared port
    assert loop.stats.routed == 1


def test_target_zero_and_untargeted_messages_reach_every_vehicle():
    loop, links, clock = fleet()
    loop.run_pass()
    fed: list[int] = []
    for m in loop.members:
        m.vehicle.gcs_heartbeat = lambda t, s=m.protocol.sysid: fed.append(s)
    links[2].incoming.append((GCS_PEER, arm(0)))
    links[1].incoming.append((GCS_PEER, decoded("heartbeat_encode", M.MAV_TYPE_GCS,
                                                M.MAV_AUTOPILOT_INVALID, 0, 0, 0)))
    clock.t += 0.1
    loop.run_pass()
    assert all(m.vehicle.armed for m in loop.members)
    assert [len(acks(lk)) for lk in links] == [1, 1, 1]
    # the GCS heartbeat fed every vehicle's failsafe, though one socket got it
    assert sorted(fed) == [1, 2, 3]
    assert loop.stats.broadcasts == 2


def test_a_target_outside_the_fleet_stays_with_the_vehicle_that_got_it():
    loop, links, clock = fleet()
    loop.run_pass()
    links[1].incoming.append((GCS_PEER, arm(9)))
    loop.run_pass()
    assert not any(m.vehicle.armed for m in loop.members)  # nobody is 9; 2 ignores it
    assert loop.stats.routed == 0


def test_copies_sent_to_every_vehicle_are_handled_once_a_resend_again():
    loop, links, clock = fleet()
    loop.run_pass()
    msg = decoded("param_request_read_encode", 2, 1, b"CTRL_TYPE", -1)
    for lk in links:  # QGroundControl writes each message to every address it knows
        lk.incoming.append((GCS_PEER, msg))
    loop.run_pass()
    values = [m for _p, m in links[1].also if m.get_type() == "PARAM_VALUE"]
    assert len(values) == 1 and loop.stats.copies == 2
    links[0].incoming.append((GCS_PEER, msg))  # the same bytes on the first socket: a resend
    clock.t += 0.1
    loop.run_pass()
    values = [m for _p, m in links[1].also if m.get_type() == "PARAM_VALUE"]
    assert len(values) == 2


def test_datagrams_from_the_fleets_own_sockets_are_dropped():
    loop, links, clock = fleet(2)
    loop._own = frozenset({("127.0.0.1", 40000)})
    links[0].incoming.append(((1, ("127.0.0.1", 40000)), arm(0)))
    loop.run_pass()
    assert not any(m.vehicle.armed for m in loop.members) and loop.stats.own_echoes == 1


# -- one clock, bounded slices ----------------------------------------------------------

def test_every_vehicle_runs_on_one_clock_with_its_own_stream_slots():
    loop, links, clock = fleet()
    loop.run_pass()
    for _ in range(10):
        clock.t += 0.1
        loop.run_pass()
    assert all(m.vehicle.t_s == pytest.approx(1.0) for m in loop.members)
    for lk in links:
        counts = Counter(m.get_type() for m in lk.broadcasts)
        assert counts["ATTITUDE"] == 21 and counts["HEARTBEAT"] == 2
    assert loop.next_wake(clock.t) == pytest.approx(100.0 + 1.05)


def test_slices_interleave_so_a_busy_vehicle_cannot_starve_the_others():
    loop, links, clock = fleet()
    order: list[tuple[int, float]] = []
    for i, m in enumerate(loop.members):
        step = m.vehicle.step

        def spy(t, i=i, step=step):
            order.append((i, round(t, 3)))
            step(t)
        m.vehicle.step = spy
    loop.members[1].protocol.streams.set_interval("ATTITUDE", 10_000)  # 100 Hz
    loop.run_pass()
    order.clear()
    clock.t += 0.2
    loop.run_pass()
    times = [t for _i, t in order]
    assert times == sorted(times)  # in simulated-time order: nobody runs ahead
    per = Counter(i for i, _t in order)
    assert per[0] == per[2] == 4 and per[1] == 20  # each in its own slots


def test_a_slow_pass_drops_the_backlog_for_every_vehicle_alike():
    loop, links, clock = fleet()
    loop.run_pass()
    clock.t += 10.0
    loop.run_pass()
    assert all(m.vehicle.t_s == pytest.approx(loop.max_catchup_s) for m in loop.members)
    assert loop.stats.resyncs == 1
    clock.t += 0.1
    loop.run_pass()
    assert all(m.vehicle.t_s == pytest.approx(loop.max_catchup_s + 0.1)
               for m in loop.members)


def test_shared_readiness_boots_every_vehicle_and_the_console_says_it_once():
    console: list[str] = []
    readiness = StandInReadiness()
    loop, links, clock = fleet(3, readiness, console.append)
    readiness.links = links[0]
    readiness.lines.append("kernel run   paper pid     14.1 s compiled")
    loop.run_pass()
    assert not any(m.vehicle.ready for m in loop.members)
    readiness.ready.add("pid")
    clock.t += 0.1
    loop.run_pass()
    clock.t += 0.1
    loop.run_pass()
    assert all(m.vehicle.ready for m in loop.members)
    assert console == ["autopilot: kernel run   paper pid     14.1 s compiled",
                       "autopilot: kernels ready in 14.2 s (sysids 1-3)"]
    assert sysids_text([5, 1, 3]) == "sysids 1, 3, 5" and sysids_text([4]) == "sysid 4"


# -- options and endpoints --------------------------------------------------------------

def args_of(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


def test_fleet_endpoints_follow_px4_and_out_replaces_only_the_shared_one():
    plans = fleet_endpoints(args_of("--count", "3"))
    assert [[e.url for e in p] for p in plans] == [
        ["udpout:127.0.0.1:14550", f"udpout:127.0.0.1:{14540 + i}",
         f"udpin:127.0.0.1:{14560 + i}"] for i in range(3)]
    plans = fleet_endpoints(args_of("--count", "2", "--out", "udpout:10.0.0.9:14550",
                                    "--listen", "udpin:127.0.0.1:0", "--sdk-out", "none"))
    assert [[e.url for e in p] for p in plans] == [
        ["udpout:10.0.0.9:14550", "udpin:127.0.0.1:0"]] * 2
    eleven = fleet_endpoints(args_of("--count", "11"))
    assert [e.url for e in eleven[10]] == ["udpout:127.0.0.1:14550",
                                           "udpin:127.0.0.1:14570"]  # SDK port = GCS port
    args = args_of("--count", "100")
    plans = fleet_endpoints(args)  # SDK ports 14560.. are listen ports: left out
    assert [e.url for e in plans[19]][1] == "udpout:127.0.0.1:14559"
    assert [e.url for e in plans[20]] == ["udpout:127.0.0.1:14550", "udpin:127.0.0.1:14580"]
    (warning,) = sdk_ports_left_out(args, plans)
    assert "vehicles 20..99" in warning and "14560..14639" in warning
    twenty = args_of("--count", "20")
    assert not sdk_ports_left_out(twenty, fleet_endpoints(twenty))
    for argv, words in ((("--listen", "udpin:127.0.0.1:1", "--listen", "udpin:127.0.0.1:2"),
                         "one URL"),
                        (("--sdk-out", "udpin:127.0.0.1:5"), "want udpout"),
                        (("--listen", "udpin:127.0.0.1:65535"), "beyond 65535")):
        with pytest.raises(OptionError, match=words):
            fleet_endpoints(args_of("--count", "3", *argv))


@pytest.mark.parametrize("argv, words", [
    (("--count", "0"), "--count must be 1..255"),
    (("--count", "300"), "--count must be 1..255"),
    (("--count", "3", "--sysid", "249"), "249..251"),
    (("--count", "2", "--sysid", "0"), "1..250"),
    (("--sdk-out", "udpout:127.0.0.1:9"), "for a fleet"),
])
def test_bad_fleet_options_are_refused_before_any_socket(argv, words):
    with pytest.raises(OptionError, match=words):
        build_app(args_of(*argv), list(argv))


def fleet_argv(tmp_path, base: int, *extra: str) -> list[str]:
    return ["--count", "3", "--out", f"udpout:127.0.0.1:{free_udp_port()}",
            "--sdk-out", "none",
            "--listen", f"udpin:127.0.0.1:{base}", "--background-warmup", "none", *extra]


def test_a_port_in_use_names_the_vehicle_and_closes_every_socket_opened(tmp_path):
    base = free_port_range(3)
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", base + 1))  # vehicle 1's listen port: another fleet's
    try:
        argv = fleet_argv(tmp_path, base)
        with pytest.raises(OptionError, match=rf"vehicle 1 \(sysid 2\).*{base + 1}"):
            build_app(args_of(*argv), argv)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
            again.bind(("127.0.0.1", base))  # vehicle 0's socket was closed again
    finally:
        blocker.close()


def test_the_fleet_app_has_homes_east_sysids_and_one_banner_line_each(tmp_path):
    base = free_port_range(3)
    argv = fleet_argv(tmp_path, base, "--sysid", "4", "--spacing-m", "7")
    app = build_app(args_of(*argv), argv)
    try:
        assert [v.sysid for v in app.vehicles] == [4, 5, 6]
        assert [v.protocol.params.value("SYSID_THISMAV") for v in app.vehicles] == [4, 5, 6]
        home = Home()
        for i, v in enumerate(app.vehicles):
            north, east = global_to_local(v.home.lat_deg, v.home.lon_deg, home)
            assert north == pytest.approx(0.0, abs=1e-6) and east == pytest.approx(7.0 * i)
            assert v.vehicle.home == v.home
        lines = app.banner.splitlines()
        assert len(lines) == 4 and "fleet of 3" in lines[0]
        assert "sysid 5 " in lines[2] and f"udpin:127.0.0.1:{base + 1}" in lines[2]
        assert isinstance(app.loop, FleetLoop) and len(app.loop.members) == 3
    finally:
        app.close()


# -- parameters: one section per sysid --------------------------------------------------

def test_sections_round_trip_and_keep_the_sections_of_other_sysids(tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text("sysid_9:\n  WPNAV_SPEED: 300\nsysid_1:\n  WPNAV_SPEED: 150\n")
    store = ParamSections(path)
    specs = param_specs(Flight().gains, "pid", Vehicle(Flight()).settings)
    assert store.values(1, specs) == {"WPNAV_SPEED": 150.0}
    assert store.values(2, specs) == {}
    assert store.flush() == set()  # nothing changed: nothing written
    store.put(2, {"WPNAV_SPEED": 175.0, "PID_X_KP": 0.5})
    assert store.flush() == {2}
    data = yaml.safe_load(path.read_text())
    assert list(data) == ["sysid_1", "sysid_2", "sysid_9"]
    assert data["sysid_9"] == {"WPNAV_SPEED": 300} and data["sysid_2"]["PID_X_KP"] == 0.5
    assert load_param_sections(path)[2] == {"WPNAV_SPEED": 175, "PID_X_KP": 0.5}
    with pytest.raises(ValueError):
        store.put(3, {"PID_X_KP": math.nan})
        store.flush()
    assert yaml.safe_load(path.read_text()) == data  # left untouched


@pytest.mark.parametrize("text, words", [
    ("WPNAV_SPEED: 150\n", "flat NAME: value file"),
    ("sysid_1: [1, 2]\n", "mapping"),
    ("- 1\n", "sections"),
])
def test_a_fleet_refuses_a_flat_or_malformed_file(tmp_path, text, words):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ParamFileError, match=words):
        ParamSections(path)


def test_one_vehicles_gains_section_leaves_the_next_vehicles_gains_shipped(tmp_path):
    # The fleet reads the gains files once and every vehicle starts from what was read:
    # vehicle 1's section must not become vehicle 2's starting point.
    path = tmp_path / "fleet.yaml"
    path.write_text("sysid_1:\n  PID_X_KP: 3.25\n")
    argv = fleet_argv(tmp_path, free_port_range(3), "--params", str(path))
    app = build_app(args_of(*argv), argv)
    try:
        shipped = default_gains("pid").get("x", "kp")
        kp = [v.vehicle.flight.gains["pid"].get("x", "kp") for v in app.vehicles]
        assert kp == [3.25, shipped, shipped] and shipped != 3.25
        assert [v.protocol.params.value("PID_X_KP") for v in app.vehicles] == pytest.approx(
            [3.25, shipped, shipped])
    finally:
        app.close()


def test_each_vehicle_of_a_fleet_restores_and_saves_only_its_section(tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text("sysid_2:\n  WPNAV_SPEED: 250\n  SYSID_THISMAV: 7\n"
                    "sysid_8:\n  WPNAV_SPEED: 120\n")
    base = free_port_range(3)
    argv = fleet_argv(tmp_path, base, "--params", str(path))
    app = build_app(args_of(*argv), argv)
    try:
        v1, v2, v3 = (v.protocol.params for v in app.vehicles)
        assert [p.value("WPNAV_SPEED") for p in (v1, v2, v3)] == [100.0, 250.0, 100.0]
        assert v2.value("SYSID_THISMAV") == 2  # a fleet's sysids are --sysid + i
        mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        (set_msg,) = M.MAVLink(None).parse_buffer(
            mav.param_set_encode(3, 1, b"WPNAV_SPEED", 180.0, M.MAV_PARAM_TYPE_REAL32)
            .pack(mav))
        app.vehicles[2].loop.deliver(GCS_PEER, set_msg, True)
        (sysid_msg,) = M.MAVLink(None).parse_buffer(
            mav.param_set_encode(1, 1, b"SYSID_THISMAV", 9.0, M.MAV_PARAM_TYPE_REAL32)
            .pack(mav))
        app.vehicles[0].loop.deliver(GCS_PEER, sysid_msg, True)
        assert v1.value("SYSID_THISMAV") == 1  # refused
        assert v3.value("WPNAV_SPEED") == 180.0
        app.loop.after_pass()
        data = yaml.safe_load(path.read_text())
        assert data["sysid_3"]["WPNAV_SPEED"] == 180 and data["sysid_8"] == {"WPNAV_SPEED": 120}
        assert data["sysid_2"]["WPNAV_SPEED"] == 250 and "sysid_1" not in data
    finally:
        app.close()
