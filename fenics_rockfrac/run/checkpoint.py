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
from typing import TYPE_CHECKING, Any

import numpy as np

from fenics_rockfrac.errors import SetupError

if TYPE_CHECKING:
    from fenics_rockfrac.cracks.driver import CrackDriver
    from fenics_rockfrac.diagnostics import Probes
    from fenics_rockfrac.methods.base import DGStateMethod

__all__ = ["load_checkpoint", "restore", "save_checkpoint"]

NAME = "checkpoint.npz"


# the interface point state a checkpoint keeps: facet fields, then the rupture records
_POINT_FIELDS = ("D", "eta", "gap", "s_bar", "slip", "rupture_time", "peak_rate", "slip_rate")
_RECORDS = ("rupture_time", "peak_rate", "slip_rate")


def _keys(xy: np.ndarray) -> list[tuple[float, float]]:
    return [(round(float(a), 12), round(float(b), 12)) for a, b in xy]


def save_checkpoint(outdir: Path, method: DGStateMethod, step: int, t: float, dt: float,
                    hist: np.ndarray, probes: Probes, cracks: CrackDriver | None = None,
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
        fparts = comm.gather((xy, *(getattr(itf, name)[:n] if name in _RECORDS else
                                    getattr(itf, name).x.array[:n] for name in _POINT_FIELDS)),
                             root=0)
        if comm.rank == 0:
            assert fparts is not None
            for k, name in enumerate(("xy", *_POINT_FIELDS)):
                fields[f"itf_{name}"] = np.concatenate([p[k] for p in fparts])
    if itf is not None and itf.stations:  # the on-fault station series so far
        from fenics_rockfrac.rupture import station_table

        st = station_table(itf)
        if st is not None:
            fields["itf_stations"] = st[1]
    if comm.rank != 0:
        return
    assert parts is not None
    orig_all = np.concatenate([p[0] for p in parts])
    order = np.argsort(orig_all)
    header, prob = probes.table()
    meta = {"step": step, "t": t, "dt": dt, "integrals": dict(method.integrals),
            "steps_by_method": dict(method.steps_by_method), "probe_header": header,
            **(extra or {})}
    if nuc_state is not None:
        assert cracks is not None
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
    _check_layout(data, f"--resume {outdir}: {NAME}")
    return data


HISTORY_COLUMNS = 6  # t, kinetic, strain, work, radiated, dissipated (EnergyHistory)


def _check_layout(data: dict[str, Any], where: str) -> None:
    """The arrays a readable archive must hold, with consistent shapes (one-line errors)."""
    def bad(what: str) -> SetupError:
        return SetupError(f"{where} {what}; rerun without --resume")

    meta = data.get("meta")
    if not isinstance(meta, dict) or not all(k in meta for k in ("step", "t", "dt",
                                                                   "integrals")):
        raise bad("has no valid 'meta' (step, t, dt, integrals)")
    for key in ("cells", "state", "history", "probes"):
        if key not in data:
            raise bad(f"holds no array {key!r}")
    cells, state = data["cells"], data["state"]
    if cells.ndim != 1 or not np.issubdtype(cells.dtype, np.integer):
        raise bad(f"holds 'cells' of shape {cells.shape} ({cells.dtype}): expected one "
                  "integer per cell")
    if state.ndim != 2 or state.shape[0] != cells.size:
        raise bad(f"holds 'state' of shape {state.shape}: expected ({cells.size}, values "
                  "per cell), one row per cell")
    disp = data.get("displacement")
    if disp is not None and disp.shape != state.shape:
        raise bad(f"holds 'displacement' of shape {disp.shape}: expected {state.shape}, "
                  "the shape of 'state'")
    hist = data["history"]
    if hist.ndim != 2 or hist.shape[0] < 1 or hist.shape[1] != HISTORY_COLUMNS:
        raise bad(f"holds 'history' of shape {hist.shape}: expected (rows >= 1, "
                  f"{HISTORY_COLUMNS})")
    probes, header = data["probes"], meta.get("probe_header")
    width = len(header) if isinstance(header, list) else None
    if probes.ndim != 2 or (width is not None and probes.shape[1] != width):
        raise bad(f"holds 'probes' of shape {probes.shape}: expected (rows, "
                  f"{width if width is not None else 'columns'})")
    if "itf_xy" in data:
        n = data["itf_xy"].shape[0] if data["itf_xy"].ndim == 2 else -1
        for key in ("itf_D", "itf_eta", "itf_gap", "itf_s_bar", *(
                f"itf_{k}" for k in _POINT_FIELDS[4:] if f"itf_{k}" in data)):
            if key not in data or data[key].shape != (n,):
                shape = data[key].shape if key in data else "none"
                raise bad(f"holds {key!r} of shape {shape}: expected ({n},), one value per "
                          "interface point of 'itf_xy'")


def restore(data: dict[str, Any], method: DGStateMethod) -> None:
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
    per_cell = space.W.dofmap.list.shape[1]
    if data["state"].shape[1] != per_cell:
        raise SetupError(f"checkpoint: its state has {data['state'].shape[1]} values per cell, "
                         f"this scene's space {per_cell}; rerun without --resume")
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
        for name in _POINT_FIELDS:
            if f"itf_{name}" not in data:  # written before the field was kept
                continue
            target = getattr(itf, name) if name in _RECORDS else getattr(itf, name).x.array
            target[:] = data[f"itf_{name}"][j]
        itf.update_friction(float(data["meta"]["t"]))  # k of the restored slip
        if "itf_stations" in data and itf.stations:
            st = np.asarray(data["itf_stations"], dtype=float).reshape(-1, 1 + 4 * len(
                itf.stations))
            itf.station_times = [float(t) for t in st[:, 0]]
            itf.station_rows = list(st[:, 1:].reshape(len(st), len(itf.stations), 4))
