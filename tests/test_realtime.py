"""The real-time shell with a fake clock and fake links: pacing, slicing, catch-up bound."""

from __future__ import annotations

from collections import Counter

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.cli.realtime import RealtimeLoop
from autopilot.flight.flight import Flight
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.params_table import param_specs
from autopilot.mavlink.vehicle_protocol import VehicleProtocol
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle
from tests.support.realtime_fakes import Clock, FakeLinks


def make(speedup: float = 1.0):
    vehicle = Vehicle(Flight(), Home())
    specs = param_specs(vehicle.flight.gains, "pid", vehicle.settings)
    proto = VehicleProtocol(vehicle, ParamServer(specs), link_time_scale=speedup)
    links, clock = FakeLinks(), Clock()
    loop = RealtimeLoop(links, proto, speedup, clock=clock, wait=lambda fds, t: None)
    return loop, links, clock, vehicle


def test_simulated_time_follows_the_wall_clock_times_the_speedup():
    loop, links, clock, vehicle = make(speedup=2.0)
    loop.run_pass()
    for _ in range(5):
        clock.t += 0.1
        loop.run_pass()
    assert vehicle.t_s == pytest.approx(1.0) and loop.stats.resyncs == 0
    counts = Counter(m.get_type() for m in links.broadcasts)
    assert counts["ATTITUDE"] == 21  # t = 0, 0.05, ..., 1.0: every 20 Hz slot
    assert counts["HEARTBEAT"] == 2
    times = [m.time_boot_ms for m in links.broadcasts if m.get_type() == "ATTITUDE"]
    assert times == list(range(0, 1001, 50))


def test_a_late_pass_catches_up_only_within_the_bound():
    loop, links, clock, vehicle = make(speedup=1.0)
    loop.run_pass()
    clock.t += 10.0  # the process was stopped for 10 s
    loop.run_pass()
    assert vehicle.t_s == pytest.approx(loop.max_catchup_s)
    assert loop.stats.resyncs == 1
    clock.t += 0.1  # and from there on it paces normally again
    loop.run_pass()
    assert vehicle.t_s == pytest.approx(loop.max_catchup_s + 0.1)


def test_next_wake_is_the_next_stream_slot_at_low_speedups():
    loop, _links, clock, vehicle = make(speedup=1.0)
    loop.run_pass()
    clock.t += 0.012
    loop.run_pass()
    assert loop.next_wake(clock.t) == pytest.approx(100.05)
    fast, _l, fclock, _v = make(speedup=100.0)
    fast.run_pass()
    assert fast.next_wake(fclock.t) == pytest.approx(fclock.t + fast.tick_s)


def test_messages_are_answered_to_their_peer_at_the_vehicles_time():
    loop, links, clock, vehicle = make()
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = mavlink2.MAVLink(None)
    cmd = mav.command_long_encode(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0,
                                  0, 0, 0, 0)
    (decoded,) = parser.parse_buffer(cmd.pack(mav))
    links.incoming.append(("peer-a", decoded))
    clock.t += 0.3
    loop.run_pass()
    ((peer, ack),) = [(p, m) for p, m in links.sent if m.get_type() == "COMMAND_ACK"]
    assert peer == "peer-a" and ack.result == mavlink2.MAV_RESULT_ACCEPTED
    assert vehicle.armed


def test_passes_that_lose_the_pace_are_counted_late():
    loop, _links, clock, _vehicle = make(speedup=100.0)
    loop.run_pass()
    for _ in range(10):  # on time: one tick apart
        clock.t += loop.tick_s
        loop.run_pass()
    assert loop.stats.late_passes == 0
    clock.t += 0.1  # a pass that came 0.1 s (ten ticks) after the last one
    loop.run_pass()
    assert loop.stats.late_passes == 1 and loop.stats.resyncs == 0
    assert loop.stats.max_behind_s == pytest.approx(0.1)


def test_links_are_given_the_link_clock_sim_time_over_speedup():
    loop, links, clock, vehicle = make(speedup=20.0)
    loop.run_pass()
    for _ in range(5):  # 10 s simulated at 20x: half a second of the link's (wall) time
        clock.t += 0.1
        loop.run_pass()
    assert vehicle.t_s == pytest.approx(10.0)
    assert links.receive_times[-1] == pytest.approx(0.5)
    assert loop.link_s() == pytest.approx(vehicle.t_s / 20.0)


def test_a_broadcast_answer_also_reaches_the_requester():
    """PARAM_SET is answered with a PARAM_VALUE to everyone: the sender, telemetry peer
    or not, gets it too; telemetry the protocol sends meanwhile is not sent to it."""
    loop, links, clock, _vehicle = make()
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = mavlink2.MAVLink(None)
    msg = mav.param_set_encode(1, 1, b"WPNAV_SPEED", 150.0, mavlink2.MAV_PARAM_TYPE_REAL32)
    (decoded,) = parser.parse_buffer(msg.pack(mav))
    links.incoming.append(("stranger", decoded))
    clock.t += 0.3
    loop.run_pass()
    assert [(p, m.get_type(), m.param_value) for p, m in links.also] == [
        ("stranger", "PARAM_VALUE", 150.0)]
    assert any(m.get_type() == "ATTITUDE" for m in links.broadcasts)  # telemetry: not to it
