"""Write cases/data/testtopo_dem.asc: a small synthetic barred beach with a rip channel.

The grid is 43.25 m cross-shore (x, east) by 13.4 m alongshore (y, north), as GPUSPH's TestTopo,
at 0.25 m spacing (a GRASS ASCII DEM, north row first): a flat offshore bed at z = 0 up to
x = 10 m, then a 1:20 beach (the still water of testtopo.toml, z = 0.8, meets it at x = 26 m),
with a shore-parallel bar (0.25 m high, crest at x = 20 m) cut by a rip channel 2.4 m wide in
the middle of the beach. Run: python cases/make_testtopo_dem.py [OUT]
"""

import sys
from pathlib import Path

import numpy as np

LENGTH, WIDTH, SPACING = 43.25, 13.4, 0.25


def elevation(x, y):
    beach = np.clip((x - 10.0) / 20.0, 0.0, None)
    bar = 0.25 * np.exp(-(((x - 20.0) / 1.5) ** 2))
    rip = 1.0 - np.exp(-(((y - 0.5 * WIDTH) / 1.2) ** 2))
    return beach + bar * rip


def write(path):
    cols = int(round(LENGTH / SPACING)) + 1
    rows = int(round(WIDTH / SPACING)) + 1
    x = np.linspace(0.0, LENGTH, cols)
    y = np.linspace(0.0, WIDTH, rows)
    X, Y = np.meshgrid(x, y)                     # rows along y
    Z = elevation(X, Y)[::-1]                    # north (largest y) first
    lines = [f"north: {WIDTH:g}", f"south: 0", f"east: {LENGTH:g}", f"west: 0",
             f"rows: {rows}", f"cols: {cols}"]
    lines += [" ".join(f"{v:.3f}" for v in row) for row in Z]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent / "data" / "testtopo_dem.asc"
    print(write(out))
