"""Tiny CPU cases with every kind of output (for tests/test_output_*.py)."""

import copy

from gsph.case import case_from_dict


def output_case_dict(out_dir, dim=2, dp=0.02, width=0.4, depth=0.2, height=0.3, t_end=0.02,
                     precision="double", every_output=True, **sections):
    lo = [0.0] * dim
    hi = [width] * (dim - 1) + [height]
    fhi = [width] * (dim - 1) + [depth]
    data = {
        "schema_version": 1,
        "case": {"name": "outtest", "title": "output test tank"},
        "domain": {"dim": dim},
        "tank": {"lo": lo, "hi": hi},
        "fluid": [{"lo": lo, "hi": fhi}],
        "sph": {"dp": dp},
        "time": {"t_end": t_end},
        "physics": {"precision": precision, "diffusion": "molteni"},
        "output": {"dir": str(out_dir), "progress_interval": 0.0, "flush_interval": 0.0,
                   "particles": {"dt": 0.0}, "gauges": {"dt": 0.002}, "probes": {"dt": 0.002}},
        "checkpoint": {"at_end": True},
    }
    yh = {} if dim == 2 else {"y": width / 2}
    if every_output:
        data["gauges"] = [{"name": "WG01", "x": 0.1, **yh}, {"name": "WG02", "x": 0.3, **yh}]
        probe_z = {"y": 0.1} if dim == 2 else {"y": width / 2, "z": 0.1}
        data["probes"] = [{"name": "P01", "x": 0.2, **probe_z},
                          {"name": "P_air", "x": 0.2, **({"y": 0.28} if dim == 2 else {"y": width / 2, "z": 0.28}),
                           "quantities": ["p", "u"]}]
        data["runup_gauges"] = [{"name": "R01", "x0": 0.05, "x1": 0.35, **yh}]
        data["overtopping_sections"] = [{"name": "S01", "x": 0.2, "z_min": 0.05, **yh}]
        data["output"]["transect"] = {"x": [0.05, 0.35, 0.05], **yh}
        grid = {"x": [0.0, width, 0.05], "y": [0.0, height, 0.05]} if dim == 2 else \
            {"x": [0.0, width, 0.1], "y": [0.0, width, 0.1], "z": [0.0, height, 0.1]}
        data["output"]["fields"] = {"dt": 0.01, **grid}
        data["output"]["mean"] = {"spin_up": 0.0}
        data["output"]["vtk"] = {"dt": 0.01}
        data["output"]["energy"] = {"dt": 0.002}
    for key, value in sections.items():
        if isinstance(value, dict):
            data.setdefault(key, {}).update(value)
        else:
            data[key] = value
    return data


def output_case(out_dir, **kw):
    return case_from_dict(copy.deepcopy(output_case_dict(out_dir, **kw)))
