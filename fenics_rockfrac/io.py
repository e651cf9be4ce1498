"""Outputs: fields (VTK XML .vtu + .pvd), a PNG of the state, CSV tables, summary.json.

Files are written by rank 0 to a temporary name and renamed, so a killed run never leaves a
half-written table or summary; a write that fails (a full disk) removes its temporary file
and raises OSError, which the run turns into exit status 4 after writing what still fits.

Fields are VTK XML files, one ``fields/fields_NNNNNN.vtu`` per output time, collected with
their times by ``fields.pvd``: ParaView opens the .pvd, and so does ``pyvista.read`` (installed
with the package; :func:`read_fields`). The DG fields are written at the nodes of
discontinuous P_p Lagrange triangles (VTK_LAGRANGE_TRIANGLE, VTK_TRIANGLE for p = 1), each
cell with its own nodes, so the values are the computed polynomials, jumps included:
``velocity`` (vx, vy, 0) and the stress components ``sxx``, ``syy``, ``sxy``.
"""

from __future__ import annotations

import base64
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from dolfinx import fem
from mpi4py import MPI

__all__ = ["FieldWriter", "atomic_write_bytes", "atomic_write_text", "plot_state",
           "read_fields", "write_csv", "write_json"]


def _file_mode() -> int:
    """The mode a plain open() would give a new file (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _file_mode()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write bytes to path through a temporary file in the same folder and a rename.

    On failure (a full disk) the temporary file is removed and the error raised; an existing
    file at path is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        os.fchmod(fd, _MODE)  # mkstemp's 0600 would hide the outputs from the user's group
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same folder and a rename."""
    atomic_write_bytes(path, text.encode())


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


def _b64(a: np.ndarray) -> str:
    """VTK XML inline binary: base64 of a UInt64 byte count followed by the data."""
    raw = np.ascontiguousarray(a).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


def _array(name: str, a: np.ndarray, ncomp: int = 1) -> str:
    vtype = {"f": "Float64", "i": "Int64", "u": "UInt8"}[a.dtype.kind]
    comp = f' NumberOfComponents="{ncomp}"' if ncomp > 1 else ""
    nm = f' Name="{name}"' if name else ""
    return (f'<DataArray type="{vtype}"{nm}{comp} format="binary">{_b64(a)}</DataArray>\n')


def vtu_text(points: np.ndarray, cells: np.ndarray, types: np.ndarray,
             point_data: dict[str, np.ndarray], t: float) -> str:
    """An UnstructuredGrid as VTK XML (points (n, 2), cells (m, k) of one size, data by name)."""
    n, m = points.shape[0], cells.shape[0]
    pts = np.zeros((n, 3), dtype="<f8")
    pts[:, :2] = points[:, :2]
    offsets = (np.arange(1, m + 1, dtype="<i8") * cells.shape[1]).astype("<i8")
    out = ['<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
           'byte_order="LittleEndian" header_type="UInt64">\n<UnstructuredGrid>\n'
           '<FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" '
           f'format="ascii">{t!r}</DataArray></FieldData>\n'
           f'<Piece NumberOfPoints="{n}" NumberOfCells="{m}">\n<PointData Vectors="velocity">\n']
    for name, a in point_data.items():
        a = np.asarray(a, dtype="<f8")
        out.append(_array(name, a, 1 if a.ndim == 1 else a.shape[1]))
    out.append("</PointData>\n<Points>\n" + _array("", pts, 3) + "</Points>\n<Cells>\n")
    out.append(_array("connectivity", cells.astype("<i8").ravel()))
    out.append(_array("offsets", offsets))
    out.append(_array("types", types.astype(np.uint8)))
    out.append("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    return "".join(out)


def pvd_text(entries: list[tuple[float, str]]) -> str:
    """A ParaView collection of (time, relative file) entries."""
    rows = "".join(f'<DataSet timestep="{t!r}" group="" part="0" file="{f}"/>\n'
                   for t, f in entries)
    return ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
            f'byte_order="LittleEndian">\n<Collection>\n{rows}</Collection>\n</VTKFile>\n')


class FieldWriter:
    """Velocity, stress and displacement at output times: fields/fields_NNNNNN.vtu, fields.pvd.

    All are interpolated into discontinuous P_p (p: the velocity's degree, at least 1),
    whatever spaces the method's views live in (DG, or CG-Newmark's continuous velocity and
    piecewise stress), gathered on rank 0 and written there (atomically; the .pvd is rewritten
    after every time, so a killed run leaves a collection of the complete files). A failed
    write raises OSError on every rank.

    A crack check that rebuilds the mesh gets a writer on the new mesh from :meth:`moved`,
    which continues the same collection (each frame carries its own mesh).

    Args:
        outdir: The run's output folder.
        v: Velocity Function.
        sigma: Stress Function (2x2, possibly with symmetry).
        u: Displacement Function (in v's space), or None.
    """

    FOLDER = "fields"
    COLLECTION = "fields.pvd"

    def __init__(self, outdir: Path, v: fem.Function, sigma: fem.Function,
                 u: fem.Function | None = None) -> None:
        import basix.ufl
        from dolfinx.plot import vtk_mesh

        msh = v.function_space.mesh
        self.comm = msh.comm
        p = max(1, v.function_space.element.basix_element.degree)
        V = fem.functionspace(msh, basix.ufl.element("DG", "triangle", p, shape=(2,)))
        T = fem.functionspace(msh, basix.ufl.element("DG", "triangle", p, shape=(2, 2)))
        self.v_out = fem.Function(V, name="velocity")
        self.sigma_full = fem.Function(T, name="stress")
        self._exprs = [(self.v_out, fem.Expression(v, V.element.interpolation_points)),
                       (self.sigma_full, fem.Expression(sigma, T.element.interpolation_points))]
        self.u_out: fem.Function | None = None
        if u is not None:
            self.u_out = fem.Function(V, name="displacement")
            self._exprs.append((self.u_out, fem.Expression(u, V.element.interpolation_points)))
        topo, types, x = vtk_mesh(V)  # type: ignore[arg-type, unused-ignore]
        self._n = V.dofmap.index_map.size_local  # DG: owned cells use owned nodes only
        cells = np.asarray(topo).reshape(len(types), -1)[:, 1:]
        parts = self.comm.gather((np.asarray(x)[: self._n, :2], cells, np.asarray(types)),
                                 root=0)
        if self.comm.rank == 0:
            assert parts is not None
            offs = np.cumsum([0] + [q[0].shape[0] for q in parts])
            self._points = np.concatenate([q[0] for q in parts])
            self._cells = np.concatenate([q[1] + o for q, o in zip(parts, offs, strict=False)])
            self._types = np.concatenate([q[2] for q in parts])
        self.outdir = Path(outdir)
        self.entries: list[tuple[float, str]] = []  # rank 0
        self.last_t: float | None = None  # the time last written (every rank)

    def moved(self, v: fem.Function, sigma: fem.Function,
              u: fem.Function | None = None) -> FieldWriter:
        """A writer on the (new) mesh of v that continues this one's collection."""
        out = FieldWriter(self.outdir, v, sigma, u)
        out.entries, out.last_t = self.entries, self.last_t
        return out

    def write(self, t: float) -> None:
        """Write the current fields at time t (collective)."""
        for f, e in self._exprs:
            f.interpolate(e)
        n = self._n
        va = self.v_out.x.array.reshape(-1, 2)[:n]
        sa = self.sigma_full.x.array.reshape(-1, 4)[:n]
        ua = None if self.u_out is None else self.u_out.x.array.reshape(-1, 2)[:n].copy()
        parts = self.comm.gather((va.copy(), sa.copy(), ua), root=0)
        err = None
        if self.comm.rank == 0:
            assert parts is not None
            v = np.concatenate([q[0] for q in parts])
            s = np.concatenate([q[1] for q in parts])
            vel = np.zeros((v.shape[0], 3))
            vel[:, :2] = v
            data = {"velocity": vel, "sxx": s[:, 0], "syy": s[:, 3], "sxy": s[:, 1]}
            if self.u_out is not None:
                disp = np.zeros((v.shape[0], 3))
                disp[:, :2] = np.concatenate([q[2] for q in parts])
                data["displacement"] = disp
            name = f"{self.FOLDER}/fields_{len(self.entries):06d}.vtu"
            try:
                atomic_write_text(self.outdir / name, vtu_text(self._points, self._cells,
                                                               self._types, data, t))
                atomic_write_text(self.outdir / self.COLLECTION,
                                  pvd_text([*self.entries, (t, name)]))
                self.entries.append((t, name))
            except OSError as e:
                err = (e.errno, e.strerror or str(e), str(self.outdir / name))
        err = self.comm.bcast(err, root=0)
        if err is not None:
            raise OSError(err[0], f"{err[1]} (writing {err[2]})")
        self.last_t = t

    def close(self) -> None:
        """Nothing to close (every file is complete once written)."""


def read_fields(path: Path | str) -> list[tuple[float, Any]]:
    """The fields a run wrote, as (time, pyvista UnstructuredGrid) pairs in time order.

    ``path`` is the run's folder or its fields.pvd. Needs pyvista (a dependency).
    """
    import xml.etree.ElementTree as ET

    import pyvista

    p = Path(path)
    pvd = p / FieldWriter.COLLECTION if p.is_dir() else p
    root = ET.parse(pvd).getroot()
    return [(float(d.attrib["timestep"]), pyvista.read(pvd.parent / d.attrib["file"]))
            for d in root.iter("DataSet")]


def plot_state(path: Path, v: fem.Function, sigma: fem.Function, title: str,
               segments: np.ndarray | None = None) -> None:
    """PNG of |v| and the mean in-plane stress (sxx + syy)/2, gathered on rank 0.

    The panels keep the domain's aspect: side by side for square or tall domains, stacked
    for wide ones (width / height > 1.6), in a figure of at most about 12 x 10 inches, each
    with a colourbar as long as its panel. Colour limits are the 1st-99th percentiles of the values
    (symmetric about 0 for the stress), so a few extreme nodes do not wash out the picture;
    the colourbar label says so when values lie beyond them. ``segments`` (rows x0, y0, x1,
    y1: interfaces and cracks) are drawn on both panels.
    """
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
    assert parts is not None
    pts = np.concatenate([p[0] for p in parts])
    sp = np.concatenate([p[1] for p in parts])
    mn = np.concatenate([p[2] for p in parts])
    fig = state_figure(pts, sp, mn, title, segments)
    _save_png(fig, Path(path))


def _limits(val: np.ndarray, symmetric: bool) -> tuple[float, float, bool]:
    """1st-99th percentile colour limits and whether any value lies beyond them.

    Symmetric: +-the larger of the two; otherwise non-negative data (a speed) start at 0.
    """
    if val.size == 0 or not np.all(np.isfinite(val)):
        val = val[np.isfinite(val)] if val.size else val
    if val.size == 0:
        return (-1.0, 1.0, False) if symmetric else (0.0, 1.0, False)
    lo, hi = (float(q) for q in np.percentile(val, [1.0, 99.0]))
    if symmetric:
        lim = max(abs(lo), abs(hi)) or float(np.max(np.abs(val))) or 1.0
        lo, hi = -lim, lim
    elif lo >= 0.0:
        lo = 0.0
    if hi <= lo:
        hi = lo + (abs(lo) or 1.0)
    return lo, hi, bool(np.any(val < lo) or np.any(val > hi))


def state_figure(pts: np.ndarray, speed: np.ndarray, mean: np.ndarray, title: str,
                 segments: np.ndarray | None = None) -> Any:
    """The two-panel figure of :func:`plot_state` from per-cell-vertex values (3 per cell)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    tri = mtri.Triangulation(pts[:, 0], pts[:, 1], np.arange(pts.shape[0]).reshape(-1, 3))
    W = float(np.ptp(pts[:, 0])) or 1.0
    H = float(np.ptp(pts[:, 1])) or 1.0
    aspect = W / H
    wide = aspect > 1.6
    if wide:  # stacked, each panel the figure's width, a horizontal colourbar below
        pw = 10.0
        ph = min(max(pw / aspect, 0.8), 4.0)
        fig, axes = plt.subplots(2, 1, figsize=(pw, 2 * ph + 2.2))
        fig.subplots_adjust(hspace=2.0 / ph)
    else:  # side by side, each at most 5 in wide and 8 in tall, a vertical colourbar right
        ph = min(8.0, 5.0 / aspect) if aspect < 1 else 4.5
        pw = min(5.0, ph * aspect)
        fig, axes = plt.subplots(1, 2, figsize=(2 * pw + 2.0, ph))
        fig.subplots_adjust(wspace=2.2 / pw)
    for ax, val, label, cmap, sym in ((axes[0], speed, "|v| (m/s)", "viridis", False),
                                      (axes[1], mean, "(sxx+syy)/2 (Pa)", "RdBu_r", True)):
        lo, hi, clipped = _limits(val, sym)
        im = ax.tripcolor(tri, val, shading="gouraud", cmap=cmap, vmin=lo, vmax=hi)
        if segments is not None and len(segments):
            for x0, y0, x1, y1 in np.asarray(segments).reshape(-1, 4):
                ax.plot([x0, x1], [y0, y1], color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlim(pts[:, 0].min(), pts[:, 0].max())
        ax.set_ylim(pts[:, 1].min(), pts[:, 1].max())
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        # the colourbar in the panel's own coordinates: as long as the drawn panel
        if wide:
            cax = ax.inset_axes((0.0, -0.62 / ph - 0.12, 1.0, 0.12 / ph))
        else:
            cax = ax.inset_axes((1.0 + 0.12 / pw, 0.0, 0.14 / pw, 1.0))
        if clipped:
            label += "; colours clipped to the 1-99 % range"
        fig.colorbar(im, cax=cax, orientation="horizontal" if wide else "vertical",
                     label=label, extend=("both" if sym else "max") if clipped else "neither")
    fig.suptitle(title)
    return fig


def _save_png(fig: Any, path: Path) -> None:
    """Save a figure atomically (a temporary PNG renamed into place; removed on failure)."""
    import matplotlib.pyplot as plt

    tmp = path.with_name(f".{path.name}.tmp.png")
    try:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
        os.chmod(tmp, _MODE)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
