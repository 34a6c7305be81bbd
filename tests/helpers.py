"""Small case builders shared by the tests."""

import os
import subprocess
import sys
from pathlib import Path

from gsph.case import case_from_dict

ROOT = Path(__file__).resolve().parents[1]

# The head of a cache-key probe script (tests/test_cpu_cache.py, tests/test_cuda_cache.py): the
# simulator off, a small 2D case with precision sys.argv[1] and density diffusion sys.argv[2].
KEY_PROBE_CASE = """
import os, sys
os.environ.pop("NUMBA_ENABLE_CUDASIM", None)
from gsph.case import case_from_dict
from gsph.physics.record import Physics
case = case_from_dict({"schema_version": 1, "case": {"name": "k"}, "domain": {"dim": 2},
    "tank": {"lo": [0, 0], "hi": [0.4, 0.3]}, "fluid": [{"lo": [0, 0], "hi": [0.1, 0.1]}],
    "sph": {"dp": 0.02}, "time": {"t_end": 0.1},
    "physics": {"precision": sys.argv[1], "diffusion": sys.argv[2]}})
"""


def pythonpath(*first) -> str:
    """PYTHONPATH for a subprocess: the given directories (default the repository), then this
    process's own (where the dependencies may be installed, as on the device machines)."""
    inherited = os.environ.get("PYTHONPATH", "")
    return os.pathsep.join([str(p) for p in (first or (ROOT,))] + ([inherited] if inherited else []))


def probe_key(script, precision, diffusion, path="/usr/bin:/bin"):
    """The last line a probe script prints, run in a fresh process with a random string hash
    seed (keys must not depend on it) and nothing of this process's environment but PATH and
    the module search path."""
    env = {"PYTHONHASHSEED": "random", "PATH": path, "PYTHONPATH": pythonpath()}
    out = subprocess.run([sys.executable, "-c", script, precision, diffusion], cwd=ROOT, capture_output=True,
                         text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.strip().splitlines()[-1]


def tank_case(dim=2, dp=0.02, width=0.4, depth=0.3, height=None, t_end=0.05, precision="double",
              fluid_hi=None, **sections):
    """A box tank with fluid `depth` deep (or up to fluid_hi), walls of boundary particles."""
    height = height if height is not None else depth * 1.5
    lo = [0.0] * dim
    hi = [width] * (dim - 1) + [height]
    fhi = fluid_hi if fluid_hi is not None else [width] * (dim - 1) + [depth]
    data = {
        "schema_version": 1,
        "case": {"name": "test"},
        "domain": {"dim": dim},
        "tank": {"lo": lo, "hi": hi},
        "fluid": [{"lo": lo, "hi": fhi}],
        "sph": {"dp": dp},
        "time": {"t_end": t_end},
        "physics": {"precision": precision},
    }
    for key, value in sections.items():
        data.setdefault(key, {}).update(value)
    return case_from_dict(data)
