"""First start: the vehicle talks while its kernels load (BOOT), then is ready (STANDBY).

State-machine level: a vehicle with ``ready`` False, then the real-time loop's switch
with a stand-in readiness (no compile).  Process level: the real `autopilot` on an empty
``NUMBA_CACHE_DIR`` (it compiles the one closed loop it flies, ~15 s of CPU), answering
parameters, missions and a refused arm while it heartbeats BOOT, then STANDBY.  The GCS:
the vehicle panel says "initialising" while the real vehicle (in-process) heartbeats BOOT.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.cli.realtime import RealtimeLoop
from autopilot.flight import warmup
from autopilot.flight.kernel_readiness import KernelReadiness, background_argv
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.yaml_file import load_mission
from autopilot.vehicle.prearm import INITIALISING
from tests.support.gcs_fake_links import LiveTransport
from tests.support.gcs_real_vehicle import LinkVehicle
from tests.support.realtime_fakes import Clock, FakeLinks, StandInReadiness
from tests.support.vehicle_protocol_gcs import MISSIONS, Gcs

M = mavlink2
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196
ROOT = Path(__file__).resolve().parent.parent


def of_type(msgs: list, kind: str) -> list:
    return [m for m in msgs if m.get_type() == kind]


def texts(msgs: list) -> list[str]:
    return [m.text for m in of_type(msgs, "STATUSTEXT")]


# -- the vehicle while it boots ---------------------------------------------------------

def test_a_booting_vehicle_reports_boot_refuses_to_arm_and_serves_the_link():
    gcs = Gcs()
    gcs.vehicle.ready = False
    out = gcs.run(1.0)
    assert {m.system_status for m in of_type(out, "HEARTBEAT")} == {M.MAV_STATE_BOOT}
    ekf = of_type(out, "EKF_STATUS_REPORT")
    assert ekf and all(m.flags == M.EKF_UNINITIALIZED for m in ekf)
    assert not of_type(out, "LOCAL_POSITION_NED")  # no position before the "EKF" is up
    for force in (0, FORCE):  # not even forced: nothing could fly it
        replies = gcs.cmd(ARM, 1, force)
        (ack,) = of_type(replies, "COMMAND_ACK")
        assert ack.result == M.MAV_RESULT_DENIED
        assert f"PreArm: {INITIALISING}" in texts(replies)
    assert not gcs.vehicle.armed
    sys_status = of_type(gcs.run(1.0), "SYS_STATUS")[-1]
    assert not sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    # parameters and missions are served meanwhile, as ArduPilot's are while it boots
    replies = gcs.send("param_request_read", 1, 1, b"CTRL_TYPE", -1)
    assert of_type(replies, "PARAM_VALUE")
    items = mission_to_mav_items(load_mission(MISSIONS / "square.yaml"), gcs.vehicle.home)
    assert gcs.upload(items) == M.MAV_MISSION_ACCEPTED
    assert gcs.vehicle.flight.t_s == pytest.approx(2.0)  # the clock runs, on the ground
    assert gcs.vehicle.flight.altitude_m == 0.0


def test_a_ready_vehicle_is_standby_and_arms():
    gcs = Gcs()
    gcs.vehicle.ready = False
    gcs.run(1.0)
    gcs.vehicle.ready = True
    out = gcs.run(1.0)
    assert {m.system_status for m in of_type(out, "HEARTBEAT")} == {M.MAV_STATE_STANDBY}
    assert of_type(out, "LOCAL_POSITION_NED")
    assert all(m.flags != M.EKF_UNINITIALIZED for m in of_type(out, "EKF_STATUS_REPORT"))
    (ack,) = of_type(gcs.cmd(ARM, 1), "COMMAND_ACK")
    assert ack.result == M.MAV_RESULT_ACCEPTED and gcs.vehicle.armed


# -- the real-time loop's switch --------------------------------------------------------

def make_loop():
    gcs = Gcs()
    links, clock = FakeLinks(), Clock()
    readiness = StandInReadiness(links=links)
    console: list[str] = []
    loop = RealtimeLoop(links, gcs.proto, 1.0, clock=clock, wait=lambda fds, t: None,
                        readiness=readiness, console=console.append)
    return loop, links, clock, readiness, console


def run_for(loop: RealtimeLoop, clock: Clock, seconds: float, after=None) -> None:
    """``loop.run`` for ``seconds`` of fake wall time in 0.05 s passes."""
    passes = {"n": 0}

    def stop() -> bool:
        passes["n"] += 1
        clock.t += 0.05
        if after is not None:
            after(passes["n"])
        return passes["n"] > seconds / 0.05

    loop.run(stop)


def test_the_loop_boots_until_the_kernels_are_ready_then_says_so():
    loop, links, clock, readiness, console = make_loop()
    assert not loop.vehicle.ready
    readiness.lines.append("kernel run   paper pid     14.1 s compiled")
    run_for(loop, clock, 2.0)
    hbs = of_type(links.broadcasts, "HEARTBEAT")
    assert hbs and {m.system_status for m in hbs} == {M.MAV_STATE_BOOT}
    first = links.broadcasts.index(hbs[0])
    assert readiness.started_after is not None and readiness.started_after > first
    assert console == ["autopilot: kernel run   paper pid     14.1 s compiled"]
    readiness.ready.add("pid")
    before = len(links.broadcasts)
    loop.run_pass()  # leaves BOOT: STANDBY at once, not at the next 1 Hz slot
    assert M.MAV_STATE_STANDBY in [m.system_status for m in
                                   of_type(links.broadcasts[before:], "HEARTBEAT")]
    run_for(loop, clock, 2.0)
    assert loop.vehicle.ready
    assert of_type(links.broadcasts, "HEARTBEAT")[-1].system_status == M.MAV_STATE_STANDBY
    assert texts(links.broadcasts).count("Kernels ready in 14.2 s") == 1
    assert console[-1] == "autopilot: kernels ready in 14.2 s"
    assert loop.vehicle.arm(loop.vehicle.t_s).ok


def test_a_controller_changed_while_booting_is_made_ready_before_standby():
    loop, links, clock, readiness, console = make_loop()
    run_for(loop, clock, 1.0)
    loop.vehicle.set_controller("se3")  # CTRL_TYPE set during BOOT
    readiness.ready.add("pid")
    run_for(loop, clock, 2.0)
    assert not loop.vehicle.ready and readiness.requested[-1] == "se3"
    assert of_type(links.broadcasts, "HEARTBEAT")[-1].system_status == M.MAV_STATE_BOOT
    readiness.ready.add("se3")
    run_for(loop, clock, 2.0)
    assert loop.vehicle.ready
    assert of_type(links.broadcasts, "HEARTBEAT")[-1].system_status == M.MAV_STATE_STANDBY


def test_kernels_that_fail_leave_the_vehicle_in_boot_and_say_why():
    loop, links, clock, readiness, console = make_loop()
    readiness.error = "LoweringError: boom"
    run_for(loop, clock, 2.0)
    assert not loop.vehicle.ready
    assert of_type(links.broadcasts, "HEARTBEAT")[-1].system_status == M.MAV_STATE_BOOT
    (text,) = of_type(links.broadcasts, "STATUSTEXT")[-1:]
    assert text.text == "Kernels failed: LoweringError: boom"
    assert text.severity == M.MAV_SEVERITY_CRITICAL
    assert console[-1] == "autopilot: kernels failed: LoweringError: boom"


# -- the readiness worker ---------------------------------------------------------------

def test_readiness_loads_the_vehicles_entry_and_reports_it_per_kernel():
    """In this process (compiled, or loaded from the suite's cache): ready, one line per
    kernel in the warm-up command's format."""
    r = KernelReadiness("paper", "pid", background="none")
    r.start()
    assert r.wait(600.0) and r.ready and not r.error
    assert r.ready_s > 0
    assert r.join(600.0)  # the helpers follow
    lines = r.take_lines()
    assert len(lines) == 2
    assert re.match(r"kernel run   paper pid +[0-9.]+ s (compiled|loaded)", lines[0])
    assert lines[1].startswith("kernel helpers (paper plant)")
    r.request("ibsm")  # as the loop asks after a CTRL_TYPE change while booting
    assert r.wait_for("ibsm", 600.0) and r.seconds_for("ibsm") >= r.ready_s
    assert re.match(r"kernel run   paper ibsm +[0-9.]+ s (compiled|loaded)",
                    r.take_lines()[0])
    r.stop()


def test_readiness_of_a_realistic_vehicle_is_its_sensed_closed_loop():
    r = KernelReadiness("full", "pid", background="none", kind="sensed")
    r.start()
    assert r.wait(600.0) and r.ready and not r.error
    assert r.join(600.0)
    lines = r.take_lines()
    assert re.match(r"kernel sensed full  pid +[0-9.]+ s (compiled|loaded)", lines[0])
    assert lines[1].startswith("kernel helpers (full plant)")
    assert warmup.entry_loaded("full", "pid", "sensed") or r.compiled
    with pytest.raises(ValueError):
        KernelReadiness("full", "pid", kind="sensed_batch")


def test_background_warmup_command_and_entry_names():
    sensed = background_argv("full", "se3", "plant", "sensed")
    assert sensed[sensed.index("--skip") + 1] == "full:se3:sensed"
    assert sensed[sensed.index("--kind") + 1] == "sensed"
    argv = background_argv("full", "se3", "plant")
    assert argv[1:3] == ["-m", "autopilot.flight.warmup"]
    assert argv[argv.index("--skip") + 1] == "full:se3:run"
    assert argv[argv.index("--plant") + 1] == "full" and "--kind" in argv
    assert "--plant" not in background_argv("full", "se3", "all")
    assert warmup.parse_entry("paper:pid:batch") == ("paper", "pid", "batch")
    for bad in ("paper:pid", "moon:pid:run", "paper:pid:swarm"):
        with pytest.raises(ValueError):
            warmup.parse_entry(bad)
    with pytest.raises(ValueError):
        KernelReadiness("paper", "pid", background="some")


# -- the real process on an empty cache -------------------------------------------------

@pytest.mark.timeout(300)
def test_process_on_an_empty_cache_boots_serving_the_link_then_is_standby(tmp_path):
    """Ordering, not timing: the first HEARTBEAT says BOOT; while it does, a parameter
    download starts, a mission uploads and arming is refused with ArduPilot's text; then
    STANDBY after the "Kernels ready" STATUSTEXT, and arming works."""
    from tests.support.autopilot_process import Vehicle as ProcessVehicle
    from tests.support.autopilot_process import square_items

    v = ProcessVehicle.__new__(ProcessVehicle)  # its __init__ waits for STANDBY
    _start_booting(v, tmp_path)
    try:
        first = v.wait("HEARTBEAT", 60.0)
        assert first.system_status == M.MAV_STATE_BOOT
        conn = v.conn
        conn.mav.param_request_list_send(1, 1)
        got_param = v.wait("PARAM_VALUE", 30.0)
        assert got_param is not None
        assert v.upload(square_items()) == M.MAV_MISSION_ACCEPTED
        assert v.command(ARM, 1) == M.MAV_RESULT_DENIED
        v.wait("STATUSTEXT", 10.0, lambda m: m.text == f"PreArm: {INITIALISING}")
        assert v.last["HEARTBEAT"].system_status == M.MAV_STATE_BOOT  # all that in BOOT
        assert not [t for t in v.texts if t.startswith("Kernels ready")]
        v.wait("STATUSTEXT", 240.0, lambda m: m.text.startswith("Kernels ready in "))
        v.wait("HEARTBEAT", 10.0, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert v.command(ARM, 1) == M.MAV_RESULT_ACCEPTED
    finally:
        assert v.stop() == 0
    out = v.proc.stdout.read() if v.proc.stdout else ""
    assert "autopilot: kernel sensed paper pid" in out and "compiled" in out  # the default
    assert "autopilot: kernels ready in " in out


def _start_booting(v, tmp_path: Path) -> None:
    """Start the process as ``tests.support.autopilot_process.Vehicle`` does, on an empty
    numba cache (``tmp_path / "numba"``), without waiting for it to be ready; no
    background warm-up."""
    import socket

    from pymavlink import mavutil

    from tests.support.gcs_vehicle import free_udp_port

    v.port = free_udp_port()
    v.speedup = 20.0
    v.params_file = tmp_path / "params.yaml"
    v.stderr_path = tmp_path / "autopilot.err"
    env = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1",
               NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    v.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{v.port}", source_system=255,
                                        source_component=190, dialect="ardupilotmega")
    v.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
    err = v.stderr_path.open("w")
    v.proc = subprocess.Popen(
        [sys.executable, "-m", "autopilot.cli", "--speedup", "20", "--out",
         f"udpout:127.0.0.1:{v.port}", "--params", str(v.params_file),
         "--background-warmup", "none"],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=err, text=True)
    err.close()
    v.texts, v.reached, v.last = [], [], {}


# -- the ground station ----------------------------------------------------------------

async def test_gcs_vehicle_panel_says_initialising_while_the_vehicle_boots():
    from gcs.link.vehicle_link import VehicleLink
    from gcs.ui.app import GcsApp
    from tests.support.gcs_app_pilot import MISSIONS, SIZE, text_of, wait_until

    vehicle = LinkVehicle()
    vehicle.vehicle.ready = False  # its kernels still loading, as at a first start
    link = VehicleLink(transport=LiveTransport(vehicle))
    link.start()
    try:
        app = GcsApp(link, MISSIONS)
        async with app.run_test(size=SIZE) as pilot:
            panel = app.flight.vehicle_panel
            await wait_until(pilot, lambda: "initialising" in text_of(panel),
                             "the vehicle panel to say initialising",
                             detail=lambda: text_of(panel))
            assert link.snapshot().initialising
            vehicle.vehicle.ready = True  # as the real-time loop sets it (the link's
            # thread, which steps the vehicle, reads the bool whole)
            await wait_until(pilot, lambda: "standby" in text_of(panel),
                             "the vehicle panel to say standby once the vehicle is ready",
                             detail=lambda: text_of(panel))
            assert "initialising" not in text_of(panel)
    finally:
        link.stop()
