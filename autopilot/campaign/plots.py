"""A campaign's plots: rms error and success rate against wind, one line per controller.

One PNG per plant (``DIR/rms_vs_wind_<plant>.png``, ``DIR/success_vs_wind_<plant>.png``),
pooled over missions, masses, inertias and seeds: the median rms with its p10-p90 band,
and the success rate with its Wilson 95 % interval as the band.  A campaign with more
than one sensing draws a line per controller and sensing, and adds
``DIR/sensing_<plant>.png``: per controller (columns), the median rms error and the
median control effort (``effort_tv_nm_s``) against wind (rows), one line per sensing
with its p10-p90 band.  matplotlib, Agg, written atomically.
"""

from __future__ import annotations

import io
from collections import defaultdict
from pathlib import Path

import numpy as np

from autopilot.campaign.summary import wilson_interval
from autopilot.files import write_atomic


def _save(fig: object, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    write_atomic(path, buf.getvalue())


def _bands(cells: dict[float, list[dict]], key: str) -> tuple[list, list, list, list]:
    """winds, and per wind the p50, p10 and p90 of ``key``'s finite values (nan if none)."""
    winds = sorted(cells)
    vals = [np.array([r.get(key) for r in cells[w]], dtype=float) for w in winds]
    vals = [v[np.isfinite(v)] for v in vals]
    pct = [[np.percentile(v, q) if len(v) else np.nan for v in vals] for q in (50, 10, 90)]
    return winds, pct[0], pct[1], pct[2]


def _sensing_plots(plt: object, out_dir: Path, rows: list[dict], title: str) -> list[Path]:
    """``DIR/sensing_<plant>.png`` for each plant (module docstring)."""
    by: dict[tuple, dict[float, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        by[(r["plant"], r["controller"], r["sensors"])][r["wind_m_s"]].append(r)
    written = []
    for plant in sorted({k[0] for k in by}):
        controllers = sorted({k[1] for k in by if k[0] == plant})
        fig, axes = plt.subplots(2, len(controllers), figsize=(3.6 * len(controllers), 6.5),
                                 sharex=True, sharey="row", squeeze=False)
        for col, controller in enumerate(controllers):
            for sensors in sorted({k[2] for k in by if k[:2] == (plant, controller)}):
                cells = by[(plant, controller, sensors)]
                for row, key in enumerate(("rms_error_m", "effort_tv_nm_s")):
                    ax = axes[row][col]
                    winds, med, lo, hi = _bands(cells, key)
                    (line,) = ax.plot(winds, med, marker="o", label=sensors)
                    ax.fill_between(winds, lo, hi, color=line.get_color(), alpha=0.2)
            axes[0][col].set_title(controller.upper())
            axes[1][col].set_xlabel("mean wind (m/s)")
            for ax in axes[:, col]:
                ax.set_yscale("log")
                ax.grid(True, alpha=0.3)
        axes[0][0].set_ylabel("rms position error (m)")
        axes[1][0].set_ylabel("control effort U2-U4 (N·m/s)")
        axes[0][0].legend(title="sensors")
        fig.suptitle(f"{title}: {plant} plant, median and p10-p90 band")
        path = out_dir / f"sensing_{plant}.png"
        _save(fig, path)
        plt.close(fig)
        written.append(path)
    return written


def write_plots(out_dir: Path, rows: list[dict], title: str) -> list[Path]:
    """Write the plots; the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sensings = {r["sensors"] for r in rows}
    by: dict[tuple, dict[float, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        label = r["controller"].upper()
        if len(sensings) > 1:
            label += f" ({r['sensors']})"
        by[(r["plant"], label)][r["wind_m_s"]].append(r)
    written = []
    for plant in sorted({p for p, _ in by}):
        figs = {"rms": plt.subplots(figsize=(7, 4.5)), "success": plt.subplots(figsize=(7, 4.5))}
        for (p, label), cells in sorted(by.items()):
            if p != plant:
                continue
            winds, med, lo, hi = _bands(cells, "rms_error_m")
            _, ax = figs["rms"]
            (line,) = ax.plot(winds, med, marker="o", label=label)
            ax.fill_between(winds, lo, hi, color=line.get_color(), alpha=0.2)
            ok = [sum(r["completed"] for r in cells[w]) for w in winds]
            n = [len(cells[w]) for w in winds]
            ci = [wilson_interval(k, m) for k, m in zip(ok, n, strict=True)]
            _, ax = figs["success"]
            (line,) = ax.plot(winds, [100 * k / m for k, m in zip(ok, n, strict=True)],
                              marker="o", label=label)
            ax.fill_between(winds, [100 * c[0] for c in ci], [100 * c[1] for c in ci],
                            color=line.get_color(), alpha=0.2)
        for kind, (fig, ax) in figs.items():
            ax.set_xlabel("mean wind (m/s)")
            if kind == "rms":
                ax.set_ylabel("rms position error (m): median, p10-p90 band")
                ax.set_yscale("log")
            else:
                ax.set_ylabel("flights completed (%), Wilson 95 % band")
                ax.set_ylim(-2, 102)
            ax.set_title(f"{title}: {plant} plant")
            ax.grid(True, alpha=0.3)
            ax.legend()
            path = out_dir / f"{kind}_vs_wind_{plant}.png"
            _save(fig, path)
            plt.close(fig)
            written.append(path)
    if len(sensings) > 1:
        written += _sensing_plots(plt, out_dir, rows, title)
    return written
