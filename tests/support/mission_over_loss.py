"""Mission uploads and downloads through seeded lossy links, both ends at the shipped
retry policy (``autopilot.mission.wire.RETRY_INTERVAL_S`` and ``MAX_RETRIES``).

- ``upload_and_download``: the vehicle's ``MissionServer`` and the ground station's
  ``MissionUpload`` / ``MissionDownload`` exchange packed MAVLink 2 datagrams through a
  ``FakeTimeLink`` on fake time.  Everything is a function of the seed: the same seed
  gives the same exchange, datagram for datagram, and the same fake durations.
- ``Lane``: the real ``autopilot`` process behind a UDP ``LossyRelay``, driven by the
  same GCS state machines.  The vehicle runs with ``--link-timeouts sim`` at
  ``speedup``, so its link clock is simulated time; the GCS reads its clock as wall
  time x ``speedup``, the same link seconds, so both ends retry every 0.25 link s.

Used by tests/test_reliability.py and benchmarks/bench_reliability.py.
"""

from __future__ import annotations

import select
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.transport import UdpLinks
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.streams import DEFAULT_STREAM_HZ, message_id
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.mission.wire import MAX_RETRIES, RETRY_INTERVAL_S
from gcs.protocol.mission_client import MissionDownload, MissionUpload
from tests.support.gcs_vehicle import Autopilot
from tests.support.lossy_relay import (
    TO_CLIENT,
    TO_VEHICLE,
    DirectionStats,
    FakeTimeLink,
    Impairment,
    LossyRelay,
)

VEHICLE_ID = (1, 1)
GCS_ID = (255, 190)
TICK_S = 0.01
"""How often each end polls its retry timer (s of fake time), as a 100 Hz loop would."""
LIMIT_S = 3600.0
"""A transfer still running after this much fake time is a livelock (s)."""
SHIPPED = {"timeout_s": RETRY_INTERVAL_S, "max_retries": MAX_RETRIES, "sysid": GCS_ID[0],
           "compid": GCS_ID[1]}
"""The GCS transfers' retry policy and identity."""


def lawnmower(seed: int, n_items: int = 300, home: Home | None = None) -> Mission:
    """A seeded lawnmower survey: takeoff, back-and-forth rows of waypoints, land.

    With the mission's leading DO_CHANGE_SPEED it makes ``n_items`` MAVLink items.  Each
    seed changes the spacing, altitude and speed, so a stale item of an earlier run
    could not pass for one of this run.
    """
    rng = np.random.default_rng(seed)
    spacing = round(float(rng.uniform(0.5, 3.0)), 2)
    alt = round(float(rng.uniform(3.0, 20.0)), 1)
    per_row = int(rng.integers(10, 30))
    wps = []
    for i in range(n_items - 3):
        row, col = divmod(i, per_row)
        east = col if row % 2 == 0 else per_row - 1 - col
        wps.append(Waypoint(round(row * spacing, 2), round(east * spacing, 2), alt))
    return Mission(f"lawnmower-{seed}", (Takeoff(alt), *wps, Land()),
                   speed_m_s=round(float(rng.uniform(0.5, 3.0)), 1),
                   acceptance_radius_m=0.3, home=home or Home())


@dataclass
class Transfer:
    """One upload or download: its error (None when it succeeded) and fake duration (s)."""

    error: str | None
    duration_s: float


@dataclass
class Run:
    """An upload then a download of the same items over one seed's loss pattern."""

    seed: int
    upload: Transfer
    download: Transfer
    committed: tuple[MavItem, ...]
    """What the vehicle holds after the upload."""
    downloaded: list[MavItem]
    to_vehicle: DirectionStats
    to_client: DirectionStats
    datagrams: list[tuple[int, bytes]]
    """Every datagram offered to the link, (direction, bytes), in order."""


class _Ends:
    """The vehicle's server and one GCS transfer at a time, joined by the link."""

    def __init__(self, link: FakeTimeLink) -> None:
        self.link = link
        self.server = MissionServer(sysid=VEHICLE_ID[0], compid=VEHICLE_ID[1],
                                    item_timeout_s=RETRY_INTERVAL_S, max_retries=MAX_RETRIES)
        self.vehicle_mav = mavlink2.MAVLink(None, *VEHICLE_ID)
        self.gcs_mav = mavlink2.MAVLink(None, *GCS_ID)
        self.vehicle_parser = mavlink2.MAVLink(None)
        self.gcs_parser = mavlink2.MAVLink(None)
        self.datagrams: list[tuple[int, bytes]] = []

    def _send(self, direction: int, msgs: list, now: float) -> None:
        mav = self.gcs_mav if direction == TO_VEHICLE else self.vehicle_mav
        for msg in msgs:
            data = msg.pack(mav)
            self.datagrams.append((direction, data))
            self.link.send(direction, data, now)

    def run(self, transfer: MissionUpload | MissionDownload, now: float) -> Transfer:
        """Drive ``transfer`` to its end; its duration in fake seconds."""
        start = now
        self._send(TO_VEHICLE, transfer.start(now), now)
        next_tick = now + TICK_S
        while not transfer.done:
            assert now - start < LIMIT_S, "the transfer never ended"
            arrival = self.link.next_arrival_s()
            now = min(next_tick, arrival) if arrival is not None else next_tick
            for data in self.link.receive(TO_VEHICLE, now):
                for msg in self.vehicle_parser.parse_buffer(data) or ():
                    self._send(TO_CLIENT, [m for _, m in self.server.handle(msg, now, "gcs")],
                               now)
            for data in self.link.receive(TO_CLIENT, now):
                for msg in self.gcs_parser.parse_buffer(data) or ():
                    self._send(TO_VEHICLE, transfer.handle(msg, now), now)
            if now >= next_tick:
                next_tick = now + TICK_S
                self._send(TO_CLIENT, [m for _, m in self.server.poll(now)], now)
                self._send(TO_VEHICLE, transfer.poll(now), now)
        return Transfer(transfer.error, now - start)


def upload_and_download(seed: int, items: list[MavItem], impairment: Impairment,
                        latency_s: float = 0.002) -> Run:
    """Upload ``items`` then download them, both ends at the shipped retry policy."""
    link = FakeTimeLink(seed, impairment, latency_s)
    ends = _Ends(link)
    up = ends.run(MissionUpload(items, *VEHICLE_ID, 0.0, **SHIPPED), 0.0)
    committed = ends.server.items
    now = up.duration_s
    download = MissionDownload(*VEHICLE_ID, now, **SHIPPED)
    down = ends.run(download, now)
    return Run(seed, up, down, committed, download.items, link.patterns[0].stats,
               link.patterns[1].stats, ends.datagrams)


# ---- the real process behind a UDP relay ----------------------------------------------


@dataclass
class LaneRun:
    """One seed's upload then download through a lane."""

    seed: int
    upload_error: str | None
    download_error: str | None
    downloaded: list[MavItem]
    to_vehicle: DirectionStats
    to_client: DirectionStats
    wall_s: float


class Lane:
    """One vehicle process behind one relay, and a GCS socket writing to the relay."""

    def __init__(self, log: Path, speedup: float) -> None:
        self.speedup = speedup
        self.relay = LossyRelay(seed=0)  # lossless until a run starts its pattern
        self.vehicle = Autopilot(self.relay.b_port, speedup, log,
                                 ("--link-timeouts", "sim")).start()
        self.links = UdpLinks([f"udpout:127.0.0.1:{self.relay.a_port}"], *GCS_ID)
        self.peer = self.links.peers[0]
        self.mav = mavlink2.MAVLink(None, *GCS_ID)
        self.runs: list[tuple[int, list[MavItem], Impairment]] = []
        self.results: list[LaneRun] = []
        self._transfer: MissionUpload | MissionDownload | None = None
        self._run: tuple[int, list[MavItem], Impairment] | None = None
        self._upload_error: str | None = None
        self._wall0 = 0.0

    def now(self) -> float:
        """The GCS's link clock: wall seconds x speedup (s)."""
        return time.monotonic() * self.speedup

    def close(self) -> None:
        self.links.close()
        self.vehicle.stop()
        self.relay.close()

    def send(self, msgs: list) -> None:
        for m in msgs:
            self.links.send(self.peer, m)

    def receive(self, wait_s: float) -> list:
        select.select(self.links.filenos(), [], [], wait_s)
        return [m for _, m in self.links.receive()]

    def wait(self, kind: str, timeout_s: float = 60.0) -> None:
        """Until a ``kind`` message arrives, heartbeating (the relay learns our address)."""
        end = time.monotonic() + timeout_s
        while True:
            assert time.monotonic() < end, f"no {kind} from the vehicle"
            self.send([self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS,
                                                 mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)])
            if any(m.get_type() == kind for m in self.receive(0.2)):
                return

    def quiet_streams(self, timeout_s: float = 60.0) -> None:
        """Turn every stream but HEARTBEAT off (the relay is still lossless), so that the
        relay's datagrams are the mission protocol's, and check that they stay off."""
        self.wait("HEARTBEAT")
        names = {n for n in DEFAULT_STREAM_HZ if n != "HEARTBEAT"}
        self.send([self.mav.command_long_encode(*VEHICLE_ID,
                                                mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                message_id(n), -1, 0, 0, 0, 0, 0)
                   for n in names])
        acks, end = 0, time.monotonic() + timeout_s
        after: list[str] = []  # what came after the last ACK (the relay keeps order)
        while acks < len(names):
            assert time.monotonic() < end, "streams not turned off"
            for m in self.receive(0.05):
                if m.get_type() == "COMMAND_ACK" and m.result == mavlink2.MAV_RESULT_ACCEPTED:
                    acks, after = acks + 1, []
                else:
                    after.append(m.get_type())
        beats = 0
        while beats < 2:  # two more seconds of simulated time
            assert time.monotonic() < end, "no HEARTBEAT"
            kinds = [m.get_type() for m in self.receive(0.2)]
            beats += kinds.count("HEARTBEAT")
            after += kinds
        assert not set(after) & names, after

    def next_transfer(self) -> bool:
        """Start the next upload or download; False when every run is done."""
        now = self.now()
        if isinstance(self._transfer, MissionUpload):
            self._upload_error = self._transfer.error
            self._transfer = MissionDownload(*VEHICLE_ID, now, **SHIPPED)
        else:
            if self._transfer is not None and self._run is not None:
                to_vehicle, to_client = self.relay.stats()
                self.results.append(LaneRun(self._run[0], self._upload_error,
                                            self._transfer.error, self._transfer.items,
                                            to_vehicle, to_client,
                                            time.monotonic() - self._wall0))
            if not self.runs:
                self._transfer = None
                return False
            self._run = self.runs.pop(0)
            seed, items, impairment = self._run
            self.relay.start_pattern(seed, impairment)
            self._wall0 = time.monotonic()
            self._transfer = MissionUpload(items, *VEHICLE_ID, now, **SHIPPED)
        self.send(self._transfer.start(now))
        return True

    def pump(self) -> bool:
        """One round of receiving and polling; False once every run is done."""
        t = self._transfer
        if t is None:
            return False
        for _, msg in self.links.receive():
            self.send(t.handle(msg, self.now()))
        self.send(t.poll(self.now()))
        return not t.done or self.next_transfer()


def run_lanes(lanes: list[Lane], runs: list[tuple[int, list[MavItem], Impairment]],
              timeout_s: float) -> list[LaneRun]:
    """Share ``runs`` among ``lanes`` (round robin), run them all, results by seed."""
    for k, lane in enumerate(lanes):
        lane.runs = runs[k::len(lanes)]
        lane.quiet_streams()
    for lane in lanes:
        lane.next_transfer()
    busy, end = list(lanes), time.monotonic() + timeout_s
    while busy:
        assert time.monotonic() < end, "transfers never finished"
        select.select([fd for ln in busy for fd in ln.links.filenos()], [], [], 0.001)
        busy = [ln for ln in busy if ln.pump()]
    return sorted((r for lane in lanes for r in lane.results), key=lambda r: r.seed)
