"""Ground-station figures with the vehicle at --speedup 20 (prints them; not a test).

Runs a real `autopilot --speedup 20` and the real `gcs` app in a pseudo-terminal of
170 x 48 (this script plays the terminal: it answers Textual's synchronized-output query
and reads everything the app draws), then measures:

- UI redraw rate: synchronized-output frames the app writes per second, on the ground
  and while flying the IBSM figure eight (GUIDED streaming); target >= 10 Hz.
- Keypress-to-screen latency: from writing a key to the terminal until its effect is
  drawn on it: ``h`` (hold, on the ground) until its log line, and ``p`` until the
  parameters screen (a whole-screen change); target < 100 ms.
- GCS CPU use: the app process's user+system time per wall second (all its threads,
  link included), on the ground and in flight; target < 0.5 core. Also the VehicleLink
  alone (no UI) in this process, for comparison.

    .venv/bin/python benchmarks/bench_gcs.py [--speedup 20] [--flight-s 10]

``--vehicles N`` (e.g. 20): N vehicles stream to the GCS's one port instead (sysids 1..N,
homes 10 m apart, at ``--speedup``, default 1 in this mode): `autopilot --count N` when
the vehicle has that option, else N `autopilot --sysid i` processes. It measures the
same on the ground and with every vehicle in the air (``T``: take off all): redraw rate
(target >= 5 Hz), ``v`` (next vehicle) until the log says the new active vehicle and
``h`` until its log line (target < 200 ms), and the GCS's CPU (target < 0.5 core); and
the FleetLink alone, without UI. In the air: ``A`` (arm all), then ``T`` (take off all).
"""

from __future__ import annotations

import argparse
import fcntl
import os
import pty
import re
import select
import signal
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COLS, ROWS = 170, 48
SYNC_END = b"\x1b[?2026l"
SYNC_QUERY = b"\x1b[?2026$p"
ANSI = re.compile(rb"\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][A-Z0-9]|\x1b[=>]")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (all threads)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Terminal:
    """The parent side of a pty running the GCS: reads output, counts frames, types keys."""

    def __init__(self, argv: list[str], env: dict[str, str]) -> None:
        pid, fd = pty.fork()
        if pid == 0:  # child: size the terminal, become the GCS
            fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLS, 0, 0))
            os.execvpe(argv[0], argv, env)
        self.pid, self.fd = pid, fd
        self.frames: list[float] = []
        self._text = bytearray()
        self._dropped = 0  # bytes of text already discarded from the front
        self._lock = threading.Lock()
        self._stop = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while not self._stop:
            ready, _, _ = select.select([self.fd], [], [], 0.1)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 1 << 16)
            except OSError:
                return
            now = time.monotonic()
            if SYNC_QUERY in data:  # "mode 2026 is supported": Textual then syncs frames
                os.write(self.fd, b"\x1b[?2026;2$y")
            plain = ANSI.sub(b"", data)
            with self._lock:
                self.frames += [now] * data.count(SYNC_END)
                self._text += plain
                drop = max(0, len(self._text) - 400_000)
                if drop:
                    del self._text[:drop]
                    self._dropped += drop

    def mark(self) -> int:
        """An offset into everything the app has written so far."""
        with self._lock:
            return self._dropped + len(self._text)

    def wait_text(self, needle: str, since: int, timeout_s: float) -> float | None:
        """Time at which ``needle`` appeared after text offset ``since`` (None: timeout)."""
        end = time.monotonic() + timeout_s
        pattern = needle.encode()
        while time.monotonic() < end:
            with self._lock:
                found = pattern in self._text[max(0, since - self._dropped - 200):]
            if found:
                return time.monotonic()
            time.sleep(0.001)
        return None

    def key(self, data: bytes) -> float:
        t = time.monotonic()
        os.write(self.fd, data)
        return t

    def frame_rate(self, t0: float, t1: float) -> float:
        with self._lock:
            n = sum(1 for t in self.frames if t0 <= t < t1)
        return n / (t1 - t0)

    def close(self) -> None:
        try:
            os.kill(self.pid, signal.SIGTERM)
            os.waitpid(self.pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
        self._stop = True
        os.close(self.fd)


def link_only_cpu(port: int, seconds: float) -> tuple[float, float]:
    """(CPU cores, msg/s) of a VehicleLink thread with no UI, in this process."""
    sys.path.insert(0, str(ROOT))
    from gcs.link.vehicle_link import VehicleLink

    link = VehicleLink(f"udpin:127.0.0.1:{port}")
    link.start()
    link.wait_connected(5.0)
    time.sleep(1.0)
    c0, t0 = time.process_time(), time.monotonic()
    time.sleep(seconds)
    cores = (time.process_time() - c0) / (time.monotonic() - t0)
    rate = link.fresh_snapshot().msg_rate_hz
    link.stop()
    return cores, rate


def measure_window(term: Terminal, seconds: float) -> tuple[float, float]:
    """(frames/s, CPU cores) of the GCS over the next ``seconds``."""
    c0, t0 = cpu_s(term.pid), time.monotonic()
    time.sleep(seconds)
    t1 = time.monotonic()
    return term.frame_rate(t0, t1), (cpu_s(term.pid) - c0) / (t1 - t0)


def log_key_latencies(term: Terminal, n: int) -> list[float]:
    """Milliseconds from 'h' (hold) to its "> hold (LOITER)" log line on the terminal."""
    out = []
    for _ in range(n):
        since = term.mark()
        t0 = term.key(b"h")
        t1 = term.wait_text("> hold (LOITER)", since, 3.0)
        if t1 is not None:
            out.append(1000.0 * (t1 - t0))
        time.sleep(0.3)
    return out


def key_latencies(term: Terminal, n: int) -> list[float]:
    """Milliseconds from 'p' to the parameters screen on the terminal, ``n`` times."""
    out = []
    for _ in range(n):
        since = term.mark()
        t0 = term.key(b"p")
        t1 = term.wait_text("filter by name", since, 3.0)
        if t1 is not None:
            out.append(1000.0 * (t1 - t0))
        time.sleep(0.2)
        since = term.mark()
        term.key(b"\x1b")
        term.wait_text("Track (top-down)", since, 3.0)
        time.sleep(0.3)
    return out


def has_count_option() -> bool:
    """True if `autopilot` takes --count N (many vehicles in one process)."""
    out = subprocess.run([sys.executable, "-m", "autopilot.cli", "run", "--help"], cwd=ROOT,
                         capture_output=True, text=True, timeout=60).stdout
    return "--count" in out


def start_vehicles(n: int, port: int, speedup: float) -> list[subprocess.Popen]:
    """N vehicles sending to udpout:127.0.0.1:PORT: one `--count N` process, or N."""
    common = [sys.executable, "-m", "autopilot.cli", "--speedup", f"{speedup:g}",
              "--out", f"udpout:127.0.0.1:{port}"]
    quiet = dict(cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    if has_count_option():
        print(f"vehicles: one `autopilot --count {n}` process")
        return [subprocess.Popen([*common, "--count", str(n), "--spacing-m", "10",
                                  "--listen", "udpin:127.0.0.1:0", "--sdk-out", "none"],
                                 **quiet)]
    print(f"vehicles: {n} `autopilot --sysid i` processes (no --count option yet)")
    lat, lon, alt = 47.397742, 8.545594, 488.0
    step = 10.0 / (111_320.0 * 0.6768)  # 10 m of longitude at this latitude
    return [subprocess.Popen([*common, "--sysid", str(i),
                              "--home", f"{lat},{lon + (i - 1) * step:.7f},{alt}"], **quiet)
            for i in range(1, n + 1)]


def fleet_only_cpu(port: int, n: int, seconds: float) -> tuple[float, int, float]:
    """(CPU cores, vehicles heard, msg/s of all) of a FleetLink thread with no UI."""
    sys.path.insert(0, str(ROOT))
    from gcs.link.fleet_link import FleetLink

    link = FleetLink(f"udpin:127.0.0.1:{port}")
    link.start()
    link.wait_until(lambda: len(link.vehicles) >= n, 120.0)
    time.sleep(2.0)
    c0, t0 = time.process_time(), time.monotonic()
    time.sleep(seconds)
    cores = (time.process_time() - c0) / (time.monotonic() - t0)
    snaps = link.snapshots()
    rate = sum(s.msg_rate_hz for s in snaps.values())
    link.stop()
    return cores, len(snaps), rate


def text_latencies(term: Terminal, key: bytes, needles: list[str], n: int) -> list[float]:
    """Milliseconds from ``key`` to the next of ``needles`` (cycled) on the terminal."""
    out = []
    for i in range(n):
        since = term.mark()
        t0 = term.key(key)
        t1 = term.wait_text(needles[i % len(needles)], since, 3.0)
        if t1 is not None:
            out.append(1000.0 * (t1 - t0))
        time.sleep(0.3)
    return out


def report(label: str, values: list[float]) -> None:
    if not values:
        print(f"keypress to screen, {label}: no sample (screen never changed)")
        return
    values.sort()
    p95 = values[min(len(values) - 1, int(0.95 * len(values)))]
    print(f"keypress to screen, {label}: median {statistics.median(values):.0f} ms, "
          f"p95 {p95:.0f} ms, max {values[-1]:.0f} ms (n={len(values)})")


def main_fleet(args: argparse.Namespace) -> int:
    """The ``--vehicles N`` figures (module doc)."""
    n = args.vehicles
    speedup = args.speedup if args.speedup_given else 1.0
    port = free_port()
    tmp = Path(tempfile.mkdtemp(prefix="bench_gcs_"))
    vehicles = start_vehicles(n, port, speedup)
    term = None
    try:
        cores, heard, rate = fleet_only_cpu(port, n, 5.0)
        print(f"{heard} vehicles at --speedup {speedup:g}: {rate:.0f} msg/s to the GCS")
        print(f"FleetLink alone (no UI): {cores:.3f} core")
        env = dict(os.environ, TERM="xterm-256color", COLUMNS=str(COLS), LINES=str(ROWS))
        term = Terminal([sys.executable, "-m", "gcs.cli.main", "--connect",
                         f"udpin:127.0.0.1:{port}", "--missions", str(ROOT / "missions"),
                         "--log-dir", str(tmp)], env)
        if term.wait_text("CONNECTED", 0, 30.0) is None:
            print("the GCS did not connect", file=sys.stderr)
            return 1
        if term.wait_text(f"{n - 8} more", 0, 30.0) is None and n > 8:
            print("the vehicle list did not fill", file=sys.stderr)
        time.sleep(2.0)
        fps, cpu = measure_window(term, 5.0)
        print(f"on the ground: UI {fps:.1f} frames/s, GCS CPU {cpu:.3f} core")
        lat_v = text_latencies(term, b"v", ["active vehicle: "], args.keys)
        lat_h = text_latencies(term, b"h", ["> hold (LOITER)"], args.keys)
        since = term.mark()
        term.key(b"A")  # arm all, then take off all (GUIDED, NAV_TAKEOFF to 3 m)
        term.wait_text("] arm: accepted", since, 10.0)  # the note scrolls out at once
        time.sleep(1.0)
        since = term.mark()
        term.key(b"T")
        if term.wait_text("] takeoff: accepted", since, 10.0) is None:
            with term._lock:
                tail = bytes(term._text[-600:]).decode(errors="replace")
            print(f"take off all was not sent; the screen ends with: {tail!r}",
                  file=sys.stderr)
        if term.wait_text("in air", since, 30.0) is None:
            print("the active vehicle did not report IN_AIR", file=sys.stderr)
        time.sleep(3.0)
        fps_f, cpu_f = measure_window(term, args.flight_s)
        print(f"in the air (all {n} after T): UI {fps_f:.1f} frames/s, GCS CPU {cpu_f:.3f} core")
        lat_vf = text_latencies(term, b"v", ["active vehicle: "], args.keys)
        term.key(b"L")
        report("'v' (next vehicle) to its log line, on the ground", lat_v)
        report("'h' to its log line, on the ground", lat_h)
        report("'v' (next vehicle) to its log line, in the air", lat_vf)
        print(f"targets: UI >= 5 frames/s, keypress < 200 ms, GCS CPU < 0.5 core "
              f"({os.cpu_count()} cores here)")
        return 0
    finally:
        if term is not None:
            term.close()
        for v in vehicles:
            v.terminate()
        for v in vehicles:
            v.wait(timeout=10)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speedup", type=float, default=None,
                    help="vehicle --speedup (default 20; 1 with --vehicles)")
    ap.add_argument("--flight-s", type=float, default=10.0, help="in-flight window (wall s)")
    ap.add_argument("--keys", type=int, default=10, help="keypress samples per phase")
    ap.add_argument("--vehicles", type=int, default=0, metavar="N",
                    help="N vehicles on the GCS's port (see the module doc)")
    args = ap.parse_args()
    args.speedup_given = args.speedup is not None
    if args.speedup is None:
        args.speedup = 20.0
    if args.vehicles > 0:
        return main_fleet(args)
    port = free_port()
    tmp = Path(tempfile.mkdtemp(prefix="bench_gcs_"))
    vehicle = subprocess.Popen(
        [sys.executable, "-m", "autopilot.cli", "--speedup", f"{args.speedup:g}",
         "--out", f"udpout:127.0.0.1:{port}"], cwd=ROOT, stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT)
    term = None
    try:
        cores, rate = link_only_cpu(port, 5.0)
        print(f"vehicle at --speedup {args.speedup:g}: {rate:.0f} msg/s to the GCS")
        print(f"VehicleLink alone (no UI): {cores:.3f} core")
        env = dict(os.environ, TERM="xterm-256color", COLUMNS=str(COLS), LINES=str(ROWS))
        term = Terminal([sys.executable, "-m", "gcs.cli.main", "--connect",
                         f"udpin:127.0.0.1:{port}", "--missions", str(ROOT / "missions"),
                         "--log-dir", str(tmp)], env)
        if term.wait_text("CONNECTED", 0, 15.0) is None:
            print("the GCS did not connect", file=sys.stderr)
            return 1
        time.sleep(1.5)
        fps, cpu = measure_window(term, 5.0)
        print(f"on the ground: UI {fps:.1f} frames/s, GCS CPU {cpu:.3f} core")
        lat_log = log_key_latencies(term, args.keys)  # on the ground LOITER is harmless
        lat = key_latencies(term, args.keys)
        # fly the IBSM figure eight (first file): upload, start, confirm (y arms and starts)
        since = term.mark()
        term.key(b"u")
        if term.wait_text("mission upload: done", since, 10.0) is None:
            print("upload did not finish", file=sys.stderr)
            return 1
        since = term.mark()
        term.key(b"s")
        if term.wait_text("Arm and start", since, 10.0) is None:
            print("start did not ask for confirmation", file=sys.stderr)
            return 1
        term.key(b"y")
        if term.wait_text("guided leg: item", since, 30.0) is None:
            print("the guided leg did not start", file=sys.stderr)
            return 1
        time.sleep(0.5)
        fps_f, cpu_f = measure_window(term, args.flight_s)
        print(f"in flight (GUIDED streaming): UI {fps_f:.1f} frames/s, "
              f"GCS CPU {cpu_f:.3f} core")
        lat_f = key_latencies(term, args.keys)
        for label, values in (("'h' to its log line, on the ground", lat_log),
                              ("'p' to the parameters screen, on the ground", lat),
                              ("'p' to the parameters screen, in flight", lat_f)):
            if values:
                values.sort()
                p95 = values[min(len(values) - 1, int(0.95 * len(values)))]
                print(f"keypress to screen, {label}: median {statistics.median(values):.0f} ms, "
                      f"p95 {p95:.0f} ms, max {values[-1]:.0f} ms (n={len(values)})")
            else:
                print(f"keypress to screen, {label}: no sample (screen never changed)")
        print(f"targets: UI >= 10 frames/s, keypress < 100 ms, GCS CPU < 0.5 core "
              f"({os.cpu_count()} cores here)")
        return 0
    finally:
        if term is not None:
            term.close()
        vehicle.terminate()
        vehicle.wait(timeout=5)


if __name__ == "__main__":
    sys.exit(main())
