"""VehicleLink's parameters and controller selection against a scripted vehicle: the
table fetched with its gaps filled, a set echoed or refused, and CTRL_TYPE chosen by
number or by the label the vehicle announces."""

from __future__ import annotations

import pytest

from gcs.link.events import ParamEvent
from tests.support.gcs_link_rig import Rig


@pytest.fixture
def rig(tmp_path) -> Rig:
    r = Rig(tmp_path)
    r.run(0.2)
    return r


def test_param_fetch_fills_gaps_and_set_shows_echo(tmp_path):
    r = Rig(tmp_path, drop_param_index=2)
    r.run(0.2)
    r.link.fetch_params()
    r.run(0.5)
    assert len(r.link.params.params) == 3 and r.link.params.fetching
    r.run(1.0)  # quiet for 1 s: the missing index is read by index
    assert sorted(r.link.params.params) == ["CTRL_TYPE", "PID_X_KD", "PID_X_KP", "WPNAV_SPEED"]
    assert not r.link.params.fetching and r.link.params.progress == (4, 4)
    assert r.link.params.params["WPNAV_SPEED"].value == 100.0  # cm/s, as the vehicle sends
    h = r.link.set_param("PID_X_KP", 0.75)
    r.run(0.05)
    assert h.accepted and h.echo == pytest.approx(0.75)
    assert r.vehicle.params.value("PID_X_KP") == 0.75
    echoes = [e for e in r.events if isinstance(e, ParamEvent) and e.echo]
    assert echoes[-1].entry.name == "PID_X_KP"
    h = r.link.set_param("PID_X_KP", -1.0)  # out of the vehicle's range (gains >= 0)
    r.run(0.05)
    assert h.done and not h.accepted and h.echo == pytest.approx(0.75)
    assert "refused, the vehicle kept 0.75" in h.message


def ctrl_sets(r: Rig) -> list[float]:
    """The CTRL_TYPE values the GCS sent, in order."""
    return [m.param_value for m in r.vehicle.received
            if m.get_type() == "PARAM_SET" and m.param_id == "CTRL_TYPE"]


def test_controller_shown_by_the_label_the_vehicle_announces(rig):
    assert rig.link.fresh_snapshot().controller == "CTRL_TYPE 0"  # read at link up, no label
    h = rig.link.set_controller("2")
    rig.run(0.05)
    snap = rig.link.fresh_snapshot()
    assert h.accepted and snap.ctrl_type == 2 and snap.controller == "SE3"
    assert any("vehicle: Controller: SE3" in t for t in rig.logs())


def test_controller_key_cycles_and_wraps_when_the_vehicle_refuses(rig):
    labels = []
    for _ in range(4):
        rig.link.cycle_controller()
        rig.run(0.05)
        labels.append(rig.link.fresh_snapshot().controller)
    assert labels == ["IBSM", "SE3", "PID", "IBSM"]  # CTRL_TYPE 3 refused: back to 0
    assert ctrl_sets(rig) == [1.0, 2.0, 3.0, 0.0, 1.0]
    assert any("no CTRL_TYPE 3: back to CTRL_TYPE 0" in t for t in rig.logs())


def test_controller_by_label_steps_ctrl_type_until_announced(rig):
    h = rig.link.set_controller("se3")
    rig.run(0.1)
    assert h.accepted and (h.ctrl_type, h.label) == (2, "SE3")
    assert ctrl_sets(rig) == [1.0, 2.0]  # 0 is the present value: skipped
    assert rig.vehicle.params.value("CTRL_TYPE") == 2
    h = rig.link.set_controller("SE3")  # announced already: nothing to send
    assert h.done and h.accepted and ctrl_sets(rig) == [1.0, 2.0]
    h = rig.link.set_controller("pid")
    rig.run(0.1)
    assert h.accepted and h.ctrl_type == 0 and rig.link.fresh_snapshot().controller == "PID"


def test_controller_label_the_vehicle_lacks_is_a_clear_error(rig):
    h = rig.link.set_controller("lqr")
    rig.run(0.2)
    assert h.done and not h.accepted
    assert h.error == ("the vehicle has no controller 'lqr' (CTRL_TYPE values it took "
                       "announced: IBSM, SE3, PID)")
    assert ctrl_sets(rig) == [1.0, 2.0, 3.0, 0.0]  # 3 refused; 0 (unlabelled) tried last
    with pytest.raises(ValueError, match="CTRL_TYPE must be >= 0"):
        rig.link.set_controller("-1")


def test_controller_label_needs_a_vehicle_that_announces(tmp_path):
    r = Rig(tmp_path, announce=False)
    r.run(0.2)
    h = r.link.set_controller("ibsm")
    r.run(4.0)
    assert h.done and not h.accepted and "announced no 'Controller: <label>'" in h.error
    h = r.link.set_controller("1")  # a number needs no announcement
    r.run(0.05)
    assert h.accepted and r.link.fresh_snapshot().controller == "CTRL_TYPE 1"
