"""Checkpoints: everything needed to continue a run exactly, independent of the rank count.

A checkpoint is one NumPy archive written by rank 0 through a temporary file and a rename,
so a kill at any moment leaves the previous complete checkpoint readable. The DG state is
stored per cell keyed by the cell's original (input-mesh) index; interface facet fields per
quadrature point keyed by the point's coordinates; histories (energy, probes, interface
samples), integrals, time and step as they are (they are the same on every rank). Resuming
on any number of ranks maps the keys back.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from fenics_rockfrac.errors import SetupError

__all__ = ["load_checkpoint", "restore", "save_checkpoint"]

NAME = "checkpoint.npz"


def _keys(xy: np.ndarray) -> list[tuple[float, float]]:
    return [(round(float(a), 12), round(float(b), 12)) for a, b in xy]


def save_checkpoint(outdir: Path, method: Any, step: int, t: float, dt: float,
                    hist: np.ndarray, probes: Any, cracks: Any = None,
                    extra: dict[str, Any] | None = None,
                    interface_log: np.ndarray | None = None) -> None:
    """Write outdir/checkpoint.npz (collective; rank 0 writes).

    ``hist``, ``probes`` and ``interface_log`` are the recorder's energy history, probes and
    interface samples (:meth:`~fenics_rockfrac.diagnostics.InterfaceLog.array`).

    With ``cracks`` (a run whose mesh and cracks change) it also holds rank 0's serial mesh
    (vertices, cells, crack edges) and the crack network's state; the state is keyed by the
    original cell index, which is the serial mesh's row. ``extra`` goes into the meta (the
    scene's hash among it, so that a resume into another scene is refused).
    """
    space = method.space
    comm = space.comm
    nuc_state = cracks.state() if cracks is not None else None
    crack_arrays = cracks.arrays() if cracks is not None else {}
    nc = space.domain.num_cells_owned
    orig = np.asarray(space.msh.topology.original_cell_index[:nc], dtype=np.int64)
    ycells = method.checkpoint_state()[space.W.dofmap.list[:nc]]
    ucells = method.displacement_state()[space.W.dofmap.list[:nc]]
    parts = comm.gather((orig, ycells, ucells), root=0)
    fields: dict[str, Any] = {}
    itf = method.interfaces
    if itf is not None:
        n = itf.n_owned
        xy = itf.point_coordinates()[:n]
        fparts = comm.gather((xy, itf.D.x.array[:n], itf.eta.x.array[:n], itf.gap.x.array[:n],
                              itf.s_bar.x.array[:n]), root=0)
        if comm.rank == 0:
            for k, name in enumerate(("xy", "D", "eta", "gap", "s_bar")):
                fields[f"itf_{name}"] = np.concatenate([p[k] for p in fparts])
    if comm.rank != 0:
        return
    orig_all = np.concatenate([p[0] for p in parts])
    order = np.argsort(orig_all)
    header, prob = probes.table()
    meta = {"step": step, "t": t, "dt": dt, "integrals": dict(method.integrals),
            "steps_by_method": dict(method.steps_by_method), "probe_header": header,
            **(extra or {})}
    if nuc_state is not None:
        meta["nucleation"] = nuc_state
        meta["crack_t_next"] = cracks.t_next
    fields.update(crack_arrays)
    if interface_log is not None:
        fields["interface_log"] = np.asarray(interface_log, dtype=float)
    arrays = {"cells": orig_all[order], "state": np.concatenate([p[1] for p in parts])[order],
              "displacement": np.concatenate([p[2] for p in parts])[order],
              "history": hist, "probes": prob, "meta": np.array(json.dumps(meta)), **fields}
    outdir.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=outdir, prefix=".checkpoint.", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, outdir / NAME)
    except BaseException:  # a full disk or a kill: the last complete checkpoint stays
        Path(tmp).unlink(missing_ok=True)
        raise


def load_checkpoint(outdir: Path) -> dict[str, Any]:
    """Read outdir/checkpoint.npz (every rank)."""
    path = Path(outdir) / NAME
    if not path.is_file():
        raise SetupError(f"--resume {outdir}: no {NAME} there to resume from")
    try:
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
        data["meta"] = json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as e:
        raise SetupError(f"--resume {outdir}: {NAME} is truncated or corrupt "
                         f"({type(e).__name__}); rerun without --resume") from None
    return data


def restore(data: dict[str, Any], method: Any) -> None:
    """Put a checkpoint's state into the method (owned and ghost cells) and the facet fields."""
    cells = data["cells"]
    space = method.space
    msh = space.msh
    nc_all = msh.topology.index_map(2).size_local + msh.topology.index_map(2).num_ghosts
    orig = np.asarray(msh.topology.original_cell_index[:nc_all], dtype=np.int64)
    pos = np.searchsorted(cells, orig)
    if np.any(pos >= cells.size) or np.any(cells[np.minimum(pos, cells.size - 1)] != orig):
        raise SetupError("checkpoint: its cells do not match this scene's mesh")
    y = method.checkpoint_state().copy()
    y[space.W.dofmap.list[:nc_all]] = data["state"][pos]
    method.restore_state(y)
    if "displacement" in data:
        uy = np.zeros_like(y)
        uy[space.W.dofmap.list[:nc_all]] = data["displacement"][pos]
        method.set_displacement_state(uy)
    itf = method.interfaces
    if itf is not None:
        index = {k: i for i, k in enumerate(_keys(data["itf_xy"]))}
        mine = _keys(itf.point_coordinates())
        try:
            j = np.array([index[k] for k in mine], dtype=np.int64)
        except KeyError:
            raise SetupError("checkpoint: interface points do not match this mesh") from None
        for name, f in (("D", itf.D), ("eta", itf.eta), ("gap", itf.gap), ("s_bar", itf.s_bar)):
            f.x.array[:] = data[f"itf_{name}"][j]
