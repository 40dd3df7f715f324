"""I/O-free vehicles for the vehicle tests, on fake time: built on the ground or hovering
in GUIDED, their STATUSTEXTs, and the square mission as MAVLink items."""

from __future__ import annotations

from pathlib import Path

from autopilot.flight.flight import Flight
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home
from autopilot.mission.yaml_file import load_mission
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import VehicleSettings
from autopilot.vehicle.vehicle import Vehicle

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
HOME = Home()


def make(settings: VehicleSettings | None = None, plant: str = "paper") -> Vehicle:
    return Vehicle(Flight(plant=plant), HOME, settings)


def texts(v: Vehicle) -> list[str]:
    return [e.text for e in v.take_events() if e.kind == "text"]


def airborne(alt: float = 2.0, settings: VehicleSettings | None = None) -> Vehicle:
    """A vehicle hovering at ``alt`` m in GUIDED."""
    v = make(settings)
    assert v.set_mode(Mode.GUIDED, 0.0).ok
    assert v.arm(0.0).ok
    assert v.takeoff(alt, 0.0).ok
    v.step(alt / v.settings.climb_speed_m_s + 4.0)
    assert abs(v.flight.altitude_m - alt) < 0.1
    v.take_events()
    return v


def square_items() -> list[MavItem]:
    return mission_to_mav_items(load_mission(MISSIONS / "square.yaml"), HOME)
