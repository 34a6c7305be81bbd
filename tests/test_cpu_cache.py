"""The CPU backend's closures get the same on-disk cache key in every process (numba's own key
pickles the dispatchers in a closure with a per-process uuid, so it never matched and every
process recompiled), and different physics get different keys."""

import hashlib
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import hashlib, os, sys
os.environ.pop("NUMBA_ENABLE_CUDASIM", None)
from gsph.backend import CPU
from gsph.case import case_from_dict
from gsph.cpu.cache import _value_key
from gsph.physics.record import Physics
case = case_from_dict({"schema_version": 1, "case": {"name": "k"}, "domain": {"dim": 2},
    "tank": {"lo": [0, 0], "hi": [0.4, 0.3]}, "fluid": [{"lo": [0, 0], "hi": [0.1, 0.1]}],
    "sph": {"dp": 0.02}, "time": {"t_end": 0.1},
    "physics": {"precision": sys.argv[1], "diffusion": sys.argv[2]}})
from gsph.cpu.cache import StableFunctionCache
from numba.core.dispatcher import Dispatcher
k = CPU().kernels(Physics.from_case(case))
compiled = [c.cell_contents for c in k.launch_forces.__closure__ if isinstance(c.cell_contents, Dispatcher)]
assert compiled and all(isinstance(d._cache, StableFunctionCache) for d in compiled)
print(hashlib.sha256(_value_key(k.launch_forces, frozenset())).hexdigest())
"""


def key(precision, diffusion):
    out = subprocess.run([sys.executable, "-c", PROBE, precision, diffusion], cwd=ROOT, capture_output=True,
                         text=True, timeout=300, env={"PYTHONHASHSEED": "random", "PATH": "/usr/bin:/bin",
                                                      "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.strip().splitlines()[-1]


def test_cache_key_is_the_same_in_every_process_and_follows_the_physics():
    a, b = key("single", "molteni"), key("single", "molteni")
    assert a == b
    assert key("double", "molteni") != a
    assert key("single", "fourtakas") != a
