"""The vehicle's fence watch: breaches, their count and time (FENCE_STATUS), and the
recovery mode a new breach asks for (I/O-free, no clock of its own).

The geometry is ``autopilot.mission.areas.breaches`` (shared with the offline
``autopilot fly``); this module keeps what ArduCopter's fence keeps between checks: the
fences breached now, how many breaches there were and when the last began.  A breach is
*new* when a fence that was not breached at the previous check is (a breached fence
stays breached until the vehicle is FENCE_MARGIN back inside it); it is reported with
ArduPilot's text ("Max Alt fence breached") and, armed in flight, answered with
FENCE_ACTION's recovery mode.  Checks run after every flown chunk of the vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.mission.areas import (
    ACTION_LAND,
    ACTION_RTL,
    BREACH_ALT_MAX,
    BreachWatch,
    FenceSettings,
    Geofence,
    breach_message,
)
from autopilot.vehicle.modes import Mode

# MAVLink FENCE_BREACH (FENCE_STATUS.breach_type), as ArduPilot's GCS_Fence maps them
FENCE_BREACH_NONE, FENCE_BREACH_MAXALT, FENCE_BREACH_BOUNDARY = 0, 2, 3


@dataclass(frozen=True)
class Breach:
    """A new breach: the fences newly breached (FENCE_TYPE bits), its text, and the mode
    to switch to (None: report only, or the vehicle is already recovering)."""

    new: int
    text: str
    mode: Mode | None


class FenceMonitor:
    """Breach state between checks (see the module docstring)."""

    def __init__(self) -> None:
        self._watch = BreachWatch()
        self.count = 0
        self.last_breach_s = 0.0

    @property
    def breached(self) -> int:
        """The fences (FENCE_TYPE bits) breached at the last check."""
        return self._watch.breached

    def check(self, t_s: float, north_m: float, east_m: float, alt_m: float,
              fence: Geofence | None, settings: FenceSettings, airborne: bool,
              mode: Mode) -> Breach | None:
        """Check the position at ``t_s``; a ``Breach`` when a fence is newly breached."""
        new = self._watch.check(north_m, east_m, alt_m, fence, settings)
        if not new:
            return None
        self.count = min(self.count + 1, 65535)
        self.last_breach_s = t_s
        if not airborne:
            return Breach(new, "", None)  # ArduCopter stays silent on the ground
        return Breach(new, breach_message(new), recovery_mode(settings, mode))

    @property
    def breach_type(self) -> int:
        """FENCE_STATUS.breach_type of the fences breached now (boundary wins)."""
        if self.breached & ~BREACH_ALT_MAX:
            return FENCE_BREACH_BOUNDARY
        return FENCE_BREACH_MAXALT if self.breached else FENCE_BREACH_NONE


def recovery_mode(settings: FenceSettings, mode: Mode) -> Mode | None:
    """The mode FENCE_ACTION asks for in ``mode`` (None: stay, report only).

    A vehicle already landing stays landing; one already returning stays returning
    unless the action is to land.
    """
    action = settings.recovery
    if action == ACTION_LAND:
        return None if mode == Mode.LAND else Mode.LAND
    if action == ACTION_RTL:
        return None if mode in (Mode.RTL, Mode.LAND) else Mode.RTL
    return None
