"""Timings and quality of the remeshing core on gmsh meshes of about 1e4 and 1e5 triangles.

One crack scenario per mesh: a segment of 20 h along 36.65 deg from the centre, repaired
(flips and smoothing, the chain's inner vertices sliding on it); the tip refined to h/8 within
2 h; a growth of 1.5 h from the tip inside the refined zone; coarsening back toward h once the
tip is taken as inactive. Each step is timed (median of repeats, each on a fresh copy) and
reported with the smallest angle after it; one transfer of a DG P2 state (a smooth wave and a
random discontinuous field) from the original mesh to the final one reports the energy change,
the momentum error and the error on a uniform state.

    python benchmarks/remesh.py [--quick] [--out benchmarks/results/remesh]

writes remesh.json and remesh.png (the 1e4 mesh around the crack after each stage).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from fenics_rockfrac.remesh import (
    TriMesh,
    coarsen,
    dg_element,
    insert_segment,
    rectangle_sides,
    refine_near,
    repair,
    state_energy,
    transfer,
)

THETA = math.radians(36.65)
FLOOR = 20.0


def gmsh_square(h: float) -> tuple[np.ndarray, np.ndarray]:
    import gmsh

    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.model.add("square")
    gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
    gmsh.model.occ.synchronize()
    for key in ("Mesh.MeshSizeMin", "Mesh.MeshSizeMax"):
        gmsh.option.setNumber(key, h)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.option.setNumber("Mesh.RandomSeed", 1)
    gmsh.model.mesh.generate(2)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    _, _, enodes = gmsh.model.mesh.getElements(2)
    gmsh.finalize()
    idx = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    idx[tags.astype(np.int64)] = np.arange(len(tags))
    return xyz.reshape(-1, 3)[:, :2], idx[np.asarray(enodes[0], dtype=np.int64).reshape(-1, 3)]


def states(m: TriMesh, p: int) -> dict[str, np.ndarray]:
    X = dg_element(p).points
    T = m.triangles()
    N = T[:, None, 0] + X[None, :, :1] * (T[:, None, 1] - T[:, None, 0]) \
        + X[None, :, 1:] * (T[:, None, 2] - T[:, None, 0])
    ph = 2 * math.pi * (N[..., 0] * math.cos(0.5) + N[..., 1] * math.sin(0.5)) / 0.2
    wave = np.stack([np.sin(ph), 0.5 * np.sin(ph), np.cos(ph), 0.3 * np.cos(ph), -np.cos(ph)],
                    axis=-1)
    nc = m.nc
    smooth = np.concatenate([wave[..., :2].reshape(nc, -1), wave[..., 2:].reshape(nc, -1)], axis=1)
    rnd = 1 + np.random.default_rng(0).uniform(-1, 1, smooth.shape)
    nb = dg_element(p).dim
    uni = np.tile(np.concatenate([np.tile([0.3, -0.4], nb), np.tile([1.0, -2.0, 0.5], nb)]),
                  (nc, 1))
    return {"smooth": smooth, "random": rnd, "uniform": uni}


def scenario(m: TriMesh, h: float) -> tuple[dict, list[TriMesh]]:
    """The steps on mesh m (changed in place): timings, min angles, cell counts, snapshots."""
    out: dict = {"cells_initial": m.nc, "min_angle_initial": float(m.min_angles().min())}
    shots = [m.copy()]
    tic = time.perf_counter()
    v = int(np.argmin(np.linalg.norm(m.x - 0.5, axis=1)))
    res = insert_segment(m, v, THETA, 20 * h, 1)
    out["t_insert"] = time.perf_counter() - tic
    out["min_angle_insert"] = float(m.min_angles().min())
    tic = time.perf_counter()
    repair(m, FLOOR, region=np.array(res.vertices), slide=np.array(res.vertices[1:-1]))
    out["t_repair"] = time.perf_counter() - tic
    out["min_angle_repair"] = float(m.min_angles().min())
    shots.append(m.copy())
    tip = res.vertices[-1]
    tic = time.perf_counter()
    ch = refine_near(m, tips=m.x[[tip]], h_tip=h / 8, radius=2 * h)
    out["t_refine"] = time.perf_counter() - tic
    out["cells_refined"] = m.nc
    out["min_angle_refine"] = float(m.min_angles().min())
    tic = time.perf_counter()
    repair(m, FLOOR, region=np.unique(m.cells[m.slot_of_cid(ch.added)]))
    out["t_repair_refined"] = time.perf_counter() - tic
    out["min_angle_repair_refined"] = float(m.min_angles().min())
    tic = time.perf_counter()
    grow = insert_segment(m, tip, THETA, 1.5 * h, 1)
    repair(m, FLOOR, region=np.array(grow.vertices), slide=np.array(grow.vertices[1:-1]))
    out["t_grow_and_repair"] = time.perf_counter() - tic
    out["grow_edges"] = len(grow.edges)
    out["min_angle_grow"] = float(m.min_angles().min())
    shots.append(m.copy())
    tic = time.perf_counter()
    coarsen(m, lambda T: np.full(len(T), h), min_angle_floor=FLOOR)
    out["t_coarsen"] = time.perf_counter() - tic
    out["cells_coarsened"] = m.nc
    out["min_angle_coarsen"] = float(m.min_angles().min())
    shots.append(m.copy())
    return out, shots


def transfers(shots: list[TriMesh], p: int = 2) -> dict:
    old, new = shots[0], shots[-2]
    out = {}
    for name, U in states(old, p).items():
        tic = time.perf_counter()
        V = transfer(old, new, U, p)
        t = time.perf_counter() - tic
        if name == "uniform":
            out["uniform_max_rel_error"] = float(np.abs(V - states(new, p)["uniform"]).max() / 2)
            continue
        e0 = state_energy(old, U, p, 1.3, 0.8, 2.1)
        e1 = state_energy(new, V, p, 1.3, 0.8, 2.1)
        out[f"{name}_energy_rel_change"] = (e1["total"] - e0["total"]) / e0["total"]
        out[f"{name}_momentum_rel_error"] = float(
            np.abs(e1["momentum"] - e0["momentum"]).max() / (2.1 * np.abs(U).max()))
        out["t_transfer"] = max(t, out.get("t_transfer", 0.0))
    return out


def run(h: float, repeats: int) -> tuple[dict, list[TriMesh]]:
    x, c = gmsh_square(h)
    tic = time.perf_counter()
    base = TriMesh(x, c, boundary_label=rectangle_sides(0, 0, 1, 1))
    t_build = time.perf_counter() - tic
    runs = [scenario(base.copy(), h) for _ in range(repeats)]
    rec = {k: (float(np.median([r[0][k] for r in runs])) if k.startswith("t_") else runs[0][0][k])
           for k in runs[0][0]}
    rec["t_build"] = t_build
    rec["h"] = h
    rec.update(transfers(runs[0][1]))
    return rec, runs[0][1]


def figure(shots: list[TriMesh], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    titles = ["gmsh mesh", "crack inserted, repaired", "tip refined to h/8, grown",
              "coarsened back"]
    fig, axes = plt.subplots(2, 4, figsize=(13, 7))
    windows = (((0.45, 0.9), (0.42, 0.78)), ((0.69, 0.81), (0.63, 0.72)))  # crack; its tip
    for row, (xl, yl) in zip(axes, windows, strict=True):
        for ax, m, title in zip(row, shots, titles, strict=True):
            mid = m.triangles().mean(axis=1)  # only the cells in view: a small file
            pad = 0.05 * (xl[1] - xl[0])
            show = (np.abs(mid[:, 0] - np.mean(xl)) < (xl[1] - xl[0]) / 2 + pad) & \
                (np.abs(mid[:, 1] - np.mean(yl)) < (yl[1] - yl[0]) / 2 + pad)
            ax.triplot(m.x[:, 0], m.x[:, 1], m.cells[show], lw=0.3, color="0.4")
            e, _ = m.crack_edges()
            if len(e):
                ax.add_collection(LineCollection(m.x[e], colors="C3", linewidths=1.6))
            ax.set_xlim(*xl)
            ax.set_ylim(*yl)
            ax.set_aspect("equal")
            ax.set_title(f"{title}\nmin angle {m.min_angles().min():.1f} deg, {m.nc} cells",
                         fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the 1e4 mesh, one repeat")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/remesh"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    sizes = [0.0152] if args.quick else [0.0152, 0.0048]
    results = []
    for h in sizes:
        rec, shots = run(h, 1 if args.quick else 3)
        results.append(rec)
        print(json.dumps(rec, indent=1))
        if h == sizes[0]:
            figure(shots, args.out / "remesh.png")
    (args.out / "remesh.json").write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
