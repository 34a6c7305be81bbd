"""Compiled per scene: each model choice is a compile-time constant, so a simpler scene's force
kernel is a different and smaller program (PTX compiled without a GPU, in a subprocess as in
test_ptx.py); the aux passes exist only where their model is on; the run log names the choices."""

import json
import os
import subprocess
import sys

from gsph.backend import CPU
from gsph.physics.record import Physics
from gsph.simulation import Simulation

from helpers import tank_case

SCRIPT = r"""
import json
from gsph.physics.record import Physics
from gsph.cuda.ptx import force_kernel_ptx, count_f64, registers
simple = Physics(dim=3, precision="single", viscosity="none")
plain = Physics(dim=3, precision="single")
full = Physics(dim=3, precision="single", viscosity="sps", diffusion="fourtakas", shepard=True, xsph=True,
               periodic_x=True, periodic_y=True)
rows = {}
for name, p in (("simple", simple), ("plain", plain), ("full", full)):
    ptx = force_kernel_ptx(p)
    body = [l for l in ptx.splitlines() if l.strip() and not l.strip().startswith(("//", "."))]
    rows[name] = dict(lines=len(body), registers=registers(ptx), sqrt=ptx.count("sqrt."), f64=count_f64(ptx),
                      text=ptx)
print(json.dumps({k: {kk: vv for kk, vv in v.items() if kk != "text"} | {"hash": hash(v["text"])} for k, v in rows.items()}))
"""


def test_simpler_scene_compiles_to_a_smaller_kernel():
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    for k, r in rows.items():
        print(f"force kernel PTX, {k}: {r['lines']} instructions, {r['registers']} registers")
    simple, plain, full = rows["simple"], rows["plain"], rows["full"]
    assert simple["hash"] != plain["hash"] != full["hash"]
    # registers measure the kernel (PTX line counts move with loop unrolling: the simplest
    # scene's loop unrolls further)
    assert simple["lines"] < full["lines"]
    if simple["registers"] is not None:
        assert simple["registers"] <= plain["registers"] < full["registers"]
    assert all(r["f64"] == 0 for r in rows.values())


def test_model_passes_compiled_only_when_chosen():
    base = tank_case(dim=2, dp=0.04, width=0.2, depth=0.1, height=0.2, t_end=0.01)
    sim = Simulation(base, backend=CPU(), write_output=False, log=lambda m: None)
    assert sim.kernels.models.compiled == []
    assert sim.ws.aux.shape == (1, 1)        # a dummy: nothing reads it
    full = tank_case(dim=2, dp=0.04, width=0.2, depth=0.1, height=0.2, t_end=0.01,
                     physics={"precision": "double", "viscosity": "sps", "xsph": 0.5, "density_reinit": "shepard"})
    sim = Simulation(full, backend=CPU(), write_output=False, log=lambda m: None)
    assert set(sim.kernels.models.compiled) == {"sps_strain", "xsph_shift", "shepard_density", "set_density"}
    assert sim.ws.aux.shape == (sim.ws.n, 9)


def test_run_log_lists_the_choices():
    case = tank_case(dim=2, dp=0.04, width=0.2, depth=0.1, height=0.2, t_end=0.002,
                     physics={"precision": "double", "viscosity": "laminar", "diffusion": "ferrari",
                              "boundary": "lennard_jones", "wall_slip": "free_slip", "xsph": 0.5},
                     sph={"kernel": "gaussian"})
    lines = []
    Simulation(case, backend=CPU(), write_output=False, log=lines.append).run(progress=False)
    text = "\n".join(lines)
    for piece in ("kernel gaussian", "viscosity laminar", "diffusion ferrari", "boundary lennard_jones (free-slip)",
                  "xsph on", "periodic none", "density re-init none"):
        assert piece in text, text
    assert Physics.from_case(case).describe() in text
