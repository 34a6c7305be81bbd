"""Small case builders shared by the tests."""

from gsph.case import case_from_dict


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
