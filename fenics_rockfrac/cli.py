"""The ``rockfrac`` command line: run, scenes, show."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rockfrac", description="Dynamic fracture in rock (DG).")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene (built-in name or TOML file)")
    r.add_argument("scene")
    r.add_argument("--out", default=None, help="output folder (default: out/<scene name>)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set numerics.degree=3")
    r.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    sub.add_parser("scenes", help="list the built-in scenes")
    s = sub.add_parser("show", help="print a built-in scene as TOML")
    s.add_argument("scene")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    from fenics_rockfrac.material import MaterialError
    from fenics_rockfrac.scene import SceneError, builtin_names, builtin_text, load_scene

    try:
        if args.cmd == "scenes":
            import tomllib

            for name in builtin_names():
                desc = tomllib.loads(builtin_text(name)).get("scene", {}).get("description", "")
                print(f"{name:24s} {desc}")
            return 0
        if args.cmd == "show":
            print(builtin_text(args.scene), end="")
            return 0
        scene = load_scene(args.scene, args.set)
        from mpi4py import MPI

        import fenics_rockfrac  # noqa: F401  (MPI bootstrap before dolfinx)
        from fenics_rockfrac.run import run_scene

        comm = MPI.COMM_WORLD
        out = Path(args.out) if args.out else Path("out") / scene["scene"]["name"]
        summary = run_scene(scene, out, comm, progress=not args.no_progress)
        if comm.rank == 0:
            e = summary["energies"]
            msg = (f"{summary['scene']}: {summary['steps']} steps, {summary['cells']} cells, "
                   f"{summary['dofs']} dofs, {summary['wall_s']:.2f} s; energy "
                   f"{e['total']:.6g} (initial {e['initial']:.6g}, work {e['work']:.4g}, "
                   f"radiated {e['radiated']:.4g}, dissipated {e['dissipated']:.4g})")
            if "error_energy_rel" in summary:
                msg += f"; relative error {summary['error_energy_rel']:.3e}"
            print(msg)
            print(f"outputs in {out}/")
        return 0
    except (SceneError, MaterialError, ValueError) as e:
        print(f"rockfrac: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
