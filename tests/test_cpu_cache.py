"""The CPU backend's closures get the same on-disk cache key in every process (numba's own key
pickles the dispatchers in a closure with a per-process uuid, so it never matched and every
process recompiled), and different physics get different keys."""

from helpers import KEY_PROBE_CASE, probe_key

PROBE = KEY_PROBE_CASE + """
import hashlib
from gsph.backend import CPU
from gsph.cpu.cache import StableFunctionCache, _value_key
from numba.core.dispatcher import Dispatcher
k = CPU().kernels(Physics.from_case(case))
compiled = [c.cell_contents for c in k.launch_forces.__closure__ if isinstance(c.cell_contents, Dispatcher)]
assert compiled and all(isinstance(d._cache, StableFunctionCache) for d in compiled)
print(hashlib.sha256(_value_key(k.launch_forces, frozenset())).hexdigest())
"""


def key(precision, diffusion):
    return probe_key(PROBE, precision, diffusion)


def test_cache_key_is_the_same_in_every_process_and_follows_the_physics():
    a, b = key("single", "molteni"), key("single", "molteni")
    assert a == b
    assert key("double", "molteni") != a
    assert key("single", "fourtakas") != a
