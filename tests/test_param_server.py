"""Parameter protocol server and parameter file, with scripted messages and fake time."""

from __future__ import annotations

import math
import os

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_file import ParamFileError, load_params, save_params
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.param_spec import ParamSpec

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT32 = mavlink2.MAV_PARAM_TYPE_INT32
UINT8 = mavlink2.MAV_PARAM_TYPE_UINT8

SPECS = [
    ParamSpec("PID_KP_X", REAL32, 0.1, 0.0, 10.0, "x position gain"),
    ParamSpec("CTRL_TYPE", UINT8, 0, 0, 1, "0 PID, 1 IBSM"),
    ParamSpec("FS_TIMEOUT_MS", INT32, 1500, 100, 60000, "failsafe timeout, ms"),
    ParamSpec("ABCDEFGHIJKLMNOP", REAL32, 1.0, -5.0, 5.0, "16-character name"),
]


def wire(msg, src: mavlink2.MAVLink | None = None):
    """Pack ``msg`` with ``src`` and decode it as the other side would see it."""
    src = src or mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    rx = mavlink2.MAVLink(None, srcSystem=9, srcComponent=9)
    out = rx.parse_buffer(msg.pack(src))
    assert out is not None and len(out) == 1
    return out[0]


def gcs_set(name: str, value: float, param_type: int = REAL32, target=(1, 1)):
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    return wire(gcs.param_set_encode(target[0], target[1], name.encode(), value, param_type), gcs)


def gcs_read(name: str = "", index: int = -1, target=(1, 1)):
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    return wire(gcs.param_request_read_encode(target[0], target[1], name.encode(), index), gcs)


def gcs_list(target=(1, 0)):
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    return wire(gcs.param_request_list_encode(*target), gcs)


def vehicle_wire(msg):
    return wire(msg, mavlink2.MAVLink(None, srcSystem=1, srcComponent=1))


def types(msgs) -> list[str]:
    return [m.get_type() for m in msgs]


# ---- list ------------------------------------------------------------------------------


def test_request_list_is_paced_in_index_order_with_consistent_count():
    specs = [ParamSpec(f"P{i:04d}", REAL32, float(i), 0.0, 1e4) for i in range(600)]
    server = ParamServer(specs, list_rate_hz=100.0)
    assert server.handle(gcs_list(), now_s=10.0) == []
    assert server.pending_count == 600
    first = server.poll(10.0)
    assert [m.param_index for m in first] == [0]
    batch = server.poll(10.5)  # due: indices 1..50
    assert [m.param_index for m in batch] == list(range(1, 51))
    capped = server.poll(20.0, max_count=7)
    assert [m.param_index for m in capped] == list(range(51, 58))
    rest = server.poll(20.0)
    got = first + batch + capped + rest
    assert [m.param_index for m in got] == list(range(600))
    assert {m.param_count for m in got} == {600}
    assert [m.param_id for m in got] == [s.name for s in specs]
    assert [m.param_value for m in got[:3]] == [0.0, 1.0, 2.0]
    assert server.pending_count == 0
    assert server.poll(30.0) == []


def test_new_request_list_restarts_from_index_zero():
    server = ParamServer(SPECS, list_rate_hz=1.0)
    server.handle(gcs_list(), 0.0)
    assert [m.param_index for m in server.poll(1.0)] == [0, 1]
    server.handle(gcs_list(), 5.0)
    assert [m.param_index for m in server.poll(5.0)] == [0]


def test_list_for_other_system_or_component_is_ignored():
    server = ParamServer(SPECS)
    server.handle(gcs_list(target=(2, 0)), 0.0)
    server.handle(gcs_list(target=(1, 7)), 0.0)
    assert server.pending_count == 0
    server.handle(gcs_list(target=(0, 0)), 0.0)  # broadcast is for us
    assert server.pending_count == len(SPECS)


# ---- read ------------------------------------------------------------------------------


def test_read_by_name_and_by_index():
    server = ParamServer(SPECS)
    (by_name,) = server.handle(gcs_read("FS_TIMEOUT_MS"), 0.0)
    assert by_name.get_type() == "PARAM_VALUE"
    got = (by_name.param_id, by_name.param_value, by_name.param_index)
    assert got == ("FS_TIMEOUT_MS", 1500, 2)
    assert by_name.param_count == len(SPECS)
    (by_index,) = server.handle(gcs_read("IGNORED", index=3), 0.0)
    assert by_index.param_id == "ABCDEFGHIJKLMNOP"
    assert vehicle_wire(by_index).param_id == "ABCDEFGHIJKLMNOP"


def test_read_unknown_gives_param_error_to_requester_or_nothing():
    server = ParamServer(SPECS)
    (err,) = server.handle(gcs_read("NO_SUCH"), 0.0)
    assert err.get_type() == "PARAM_ERROR"
    assert err.error == mavlink2.MAV_PARAM_ERROR_DOES_NOT_EXIST
    assert (err.target_system, err.target_component) == (255, 190)
    assert err.param_id == "NO_SUCH" and err.param_index == -1
    (err_idx,) = server.handle(gcs_read(index=99), 0.0)
    assert err_idx.param_index == 99
    quiet = ParamServer(SPECS, param_error=False)
    assert quiet.handle(gcs_read("NO_SUCH"), 0.0) == []
    assert quiet.handle(gcs_read(index=4), 0.0) == []


# ---- set -------------------------------------------------------------------------------


def test_accepted_set_stores_calls_on_change_and_echoes():
    changes: list[tuple[str, float]] = []
    server = ParamServer(SPECS, on_change=lambda n, v: changes.append((n, v)))
    (echo,) = server.handle(gcs_set("PID_KP_X", 0.7), 0.0)
    assert echo.get_type() == "PARAM_VALUE" and echo.param_id == "PID_KP_X"
    assert server.value("PID_KP_X") == 0.7  # float32 on the wire, shortest decimal stored
    assert math.isclose(echo.param_value, 0.7)
    assert changes == [("PID_KP_X", 0.7)]
    server.handle(gcs_set("PID_KP_X", 0.7), 1.0)  # retransmission: echoed, no new change
    assert changes == [("PID_KP_X", 0.7)]


def test_integer_param_is_c_cast_on_the_wire_and_accepts_real32_typed_set():
    server = ParamServer(SPECS)
    # pymavlink's param_set_send says REAL32 whatever the parameter; we trust the spec.
    (echo,) = server.handle(gcs_set("FS_TIMEOUT_MS", 2500.0, REAL32), 0.0)
    on_wire = vehicle_wire(echo)
    assert on_wire.param_type == INT32
    assert on_wire.param_value == 2500.0  # C-cast: the number itself, not its bytes
    assert server.value("FS_TIMEOUT_MS") == 2500


@pytest.mark.parametrize(
    "name, value",
    [
        ("PID_KP_X", math.nan),
        ("PID_KP_X", math.inf),
        ("PID_KP_X", 10.5),
        ("PID_KP_X", -0.1),
        ("CTRL_TYPE", 0.5),
        ("CTRL_TYPE", 2.0),
        ("FS_TIMEOUT_MS", 99.0),
    ],
)
def test_rejected_set_answers_current_value_unchanged(name, value):
    changes: list[tuple[str, float]] = []
    server = ParamServer(SPECS, on_change=lambda n, v: changes.append((n, v)))
    before = server.values
    replies = server.handle(gcs_set(name, value), 0.0)
    assert types(replies) == ["PARAM_VALUE", "PARAM_ERROR"]
    assert replies[0].param_value == pytest.approx(before[name])
    assert replies[1].error == mavlink2.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
    assert server.values == before
    assert changes == []


def test_on_change_veto_keeps_old_value():
    def veto(name: str, value: float) -> None:
        raise ValueError("not while flying")

    server = ParamServer(SPECS, on_change=veto)
    replies = server.handle(gcs_set("CTRL_TYPE", 1.0), 0.0)
    assert types(replies) == ["PARAM_VALUE", "PARAM_ERROR"]
    assert replies[0].param_value == 0
    assert server.value("CTRL_TYPE") == 0


def test_set_unknown_name_or_wrong_target_changes_nothing():
    server = ParamServer(SPECS)
    before = server.values
    assert types(server.handle(gcs_set("NO_SUCH", 1.0), 0.0)) == ["PARAM_ERROR"]
    assert server.handle(gcs_set("PID_KP_X", 2.0, target=(3, 1)), 0.0) == []
    assert server.handle(gcs_set("PID_KP_X", 2.0, target=(1, 50)), 0.0) == []
    assert server.values == before


def test_untrusted_set_is_refused_but_reads_work():
    changes: list[tuple[str, float]] = []
    server = ParamServer(SPECS, on_change=lambda n, v: changes.append((n, v)))
    replies = server.handle(gcs_set("CTRL_TYPE", 1.0), 0.0, trusted=False)
    assert types(replies) == ["PARAM_VALUE", "PARAM_ERROR"]
    assert replies[0].param_value == 0
    assert replies[1].error == mavlink2.MAV_PARAM_ERROR_PERMISSION_DENIED
    assert server.value("CTRL_TYPE") == 0 and changes == []
    assert types(server.handle(gcs_read("CTRL_TYPE"), 0.0, trusted=False)) == ["PARAM_VALUE"]


def test_set_value_for_vehicle_changes():
    changes: list[tuple[str, float]] = []
    server = ParamServer(SPECS, on_change=lambda n, v: changes.append((n, v)))
    (msg,) = server.set_value("CTRL_TYPE", 1, now_s=3.0)
    assert (msg.param_id, msg.param_value, msg.param_index) == ("CTRL_TYPE", 1.0, 1)
    assert changes == []
    server.set_value("PID_KP_X", 2.0, now_s=3.0, notify=True)
    assert changes == [("PID_KP_X", 2.0)]
    with pytest.raises(ValueError):
        server.set_value("CTRL_TYPE", 7, now_s=3.0)
    with pytest.raises(KeyError):
        server.set_value("NO_SUCH", 1, now_s=3.0)
    assert server.value("CTRL_TYPE") == 1


# ---- construction ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(name="A" * 17, param_type=REAL32, default=0, minimum=0, maximum=1),
        dict(name="", param_type=REAL32, default=0, minimum=0, maximum=1),
        dict(name="HAS SPACE", param_type=REAL32, default=0, minimum=0, maximum=1),
        dict(name="X", param_type=REAL32, default=2, minimum=0, maximum=1),
        dict(name="X", param_type=REAL32, default=0, minimum=0, maximum=math.inf),
        dict(name="X", param_type=INT32, default=0.5, minimum=0, maximum=1),
        dict(name="X", param_type=UINT8, default=0, minimum=0, maximum=300),
        dict(name="X", param_type=mavlink2.MAV_PARAM_TYPE_REAL64, default=0, minimum=0,
             maximum=1),
    ],
)
def test_bad_spec_is_refused(kwargs):
    with pytest.raises(ValueError):
        ParamSpec(**kwargs)


def test_initial_values_override_defaults_and_are_checked():
    server = ParamServer(SPECS, values={"CTRL_TYPE": 1})
    assert server.value("CTRL_TYPE") == 1 and server.value("PID_KP_X") == 0.1
    with pytest.raises(ValueError):
        ParamServer(SPECS, values={"NO_SUCH": 1})
    with pytest.raises(ValueError):
        ParamServer(SPECS, values={"CTRL_TYPE": 5})
    with pytest.raises(ValueError):
        ParamServer(SPECS + [SPECS[0]])


# ---- persistence -----------------------------------------------------------------------


def test_save_load_round_trip_is_atomic(tmp_path):
    path = tmp_path / "params.yaml"
    values = {"PID_KP_X": 1e-05, "CTRL_TYPE": 1.0, "FS_TIMEOUT_MS": 2000.0}
    save_params(path, values)
    assert "CTRL_TYPE: 1\n" in path.read_text()
    assert load_params(path, SPECS) == values
    save_params(path, {"PID_KP_X": 0.25})
    assert load_params(path, SPECS) == {"PID_KP_X": 0.25}
    assert os.listdir(tmp_path) == ["params.yaml"]  # no temp files left behind
    with pytest.raises(ValueError):
        save_params(path, {"PID_KP_X": math.nan})
    assert load_params(path, SPECS) == {"PID_KP_X": 0.25}
    assert os.listdir(tmp_path) == ["params.yaml"]


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("PID_KP_X: [1, 2\n", "YAML"),
        ("- 1\n- 2\n", "mapping"),
        ("NO_SUCH: 1\n", "unknown"),
        ("PID_KP_X: 11\n", "outside"),
        ("CTRL_TYPE: 0.5\n", "integer"),
        ("PID_KP_X: fast\n", "number"),
        ("CTRL_TYPE: true\n", "number"),
        ("PID_KP_X: .nan\n", "finite"),
    ],
)
def test_load_rejects_bad_files(tmp_path, text, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ParamFileError, match=fragment):
        load_params(path, SPECS)


def test_load_empty_and_missing(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing\n")
    assert load_params(empty, SPECS) == {}
    with pytest.raises(FileNotFoundError):
        load_params(tmp_path / "missing.yaml", SPECS)


# ---- linked names (ParamSpec.same_as) ---------------------------------------------

LINKED = SPECS + [
    ParamSpec("OLD_ID", INT32, 1, 1, 255, "system id"),
    ParamSpec("NEW_ID", INT32, 1, 1, 255, "system id, newer name", same_as="OLD_ID"),
]


def test_linked_names_are_set_together_and_both_broadcast():
    changes = []
    server = ParamServer(LINKED, on_change=lambda n, v: changes.append((n, v)))
    out = server.handle(gcs_set("NEW_ID", 7.0), 0.0)
    assert [(m.param_id, m.param_value) for m in out] == [("NEW_ID", 7.0), ("OLD_ID", 7.0)]
    assert server.value("OLD_ID") == server.value("NEW_ID") == 7.0
    assert changes == [("NEW_ID", 7.0)]
    out = server.set_value("OLD_ID", 9.0, 0.0)
    assert [m.param_id for m in out] == ["OLD_ID", "NEW_ID"]
    assert server.value("NEW_ID") == 9.0
    bad = server.handle(gcs_set("OLD_ID", 300.0), 0.0)
    assert types(bad) == ["PARAM_VALUE", "PARAM_ERROR"]
    assert server.value("OLD_ID") == server.value("NEW_ID") == 9.0
    assert server.linked("PID_KP_X") == ("PID_KP_X",)


def test_a_vetoed_change_keeps_both_linked_names():
    def veto(name, value):
        raise ValueError("no")

    server = ParamServer(LINKED, on_change=veto)
    server.handle(gcs_set("NEW_ID", 5.0), 0.0)
    assert server.value("OLD_ID") == server.value("NEW_ID") == 1.0


def test_linked_values_given_at_start_and_bad_links_refused():
    server = ParamServer(LINKED, values={"NEW_ID": 4})
    assert server.value("OLD_ID") == 4.0
    with pytest.raises(ValueError, match="not in the table"):
        ParamServer(SPECS + [ParamSpec("NEW_ID", INT32, 1, 1, 255, same_as="NOPE")])
    with pytest.raises(ValueError, match="bounds"):
        ParamServer(SPECS + [ParamSpec("OLD_ID", INT32, 1, 1, 255),
                             ParamSpec("NEW_ID", INT32, 1, 1, 100, same_as="OLD_ID")])
    with pytest.raises(ValueError, match="itself"):
        ParamSpec("OLD_ID", INT32, 1, 1, 255, same_as="OLD_ID")
