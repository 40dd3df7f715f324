"""Atomic writers: a write that dies half-way leaves the old file whole."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.files import atomic_open, write_atomic

ROOT = Path(__file__).resolve().parent.parent


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_write_atomic_text_and_bytes(tmp_path):
    target = tmp_path / "gains.yaml"
    write_atomic(target, "kp: 1.5\n")
    assert target.read_text() == "kp: 1.5\n"
    write_atomic(target, b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    assert leftovers(tmp_path) == []


def test_an_exception_inside_atomic_open_leaves_the_old_file_and_no_temp(tmp_path):
    target = tmp_path / "mission.plan"
    target.write_text("old contents\n")
    with pytest.raises(RuntimeError, match="half-way"), atomic_open(target) as fh:
        fh.write("new contents, the first half")
        fh.flush()
        raise RuntimeError("died half-way")
    assert target.read_text() == "old contents\n"
    assert leftovers(tmp_path) == []


def test_keyboard_interrupt_inside_atomic_open_is_cleaned_up_too(tmp_path):
    target = tmp_path / "a.csv"
    with pytest.raises(KeyboardInterrupt), atomic_open(target, "wb") as fh:
        fh.write(b"t,x\n")
        raise KeyboardInterrupt
    assert not target.exists()
    assert leftovers(tmp_path) == []


CHILD = """
import sys
from autopilot.files import atomic_open
with atomic_open(sys.argv[1]) as fh:
    fh.write("new " * 100_000)
    fh.flush()
    print("half", flush=True)
    sys.stdin.readline()  # wait here until killed
    fh.write("rest")
"""


def test_a_writer_killed_with_sigkill_mid_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "params.yaml"
    target.write_text("CTRL_TYPE: 0\n")
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(target)], cwd=ROOT,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "half"  # it has written 400 kB
        (temp,) = leftovers(tmp_path)
        assert (tmp_path / temp).stat().st_size >= 400_000
        child.send_signal(signal.SIGKILL)
        assert child.wait(30) == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
        child.stdin.close()
        child.stdout.close()
    assert target.read_text() == "CTRL_TYPE: 0\n"
    # SIGKILL leaves no chance to clean up: the temporary stays, hidden and apart.
    assert all(name.startswith(".params.yaml.") for name in leftovers(tmp_path))


def test_permissions_of_the_old_file_are_kept(tmp_path):
    target = tmp_path / "key-adjacent.yaml"
    target.write_text("a\n")
    target.chmod(0o640)
    write_atomic(target, "b\n")
    assert target.read_text() == "b\n"
    assert target.stat().st_mode & 0o777 == 0o640


def test_a_new_file_gets_the_umask_mode_not_mkstemps_0600(tmp_path):
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "new.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "new.txt").stat().st_mode & 0o777 == 0o640


def test_durable_write_and_relative_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_atomic("plain.txt", "here\n", durable=True)
    assert (tmp_path / "plain.txt").read_text() == "here\n"
    assert leftovers(tmp_path) == []


def test_bad_mode_is_refused(tmp_path):
    with pytest.raises(ValueError, match="mode"), atomic_open(tmp_path / "x", "a"):
        pass


def test_tlog_appends_and_never_truncates(tmp_path):
    from pymavlink.dialects.v20 import ardupilotmega as mavlink2

    from gcs.files.tlog import TlogWriter, read_tlog

    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    path = tmp_path / "flight.tlog"
    for session, wall_s in enumerate((1000.0, 2000.0)):
        log = TlogWriter(path)
        log.write(mav.heartbeat_encode(6, 8, 0, session, 0).pack(mav), wall_s)
        log.close()
    records = list(read_tlog(path))
    assert [(t, m.get_type(), m.custom_mode) for t, m in records] == [
        (1000.0, "HEARTBEAT", 0), (2000.0, "HEARTBEAT", 1)]


def test_save_figure_writes_a_whole_png_and_no_temp(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from autopilot.plots import save_figure

    target = tmp_path / "track.png"
    target.write_bytes(b"old")
    fig = plt.figure()
    fig.add_subplot(1, 1, 1).plot([0, 1], [1, 0])
    save_figure(fig, target, dpi=50)
    plt.close(fig)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert leftovers(tmp_path) == []
