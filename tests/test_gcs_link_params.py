"""VehicleLink's parameters and controller selection against the real vehicle in-process
(tests.support.gcs_link_rig.VehicleRig, ideal sensing, fake time): the table fetched
with its gaps filled, a set echoed or refused, and CTRL_TYPE chosen by number or by the
label the vehicle announces."""

from __future__ import annotations

import pytest

from gcs.link.events import ParamEvent
from tests.support.gcs_link_rig import VehicleRig


@pytest.fixture
def rig(tmp_path) -> VehicleRig:
    r = VehicleRig(tmp_path)
    r.connect()
    return r


def _lose_once(index: int):
    """A wire drop: the first PARAM_VALUE of parameter ``index`` is lost."""
    lost: list[int] = []

    def drop(msg) -> bool:
        if msg.get_type() == "PARAM_VALUE" and msg.param_index == index and not lost:
            lost.append(index)
            return True
        return False
    return drop


def test_param_fetch_fills_gaps_and_set_shows_echo(rig):
    names = list(rig.vehicle.server.values)  # the vehicle's table, in index order
    rig.transport.drops.append(_lose_once(2))
    rig.link.fetch_params()
    rig.until(lambda: len(rig.link.params.params) == len(names) - 1)
    assert rig.link.params.fetching and names[2] not in rig.link.params.params
    rig.until(lambda: not rig.link.params.fetching)  # quiet 1 s: index 2 read by index
    reads = [m.param_index for m in rig.vehicle.received if m.get_type() == "PARAM_REQUEST_READ"]
    assert 2 in reads
    assert sorted(rig.link.params.params) == sorted(names)
    assert rig.link.params.progress == (len(names), len(names))
    speed = rig.link.params.params["WPNAV_SPEED"].value
    assert speed == pytest.approx(rig.ap.settings.cruise_speed_m_s * 100.0)  # in cm/s
    h = rig.link.set_param("PID_X_KP", 0.75)
    rig.until(lambda: h.done)
    assert h.accepted and h.echo == pytest.approx(0.75)
    assert rig.vehicle.server.value("PID_X_KP") == 0.75
    echoes = [e for e in rig.events if isinstance(e, ParamEvent) and e.echo]
    assert echoes[-1].entry.name == "PID_X_KP"
    h = rig.link.set_param("PID_X_KP", -1.0)  # out of the vehicle's range (gains >= 0)
    rig.until(lambda: h.done)
    assert not h.accepted and h.echo == pytest.approx(0.75)
    assert "refused, the vehicle kept 0.75" in h.message


def ctrl_sets(r: VehicleRig) -> list[float]:
    """The CTRL_TYPE values the GCS sent, in order."""
    return [m.param_value for m in r.vehicle.received
            if m.get_type() == "PARAM_SET" and m.param_id == "CTRL_TYPE"]


def test_controller_shown_by_the_label_the_vehicle_announces(rig):
    """The vehicle says `Controller: PID` (CTRL_TYPE 0) as it starts, and again for the
    banner the link asks for at link up: the label is known from the start."""
    assert rig.link.fresh_snapshot().controller == "PID"
    h = rig.link.set_controller("2")
    rig.until(lambda: h.done)
    rig.settle()
    snap = rig.link.fresh_snapshot()
    assert h.accepted and snap.ctrl_type == 2 and snap.controller == "SE3"
    assert rig.ap.flight.controller == "se3"
    assert any("vehicle: Controller: SE3" in t for t in rig.logs())


def test_controller_key_cycles_and_wraps_when_the_vehicle_refuses(rig):
    labels = []
    for _ in range(4):
        h = rig.link.cycle_controller()
        rig.until(lambda h=h: h.done)
        rig.settle()  # and the set back to 0 after a refusal
        labels.append(rig.link.fresh_snapshot().controller)
    assert labels == ["IBSM", "SE3", "PID", "IBSM"]  # CTRL_TYPE 3 refused: back to 0
    assert ctrl_sets(rig) == [1.0, 2.0, 3.0, 0.0, 1.0]
    assert any("no CTRL_TYPE 3: back to CTRL_TYPE 0" in t for t in rig.logs())


def test_controller_by_label_steps_ctrl_type_until_announced(rig):
    h = rig.link.set_controller("se3")
    rig.until(lambda: h.done)
    assert h.accepted and (h.ctrl_type, h.label) == (2, "SE3")
    assert ctrl_sets(rig) == [1.0, 2.0]  # 0 is the present value: skipped
    assert rig.vehicle.server.value("CTRL_TYPE") == 2
    h = rig.link.set_controller("SE3")  # announced already: nothing to send
    assert h.done and h.accepted and ctrl_sets(rig) == [1.0, 2.0]
    h = rig.link.set_controller("pid")
    rig.until(lambda: h.done)
    assert h.accepted and h.ctrl_type == 0 and rig.link.fresh_snapshot().controller == "PID"


def test_controller_label_the_vehicle_lacks_is_a_clear_error(rig):
    """The present CTRL_TYPE 0 is labelled already (the vehicle said `Controller: PID` at
    link up), so the search tries only 1, 2 and the refused 3."""
    h = rig.link.set_controller("lqr")
    rig.until(lambda: h.done)
    assert not h.accepted
    assert h.error == ("the vehicle has no controller 'lqr' (CTRL_TYPE values it took "
                       "announced: IBSM, SE3)")
    assert ctrl_sets(rig) == [1.0, 2.0, 3.0]  # 3 refused: no more
    with pytest.raises(ValueError, match="CTRL_TYPE must be >= 0"):
        rig.link.set_controller("-1")


def _announcement(msg) -> bool:
    return msg.get_type() == "STATUSTEXT" and msg.text.startswith("Controller:")


def test_controller_label_search_tries_an_unlabelled_present_value_last(tmp_path):
    """The vehicle's `Controller: PID` at start and at link up are lost on the wire: the
    present CTRL_TYPE 0 has no label, so it is tried once the others are done."""
    r = VehicleRig(tmp_path)
    r.transport.drops.append(_announcement)
    r.connect()
    r.transport.drops.remove(_announcement)
    assert r.link.fresh_snapshot().controller == "CTRL_TYPE 0"  # read at link up, no label
    h = r.link.set_controller("lqr")
    r.until(lambda: h.done)
    assert not h.accepted
    assert h.error == ("the vehicle has no controller 'lqr' (CTRL_TYPE values it took "
                       "announced: IBSM, SE3, PID)")
    assert ctrl_sets(r) == [1.0, 2.0, 3.0, 0.0]  # 3 refused; 0 (unlabelled) tried last


def test_controller_label_needs_a_vehicle_that_announces(tmp_path):
    """The vehicle's `Controller: <label>` texts are lost on the wire (the real vehicle
    always says them): as a vehicle that does not announce."""
    r = VehicleRig(tmp_path)
    r.transport.drops.append(_announcement)
    r.connect()
    h = r.link.set_controller("ibsm")
    r.until(lambda: h.done)
    assert not h.accepted and "announced no 'Controller: <label>'" in h.error
    h = r.link.set_controller("1")  # a number needs no announcement
    r.until(lambda: h.done)
    assert h.accepted and r.link.fresh_snapshot().controller == "CTRL_TYPE 1"
    assert r.ap.flight.controller == "ibsm"
