"""The scene's per-particle kernels (moving bodies, sponge layers, fluid force on bodies) compiled
to PTX in single precision hold no float64 arithmetic (subprocess: the test session runs the
CUDA simulator, which cannot emit PTX)."""

import json
import os
import subprocess
import sys

SCRIPT = r"""
import json
import numpy as np
from numba import cuda, types
from gsph.backend import per_particle_kernel
from gsph.cuda.ptx import _compile_only_device, count_f64
from gsph.physics.record import Physics
from gsph.scene.damping import make_damp
from gsph.scene.floating import make_body_force
from gsph.scene.motion import make_move_body

cc = (9, 0)
_compile_only_device(cc)
jit = lambda fn: cuda.jit(device=True, fastmath=True)(fn)
F = np.float32
f = types.float32
f2 = f[:, ::1]
u8, u32, i64 = types.uint8[::1], types.uint32[::1], types.int64[::1]
rows = {}
sigs = {
    "move_body": (make_move_body(F, jit), (f2, f2, u8, i64, f2, u32, f2, types.int64, types.int64)),
    "damp": (make_damp(F, jit), (f2, f2, u8, f2, types.uint32, f)),
    "body_force": (make_body_force(Physics(dim=3, precision="single"), jit), (f2, f2, u8, u32, u32, u32, f[::1], f[::1], f2)),
}
for name, (fn, args) in sigs.items():
    ptx, _ = cuda.compile_ptx(per_particle_kernel(fn), (types.uint32, types.Tuple(args)), cc=cc, fastmath=True)
    rows[name] = count_f64(ptx)
print(json.dumps(rows))
"""


def test_scene_kernels_ptx_single_precision():
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=600,
                          cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, n in rows.items():
        assert n == 0, (name, n)
