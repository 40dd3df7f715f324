"""A campaign's summary: per controller x plant x sensors x wind x mass, pooled over the
rest.

Each cell (missions, inertia scales and seeds pooled) gives the flights, the success
rate with its Wilson 95 % score interval, the rms error's 10th/50th/90th/99th
percentiles and the max error's 99th (m, over the flights with a finite error, failed
ones included: a flight that diverged counts with its error), the median control effort
(``effort_tv_nm_s``, N·m/s, over the flights that have one: rows written before the
column existed have none), and the lowest wind at which that controller, plant and mass
had a failed flight (None: none failed).
``summary_markdown`` renders it for ``DIR/summary.md``; the dict is what ``--json``
prints.  Pure numpy.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable

import numpy as np

Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile: a two-sided 95 % interval."""

GROUP = ("controller", "plant", "sensors", "wind_m_s", "mass_scale")
GROUP_DEFAULTS = {"sensors": "ideal"}
"""A row without the key (results written before the axis existed) is in this cell."""


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (low, high) for a success rate of ``successes`` of ``n``."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be within 0..{n}, got {successes}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def _pct(values: np.ndarray, q: float) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


def _finite(members: list[dict], key: str) -> np.ndarray:
    """The finite values of ``key`` over the rows (missing or None left out)."""
    v = np.array([r.get(key) for r in members], dtype=float)  # None -> nan
    return v[np.isfinite(v)]


def summarize(rows: Iterable[dict]) -> dict:
    """The summary dict: ``cells`` (one per controller/plant/sensors/wind/mass) and
    ``flights``."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    n_all = 0
    for r in rows:
        groups[tuple(r[k] if k in r else GROUP_DEFAULTS[k] for k in GROUP)].append(r)
        n_all += 1
    onset: dict[tuple, float] = {}
    for key, members in groups.items():
        if any(not r["completed"] for r in members):
            k = (key[0], key[1], key[2], key[4])
            onset[k] = min(onset.get(k, math.inf), key[3])
    cells = []
    for key in sorted(groups):
        members = groups[key]
        ok = sum(1 for r in members if r["completed"])
        low, high = wilson_interval(ok, len(members))
        rms = _finite(members, "rms_error_m")
        mx = _finite(members, "max_error_m")
        cells.append({
            **dict(zip(GROUP, key, strict=True)), "flights": len(members), "completed": ok,
            "success_rate": ok / len(members), "success_low": low, "success_high": high,
            "rms_p10_m": _pct(rms, 10), "rms_p50_m": _pct(rms, 50),
            "rms_p90_m": _pct(rms, 90), "rms_p99_m": _pct(rms, 99),
            "max_p99_m": _pct(mx, 99),
            "effort_p50_nm_s": _pct(_finite(members, "effort_tv_nm_s"), 50),
            "failures_from_wind_m_s": onset.get((key[0], key[1], key[2], key[4])),
        })
    return {"flights": n_all, "cells": cells}


def _f(v: float | None, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def summary_markdown(summary: dict, title: str, notes: Iterable[str] = ()) -> str:
    """``DIR/summary.md``: the cells as a table, then where failures start."""
    lines = [f"# Campaign {title}", "", f"{summary['flights']} flights."]
    lines += [f"{n}" for n in notes]
    lines += ["", "Success: completed flights (Wilson 95 % interval). rms and max: 3-D "
              "position error, m, percentiles over the cell's flights (missions, inertia "
              "and seeds pooled). effort p50: median total variation of the torques U2-U4 "
              "per airborne second, N·m/s.", "",
              "| controller | plant | sensors | wind (m/s) | mass | flights | success "
              "| 95 % interval | rms p50 | rms p90 | rms p99 | max p99 | effort p50 |",
              "|---|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
    for c in summary["cells"]:
        lines.append(
            f"| {c['controller']} | {c['plant']} | {c['sensors']} | {c['wind_m_s']:g} "
            f"| {c['mass_scale']:g} "
            f"| {c['flights']} | {100 * c['success_rate']:.1f} % "
            f"| {100 * c['success_low']:.1f}-{100 * c['success_high']:.1f} % "
            f"| {_f(c['rms_p50_m'])} | {_f(c['rms_p90_m'])} | {_f(c['rms_p99_m'])} "
            f"| {_f(c['max_p99_m'])} | {_f(c['effort_p50_nm_s'])} |")
    lines += ["", "## Lowest wind with a failed flight", "",
              "| controller | plant | sensors | mass | failures from (m/s) |",
              "|---|---|---|---:|---:|"]
    seen = set()
    for c in summary["cells"]:
        k = (c["controller"], c["plant"], c["sensors"], c["mass_scale"])
        if k in seen:
            continue
        seen.add(k)
        onset = c["failures_from_wind_m_s"]
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {k[3]:g} | "
                     f"{'none failed' if onset is None else f'{onset:g}'} |")
    return "\n".join(lines) + "\n"
