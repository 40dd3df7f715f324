"""Many vehicles on one port: ``FleetLink`` shares one transport between one
``gcs.link.vehicle_link.VehicleLink`` per vehicle sysid, and acts as the link of the
active one.

The app and the headless commands use a FleetLink where they used a VehicleLink (both
are a ``gcs.link.interface.GroundLink``): every vehicle member (``arm``,
``upload_mission``, ``state``, ``plan``, ...) is the active vehicle's
(``gcs.link.active_vehicle.ActiveVehicleLink``), so commands and uploads go to the
active vehicle only. What it adds for several vehicles is ``FleetControl``. The
first vehicle heard is active; ``select(sysid)`` changes it. ``vehicle(sysid)`` is one
vehicle's own link (for commands to a chosen one), ``for_all(action)`` calls an action
on each vehicle in turn, with its own target_system (not a target-0 broadcast, as
QGroundControl's multi-vehicle actions).

Routing (``gcs.link.fleet_routing``): the FleetLink owns the transport
(``autopilot.link.transport.UdpLinks``, or a fake), the thread and the ``.tlog`` (one
file, every vehicle). A vehicle is a source
sysid whose component MAV_COMP_ID_AUTOPILOT1 heartbeats as a vehicle (not MAV_TYPE_GCS,
not MAV_AUTOPILOT_INVALID): from that heartbeat on, every message of that sysid goes to
its VehicleLink, and that link sends to the peer (address) the vehicle sends from, with
its sysid as target_system. Other GCSs and unknown systems are only recorded. The first
VehicleLink exists from the start, unbound: until a vehicle is heard it heartbeats to
every peer (so a ``udpout`` vehicle learns of the GCS), exactly as a lone VehicleLink.

Events: listeners get the active vehicle's events as a VehicleLink gives them, log
lines of every vehicle (prefixed ``[sysid]`` once there are several), and at
``fleet_hz`` a ``FleetEvent`` with the latest Snapshot of every vehicle (replaceable:
the app keeps only the newest). Locks: a vehicle's lock, then the fleet's, then the
transport's; the fleet never calls into a vehicle while holding its own lock.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from autopilot.link.transport import UdpLinks
from gcs.files.tlog import TlogWriter
from gcs.link.active_vehicle import ActiveVehicleLink
from gcs.link.events import FleetEvent, LinkEvent, LogEvent, PlanEvent, SnapshotEvent
from gcs.link.fleet_routing import FLEET_PEERS, SharedTlog, VehicleRoute, is_vehicle_heartbeat
from gcs.link.interface import FleetControl, GroundLink, Transport
from gcs.link.stepped import SteppedLink
from gcs.link.vehicle_link import DEFAULT_URL, Message, VehicleLink
from gcs.protocol.vehicle_state import Snapshot


class FleetLink(SteppedLink, ActiveVehicleLink, GroundLink, FleetControl):
    """The GCS's link to every vehicle on one transport (see module doc). Times in s."""

    _thread_name = "gcs-fleet"

    def __init__(
        self,
        url: str = DEFAULT_URL,
        *,
        transport: Transport | None = None,
        tlog_path: str | Path | None = None,
        sysid: int = 255,
        compid: int = 190,
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        idle_s: float = 0.002,
        signing_key: bytes | None = None,
        fleet_hz: float = 5.0,
        step_period_s: float = 0.01,
        **vehicle_options: Any,
    ) -> None:
        self.url = url
        self.sysid, self.compid = sysid, compid
        self._clock, self._wall = clock, wall_clock
        self._idle_s = idle_s
        self._fleet_period_s = 1.0 / fleet_hz
        self._step_period_s = step_period_s
        self._transport = transport if transport is not None else UdpLinks(
            [url], sysid=sysid, compid=compid, signing_key=signing_key,
            peer_policy=FLEET_PEERS)
        self._tlog = SharedTlog(TlogWriter(tlog_path)) if tlog_path is not None else None
        self._options = dict(sysid=sysid, compid=compid, clock=clock, wall_clock=wall_clock,
                             signing_key=signing_key, **vehicle_options)
        self._lock = threading.RLock()
        self._io = threading.Lock()
        self._links: list[VehicleLink] = []
        self._routes: dict[int, VehicleRoute] = {}  # id(link) -> its route
        self._by_sysid: dict[int, VehicleLink] = {}
        self._last_step: dict[int, float] = {}
        self._snapshots: dict[int, Snapshot] = {}
        self._events: list[LinkEvent] = []
        self._listeners: list[Callable[[LinkEvent], None]] = []
        self._broken_listeners: set[int] = set()  # id()s of listeners that raised
        self.listener_errors = 0  # exceptions raised by listeners
        self._next_fleet_s = -1.0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._closed = False
        self.steps = 0
        self._active: VehicleLink = self._new_vehicle()
        self._watch(self._active)

    # ---- vehicles ------------------------------------------------------------------

    def _new_vehicle(self) -> VehicleLink:
        route = VehicleRoute(self._lock, self._transport, self._peers, self._unclaimed_peers,
                             self._transport_send)
        link = VehicleLink(self.url, transport=route, tlog_writer=self._tlog,  # type: ignore[arg-type]
                           **self._options)
        with self._lock:
            self._links.append(link)
            self._routes[id(link)] = route
        return link

    def _watch(self, link: VehicleLink) -> None:
        """Take ``link``'s events (its replay too)."""
        link.subscribe(lambda event, link=link: self._from_vehicle(link, event))

    @property
    def vehicles(self) -> tuple[int, ...]:
        """The sysids heard, ascending."""
        with self._lock:
            return tuple(sorted(self._by_sysid))

    @property
    def active_sysid(self) -> int | None:
        with self._lock:
            return self._routes[id(self._active)].sysid

    @property
    def active(self) -> VehicleLink:
        """The active vehicle's link (the unbound first one until a vehicle is heard)."""
        with self._lock:
            return self._active

    def vehicle(self, sysid: int) -> VehicleLink | None:
        """The link of vehicle ``sysid``, None if not heard."""
        with self._lock:
            return self._by_sysid.get(sysid)

    def select(self, sysid: int) -> VehicleLink:
        """Make vehicle ``sysid`` the active one (KeyError if not heard); its snapshot,
        plan and recent log lines are replayed to the listeners."""
        with self._lock:
            link = self._by_sysid[sysid]
            changed = link is not self._active
            self._active = link
        if changed:
            plan = link.plan
            snap = link.fresh_snapshot()
            with self._lock:
                self._emit(SnapshotEvent(snap))
                self._emit(PlanEvent(plan, plan.mission if plan is not None else None))
                self._emit(self._fleet_event())
                self._emit(LogEvent("info", f"active vehicle: {sysid}", self._wall()))
            self._deliver_pending()
        return link

    def select_next(self, step: int = 1) -> int | None:
        """Activate the next (``step`` 1) or previous (-1) sysid; the new active sysid."""
        ids = self.vehicles
        if not ids:
            return None
        current = self.active_sysid
        i = ids.index(current) if current in ids else -1
        sysid = ids[(i + step) % len(ids)]
        self.select(sysid)
        return sysid

    def for_all(self, action: Callable[[VehicleLink], Any]) -> dict[int, Any]:
        """``action(link)`` for every vehicle in turn (sysid order): its result, or the
        ValueError it raised, by sysid."""
        out: dict[int, Any] = {}
        for sysid in self.vehicles:
            link = self.vehicle(sysid)
            if link is None:
                continue
            try:
                out[sysid] = action(link)
            except ValueError as exc:
                out[sysid] = exc
        return out

    def snapshots(self) -> dict[int, Snapshot]:
        """Every vehicle's latest Snapshot, by sysid."""
        with self._lock:
            return dict(sorted(self._snapshots.items()))

    # ---- the link's own (the vehicle's members are the active one's: ActiveVehicleLink)

    @property
    def tlog_path(self) -> Path | None:
        return self._tlog.path if self._tlog is not None else None

    @property
    def link_stats(self) -> Any:
        return getattr(self._transport, "stats", None)

    @property
    def unsigned_dropped(self) -> int:
        with self._lock:
            links = list(self._links)
        return sum(link.unsigned_dropped for link in links)

    # ---- lifetime ------------------------------------------------------------------

    def stop(self) -> None:
        """Stop the thread, every vehicle's link, the transport and the tlog."""
        self._stop_thread()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            links = list(self._links)
        for link in links:
            link.stop()
        with self._io:
            self._transport.close()
        if self._tlog is not None:
            self._tlog.close_file()

    close = stop

    def subscribe(self, listener: Callable[[LinkEvent], None]) -> Callable[[], None]:
        """Call ``listener(event)`` for every event (module doc); returns an unsubscribe
        function. The active vehicle's recent log lines and snapshot are replayed."""
        with self._lock:
            self._listeners.append(listener)
            active = self._active
        replay: list[LinkEvent] = []
        active.subscribe(replay.append)  # its replay: log history, then the snapshot
        with self._lock:
            replay.append(self._fleet_event())
        for event in replay:
            self._deliver(listener, event)
        return self._unsubscriber(listener)

    # ---- the round -----------------------------------------------------------------

    def step(self, now_s: float | None = None) -> None:
        """Receive and route everything pending, step the vehicles that got messages (and
        the others every ``step_period_s``), send the fleet's events."""
        now = self._clock() if now_s is None else now_s
        with self._io:
            if self._closed:
                return
            batch = self._transport.receive()
        with self._lock:
            self.steps += 1
            for peer, msg in batch:
                self._route(peer, msg)
            due = [link for link in self._links
                   if self._routes[id(link)].pending
                   or now - self._last_step.get(id(link), -1e9) >= self._step_period_s]
            for link in due:
                self._last_step[id(link)] = now
        for link in due:
            link.step(now)
        with self._lock:
            if self._by_sysid and now >= self._next_fleet_s:
                self._next_fleet_s = now + self._fleet_period_s
                self._emit(self._fleet_event())
        self._deliver_pending()

    def _route(self, peer: Any, msg: Message) -> None:
        """Give ``msg`` to its vehicle's link (a new one for a new vehicle's heartbeat)."""
        sysid = msg.get_srcSystem()
        link = self._by_sysid.get(sysid)
        trusted = getattr(self._transport, "trusted", None)
        if link is None and is_vehicle_heartbeat(msg) and (trusted is None or trusted(msg)):
            unbound = [k for k in self._links if self._routes[id(k)].sysid is None]
            link = unbound[0] if unbound else None
            if link is None:  # a new link: no other thread holds its lock yet
                link = self._new_vehicle()
                self._watch(link)
            self._routes[id(link)].sysid = sysid
            self._by_sysid[sysid] = link
        if link is None:
            if trusted is not None and not trusted(msg):
                link = self._links[0]  # counted and warned about as a lone link does
            else:
                if self._tlog is not None:
                    self._tlog.write_message(msg, self._wall())
                return
        route = self._routes[id(link)]
        if route.sysid == sysid and is_vehicle_heartbeat(msg):
            route.peer = peer
        route.put(peer, msg)

    def _peers(self) -> tuple[Any, ...]:
        with self._io:
            return () if self._closed else tuple(self._transport.peers)

    def _unclaimed_peers(self) -> tuple[Any, ...]:
        claimed = {r.peer for r in self._routes.values() if r.sysid is not None}
        return tuple(p for p in self._peers() if p not in claimed)

    def _transport_send(self, peer: Any, msg: Message) -> bool:
        with self._io:
            if self._closed:
                return False
            try:
                return bool(self._transport.send(peer, msg))
            except KeyError:  # the peer expired
                return False

    # ---- events --------------------------------------------------------------------

    def _fleet_event(self) -> FleetEvent:
        return FleetEvent(tuple(s for _k, s in sorted(self._snapshots.items())),
                          self._routes[id(self._active)].sysid)

    def _from_vehicle(self, link: VehicleLink, event: LinkEvent) -> None:
        """A vehicle link's event (on the fleet's thread, or at subscribe)."""
        with self._lock:
            sysid = self._routes[id(link)].sysid
            if isinstance(event, SnapshotEvent):
                if sysid is not None:
                    self._snapshots[sysid] = event.snapshot
                if link is self._active:
                    self._emit(event)
            elif isinstance(event, LogEvent):
                if len(self._by_sysid) > 1 and sysid is not None:
                    event = LogEvent(event.level, f"[{sysid}] {event.text}", event.wall_s)
                self._emit(event)
            elif link is self._active:
                self._emit(event)

    def _emit(self, event: LinkEvent) -> None:
        self._events.append(event)

    # ---- waiting -------------------------------------------------------------------

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait until the active vehicle is connected."""
        return self.wait_until(lambda: self.active.state.connected(self._clock()), timeout_s)

    def wait_vehicles(self, sysids: set[int], timeout_s: float) -> bool:
        """Wait until every sysid in ``sysids`` is heard and connected."""
        def heard() -> bool:
            now = self._clock()
            links = [self.vehicle(s) for s in sysids]
            return all(k is not None and k.state.connected(now) for k in links)
        return self.wait_until(heard, timeout_s)
