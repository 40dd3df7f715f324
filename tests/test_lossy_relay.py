"""The lossy link harness itself: a seed names a loss pattern, per direction.

The same seed over the same datagram sequence drops, duplicates and delays the same
datagrams; other seeds and the other direction differ.  Checked on the pattern, on the
fake-time link and through the UDP relay.
"""

from __future__ import annotations

import socket
import time
from collections import Counter

import pytest

from tests.support.lossy_relay import (
    TO_CLIENT,
    TO_VEHICLE,
    FakeTimeLink,
    Impairment,
    LossPattern,
    LossyRelay,
)

LOSSY = Impairment(loss=0.3, duplicate=0.2, max_delay_s=0.05)


def fates(seed: int, direction: int, n: int, impairment: Impairment = LOSSY) -> list:
    pattern = LossPattern(seed, direction, impairment)
    return [pattern.fate() for _ in range(n)]


def test_same_seed_names_the_same_drops_duplicates_and_delays():
    a, b = fates(5, TO_VEHICLE, 1000), fates(5, TO_VEHICLE, 1000)
    assert a == b
    dropped = [i for i, f in enumerate(a) if not f]
    doubled = [i for i, f in enumerate(a) if len(f) == 2]
    assert 250 < len(dropped) < 350  # 30 % of 1000
    assert 0.15 * 700 < len(doubled) < 0.25 * 700  # 20 % of those kept
    assert all(0.0 <= d <= 0.05 for f in a for d in f)


def test_other_seeds_and_the_other_direction_are_other_patterns():
    drops = {}
    for seed, direction in [(5, TO_VEHICLE), (6, TO_VEHICLE), (5, TO_CLIENT), (0, TO_VEHICLE)]:
        drops[seed, direction] = {i for i, f in enumerate(fates(seed, direction, 1000)) if not f}
    patterns = list(drops.values())
    for i, x in enumerate(patterns):
        for y in patterns[i + 1:]:
            assert x != y and len(x & y) < 0.5 * len(x)  # independent: ~30 % overlap


def test_the_nth_fate_does_not_depend_on_the_rates():
    """Always four draws per datagram: more loss drops a superset, same copies' delays."""
    light = fates(9, TO_VEHICLE, 500, Impairment(0.1, 0.0, 0.05))
    heavy = fates(9, TO_VEHICLE, 500, Impairment(0.3, 0.0, 0.05))
    assert {i for i, f in enumerate(light) if not f} < {i for i, f in enumerate(heavy) if not f}
    assert all(h == lt for lt, h in zip(light, heavy, strict=True) if h)


def test_bad_impairments_are_refused():
    for bad in ((1.5, 0.0, 0.0), (0.1, -0.1, 0.0), (0.1, 0.1, -1.0)):
        with pytest.raises(ValueError, match="must be"):
            Impairment(*bad)


def test_fake_time_link_delivers_the_patterns_fates_in_arrival_order():
    link = FakeTimeLink(3, LOSSY, latency_s=0.002)
    for i in range(300):
        link.send(TO_VEHICLE, str(i).encode(), i * 0.001)
    assert link.receive(TO_VEHICLE, 0.0019) == []  # nothing before the latency
    got = [int(d) for d in link.receive(TO_VEHICLE, 10.0)]
    want = Counter({i: len(f) for i, f in enumerate(fates(3, TO_VEHICLE, 300)) if f})
    assert Counter(got) == want
    assert got != sorted(got)  # reordered by the delays
    assert link.next_arrival_s() is None and link.receive(TO_CLIENT, 10.0) == []


# ---- the UDP relay ----------------------------------------------------------------------


def _await(cond, timeout_s: float = 10.0) -> None:
    """Poll ``cond`` until it holds; fail after ``timeout_s`` (a generous bound)."""
    end = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < end, "condition not met"
        time.sleep(0.005)


def _pair(relay: LossyRelay) -> tuple[socket.socket, socket.socket]:
    vehicle, client = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    for sock in (vehicle, client):  # room for every datagram, however late we read
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        sock.bind(("127.0.0.1", 0))
    vehicle.sendto(b"hello", ("127.0.0.1", relay.b_port))  # the relay learns the vehicle
    _await(lambda: relay.vehicle_addr is not None)
    return vehicle, client


def _receive(sock: socket.socket, count: int, timeout_s: float = 10.0) -> list[bytes]:
    """Exactly ``count`` datagrams (fails if they do not come within ``timeout_s``)."""
    out, end = [], time.monotonic() + timeout_s
    while len(out) < count:
        sock.settimeout(max(0.001, end - time.monotonic()))
        try:
            out.append(sock.recv(100))
        except TimeoutError:
            raise AssertionError(f"{len(out)} of {count} datagrams arrived") from None
    return out


def test_lossless_relay_delivers_everything_in_order():
    with LossyRelay(seed=1) as relay:
        vehicle, client = _pair(relay)
        for i in range(50):
            client.sendto(str(i).encode(), ("127.0.0.1", relay.a_port))
        assert _receive(vehicle, 50) == [str(i).encode() for i in range(50)]
        vehicle.sendto(b"back", ("127.0.0.1", relay.b_port))
        assert _receive(client, 1) == [b"back"]


def test_lossy_relay_applies_the_seeds_pattern_to_the_nth_datagram():
    with LossyRelay(seed=5, impairment=LOSSY) as relay:
        vehicle, client = _pair(relay)
        want = Counter({i: len(f) for i, f in enumerate(fates(5, TO_VEHICLE, 300)) if f})
        for i in range(300):
            client.sendto(str(i).encode(), ("127.0.0.1", relay.a_port))
        got = [int(d) for d in _receive(vehicle, sum(want.values()))]
        to_vehicle, _ = relay.stats()
        _await(lambda: to_vehicle.seen == 300)
    assert Counter(got) == want  # the same datagrams dropped and duplicated
    assert got != sorted(got)  # reordered
    assert (to_vehicle.dropped, to_vehicle.duplicated) == (
        300 - len(want), sum(n == 2 for n in want.values()))
