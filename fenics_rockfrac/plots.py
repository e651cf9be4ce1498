"""``rockfrac plot DIR``: the seismograms and the energy budget of a run folder as PNGs.

probes.png: one row per probe (at most :data:`MAX_PROBES`), the velocity components on the
left and the stress components on the right, against time. energy.png: the kinetic, strain
and total energy with the work supplied, the energy radiated and dissipated (the budget
E - E0 = work + radiated - dissipated), and below it the balance residual. Both are read from
probes.csv and energy.csv only, so they work for any finished, failed or interrupted run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fenics_rockfrac.errors import InputError

__all__ = ["MAX_PROBES", "plot_energy", "plot_probes", "plot_run", "read_table"]

MAX_PROBES = 12


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """A CSV table written by a run: its header and rows (InputError if unreadable)."""
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as e:
        raise InputError(f"{path}: cannot read it ({e.strerror or e})") from None
    if not lines:
        raise InputError(f"{path}: empty (not a table written by rockfrac)")
    header = lines[0].split(",")
    try:
        rows = [[float(x) for x in ln.split(",")] for ln in lines[1:] if ln.strip()]
    except ValueError:
        raise InputError(f"{path}: not a table of numbers (written by rockfrac?)") from None
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return header, data


def _save(fig: Any, path: Path) -> Path:
    from fenics_rockfrac.io import _save_png

    _save_png(fig, path)
    return path


def plot_probes(header: list[str], data: np.ndarray, path: Path, title: str = "") -> Path:
    """probes.png from the columns ``t, NAME.vx, NAME.vy, NAME.sxx, NAME.syy, NAME.sxy``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(h.rsplit(".", 1)[0] for h in header[1:]))
    shown = names[:MAX_PROBES]
    n = max(1, len(shown))
    fig, axes = plt.subplots(n, 2, figsize=(11, min(1.9 * n + 1.0, 22)), sharex=True,
                             squeeze=False)
    t = data[:, 0] if data.size else np.zeros(0)
    col = {h: k for k, h in enumerate(header)}
    for row, name in enumerate(shown):
        for ax, comps, unit in ((axes[row, 0], ("vx", "vy"), "m/s"),
                                (axes[row, 1], ("sxx", "syy", "sxy"), "Pa")):
            for c in comps:
                k = col.get(f"{name}.{c}")
                if k is not None:
                    ax.plot(t, data[:, k], lw=1.0, label=c)
            ax.set_ylabel(f"{name}\n({unit})")
            ax.grid(alpha=0.3)
            if row == 0:
                ax.legend(loc="upper right", fontsize=8, ncols=len(comps))
    if not shown:
        axes[0, 0].text(0.5, 0.5, "no probes", ha="center", va="center",
                        transform=axes[0, 0].transAxes)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    more = f" (first {MAX_PROBES} of {len(names)} probes)" if len(names) > MAX_PROBES else ""
    fig.suptitle(f"{title} seismograms{more}".strip())
    fig.tight_layout()
    return _save(fig, path)


def plot_energy(header: list[str], data: np.ndarray, path: Path, title: str = "") -> Path:
    """energy.png from energy.csv (t, kinetic, strain, work, radiated, dissipated)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col = {h: k for k, h in enumerate(header)}
    missing = [c for c in ("t", "kinetic", "strain", "work", "radiated", "dissipated")
               if c not in col]
    if missing:
        raise InputError(f"{path.parent / 'energy.csv'}: no column {missing[0]} (not an "
                         "energy table written by rockfrac?)")

    def c(name: str) -> np.ndarray:
        return data[:, col[name]]

    t = c("t")
    total = c("kinetic") + c("strain")
    e0 = total[0] if total.size else 0.0
    residual = total - e0 - c("work") - c("radiated") + c("dissipated")
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    for y, label, style in ((c("kinetic"), "kinetic", "-"), (c("strain"), "strain", "-"),
                            (total, "total E", "-"), (c("work"), "work supplied", "--"),
                            (-c("radiated"), "radiated out (-radiated)", "--"),
                            (c("dissipated"), "dissipated", ":")):
        ax.plot(t, y, style, lw=1.3, label=label)
    ax.set_ylabel("energy (J/m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncols=2)
    ax.set_title(f"{title} energy budget: E - E0 = work + radiated - dissipated".strip())
    ax2.plot(t, residual, "k-", lw=1.0)
    ax2.set_ylabel("balance\nresidual (J/m)")
    ax2.set_xlabel("t (s)")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_run(folder: Path) -> list[Path]:
    """probes.png and energy.png of a run folder (InputError naming what is missing)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"rockfrac plot {folder}: no such folder")
    have = [n for n in ("probes.csv", "energy.csv") if (folder / n).is_file()]
    if not have:
        raise InputError(f"rockfrac plot {folder}: neither probes.csv nor energy.csv there "
                         "(not a run folder, or the run wrote no tables yet)")
    title = folder.name
    out = []
    if "probes.csv" in have:
        out.append(plot_probes(*read_table(folder / "probes.csv"), folder / "probes.png",
                               title))
    if "energy.csv" in have:
        out.append(plot_energy(*read_table(folder / "energy.csv"), folder / "energy.png",
                               title))
    return out
