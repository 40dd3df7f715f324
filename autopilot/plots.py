"""Paper-style flight plots (Figs. 6-8): 3-D and top-down tracks, altitude and attitude.

Written to PNG files with matplotlib's Agg backend; shared by `autopilot fly` and
`gcs plot`.  ``save_figure`` writes any figure whole or not at all (``autopilot.files``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from autopilot.files import atomic_open


def plot_flight(path: str | Path, t_s: np.ndarray, pos_ned: np.ndarray,
                ref_ned: np.ndarray | None, euler_rad: np.ndarray | None, title: str) -> None:
    """Write a 2x2 figure: 3-D track, top-down track, altitude(t), attitude(t).

    pos_ned, ref_ned: (n, 3) NED metres; euler_rad: (n, 3) roll, pitch, yaw.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 9))
    fig.suptitle(title)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    alt = -pos_ned[:, 2]
    if ref_ned is not None:
        ref_alt = np.maximum(-ref_ned[:, 2], 0.0)
        ax3.plot(ref_ned[:, 0], ref_ned[:, 1], ref_alt, "r--", label="reference")
    ax3.plot(pos_ned[:, 0], pos_ned[:, 1], alt, "b", label="flown")
    ax3.set_xlabel("x north (m)")
    ax3.set_ylabel("y east (m)")
    ax3.set_zlabel("altitude (m)")
    ax3.legend()
    ax2 = fig.add_subplot(2, 2, 2)
    if ref_ned is not None:
        ax2.plot(ref_ned[:, 1], ref_ned[:, 0], "r--", label="reference")
    ax2.plot(pos_ned[:, 1], pos_ned[:, 0], "b", label="flown")
    ax2.set_xlabel("y east (m)")
    ax2.set_ylabel("x north (m)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.grid(True)
    ax2.legend()
    axa = fig.add_subplot(2, 2, 3)
    if ref_ned is not None:
        axa.plot(t_s, np.maximum(-ref_ned[:, 2], 0.0), "r--", label="reference")
    axa.plot(t_s, alt, "b", label="flown")
    axa.set_xlabel("time (s)")
    axa.set_ylabel("altitude (m)")
    axa.grid(True)
    axa.legend()
    axe = fig.add_subplot(2, 2, 4)
    if euler_rad is not None:
        for i, name in enumerate(("roll", "pitch", "yaw")):
            axe.plot(t_s, np.degrees(euler_rad[:, i]), label=name)
        axe.legend()
    axe.set_xlabel("time (s)")
    axe.set_ylabel("attitude (deg)")
    axe.grid(True)
    fig.tight_layout()
    save_figure(fig, path, dpi=90)
    plt.close(fig)


def plot_tracks(path: str | Path, tracks: dict[str, np.ndarray], ref_ned: np.ndarray,
                title: str) -> None:
    """Write the paper's Figs. 6-8 layout: a) 3-D and b) top-down track of every
    controller over one reference.

    tracks: label -> (n, 3) NED metres flown; ref_ned: (m, 3) NED metres.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 5.5))
    fig.suptitle(title)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    ax3.plot(ref_ned[:, 0], ref_ned[:, 1], np.maximum(-ref_ned[:, 2], 0.0), "k--", lw=1.0,
             label="reference")
    ax2.plot(ref_ned[:, 1], ref_ned[:, 0], "k--", lw=1.0, label="reference")
    for label, pos in tracks.items():
        ax3.plot(pos[:, 0], pos[:, 1], -pos[:, 2], lw=1.2, label=label)
        ax2.plot(pos[:, 1], pos[:, 0], lw=1.2, label=label)
    ax3.set_xlabel("x north (m)")
    ax3.set_ylabel("y east (m)")
    ax3.set_zlabel("altitude (m)")
    ax3.set_title("a) 3-D track", fontsize=10)
    ax3.legend(fontsize=8)
    ax2.set_xlabel("y east (m)")
    ax2.set_ylabel("x north (m)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_title("b) top-down track", fontsize=10)
    ax2.grid(True)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=90)
    plt.close(fig)


def save_figure(fig: Any, path: str | Path, dpi: int = 100) -> None:
    """``fig.savefig`` into a temporary file renamed over ``path``; the format is the
    suffix's (``.png``, ``.svg``, ``.pdf``...; PNG without one)."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=dpi)
