"""Single-precision hot kernels compiled to PTX (no GPU needed) hold no float64 arithmetic and
no signed-index wraparound (`selp.b64`): the force kernel of each model choice, the mDBC wall
pass, the MLS density pass, the particle shifting's pass and Antuono's density-gradient pass. Compiled in a subprocess: the test session itself runs
numba's CUDA simulator, which cannot emit PTX."""

import json
import os
import subprocess
import sys

SCRIPT = r"""
import json
from gsph.physics.record import Physics
from gsph.cuda.ptx import force_kernel_ptx, model_pass_ptx, count_f64, count_wraparound, registers
rows = []
for p in (Physics(dim=3, precision="single", diffusion="molteni"),
          Physics(dim=2, precision="single", shepard=True, kernel="cubic_spline"),
          Physics(dim=3, precision="single", viscosity="none"),
          # the model menu: every new choice at least once
          Physics(dim=3, precision="single", kernel="quadratic", viscosity="laminar", diffusion="ferrari",
                  periodic_x=True, periodic_y=True),
          Physics(dim=2, precision="single", kernel="gaussian", viscosity="sps", diffusion="fourtakas",
                  xsph=True, density_reinit="shepard", periodic_x=True),
          Physics(dim=3, precision="single", boundary="lennard_jones", viscosity="laminar", wall_slip="no_slip"),
          Physics(dim=3, precision="single", boundary="monaghan_kajtar", wall_slip="free_slip", diffusion="molteni"),
          Physics(dim=3, precision="single", viscosity="sps", wall_slip="free_slip"),
          Physics(dim=2, precision="single", diffusion="antuono", xsph=True),
          # cells of h (5^3 searched), also across periodic faces (the wrapped ranges of two cells)
          Physics(dim=3, precision="single", diffusion="molteni", cell_reach=2),
          Physics(dim=2, precision="single", periodic_x=True, periodic_y=True, cell_reach=2)):
    ptx = force_kernel_ptx(p)
    rows.append(dict(physics=p.describe(), f64=count_f64(ptx), selp=count_wraparound(ptx), registers=registers(ptx)))
from gsph.cuda.ptx import verlet_kernel_ptx
ptx = verlet_kernel_ptx()
rows.append(dict(physics="verlet update kernel", f64=count_f64(ptx), selp=count_wraparound(ptx), registers=registers(ptx)))
# mDBC (force kernel and wall pass) and the MLS re-initialisation pass, 2D and 3D
for name, p in (("forces", Physics(dim=3, precision="single", boundary="mdbc")),
                ("mdbc", Physics(dim=3, precision="single", boundary="mdbc")),
                ("forces", Physics(dim=3, precision="single", planes=2)),
                ("mdbc", Physics(dim=2, precision="single", boundary="mdbc", wall_slip="free_slip", periodic_x=True)),
                ("mls", Physics(dim=3, precision="single", density_reinit="mls")),
                ("mls", Physics(dim=2, precision="single", density_reinit="mls", kernel="cubic_spline")),
                ("shift", Physics(dim=3, precision="single", shifting=True, viscosity="sps", xsph=True)),
                ("shift", Physics(dim=2, precision="single", shifting=True, periodic_x=True)),
                ("density_gradient", Physics(dim=3, precision="single", diffusion="antuono", viscosity="sps")),
                ("density_gradient", Physics(dim=2, precision="single", diffusion="antuono", periodic_x=True))):
    ptx = force_kernel_ptx(p) if name == "forces" else model_pass_ptx(name, p)
    rows.append(dict(physics=f"{name} pass: " + p.describe(), f64=count_f64(ptx), selp=count_wraparound(ptx),
                     registers=registers(ptx)))
print(json.dumps(rows))
"""

# Allowed float64 / wraparound instructions, each with its reason: none so far.
ALLOWED_F64 = 0
ALLOWED_WRAPAROUND = 0


def test_force_kernel_ptx_is_single_precision_and_unsigned():
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    for r in rows:
        print(f"force kernel PTX: {r['physics']}: {r['registers']} registers, {r['f64']} f64, {r['selp']} selp.b64")
        assert r["f64"] <= ALLOWED_F64, r
        assert r["selp"] <= ALLOWED_WRAPAROUND, r
