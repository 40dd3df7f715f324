"""A fleet over worker processes, state-machine level: two ``FleetLoop``s (as two workers
would run them) of real vehicles on fake links, joined by a real ``WorkerChannel`` (the
socket pairs the workers share), on one fake clock; and how ``--workers`` splits a fleet.
"""

from __future__ import annotations

import pytest

from autopilot.cli.fleet import FleetLoop
from autopilot.cli.fleet_channel import ITEM_PARAMS, WorkerChannel, socket_mesh
from autopilot.cli.fleet_workers import blocks
from autopilot.cli.options import OptionError
from autopilot.cli.run_options import (
    VEHICLES_PER_WORKER,
    auto_workers,
    build_parser,
    worker_count,
)
from autopilot.mavlink.param_file import ParamSections
from autopilot.vehicle.vehicle import Vehicle
from tests.support.fleet_fakes import ARM, GCS_PEER, acks, arm, decoded, member
from tests.support.realtime_fakes import Clock


def two_workers(per_worker: int = 2):
    """Workers 0 and 1, ``per_worker`` vehicles each (sysids 1.. in order)."""
    clock = Clock()
    mesh = socket_mesh(2)
    sysids = list(range(1, 2 * per_worker + 1))
    worker_of = {s: (s - 1) // per_worker for s in sysids}
    loops, links = [], []
    for w in range(2):
        pairs = [member(s, clock) for s in sysids if worker_of[s] == w]
        channel = WorkerChannel(w, mesh[w], worker_of)
        loops.append(FleetLoop([m for m, _ in pairs], 1.0, clock=clock, wait=lambda t: None,
                               remote=channel, own=frozenset()))
        links += [lk for _, lk in pairs]
    return loops, links, clock


def passes(loops, clock, n: int = 2) -> None:
    """``n`` passes of each worker; the channel's datagrams are read in the next one."""
    for _ in range(n):
        clock.t += 0.05
        for loop in loops:
            loop.run_pass()


def vehicles(loops) -> list[Vehicle]:
    return [m.vehicle for loop in loops for m in loop.members]


def test_a_command_for_the_other_workers_vehicle_is_handled_and_answered_there():
    loops, links, clock = two_workers()
    passes(loops, clock, 1)
    links[0].incoming.append((GCS_PEER, arm(4)))  # reached sysid 1's socket, in worker 0
    passes(loops, clock)
    assert [v.armed for v in vehicles(loops)] == [False, False, False, True]
    assert [len(acks(lk)) for lk in links] == [0, 0, 0, 1]  # sysid 4 answers itself
    assert links[3].sent[-1][0] == GCS_PEER  # to the peer key the message came from
    assert loops[0].stats.routed == 1


def test_a_message_without_a_target_reaches_every_vehicle_of_every_worker():
    loops, links, clock = two_workers()
    passes(loops, clock, 1)
    links[3].incoming.append((GCS_PEER, arm(0)))
    passes(loops, clock)
    assert all(v.armed for v in vehicles(loops))
    assert [len(acks(lk)) for lk in links] == [1, 1, 1, 1]


def test_copies_reaching_both_workers_are_handled_once_and_a_resend_again():
    loops, links, clock = two_workers()
    passes(loops, clock, 1)
    msg = decoded("param_request_read_encode", 3, 1, b"CTRL_TYPE", -1)
    for lk in links:  # a ground station writing each message to every vehicle it heard
        lk.incoming.append((GCS_PEER, msg))
    passes(loops, clock)
    values = [m for _p, m in links[2].also if m.get_type() == "PARAM_VALUE"]
    assert len(values) == 1
    assert sum(loop.stats.copies for loop in loops) == 3
    links[2].incoming.append((GCS_PEER, msg))  # the same bytes on the same socket: a resend
    clock.t += 1.0
    passes(loops, clock)
    values = [m for _p, m in links[2].also if m.get_type() == "PARAM_VALUE"]
    assert len(values) == 2


def test_a_target_outside_the_fleet_stays_with_the_vehicle_that_got_it():
    loops, links, clock = two_workers()
    passes(loops, clock, 1)
    links[1].incoming.append((GCS_PEER, arm(9)))
    passes(loops, clock)
    assert not any(v.armed for v in vehicles(loops))
    assert all(loop.stats.routed == 0 for loop in loops)


def test_a_workers_parameter_sections_reach_the_files_one_writer(tmp_path):
    mesh = socket_mesh(2)
    worker_of = {1: 0, 2: 1}
    writer = ParamSections(tmp_path / "fleet.yaml")
    other = ParamSections(tmp_path / "fleet.yaml")  # the forked worker's copy
    w0, w1 = WorkerChannel(0, mesh[0], worker_of), WorkerChannel(1, mesh[1], worker_of)
    w0.on_params = writer.put
    other.relay = lambda sysid, values: w1.send(0, (ITEM_PARAMS, sysid, values))
    other.put(2, {"WPNAV_SPEED": 150.0})
    assert not other.dirty and not other.sections  # nothing written by that worker
    assert w0.receive() == []
    assert writer.dirty == {2} and writer.sections[2] == {"WPNAV_SPEED": 150.0}
    writer.flush()
    assert ParamSections(tmp_path / "fleet.yaml").sections == {2: {"WPNAV_SPEED": 150.0}}


def test_a_full_channel_drops_and_counts_instead_of_blocking():
    mesh = socket_mesh(2)
    w0 = WorkerChannel(0, mesh[0], {1: 0, 2: 1})
    msg = arm(2)
    sent = 0
    while w0.dropped == 0:
        w0.forward(1, 1, GCS_PEER, True, msg)
        sent += 1
        assert sent < 1_000_000
    got = WorkerChannel(1, mesh[1], {1: 0, 2: 1}).receive()
    assert len(got) == sent - 1 and got[0][0] == 1 and got[0][3].command == ARM


@pytest.mark.parametrize("count, cpus, expected", [
    (1, 2, 1), (VEHICLES_PER_WORKER, 2, 1), (VEHICLES_PER_WORKER + 1, 2, 2), (250, 2, 2),
    (250, 8, 7), (100, 1, 1),
])
def test_auto_gives_one_worker_per_block_of_vehicles_at_most_one_per_core(count, cpus,
                                                                          expected):
    assert auto_workers(count, cpus) == expected


def test_blocks_are_contiguous_cover_every_vehicle_once_and_differ_by_one_at_most():
    for count in (2, 7, 100, 250):
        for w in (1, 2, 3):
            parts = blocks(count, w)
            assert [i for part in parts for i in part] == list(range(count))
            sizes = [len(part) for part in parts]
            assert max(sizes) - min(sizes) <= 1


@pytest.mark.parametrize("workers", ["0", "5", "two", "-1"])
def test_a_worker_count_outside_one_to_count_is_refused(workers):
    args = build_parser().parse_args(["--count", "4", "--workers", workers])
    with pytest.raises(OptionError, match=r"--workers must be auto or 1\.\.4"):
        worker_count(args)
