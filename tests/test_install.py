"""A non-editable install carries every part the package needs (forms/, meshes/, the built-in
scenes, the C kernel sources) and imports from outside the source tree."""

import subprocess
import sys
import zipfile

from conftest import ROOT


def test_wheel_holds_every_part_and_imports_outside_the_tree(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                        "-q", "-w", str(tmp_path), str(ROOT)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    wheel = next(tmp_path.glob("fenics_rockfrac-*.whl"))
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        z.extractall(site)
    for part in ("fenics_rockfrac/forms/spacetime.py", "fenics_rockfrac/forms/boundary.py",
                 "fenics_rockfrac/meshes/rectangle.py", "fenics_rockfrac/kernels/_bulk.c",
                 "fenics_rockfrac/scene/builtin/plane-wave.toml", "_fenics_rockfrac_mpi_first.py",
                 "fenics_rockfrac/py.typed"):
        assert part in names, part
    code = ("import fenics_rockfrac, fenics_rockfrac.forms.spacetime, fenics_rockfrac.meshes;"
            "from fenics_rockfrac.scene import builtin_names, load_scene;"
            f"assert fenics_rockfrac.__file__.startswith({str(site)!r}), fenics_rockfrac.__file__;"
            "print(len(builtin_names()), load_scene('plane-wave').name)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr
    assert run.stdout.split()[1] == "plane-wave" and int(run.stdout.split()[0]) >= 9
