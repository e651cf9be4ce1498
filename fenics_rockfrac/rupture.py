"""Dynamic-rupture outputs of a fault (``[[interface]] rupture = true``), SCEC style.

``rupture.csv``: one row per interface point of the fault, sorted along it, with columns
``x`` (m along the fault: the along-fault coordinate s of the interface, see its ``origin``),
``rupture_time`` (s: the first time the slip rate exceeds 1 mm/s, empty where it never does),
``slip`` (m, accumulated path length at the end), ``peak_slip_rate`` (m/s) and
``final_slip_rate`` (m/s, over the last step: below ``RUPTURE_RATE`` everywhere once slip has
stopped, the benchmark's condition for a long enough t_end).
``fault_stations.csv``: the time series of the on-fault stations (``stations``), a column per
station and quantity ``st<s>.slip``, ``.slip_rate``, ``.shear`` (total shear traction along
the piece, Pa), ``.normal`` (total normal traction, tension positive, Pa).
``rupture.png``: rupture time and final slip along the fault.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fenics_rockfrac.io import atomic_write_text

if TYPE_CHECKING:
    from fenics_rockfrac.interface_set import InterfaceSet

__all__ = ["RUPTURE_COLUMNS", "plot_rupture", "read_rupture", "rupture_table", "station_table",
           "write_rupture"]

RUPTURE_COLUMNS = ("x", "rupture_time", "slip", "peak_slip_rate", "final_slip_rate")
STATION_QUANTITIES = ("slip", "slip_rate", "shear", "normal")


def rupture_table(itf: InterfaceSet) -> np.ndarray | None:
    """Rank 0: the rows of rupture.csv (collective; None elsewhere or without a fault)."""
    i = itf.rupture_index
    if i is None:
        return None
    n = itf.n_owned
    m = np.flatnonzero(itf.iface[:n] == i)
    rows = np.column_stack([itf.s_along[m], itf.rupture_time[m], itf.slip.x.array[m],
                            itf.peak_rate[m], itf.slip_rate[m]])
    parts = itf.comm.gather(rows, root=0)
    if parts is None:
        return None
    out = np.concatenate(parts).reshape(-1, len(RUPTURE_COLUMNS))
    return out[np.argsort(out[:, 0], kind="stable")]


def station_table(itf: InterfaceSet) -> tuple[list[str], np.ndarray] | None:
    """Rank 0: header and rows of fault_stations.csv (collective; None without stations)."""
    if not itf.stations:
        return None
    rows = (np.array(itf.station_rows) if itf.station_rows
            else np.zeros((0, len(itf.stations), 4)))
    parts = itf.comm.gather(rows, root=0)
    if parts is None:
        return None
    merged = np.full(rows.shape, np.nan)
    for p in parts:  # each station is filled by the rank that owns it
        merged = np.where(np.isnan(merged), p, merged)
    header = ["t"] + [f"st{s:g}.{q}" for s, _ in itf.stations for q in STATION_QUANTITIES]
    data = np.column_stack([np.asarray(itf.station_times), merged.reshape(len(merged), -1)])
    return header, data


def _fmt(x: float) -> str:
    return "" if not math.isfinite(x) else f"{x:.17g}"


def write_rupture(outdir: Path, itf: InterfaceSet, png: bool) -> None:
    """rupture.csv, fault_stations.csv and (``png``) rupture.png (collective; rank 0 writes)."""
    table = rupture_table(itf)
    stations = station_table(itf)
    if itf.comm.rank != 0 or table is None:
        return
    lines = [",".join(RUPTURE_COLUMNS)] + [",".join(_fmt(x) for x in r) for r in table]
    atomic_write_text(outdir / "rupture.csv", "\n".join(lines) + "\n")
    if stations is not None:
        header, data = stations
        lines = [",".join(header)] + [",".join(_fmt(x) for x in r) for r in data]
        atomic_write_text(outdir / "fault_stations.csv", "\n".join(lines) + "\n")
    if png:
        plot_rupture(outdir / "rupture.png", table)


def read_rupture(path: Path) -> dict[str, np.ndarray]:
    """The columns of a rupture.csv (empty rupture times read as NaN)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    rows = [[float(x) if x else math.nan for x in ln.split(",")] for ln in lines[1:] if ln]
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return {h: data[:, k] for k, h in enumerate(header)}


def plot_rupture(path: Path, table: np.ndarray, title: str = "") -> None:
    """Rupture time (front contours x(t)) and the final slip along the fault."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, rt, slip = table[:, 0], table[:, 1], table[:, 2]
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    a.plot(x / 1e3, rt, ".", ms=3)
    a.set_ylabel("rupture time (s)")
    a.grid(alpha=0.3)
    b.plot(x / 1e3, slip, "-")
    b.set_ylabel("final slip (m)")
    b.set_xlabel("along-fault x (km)")
    b.grid(alpha=0.3)
    if title:
        a.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def summary(itf: InterfaceSet) -> dict[str, Any] | None:
    """Rupture extent and the largest slip (for summary.json), None without a fault."""
    table = rupture_table(itf)
    if itf.comm.rank != 0 or table is None:
        return None
    x, rt, slip = table[:, 0], table[:, 1], table[:, 2]
    broke = np.isfinite(rt)
    return {"ruptured_from": float(x[broke].min()) if broke.any() else None,
            "ruptured_to": float(x[broke].max()) if broke.any() else None,
            "max_slip": float(slip.max()) if len(slip) else 0.0,
            "max_final_slip_rate": float(table[:, 4].max()) if len(slip) else 0.0}
