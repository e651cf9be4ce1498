"""The crack network of a run: per-segment table, statistics and figures (paper Figs. 7-9).

Every crack segment is one mesh edge (one facet of the interface submesh). Its values are the
quadrature-weighted means over the facet's points of D, the effective contact fraction eta
(0 where separating), the stick indicator gamma and the slip weight a_SL, for the state at the
end of the run. Length fractions (fully damaged, sliding) are integrated point by point with
the same weights, so they are fractions of crack length, not of segment counts.

Angles are those of each segment against a reference direction, folded into [0, 90] degrees:
``vertical`` (the loading axis of the compressed rectangle), ``horizontal``, or ``radial``
(from a centre, for the wellbore), and signed in [-90, 90] for the histogram.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI

if TYPE_CHECKING:
    from fenics_rockfrac.dgspace import DGSpace
    from fenics_rockfrac.interface_set import InterfaceSet

__all__ = ["crack_summary", "damage_profile", "draw_network", "mesh_triangulation",
           "plot_cracks", "segment_angles", "segment_table", "whole_crack_directions"]

ONE = 1.0 - 1e-9  # "= 1" for D and a_SL (both reach 1 exactly in the model)
COLUMNS = ("crack", "x0", "y0", "x1", "y1", "length", "angle_deg", "D", "eta", "gamma", "a_SL")


def segment_table(itf: InterfaceSet, first: int = 0) -> dict[str, np.ndarray]:
    """Per-segment crack data of interfaces ``first, first + 1, ...`` (the same on all ranks).

    Args:
        itf: The problem's :class:`~fenics_rockfrac.interface_set.InterfaceSet` (its traces are
            those of the problem's current state ``space.q``).
        first: Index of the first interface counted as a crack (the scene's own interfaces
            come before the nucleated ones).

    Returns:
        Arrays ``crack`` (interface index - first), ``x0, y0, x1, y1``, ``length`` and the
        weighted means ``D, eta, gamma, a_SL`` per segment, plus the point-level totals
        ``L_total``, ``L_D1`` and ``L_slide`` (length with D = 1 and with a_SL = 1).
    """
    ps = itf.point_state()
    gam = itf.gamma
    nloc = gam.topology.index_map(1).size_local
    dofs = itf.Q.dofmap.list[:nloc]
    g = gam.geometry.dofmaps[0][:nloc]
    x = gam.geometry.x[:, :2]
    w = ps["w"][dofs]
    W = w.sum(axis=1)
    cols = {"crack": ps["iface"][dofs[:, 0]] - first}
    keep = cols["crack"] >= 0
    cols.update({"x0": x[g[:, 0], 0], "y0": x[g[:, 0], 1], "x1": x[g[:, 1], 0],
                 "y1": x[g[:, 1], 1]})
    for name in ("D", "eta", "gamma", "a_SL"):
        cols[name] = (w * ps[name][dofs]).sum(axis=1) / np.where(W > 0, W, 1.0)
    local = {k: v[keep] for k, v in cols.items()}
    wk, Dk, sk = w[keep], ps["D"][dofs][keep], ps["a_SL"][dofs][keep]
    totals = np.array([wk.sum(), (wk * (Dk >= ONE)).sum(), (wk * (sk >= ONE)).sum()])
    comm = itf.comm
    parts = comm.allgather(local)
    out = {k: np.concatenate([p[k] for p in parts]) for k in local}
    tol = 1e-9 * np.hypot(out["x1"] - out["x0"], out["y1"] - out["y0"])
    dx = out["x1"] - out["x0"]
    flip = (dx < -tol) | ((np.abs(dx) <= tol) & (out["y0"] > out["y1"]))
    for a, b in (("x0", "x1"), ("y0", "y1")):  # end points in a fixed order
        out[a][flip], out[b][flip] = out[b][flip], out[a][flip].copy()
    order = np.lexsort((out["y1"], out["x1"], out["y0"], out["x0"], out["crack"]))  # any ranks
    out = {k: v[order] for k, v in out.items()}
    out["length"] = np.hypot(out["x1"] - out["x0"], out["y1"] - out["y0"])
    L, L1, Ls = comm.allreduce(totals, op=MPI.SUM)
    out["L_total"], out["L_D1"], out["L_slide"] = (np.array(L), np.array(L1), np.array(Ls))
    return out


def segment_angles(x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray,
                   reference: str = "vertical",
                   center: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Signed angle (deg, in [-90, 90)) of each segment from the reference direction.

    ``vertical``: from +y, positive clockwise toward +x; ``horizontal``: from +x; ``radial``:
    from the direction centre -> segment midpoint, positive counter-clockwise.
    """
    ang = np.arctan2(y1 - y0, x1 - x0)
    if reference == "vertical":
        ref = np.full_like(ang, math.pi / 2)
    elif reference == "horizontal":
        ref = np.zeros_like(ang)
    elif reference == "radial":
        mx, my = 0.5 * (x0 + x1) - center[0], 0.5 * (y0 + y1) - center[1]
        ref = np.arctan2(my, mx)
    else:
        raise ValueError(f"angle reference {reference!r}; allowed: vertical, horizontal, radial")
    d = np.degrees(ang - ref)
    return (d + 90.0) % 180.0 - 90.0


def whole_crack_directions(specs: Any, reference: str = "vertical",
                           center: tuple[float, float] = (0.0, 0.0)) -> dict[str, Any]:
    """End-to-end direction of each whole crack (a least-squares line through its vertices).

    Angles folded into [0, 90] deg from the reference (for "radial": the line from the centre
    to the crack's centroid); statistics over cracks, and weighted by crack length.
    """
    angles, lengths = [], []
    for sp in specs:
        pts = np.asarray(sp.polyline, dtype=float)
        if len(pts) < 2:
            continue
        c = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - c)
        d = vt[0]
        if reference == "radial":
            r = c - np.asarray(center)
            ref = r / np.linalg.norm(r) if np.linalg.norm(r) > 0 else np.array([1.0, 0.0])
        else:
            ref = np.array([0.0, 1.0]) if reference == "vertical" else np.array([1.0, 0.0])
        ang = math.degrees(math.acos(min(1.0, abs(float(d @ ref)))))
        angles.append(ang)
        lengths.append(float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    if not angles:
        return {"reference": reference, "cracks": 0, "median_abs": None, "mean_abs": None,
                "length_weighted_mean_abs": None, "std": None}
    a, w = np.array(angles), np.array(lengths)
    return {"reference": reference, "cracks": len(a), "median_abs": float(np.median(a)),
            "mean_abs": float(a.mean()), "length_weighted_mean_abs": float(a @ w / w.sum()),
            "std": float(a.std())}


def crack_summary(table: dict[str, np.ndarray], reference: str = "vertical",
                  center: tuple[float, float] = (0.0, 0.0)) -> dict[str, Any]:
    """The summary.json crack statistics of a :func:`segment_table`."""
    L = float(table["L_total"])
    ang = np.abs(segment_angles(table["x0"], table["y0"], table["x1"], table["y1"], reference,
                                center))
    return {
        "crack_segments": int(table["length"].size),
        "crack_length": float(table["length"].sum()),
        "fully_damaged_fraction": float(table["L_D1"]) / L if L > 0 else 0.0,
        "sliding_fraction": float(table["L_slide"]) / L if L > 0 else 0.0,
        "crack_angle_deg": {
            "reference": reference,
            "mean_abs": float(ang.mean()) if ang.size else None,
            "median_abs": float(np.median(ang)) if ang.size else None,
            "std": float(ang.std()) if ang.size else None,
        },
    }


def damage_profile(table: dict[str, np.ndarray], center: tuple[float, float],
                   bins: int = 12) -> dict[str, Any]:
    """D against the distance from a centre: the wellbore's fully damaged zone and its fringe.

    Segments are binned by the distance of their midpoints; per bin the crack length, its
    length-weighted mean D, and the fraction of it with D = 1 (of the segment means). The
    fully damaged zone's radius is the outer edge of the last bin, counted outward, in which
    at least half the crack length has D = 1; the cracked zone's radius is the farthest
    segment end. ``fringe``: the crack length beyond the fully damaged zone (the whole
    network where there is none), its width, share of the length and mean D.
    """
    if not table["length"].size:
        return {"r": [], "length": [], "mean_D": [], "fully_damaged": [],
                "fully_damaged_radius": None, "cracked_radius": None}
    cx, cy = center
    xm = 0.5 * (table["x0"] + table["x1"]) - cx
    ym = 0.5 * (table["y0"] + table["y1"]) - cy
    rm = np.hypot(xm, ym)
    r_end = np.maximum(np.hypot(table["x0"] - cx, table["y0"] - cy),
                       np.hypot(table["x1"] - cx, table["y1"] - cy))
    edges = np.linspace(float(rm.min()), float(rm.max()) + 1e-12, bins + 1)
    k = np.clip(np.searchsorted(edges, rm, side="right") - 1, 0, bins - 1)
    L, D = table["length"], table["D"]
    length = np.bincount(k, weights=L, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_D = np.bincount(k, weights=L * D, minlength=bins) / length
        full = np.bincount(k, weights=L * (D >= ONE), minlength=bins) / length
    inner = np.flatnonzero(np.nan_to_num(full) >= 0.5)
    zone = None
    if inner.size and inner[0] == 0:  # contiguous from the bore outward
        run = np.flatnonzero(np.diff(inner) != 1)
        last = inner[run[0]] if run.size else inner[-1]
        zone = float(edges[last + 1])

    def clean(a: np.ndarray) -> list[float | None]:
        return [None if not np.isfinite(v) else float(v) for v in a]

    return {"r": clean(0.5 * (edges[1:] + edges[:-1])), "length": clean(length),
            "mean_D": clean(mean_D), "fully_damaged": clean(full),
            "fully_damaged_radius": zone, "cracked_radius": float(r_end.max()),
            "fringe": _fringe(rm, L, D, zone, float(r_end.max()))}


def _fringe(rm: np.ndarray, L: np.ndarray, D: np.ndarray, zone: float | None,
            cracked: float) -> dict[str, float | None]:
    """The cracked rock beyond the fully damaged zone.

    Paper 5.3: cracks run well beyond it with little damage. Its radial extent, its share of
    the crack length and its length-weighted mean D.
    """
    inner = zone if zone is not None else float(rm.min())
    out = rm > inner
    total = float(L.sum())
    length = float(L[out].sum())
    return {"inner_radius": inner, "outer_radius": cracked,
            "width": max(cracked - inner, 0.0),
            "length_fraction": length / total if total > 0 else None,
            "mean_D": float((L[out] * D[out]).sum() / length) if length > 0 else None}


def write_table(path: Path, table: dict[str, np.ndarray], reference: str,
                center: tuple[float, float]) -> None:
    """cracks.csv: one row per segment (call on one rank)."""
    from fenics_rockfrac.io import write_csv

    ang = segment_angles(table["x0"], table["y0"], table["x1"], table["y1"], reference, center)
    data = np.column_stack([table["crack"], table["x0"], table["y0"], table["x1"], table["y1"],
                            table["length"], ang, table["D"], table["eta"], table["gamma"],
                            table["a_SL"]]) if table["length"].size else np.zeros((0, 11))
    write_csv(path, list(COLUMNS), data, MPI.COMM_SELF)


def plot_cracks(outdir: Path, space: DGSpace, table: dict[str, np.ndarray], title: str,
                reference: str, center: tuple[float, float],
                predicted_deg: float | None) -> list[Path]:
    """The crack figures; collective (gathers the mesh), written on rank 0.

    cracks_D.png, cracks_aSL.png, cracks_eta.png (the crack network over the mesh coloured by
    each value), strain_energy.png (the density, cracks on top) and crack_angles.png (a
    length-weighted histogram with the predicted angles marked).
    """
    tri_pts, energy = _strain_energy_nodes(space)
    if space.comm.rank != 0:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri
    from matplotlib.collections import LineCollection

    tri = mtri.Triangulation(tri_pts[:, 0], tri_pts[:, 1],
                             np.arange(tri_pts.shape[0]).reshape(-1, 3))
    out = []
    for key, label, fname in (("D", "damage D", "cracks_D.png"),
                              ("a_SL", "slip weight a_SL", "cracks_aSL.png"),
                              ("eta", "contact fraction eta", "cracks_eta.png")):
        fig, ax = plt.subplots(figsize=(5.2, 6.4), constrained_layout=True)
        lc = draw_network(ax, tri, table, key)
        fig.colorbar(lc, ax=ax, label=label, shrink=0.8)
        ax.set_title(f"{title}\n{key} on {table['length'].size} crack segments", fontsize=9)
        fig.savefig(outdir / fname, dpi=140)
        plt.close(fig)
        out.append(outdir / fname)
    segs = _segments(table)
    fig, ax = plt.subplots(figsize=(5.2, 6.4), constrained_layout=True)
    lo, hi = _log_range(energy)
    from matplotlib.colors import LogNorm

    im = ax.tripcolor(tri, np.clip(energy, lo, hi), shading="gouraud", cmap="viridis",
                      norm=LogNorm(lo, hi))
    ax.add_collection(LineCollection(list(segs), colors="w", linewidths=0.8))
    fig.colorbar(im, ax=ax, label="strain energy density (J/m$^3$), log scale", shrink=0.8)
    _metre_axes(ax)
    ax.set_title(f"{title}\nstrain energy density (clipped to its 1st-99.5th percentiles)",
                 fontsize=9)
    fig.savefig(outdir / "strain_energy.png", dpi=140)
    plt.close(fig)
    out.append(outdir / "strain_energy.png")
    ang = segment_angles(table["x0"], table["y0"], table["x1"], table["y1"], reference, center)
    fig, ax = plt.subplots(figsize=(5.5, 3.6), constrained_layout=True)
    ax.hist(ang, bins=list(range(-90, 91, 5)), weights=table["length"], color="0.45")
    if predicted_deg is not None:
        for s in (-1, 1):
            ax.axvline(s * predicted_deg, color="r", ls="--", lw=1.2)
        ax.text(predicted_deg, ax.get_ylim()[1] * 0.92, f" +-{predicted_deg:.2f} deg predicted",
                color="r", fontsize=8)
    ax.set_xlabel(f"segment angle from the {reference} direction (deg)")
    ax.set_ylabel("crack length (m)")
    ax.set_title(title, fontsize=9)
    fig.savefig(outdir / "crack_angles.png", dpi=140)
    plt.close(fig)
    out.append(outdir / "crack_angles.png")
    return out


def mesh_triangulation(space: DGSpace) -> Any:
    """A matplotlib Triangulation of a serial DG space's mesh (its current vertices)."""
    import matplotlib.tri as mtri

    x = space.msh.geometry.x
    cells = space.msh.geometry.dofmaps[0][: space.domain.num_cells_owned]
    return mtri.Triangulation(x[:, 0], x[:, 1], cells)


def _segments(table: dict[str, np.ndarray]) -> np.ndarray:
    if not table["length"].size:
        return np.zeros((0, 2, 2))
    return np.stack([np.column_stack([table["x0"], table["y0"]]),
                     np.column_stack([table["x1"], table["y1"]])], axis=1)


def draw_network(ax: Any, tri: Any, table: dict[str, np.ndarray], key: str = "D") -> Any:
    """Draw a mesh and its crack network on ax; returns the segments' collection.

    The mesh (a Triangulation, e.g. :func:`mesh_triangulation`) in grey, the crack segments
    coloured by ``key`` (in [0, 1]).
    """
    from matplotlib.collections import LineCollection

    ax.triplot(tri, color="0.82", lw=0.25)
    vals = table[key] if table["length"].size else np.zeros(0)
    lc = LineCollection(list(_segments(table)), array=vals, cmap="plasma", linewidths=1.6)
    lc.set_clim(0.0, 1.0)
    ax.add_collection(lc)
    _metre_axes(ax)
    return lc


def _metre_axes(ax: Any) -> None:
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=7)


def _log_range(values: np.ndarray) -> tuple[float, float]:
    """Colour limits of a density spanning orders of magnitude.

    Its 1st and 99.5th percentiles (of the positive values), so that one hot spot does not
    leave the rest one colour.
    """
    pos = values[values > 0]
    if not pos.size:
        return 1e-30, 1.0
    lo, hi = np.percentile(pos, [1.0, 99.5])
    return float(lo), float(max(hi, lo * 10))


def _strain_energy_nodes(space: DGSpace) -> tuple[np.ndarray, np.ndarray]:
    """Triangle-corner points and the strain energy density there (gathered on rank 0).

    The density is :func:`fenics_rockfrac.forms.energy_density` of the state, interpolated
    into DG1.
    """
    import basix.ufl
    import ufl
    from dolfinx import fem

    from fenics_rockfrac import forms as F

    msh = space.msh
    P1 = fem.functionspace(msh, basix.ufl.element("DG", "triangle", 1))
    w = fem.Function(P1)
    v, sigma = ufl.split(space.q)
    _, strain = F.energy_density(v, sigma, space.domain.mat)
    w.interpolate(fem.Expression(strain, P1.element.interpolation_points))
    nc = msh.topology.index_map(2).size_local
    dofs = P1.dofmap.list[:nc].ravel()
    xy = P1.tabulate_dof_coordinates()[:, :2][dofs]
    parts = msh.comm.gather((xy, w.x.array[dofs]), root=0)
    if msh.comm.rank != 0:
        return np.zeros((0, 2)), np.zeros(0)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
