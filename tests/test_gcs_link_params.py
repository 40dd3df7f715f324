"""VehicleLink's parameters and controller selection against the real vehicle in-process
(tests.support.gcs_link_rig.VehicleRig, ideal sensing, fake time): the table fetched
with its gaps filled, a set echoed or refused, and CTRL_TYPE chosen by number or by the
label the vehicle announces."""

from __future__ import annotations

import numpy as np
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
    """The CTRL_TYPE values the GCS sent, in order, a value resent in a row once (a set
    is resent while the vehicle reports another value: a refused one ATTEMPTS times)."""
    sent = [m.param_value for m in r.vehicle.received
            if m.get_type() == "PARAM_SET" and m.param_id == "CTRL_TYPE"]
    return [v for i, v in enumerate(sent) if i == 0 or v != sent[i - 1]]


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


# ---- a PARAM_VALUE with another value: a late answer, or the vehicle's refusal ----------

def _sent(r: VehicleRig, name: str) -> list[float]:
    """Every value the GCS sent in a PARAM_SET of ``name``, resends included."""
    return [m.param_value for m in r.vehicle.received
            if m.get_type() == "PARAM_SET" and m.param_id == name]


def _heard_after(r: VehicleRig, t: float, name: str) -> list[float]:
    """The values of the PARAM_VALUEs of ``name`` the link heard from GCS time ``t`` on."""
    return [m.param_value for s, m in r.transport.heard
            if s >= t and m.get_type() == "PARAM_VALUE" and m.param_id == name]


def _up_with_the_read_unanswered(tmp_path) -> VehicleRig:
    """Link up, the CTRL_TYPE read it sends at link up not yet answered."""
    r = VehicleRig(tmp_path)
    r.until(lambda: r.link.fresh_snapshot().connected)
    assert r.link.fresh_snapshot().ctrl_type is None
    return r


def test_set_after_link_up_is_not_ended_by_the_late_read_answer(tmp_path):
    r = _up_with_the_read_unanswered(tmp_path)
    t = r.now
    h = r.link.set_param("CTRL_TYPE", 2)
    r.until(lambda: h.done)
    assert _heard_after(r, t, "CTRL_TYPE")[0] == 0.0  # the read's answer, the set pending
    assert h.accepted and h.echo == 2.0 and "echoed by the vehicle" in h.message
    assert set(_sent(r, "CTRL_TYPE")) == {2.0}
    assert r.vehicle.server.value("CTRL_TYPE") == 2 and r.ap.flight.controller == "se3"
    assert not any("refused" in t for t in r.logs())


def test_controller_by_label_right_after_link_up(tmp_path):
    r = _up_with_the_read_unanswered(tmp_path)
    h = r.link.set_controller("se3")
    r.until(lambda: h.done)
    assert h.accepted and (h.ctrl_type, h.label) == (2, "SE3"), h.message
    assert r.ap.flight.controller == "se3"
    assert r.link.fresh_snapshot().controller == "SE3"


def test_set_superseded_its_late_echo_does_not_end_the_newer_set(rig):
    t = rig.now
    first = rig.link.set_param("PID_X_KP", 0.5)
    second = rig.link.set_param("PID_X_KP", 0.75)  # before the first's echo
    rig.until(lambda: second.done)
    assert first.done and not first.accepted and first.error == "superseded by a newer set"
    assert _heard_after(rig, t, "PID_X_KP")[0] == 0.5  # the first set's echo came first
    assert second.accepted and second.echo == 0.75
    assert rig.vehicle.server.value("PID_X_KP") == 0.75


def test_refused_only_once_every_attempt_is_answered_with_the_kept_value(rig):
    kept = float(np.float32(rig.vehicle.server.value("PID_X_KP")))  # as on the wire
    t = rig.now
    h = rig.link.set_param("PID_X_KP", -1.0)  # out of the vehicle's range (gains >= 0)
    rig.until(lambda: h.done)
    attempts = rig.link.params.attempts
    assert _sent(rig, "PID_X_KP") == [-1.0] * attempts
    assert _heard_after(rig, t, "PID_X_KP") == [kept] * attempts
    assert rig.now - t < rig.link.params.timeout_s  # resent on each answer, no timeout
    assert not h.accepted and h.echo == kept
    assert h.message == f"PID_X_KP: refused, the vehicle kept {kept:.7g} (VALUE_OUT_OF_RANGE)"
    assert rig.logs().count(h.message) == 1
    assert np.float32(rig.vehicle.server.value("PID_X_KP")) == kept


def test_refused_when_the_last_answers_are_lost(rig):
    """The vehicle's first answer (its kept value) gets through, the later ones are lost:
    the set is resent on timeouts and, unanswered, ends refused with the kept value."""
    kept = float(np.float32(rig.vehicle.server.value("PID_X_KP")))
    heard: list[int] = []

    def after_the_first(msg) -> bool:
        if msg.get_type() == "PARAM_VALUE" and msg.param_id == "PID_X_KP":
            heard.append(1)
            return len(heard) > 1
        return False
    rig.transport.drops.append(after_the_first)
    t = rig.now
    h = rig.link.set_param("PID_X_KP", -1.0)
    rig.until(lambda: h.done)
    params = rig.link.params
    assert len(_sent(rig, "PID_X_KP")) == params.attempts == len(heard)
    assert rig.now - t >= (params.attempts - 1) * params.timeout_s  # timeouts
    assert not h.accepted and h.echo == kept and "refused, the vehicle kept" in h.message
    echoes = [e for e in rig.events if isinstance(e, ParamEvent) and e.echo]
    assert echoes[-1].entry.name == "PID_X_KP" and echoes[-1].entry.value == kept
