"""Outputs: fields for ParaView (VTX), a PNG of the state, CSV tables, summary.json.

Files are written by rank 0 to a temporary name and renamed, so a killed run never leaves a
half-written table or summary.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from dolfinx import fem
from dolfinx.io import VTXWriter
from mpi4py import MPI

__all__ = ["FieldWriter", "atomic_write_text", "plot_state", "write_csv", "write_json"]


def atomic_write_text(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(path: Path, data: Any, comm: MPI.Comm) -> None:
    """Write JSON on rank 0 (atomically)."""
    if comm.rank == 0:
        atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def write_csv(path: Path, header: list[str] | tuple[str, ...], data: np.ndarray,
              comm: MPI.Comm) -> None:
    """Write a CSV table on rank 0 (atomically), full double precision."""
    if comm.rank != 0:
        return
    lines = [",".join(header)]
    lines += [",".join(f"{x:.17g}" for x in row) for row in np.atleast_2d(data)]
    atomic_write_text(path, "\n".join(lines) + "\n")


class FieldWriter:
    """VTX (ADIOS2 .bp) output of velocity and stress, readable by ParaView.

    Both are written in discontinuous P_p (p: the velocity's degree, at least 1), the stress as
    a full 2x2 tensor, whatever spaces the method's views live in (DG, or CG-Newmark's
    continuous velocity and piecewise stress).

    Args:
        path: Output folder name ending in .bp.
        v: Velocity Function.
        sigma: Stress Function (2x2, possibly with symmetry).
    """

    def __init__(self, path: Path, v: fem.Function, sigma: fem.Function) -> None:
        import basix.ufl

        msh = v.function_space.mesh
        p = max(1, v.function_space.element.basix_element.degree)
        V = fem.functionspace(msh, basix.ufl.element("DG", "triangle", p, shape=(2,)))
        T = fem.functionspace(msh, basix.ufl.element("DG", "triangle", p, shape=(2, 2)))
        self.v_out = fem.Function(V, name="velocity")
        self.sigma_full = fem.Function(T, name="stress")
        self._exprs = [(self.v_out, fem.Expression(v, V.element.interpolation_points)),
                       (self.sigma_full, fem.Expression(sigma, T.element.interpolation_points))]
        self._writer = VTXWriter(msh.comm, str(path), [self.v_out, self.sigma_full],
                                 engine="BP4")

    def write(self, t: float) -> None:
        """Write the current fields at time t."""
        for f, e in self._exprs:
            f.interpolate(e)
        self._writer.write(t)

    def close(self) -> None:
        """Close the file."""
        self._writer.close()


def plot_state(path: Path, v: fem.Function, sigma: fem.Function, title: str) -> None:
    """PNG of |v| and the mean in-plane stress (sxx + syy)/2, gathered on rank 0."""
    import basix.ufl

    msh = v.function_space.mesh
    comm = msh.comm
    V1 = fem.functionspace(msh, basix.ufl.element("DG", "triangle", 1, shape=(2,)))
    S1 = fem.functionspace(msh, basix.ufl.element("DG", "triangle", 1, shape=(2, 2)))
    v1, s1 = fem.Function(V1), fem.Function(S1)
    v1.interpolate(v)
    s1.interpolate(fem.Expression(sigma, S1.element.interpolation_points))
    nc = msh.topology.index_map(2).size_local
    dofs = V1.dofmap.list[:nc]
    xy = V1.tabulate_dof_coordinates()[:, :2]
    va = v1.x.array.reshape(-1, 2)
    sa = s1.x.array.reshape(-1, 4)
    speed = np.linalg.norm(va[dofs.ravel()], axis=1)
    mean = 0.5 * (sa[dofs.ravel(), 0] + sa[dofs.ravel(), 3])
    parts = comm.gather((xy[dofs.ravel()], speed, mean), root=0)
    if comm.rank != 0:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    pts = np.concatenate([p[0] for p in parts])
    sp = np.concatenate([p[1] for p in parts])
    mn = np.concatenate([p[2] for p in parts])
    tri = mtri.Triangulation(pts[:, 0], pts[:, 1], np.arange(pts.shape[0]).reshape(-1, 3))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    for ax, val, label, cmap in ((axes[0], sp, "|v| (m/s)", "viridis"),
                                 (axes[1], mn, "(sxx+syy)/2 (Pa)", "RdBu_r")):
        lim = float(np.max(np.abs(val))) or 1.0
        kw = {"vmin": -lim, "vmax": lim} if cmap == "RdBu_r" else {}
        im = ax.tripcolor(tri, val, shading="gouraud", cmap=cmap, **kw)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.colorbar(im, ax=ax, label=label, shrink=0.85)
    fig.suptitle(title)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
