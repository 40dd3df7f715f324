"""The lossy relay harness itself: seeded loss, duplication and reordering."""

import socket
import time

from tests.lossy_relay import LossyRelay


def _pair(relay: LossyRelay) -> tuple[socket.socket, socket.socket]:
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    vehicle.sendto(b"hello", ("127.0.0.1", relay.b_port))  # relay learns the vehicle
    time.sleep(0.05)
    return vehicle, client


def _collect(sock: socket.socket, seconds: float) -> list[bytes]:
    sock.settimeout(0.05)
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            out.append(sock.recv(100))
        except TimeoutError:
            pass
    return out


def test_lossless_relay_delivers_everything_in_order():
    with LossyRelay(seed=1) as relay:
        vehicle, client = _pair(relay)
        for i in range(50):
            client.sendto(str(i).encode(), ("127.0.0.1", relay.a_port))
        got = _collect(vehicle, 0.5)
        assert got == [str(i).encode() for i in range(50)]
        vehicle.sendto(b"back", ("127.0.0.1", relay.b_port))
        assert _collect(client, 0.3) == [b"back"]


def test_lossy_relay_drops_duplicates_and_reorders_reproducibly():
    counts = []
    for _ in range(2):
        with LossyRelay(seed=5, loss=0.3, duplicate=0.2, max_delay_s=0.05) as relay:
            vehicle, client = _pair(relay)
            for i in range(300):
                client.sendto(str(i).encode(), ("127.0.0.1", relay.a_port))
                if i % 20 == 19:
                    time.sleep(0.002)  # stay well inside the socket buffers
            got = _collect(vehicle, 0.8)
            assert relay.stats.to_vehicle == 300
            counts.append((relay.stats.dropped, relay.stats.duplicated))
        nums = [int(g) for g in got]
        assert 0.2 * 300 < relay.stats.dropped < 0.4 * 300
        assert len(nums) > len(set(nums))  # duplicates arrived
        assert nums != sorted(nums)  # reordered
    assert counts[0] == counts[1]  # same seed, same decisions
