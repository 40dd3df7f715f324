"""What every headless command (``gcs.cli.headless``, ``gcs.cli.headless_fleet``) does with
its link: open it (``open_fleet_link``, with the key of ``--signing-key-file``), say
which heartbeat did not come, upload a mission, wait for a command's answer, for the
vehicle's initialisation and for its flight (``FlightWatch``).

Failures raise ``CliError`` (one line, no traceback: the CLI prints it and exits 2, or 1
for a flight that did not complete).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from autopilot.link.signing_key import SigningKeyError, load_signing_key
from autopilot.mission.model import Mission
from gcs.link.fleet_link import FleetLink
from gcs.link.interface import GroundLink
from gcs.link.transfer_stages import PlanTransferHandle

TRANSFER_TIMEOUT_S = 30.0
COMMAND_TIMEOUT_S = 5.0
CONTROLLER_TIMEOUT_S = 30.0  # a label may take a few CTRL_TYPE sets to find
INIT_TIMEOUT_S = 180.0  # a first start compiles the flight kernels (15-30 s here)


class CliError(Exception):
    """A one-line failure; ``code`` is the exit status."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


def signing_key(args) -> bytes | None:  # noqa: ANN001 - argparse.Namespace
    """The key of ``--signing-key-file`` (None without it); CliError for a bad file."""
    path = getattr(args, "signing_key_file", None)
    if path is None:
        return None
    try:
        return load_signing_key(path)
    except SigningKeyError as exc:
        raise CliError(f"--signing-key-file: {exc}") from None


def open_fleet_link(url: str, tlog: str | Path | None, key: bytes | None) -> FleetLink:
    """A started FleetLink on ``url`` recording ``tlog`` (CliError if it cannot open)."""
    try:
        link = FleetLink(url, tlog_path=tlog, signing_key=key)
    except (OSError, ValueError) as exc:
        raise CliError(f"cannot open {url}: {exc}") from None
    link.start()
    return link


def no_heartbeat_error(link: FleetLink, url: str, timeout_s: float,
                       sysids: set[int] | None) -> CliError:
    """Stop ``link``; the error saying which heartbeat did not come (and hints)."""
    stats = link.link_stats
    heard = link.vehicles
    unsigned = link.unsigned_dropped
    link.stop()
    bad = stats.bad_signatures if stats is not None else 0
    hint = (f"; {bad} messages had a bad signature: is the key the vehicle's?" if bad
            else "")
    if unsigned:
        hint += (f"; ignored {unsigned} unsigned messages: is the vehicle "
                 "started with the same --signing-key-file?")
    if sysids is None:
        return CliError(f"no vehicle heartbeat on {url} within {timeout_s:g} s "
                        f"(is `autopilot` running and sending there?){hint}")
    missing = ", ".join(str(s) for s in sorted(sysids - set(heard)))
    others = ", ".join(str(s) for s in heard) or "none"
    return CliError(f"no heartbeat from vehicle sysid {missing} on {url} within "
                    f"{timeout_s:g} s (vehicles heard: {others}){hint}")


def upload_or_fail(link: GroundLink, mission: Mission, who: str = "") -> PlanTransferHandle:
    """Upload the mission, then its fence and rally points (when it has them and the
    vehicle takes them); warnings on stderr for what the vehicle does not take. ``who``
    ('vehicle 2: ') prefixes the messages."""
    try:
        handle = link.upload_mission(mission)
    except ValueError as exc:
        raise CliError(f"{who}mission upload: {exc}") from None
    if not handle.wait(TRANSFER_TIMEOUT_S) or not handle.ok:
        raise CliError(f"{who}mission upload failed: {handle.error or 'timed out'}")
    for note in handle.notes:
        print(f"gcs: warning: {who}{note}", file=sys.stderr)
    return handle


def must_succeed(link: GroundLink, handle, what: str,  # noqa: ANN001 - a handle
                 timeout_s: float = COMMAND_TIMEOUT_S) -> None:
    """Wait for a command or parameter set; CliError with the vehicle's reason if refused."""
    if not handle.wait(timeout_s):
        raise CliError(f"{what}: no answer from the vehicle")
    if not handle.accepted:
        time.sleep(0.1)  # the vehicle's STATUSTEXT saying why may trail the ACK
        why = "; ".join(t for t in link.recent_texts(1.0) if t not in handle.message)
        raise CliError(handle.message + (f": {why}" if why else ""))


def wait_initialised(link: GroundLink, timeout_s: float = INIT_TIMEOUT_S) -> None:
    """Wait while the vehicle heartbeats BOOT (it refuses to arm then); CliError after
    ``timeout_s`` wall seconds."""
    if not link.snapshot().initialising:
        return
    print("gcs: the vehicle is initialising (loading its flight kernels): waiting",
          file=sys.stderr, flush=True)
    if not link.wait_until(lambda: not link.snapshot().initialising, timeout_s):
        raise CliError(f"the vehicle is still initialising after {timeout_s:g} s")


class FlightWatch:
    """Watches one vehicle's flight until it has flown and is back on the ground
    disarmed, the link is lost for 5 s, a guided leg fails, or ``limit_vehicle_s`` of
    vehicle time pass. ``poll(now)`` (monotonic s): None while flying, else (landed and
    disarmed, reason)."""

    def __init__(self, link: GroundLink, limit_vehicle_s: float) -> None:
        self.link = link
        self.limit_vehicle_s = limit_vehicle_s
        self.start = link.clock_estimate.now(time.monotonic()) or 0.0
        self.flew = False
        self.lost_since: float | None = None

    def poll(self, now: float) -> tuple[bool, str] | None:
        link = self.link
        snap = link.fresh_snapshot()
        self.flew |= snap.armed
        if not snap.connected:
            self.lost_since = self.lost_since or now
            return (False, "link lost") if now - self.lost_since > 5.0 else None
        self.lost_since = None
        runner = link.runner
        if runner is not None and runner.state in ("failed", "aborted"):
            return False, f"guided leg {runner.state}"
        if self.flew and not snap.armed:
            return snap.landed_state in ("ON_GROUND", "UNDEFINED"), "landed"
        vehicle_now = link.clock_estimate.now(now) or 0.0
        if vehicle_now - self.start > self.limit_vehicle_s:
            return False, "time limit"
        return None


def wait_flight(link: GroundLink, limit_vehicle_s: float) -> tuple[bool, str]:
    """Wait until the vehicle has flown and is back on the ground disarmed.

    Returns (landed and disarmed, reason). Vehicle time bounds the wait.
    """
    watch = FlightWatch(link, limit_vehicle_s)
    while True:
        time.sleep(0.02)
        done = watch.poll(time.monotonic())
        if done is not None:
            return done


def mission_done(link: GroundLink) -> bool:
    """True when the vehicle reached (or flies) the last item of the plan it holds."""
    plan, snap = link.plan, link.fresh_snapshot()
    if plan is None or not plan.items:
        return False
    last = len(plan.items) - 1
    return last in snap.reached or snap.mission_seq == last
