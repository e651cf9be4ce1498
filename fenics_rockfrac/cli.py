"""The ``rockfrac`` command line: run, scenes, show, schema, strength, weibull, ensemble, bench.

Argument parsing and messages only; the work is in :mod:`fenics_rockfrac.run`,
:mod:`fenics_rockfrac.ensemble` and :mod:`fenics_rockfrac.study`. Bad input ends with one line
``rockfrac: error: ...`` and exit status 2; a run stopped by its health check with 3; a run that
cannot write its outputs with 4.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    from fenics_rockfrac import __version__

    ap = argparse.ArgumentParser(prog="rockfrac", description="Dynamic fracture in rock (DG).")
    ap.add_argument("--version", action="version", version=f"rockfrac {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene (built-in name or TOML file)",
                       epilog="Scene keys: 'rockfrac show NAME' prints a built-in scene as "
                       "TOML with every key and its default (a file to edit), 'rockfrac "
                       "schema' the JSON Schema of the format (each key's type, unit and "
                       "allowed values); --set takes them as section.key=value, entries of "
                       "[[arrays]] by index (--set boundary.0.kind=absorbing).")
    r.add_argument("scene", nargs="?", default=None,
                   help="a built-in scene (see 'rockfrac scenes') or a TOML file")
    r.add_argument("--out", default=None, help="output folder (default: out/<scene name>)")
    r.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run whose checkpoint is in DIR")
    r.add_argument("--overwrite", action="store_true",
                   help="allow writing into a folder that holds another scene's results")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set numerics.degree=3")
    r.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    r.add_argument("--max-cells", type=int, default=None, metavar="N",
                   help="refuse meshes estimated above N cells (default: what fits in half "
                   "of the available memory)")
    r.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help="refuse runs estimated above N time steps (default: 1e9)")
    sub.add_parser("scenes", help="list the built-in scenes")
    pl = sub.add_parser("plot", help="probes.png (seismograms) and energy.png (the energy "
                        "budget) of a run folder")
    pl.add_argument("dir", help="a run's output folder (with probes.csv and energy.csv)")
    s = sub.add_parser("show", help="print a built-in scene as TOML")
    s.add_argument("scene", help="a built-in scene name")
    sub.add_parser("schema", help="print the JSON Schema of the scene format (for editors)")
    sub.add_parser("methods", help="list the registered methods, their summaries and their own "
                   "[numerics] keys")
    st = sub.add_parser("strength", help="compressive strength and fracture angle (eq. 20-21)"
                        " and the Fig. 5 curve")
    st.add_argument("--k", type=float, default=0.3, help="friction coefficient (0 <= k <= 1)")
    st.add_argument("--json", action="store_true", help="print JSON instead of a table")
    st.add_argument("--out", default=None, metavar="DIR",
                    help="write fig5.png and fig5.csv (the Fig. 5 curve) there (default: "
                    "nothing is written)")
    wb = sub.add_parser("weibull", help="Weibull strength statistics (eq. 22) of a region")
    wb.add_argument("--m", type=float, required=True, help="Weibull modulus")
    wb.add_argument("--s0", type=float, required=True, help="scale s0 (Pa)")
    wb.add_argument("--smin", type=float, required=True, help="threshold s_min (Pa)")
    wb.add_argument("--A0", type=float, required=True, help="reference area A0 (m^2)")
    wb.add_argument("--area", type=float, required=True, help="area A of the region (m^2)")
    wb.add_argument("--json", action="store_true")
    en = sub.add_parser("ensemble", help="run N seeds of a nucleation scene (optionally over a "
                        "swept key) and write ensemble.json / ensemble.png")
    en.add_argument("scene")
    en.add_argument("--seeds", type=int, required=True, help="number of seeds (0..N-1)")
    en.add_argument("--jobs", type=int, default=1, help="runs at a time (processes)")
    en.add_argument("--sweep", default=None, metavar="KEY=v1,v2,...",
                    help="swept scene key, e.g. nucleation.A0=1,0.1,0.01,0.001")
    en.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    en.add_argument("--out", default=None, help="folder (default: out/<scene>-ensemble)")
    bn = sub.add_parser("bench", help="the speed-accuracy study of every method")
    bn.add_argument("--quick", action="store_true", help="reduced study (fewer mesh sizes)")
    bn.add_argument("--out", default="out/bench", help="folder for study.json/.png/.md")
    return ap


def _methods() -> int:
    """``rockfrac methods``: every registered method, its summary and its own keys."""
    from fenics_rockfrac.capabilities import METHODS, method_names, option_fields

    for name in method_names():
        keys = ", ".join(f.name for f in option_fields(name)) or "-"
        print(f"{name:12s} {METHODS[name].summary}\n{'':12s} options: {keys}")
    return 0


def _strength(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from fenics_rockfrac.interface.strength import strength_table
    from fenics_rockfrac.io import atomic_write_text

    if not (math.isfinite(args.k) and 0.0 <= args.k <= 1.0):
        print(f"rockfrac: error: --k = {args.k}: allowed 0 <= k <= 1", file=sys.stderr)
        return 2
    rows = strength_table(args.k)
    if args.out is None:
        _strength_print(args, rows, None)
        return 0
    out = _out_dir(args.out)
    ks = np.linspace(0.0, 1.0, 101)
    curves = {m: np.array([r["p_bar/tau_bar"] for kk in ks for r in strength_table(float(kk))
                           if r["model"] == m]) for m in ("l2", "mc")}
    out.mkdir(parents=True, exist_ok=True)
    lines = ["k,l2,mc"] + [f"{k:.4f},{a:.10g},{b:.10g}" for k, a, b in
                           zip(ks, curves["l2"], curves["mc"], strict=True)]
    atomic_write_text(out / "fig5.csv", "\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.8), constrained_layout=True)
    ax.plot(ks, curves["l2"], label="l2 (Tresca-like)")
    ax.plot(ks, curves["mc"], label="Mohr-Coulomb")
    ax.set_xlabel("friction coefficient k")
    ax.set_ylabel("p_bar / tau_bar")
    ax.set_title("uniaxial compressive strength (Fig. 5)")
    ax.legend()
    fig.savefig(out / "fig5.png", dpi=110)
    plt.close(fig)
    _strength_print(args, rows, out)
    return 0


def _strength_print(args: argparse.Namespace, rows: list[dict[str, Any]],
                    out: Path | None) -> None:
    """The table of ``rockfrac strength`` (and where the Fig. 5 curve went, if written)."""
    import json

    if args.json:
        res: dict[str, Any] = {"k": args.k, "models": rows}
        if out is not None:
            res["fig5"] = str(out / "fig5.png")
        print(json.dumps(res, indent=1))
        return
    print(f"uniaxial compression, k = {args.k:g} (s_bar: tensile strength, "
          "tau_bar = k s_bar: shear strength)")
    print(f"{'model':10s} {'p_bar/s_bar':>12s} {'p_bar/tau_bar':>14s} {'theta (deg)':>12s}")
    for r in rows:
        print(f"{r['model']:10s} {r['p_bar/s_bar']:12.4f} {r['p_bar/tau_bar']:14.4f} "
              f"{r['theta_deg']:12.2f}")
    if out is not None:
        print(f"Fig. 5 curve: {out / 'fig5.png'}, {out / 'fig5.csv'}")


def _out_dir(value: str, flag: str = "--out") -> Path:
    """An output folder given on the command line; an empty one is refused."""
    from fenics_rockfrac.errors import InputError

    if not value.strip():
        raise InputError(f"{flag} {value!r}: an empty folder name; give a folder, or omit "
                         f"{flag} for the default")
    return Path(value)


def _weibull(args: argparse.Namespace) -> int:
    import json
    import math

    from fenics_rockfrac.interface.weibull import weibull_mean, weibull_quantile

    for name, val, ok in (("--m", args.m, args.m > 0), ("--s0", args.s0, args.s0 > 0),
                          ("--smin", args.smin, args.smin >= 0), ("--A0", args.A0, args.A0 > 0),
                          ("--area", args.area, args.area > 0)):
        if not (math.isfinite(val) and ok):
            print(f"rockfrac: error: {name} = {val}: must be "
                  f"{'>= 0' if name == '--smin' else '> 0'}", file=sys.stderr)
            return 2
    par = (args.m, args.s0, args.smin, args.A0)
    qs = [0.05, 0.25, 0.5, 0.75, 0.95]
    res = {"m": args.m, "s0": args.s0, "s_min": args.smin, "A0": args.A0, "area": args.area,
           "mean": float(weibull_mean(args.area, *par)),
           "quantiles": {f"{q:g}": float(weibull_quantile(q, args.area, *par)) for q in qs}}
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        print(f"Weibull strength of an area {args.area:g} m^2 (m = {args.m:g}, s0 = {args.s0:g},"
              f" s_min = {args.smin:g}, A0 = {args.A0:g}):")
        print(f"  mean {res['mean']:.6g}")
        for q in qs:
            print(f"  {100 * q:4.0f} % quantile {res['quantiles'][f'{q:g}']:.6g}")
    return 0


def _guard_out(out: Path, scene: Scene, overwrite: bool) -> None:
    """Refuse a folder holding another scene's results (unless overwrite)."""
    import json

    from fenics_rockfrac.errors import SceneError

    f = out / "summary.json"
    if f.is_file() and not overwrite:
        try:
            other = json.loads(f.read_text()).get("scene")
        except (OSError, ValueError):
            other = "?"
        if other != scene.name:
            raise SceneError(f"--out {out} holds results of scene {other!r}; choose another "
                             "folder or pass --overwrite")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    import warnings

    warnings.formatwarning = _one_line_warning
    _RUN.clear()
    args = _parser().parse_args(argv)
    from fenics_rockfrac.errors import InputError
    from fenics_rockfrac.material import MaterialError

    try:
        code = _dispatch(args)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except (InputError, MaterialError, ValueError) as e:
        _say(f"rockfrac: error: {e}")
        return 2
    except FloatingPointError as e:
        _say(f"rockfrac: run stopped: {e}")
        return 3
    except BrokenPipeError:  # stdout closed early (rockfrac scenes | head -1): quietly
        _quiet_stdout()
        return 141
    except OSError as e:
        _say(f"rockfrac: error: cannot write outputs: {e}")
        return 4
    except KeyboardInterrupt as e:
        sig = getattr(e, "signal_name", "Ctrl-C")
        out = _RUN.get("out")
        where = ""
        if out is not None and not _RUN.get("started"):
            where = f" during the set-up, before the first step; nothing was written to {out}/"
        elif out is not None and (out / "summary.json").is_file():
            where = f"; the outputs of what was computed are in {out}/"
        _say(f"rockfrac: interrupted ({sig}){where}")
        return 143 if sig == "SIGTERM" else 130


def _dispatch(args: argparse.Namespace) -> int:
    """Run one command."""
    from fenics_rockfrac.scene import builtin_names, builtin_text

    if args.cmd == "scenes":
        import tomllib

        for name in builtin_names():
            desc = tomllib.loads(builtin_text(name)).get("scene", {}).get("description", "")
            print(f"{name:24s} {desc}")
        return 0
    if args.cmd == "show":
        print(builtin_text(args.scene), end="")
        return 0
    if args.cmd == "methods":
        return _methods()
    if args.cmd == "schema":
        import json

        from fenics_rockfrac.scene.jsonschema import json_schema

        print(json.dumps(json_schema(), indent=1))
        return 0
    if args.cmd == "strength":
        return _strength(args)
    if args.cmd == "plot":
        from fenics_rockfrac.plots import plot_run

        for f in plot_run(Path(args.dir)):
            print(f"wrote {f}")
        return 0
    if args.cmd == "weibull":
        return _weibull(args)
    if args.cmd == "ensemble":
        from fenics_rockfrac.ensemble import run_ensemble

        out = (_out_dir(args.out) if args.out is not None
               else Path("out") / f"{Path(args.scene).stem}-ensemble")
        t = run_ensemble(args.scene, args.seeds, out, args.jobs, args.set, args.sweep)
        for val, row in t["values"].items():
            n = row["nucleations"]
            ang = row["crack_angle_median_abs"]
            print(f"{t['sweep_key'] or 'runs'}={val}: {row['runs']} runs, nucleations "
                  f"{n['mean']}, median |angle| {ang['mean']}")
        print(f"wrote {out}/ensemble.json, ensemble.png")
        for f in t["failures"]:
            print(f"rockfrac: failed member: {f}", file=sys.stderr)
        return 1 if t["failures"] else 0
    if args.cmd == "bench":
        from mpi4py import MPI

        import fenics_rockfrac  # noqa: F401
        from fenics_rockfrac.study import run_study

        run_study(_out_dir(args.out), quick=args.quick, comm=MPI.COMM_WORLD)
        if MPI.COMM_WORLD.rank == 0:
            print(f"wrote {args.out}/study.json, study.png, study.md")
        return 0
    return _run(args)


# the run in progress, for the interrupt message: its folder, and whether it began writing
_RUN: dict[str, Any] = {}


def _quiet_stdout() -> None:
    """Point stdout at /dev/null (no second EPIPE when Python flushes it at exit)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _run(args: argparse.Namespace) -> int:
    """``rockfrac run``."""
    from fenics_rockfrac.errors import SceneError
    from fenics_rockfrac.run import interrupt
    from fenics_rockfrac.run.budget import check_cell_budget, check_steps
    from fenics_rockfrac.run.outdir import refuse_package_folder
    from fenics_rockfrac.scene import load_scene

    for flag, value in (("--max-cells", args.max_cells), ("--max-steps", args.max_steps)):
        if value is not None and value < 1:
            raise SceneError(f"{flag} {value}: allowed an integer >= 1")
    if args.resume is not None:
        out = Path(args.resume)
        if args.set:
            raise SceneError("--resume continues the run as its scene.toml says; --set "
                             "cannot change it (start a new run instead)")
        if args.scene is not None:
            raise SceneError(f"--resume {out} continues the scene of {out}/scene.toml; a SCENE "
                             f"({args.scene!r}) cannot be given with it")
        if args.out is not None:
            raise SceneError(f"--resume {out} continues the run in {out}; --out "
                             f"({args.out!r}) cannot be given with it")
        if args.overwrite:
            raise SceneError(f"--resume {out} continues the run in {out}; --overwrite cannot "
                             "be given with it")
        if not (out / "scene.toml").is_file():
            raise SceneError(f"--resume {out}: no scene.toml there (not a run folder)")
        scene = load_scene(str(out / "scene.toml"))
    elif args.scene is None:
        raise SceneError("rockfrac run: give a SCENE (built-in name or TOML file) or "
                         "--resume DIR")
    else:
        out_arg = _out_dir(args.out) if args.out is not None else None
        scene = load_scene(args.scene, args.set)
        out = out_arg if out_arg is not None else Path("out") / scene.name
    refuse_package_folder(out)
    check_cell_budget(scene, args.max_cells)
    check_steps(scene, args.max_steps)
    if args.resume is None:
        _guard_out(out, scene, args.overwrite)
    from mpi4py import MPI  # the package import above already ran the MPI bootstrap

    comm = MPI.COMM_WORLD
    lock = _lock(out, comm)
    try:
        _RUN.update(out=out, started=False)
        with interrupt.catching(comm):
            return _run_locked(args, scene, out, comm)
    finally:
        if lock is not None:
            lock.release()


def _lock(out: Path, comm: Any) -> Any:
    """Rank 0 takes the folder's lock; every rank raises the same refusal."""
    from fenics_rockfrac.run.outdir import OutLock, OutputInUse

    lock, msg = None, None
    if comm.rank == 0:
        lock = OutLock(out)
        try:
            lock.acquire()
        except OutputInUse as e:
            msg = str(e)
    msg = comm.bcast(msg, root=0)
    if msg is not None:
        raise OutputInUse(msg)
    return lock


def _run_locked(args: argparse.Namespace, scene: Scene, out: Path, comm: Any) -> int:
    """The run itself, once the folder is ours."""
    from fenics_rockfrac.run import run_scene

    resume = None
    if args.resume is not None:
        from fenics_rockfrac.run.checkpoint import load_checkpoint

        resume = load_checkpoint(out)

    def start() -> None:
        """Once the method is built: an earlier run's outputs go, this scene.toml comes."""
        if resume is None and comm.rank == 0:
            from fenics_rockfrac.io import atomic_write_text
            from fenics_rockfrac.run.outdir import clear_outputs
            from fenics_rockfrac.scene import scene_to_toml

            clear_outputs(out)  # nothing of an earlier run stays beside the new outputs
            atomic_write_text(out / "scene.toml", scene_to_toml(scene))
        comm.Barrier()
        _RUN["started"] = True

    summary = run_scene(scene, out, comm, progress=not args.no_progress, resume=resume,
                        max_cells=args.max_cells, max_steps=args.max_steps,
                        on_start=start).summary
    if comm.rank == 0:
        e = summary["energies"]
        msg = (f"{summary['scene']}: {summary['steps']} steps, {summary['cells']} cells, "
               f"{summary.get('dofs', '?')} dofs, {summary['wall_s']:.2f} s; energy "
               f"{e['total']:.6g} (initial {e['initial']:.6g}, work {e['work']:.4g}, "
               f"radiated {e['radiated']:.4g}, dissipated {e['dissipated']:.4g})")
        if "error_energy_rel" in summary:
            msg += f"; relative error {summary['error_energy_rel']:.3e}"
        print(msg)
        if "nucleations" in summary:
            limits = summary.get("limits_hit") or {}
            print(f"cracks: {summary['nucleations']} nucleations, {summary['crack_growths']} "
                  f"growth steps, {summary.get('branchings', 0)} branchings, crack length "
                  f"{summary['crack_length']:.4g} m; limits hit: "
                  + (", ".join(f"{k} {v}" for k, v in sorted(limits.items())) or "none"))
        print(f"outputs in {out}/")
    return 0


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, line: str | None = None) -> str:
    """Warnings as one line ``rockfrac: warning: ...`` (no file and line of the code)."""
    return f"rockfrac: warning: {message}\n"


def _say(msg: str) -> None:
    """Print an error once per run: on rank 0 only under mpiexec (every rank fails alike)."""
    import os

    if os.environ.get("PMI_RANK", os.environ.get("OMPI_COMM_WORLD_RANK", "0")) == "0":
        print(msg, file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
