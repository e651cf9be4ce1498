"""An effective stress installed by another package (entry point group
``fenics_rockfrac.effective_stress``) is named from TOML, in a run and in an ensemble, and the
project imports after dolfinx."""

import json
import os
import subprocess
import sys

from conftest import BIN, ROOT

PLUGIN = '''
def quadratic(s1, tau):
    """s_eff = sqrt(<s1>+^2 + tau^2): the l2 model with beta = 1, as a plug-in."""
    from fenics_rockfrac.ops import ops_for

    ops = ops_for(s1, tau)
    t = ops.max(s1, 0.0)
    return ops.sqrt(t * t + tau * tau)
'''
SCENE = '''
[scene]
name = "plugin-rect"
t_end = 2e-6
[geometry]
width = 0.08
height = 0.16
h = 0.02
[material]
E = 65e9
nu = 0.27
rho = 2600.0
[initial]
kind = "uniform"
sigma = [0.0, -2.5e6, 0.0]
[[boundary]]
side = "top"
kind = "pressure"
pressure = 2.5e6
[[boundary]]
side = "bottom"
kind = "pressure"
pressure = 2.5e6
[[interface]]
segment = [0.0, 0.08, 0.08, 0.08]
model = "quadratic"
k = 1.0
strength = 1e9
[nucleation]
enabled = true
every = 2
s0 = 1e5
s_min = 1e3
A0 = 1.0
zone = 0.02  # a few flaws: the test is about the plug-in, not the network
model = "quadratic"
k = 1.0
[numerics]
degree = 1
[output]
fields = false
png = false
'''


def _plugin(tmp_path):
    root = tmp_path / "site"
    (root / "rockfrac_plugin_demo-0.1.dist-info").mkdir(parents=True)
    (root / "rockfrac_plugin_demo.py").write_text(PLUGIN)
    info = root / "rockfrac_plugin_demo-0.1.dist-info"
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: rockfrac-plugin-demo\n"
                                   "Version: 0.1\n")
    (info / "entry_points.txt").write_text("[fenics_rockfrac.effective_stress]\n"
                                           "quadratic = rockfrac_plugin_demo:quadratic\n")
    env = dict(os.environ, PYTHONPATH=str(root), OMP_NUM_THREADS="1")
    return env


def test_entry_point_effective_stress_runs_from_toml_and_in_an_ensemble(tmp_path):
    env = _plugin(tmp_path)
    scene = tmp_path / "rect.toml"
    scene.write_text(SCENE)
    out = tmp_path / "run"
    r = subprocess.run([str(BIN / "rockfrac"), "run", str(scene), "--out", str(out),
                        "--no-progress"], capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["effective_stress"] == "quadratic" and s["nucleations"] > 0
    assert s["predicted_angle_deg"] is None  # no closed form for a user model
    # the same model under l2 with beta = 1 (k = 1): the same cracks
    same = tmp_path / "l2.toml"
    same.write_text(SCENE.replace('model = "quadratic"', 'model = "l2"'))
    r2 = subprocess.run([str(BIN / "rockfrac"), "run", str(same), "--out",
                         str(tmp_path / "l2"), "--no-progress"], capture_output=True,
                        text=True, env=env, cwd=ROOT)
    assert r2.returncode == 0, r2.stderr
    s2 = json.loads((tmp_path / "l2" / "summary.json").read_text())
    assert s2["nucleations"] == s["nucleations"]
    assert s2["crack_length"] == s["crack_length"]
    ens = subprocess.run([str(BIN / "rockfrac"), "ensemble", str(scene), "--seeds", "2",
                          "--out", str(tmp_path / "ens")], capture_output=True, text=True,
                         env=env, cwd=ROOT)
    assert ens.returncode == 0, ens.stderr
    table = json.loads((tmp_path / "ens" / "ensemble.json").read_text())
    assert table["values"][""]["runs"] == 2 and not table["failures"]
    # without the plug-in on the path the name is refused in one line, listing what exists
    bad = subprocess.run([str(BIN / "rockfrac"), "run", str(scene), "--out",
                          str(tmp_path / "bad")], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert "interface[0].model = 'quadratic': allowed one of 'l2', 'mc'" in bad.stderr


def test_dolfinx_imports_before_the_package():
    r = subprocess.run([sys.executable, "-c", "import dolfinx; import fenics_rockfrac; "
                        "print(dolfinx.__version__)"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("0.11")
