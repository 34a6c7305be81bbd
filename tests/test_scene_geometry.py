"""Geometry primitives: filled volumes against the exact ones, fluid minus solids, files, errors.

Pure geometry (no simulation): each fill at a fine dp holds count x dp^dim within 2% of the
exact volume (or area x layers x dp for surfaces)."""

import math

import numpy as np
import pytest

from gsph.case import CaseError, case_from_dict
from gsph.scene import build_scene
from gsph.scene import geometry as G
from gsph.scene.shapes import make_shape
from gsph.scene.stl import Mesh, box_triangles, icosphere, inside_parity, read_stl, winding_number, write_stl

R3 = G.rotation_matrix(3, 30.0, [1.0, 1.0, 0.0])
R2 = G.rotation_matrix(2, 25.0)

CLOSED = {
    "box3": (G.Box(3, [0.3, 0.2, 0.1], [0.5, 0.4, 0.3], R3), 0.006),
    "box2": (G.Box(2, [0.3, 0.2], [0.5, 0.4], R2), 0.004),
    "sphere3": (G.Sphere(3, 0.15, [0.1, 0.2, 0.3]), 0.006),
    "circle2": (G.Sphere(2, 0.15, [0.1, 0.2]), 0.004),
    "cylinder": (G.Cylinder(3, 0.1, 0.3, [0.0, 0.0, 0.1], R3), 0.006),
    "cone": (G.Cone(3, 0.12, 0.03, 0.25, None, R3), 0.005),
    "sharp_cone": (G.Cone(3, 0.12, 0.0, 0.25, None, R3), 0.005),
    "torus": (G.Torus(3, 0.15, 0.05, None, R3), 0.005),
}


@pytest.mark.parametrize("name", list(CLOSED))
def test_fluid_and_full_solid_fill_volumes(name):
    shape, dp = CLOSED[name]
    d = shape.dim
    v = shape.volume()
    fluid = shape.fill_fluid(dp, np.zeros(d))
    solid = shape.fill_solid(dp, None)
    assert abs(len(fluid) * dp ** d / v - 1) < 0.02, (len(fluid) * dp ** d, v)
    assert abs(len(solid) * dp ** d / v - 1) < 0.02, (len(solid) * dp ** d, v)
    # every particle is inside the shape
    assert np.all(shape.sdf(shape.to_local(fluid)) < 0)


def test_shell_and_walls_of_a_box():
    dp = 0.01
    box = G.Box(3, [0.3, 0.2, 0.1], [0.0, 0.0, 0.0], R3)
    shell = box.fill_solid(dp, 2)
    assert len(shell) == 30 * 20 * 10 - 26 * 16 * 6
    walls = box.fill_walls(dp, 2, open_top=True)
    assert len(walls) == 34 * 24 * 12 - 30 * 20 * 10
    # the shell of a sphere: 4/3 pi (r^3 - (r - t)^3)
    r, t = 0.15, 3 * 0.005
    sph = G.Sphere(3, r).fill_solid(0.005, 3)
    exact = 4.0 / 3.0 * math.pi * (r ** 3 - (r - t) ** 3)
    assert abs(len(sph) * 0.005 ** 3 / exact - 1) < 0.05


@pytest.mark.parametrize("shape,area", [
    (G.Rect(3, [0.4, 0.2], [0.1, 0.2, 0.3], R3), 0.08),
    (G.Rect(2, [0.4], [0.1, 0.2], R2), 0.4),
    (G.Disk(3, 0.15, [0.0, 0.0, 0.2], R3), math.pi * 0.15 ** 2),
])
def test_surface_layers(shape, area):
    dp, layers = 0.005, 3
    pts = shape.fill_solid(dp, layers)
    assert abs(len(pts) * dp ** shape.dim / (area * layers * dp) - 1) < 0.02
    h = shape.height(shape.to_local(pts))
    assert np.all((h < 0) & (h > -layers * dp))


def test_plane_clipped_to_a_box_and_fluid_behind_it_removed():
    dp = 0.01
    slope = 0.1
    # a plane well inside its clip box: three layers under the whole line
    mid = G.Plane(2, [0.0, 0.5], [-slope, 1.0], [0.0, 0.0], [2.0, 1.0])
    pts = mid.fill_solid(dp, 3)
    assert abs(len(pts) * dp * dp / (math.hypot(2.0, 0.2) * 3 * dp) - 1) < 0.02
    # a beach from the floor: the layers are clipped to the box
    plane = G.Plane(2, [0.5, 0.0], [-slope, 1.0], [0.0, 0.0], [2.0, 1.0])
    pts = plane.fill_solid(dp, 3)
    assert np.all((pts >= -1e-12).all(axis=1) & (pts <= [2.0 + 1e-12, 1.0 + 1e-12]).all(axis=1))
    fluid = G.lattice([0, 0], [2, 0.5], dp, np.zeros(2))
    ex = plane.excludes(fluid, "walls", dp, 3, 0.5 * dp)
    bed = np.maximum(0.0, (fluid[:, 0] - 0.5) * slope)
    assert not np.any(~ex & (fluid[:, 1] < bed))


def test_topography_dem_and_xyz(tmp_path):
    x = np.linspace(0.0, 2.0, 5)
    y = np.linspace(0.0, 1.0, 3)
    X, Y = np.meshgrid(x, y)
    Z = 0.1 * X + 0.05 * Y
    lines = ["north: 1.0", "south: 0.0", "east: 2.0", "west: 0.0", "rows: 3", "cols: 5"]
    lines += [" ".join(f"{v:g}" for v in row) for row in Z[::-1]]
    dem = tmp_path / "t.asc"
    dem.write_text("\n".join(lines) + "\n")
    xs, ys, z = G.read_dem(dem)
    hm = G.Heightmap(3, [xs, ys], z)
    q = np.array([[0.3, 0.7, 0.0], [1.9, 0.1, 0.0]])
    assert np.allclose(hm.elevation(q[:, :2]), 0.1 * q[:, 0] + 0.05 * q[:, 1])
    xyz = tmp_path / "t.xyz"
    np.savetxt(xyz, np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1))
    axes, z2 = G.read_xyz(xyz, 3)
    assert np.allclose(z2, z)
    dp, layers = 0.02, 3
    pts = hm.fill_solid(dp, layers)
    assert len(pts) == 100 * 50 * layers
    assert np.allclose(hm.height(pts[:, :]).reshape(-1, layers)[:, 0], -0.5 * dp)


def test_stl_ascii_binary_parity_winding(tmp_path):
    dp = 0.01
    tri = icosphere(0.15, 3)
    for binary in (True, False):
        path = tmp_path / f"s{binary}.stl"
        write_stl(path, tri, binary=binary)
        back = read_stl(path)
        assert back.shape == tri.shape and np.allclose(back, tri, atol=1e-6)
    mesh = Mesh(3, read_stl(tmp_path / "sTrue.stl"), [0.3, 0.2, 0.1], R3)
    n = len(mesh.fill_fluid(dp, np.zeros(3)))
    assert abs(n * dp ** 3 / mesh.volume() - 1) < 0.02
    # the two inside tests agree (small mesh for the O(points x triangles) winding number)
    small = icosphere(0.1, 1)
    pts = G.lattice([-0.12] * 3, [0.12] * 3, 0.012)
    assert np.array_equal(inside_parity(small, pts), winding_number(small, pts) > 0.5)
    # a box mesh: faces on lattice lines, diagonal edges on lattice columns
    cube = Mesh(3, box_triangles([0.3, 0.2, 0.1]))
    assert len(cube.fill_fluid(dp, np.zeros(3))) == 30 * 20 * 10
    assert len(cube.fill_solid(dp, 2)) == 30 * 20 * 10 - 26 * 16 * 6


def test_rotations():
    assert np.allclose(G.euler_matrix([0, 0, 90]) @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(G.euler_matrix([90, 0, 0]) @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(G.euler_matrix([20, 30, 40]), G.axis_angle_matrix([0, 0, 1], math.radians(40))
                       @ G.axis_angle_matrix([0, 1, 0], math.radians(30)) @ G.axis_angle_matrix([1, 0, 0], math.radians(20)))
    R = G.rotation_matrix(3, 45.0, [0, 0, 2.0])
    assert np.allclose(R @ [1, 0, 0], [math.sqrt(0.5), math.sqrt(0.5), 0])


def _case(geometry, dim=3, **extra):
    lo = [0.0] * dim
    hi = [1.0] * dim
    data = {"schema_version": 1, "case": {"name": "g"}, "domain": {"dim": dim},
            "tank": {"lo": lo, "hi": hi}, "fluid": [{"lo": lo, "hi": [1.0] * (dim - 1) + [0.6]}],
            "geometry": geometry, "sph": {"dp": 0.025}, "time": {"t_end": 0.1}}
    data.update(extra)
    return data


def test_fluid_minus_solids_in_a_scene(tmp_path):
    stl = tmp_path / "ball.stl"
    write_stl(stl, icosphere(0.1, 2))
    geo = [
        {"shape": "sphere", "fill": "solid", "center": [0.3, 0.3, 0.3], "radius": 0.12},
        {"shape": "cylinder", "fill": "solid", "center": [0.7, 0.7, 0.0], "radius": 0.1, "height": 0.8,
         "rotation": {"euler_deg": [10.0, 0.0, 0.0]}},
        {"shape": "torus", "fill": "solid", "center": [0.7, 0.3, 0.3], "radius": 0.15, "minor_radius": 0.05, "layers": "full"},
        {"shape": "stl", "fill": "solid", "file": str(stl), "center": [0.3, 0.75, 0.3]},
        {"shape": "cone", "fill": "solid", "center": [0.5, 0.5, 0.0], "radius": 0.1, "radius_top": 0.0, "height": 0.3},
        {"shape": "sphere", "fill": "fluid", "center": [0.5, 0.5, 0.8], "radius": 0.08},
    ]
    case = case_from_dict(_case(geo))
    scene = build_scene(case)
    pos = scene.state.posm[:, :3].astype(float)
    fluid = pos[scene.state.kind == 0]
    for g in case.geometry:
        if g.fill == "solid":
            shape = make_shape(g, case)
            assert not np.any(shape.inside(fluid)), g.shape
    # the floating drop of fluid is there (sphere of fluid above the box of fluid)
    drop = np.linalg.norm(fluid - [0.5, 0.5, 0.8], axis=1) < 0.08
    assert abs(drop.sum() * 0.025 ** 3 / (4 / 3 * math.pi * 0.08 ** 3) - 1) < 0.25
    # the whole scene: no two particles on top of each other
    from numpy.lib.stride_tricks import sliding_window_view  # noqa: F401  (numpy >= 1.20)
    key = np.round(pos / 1e-6).astype(np.int64)
    assert len(np.unique(key, axis=0)) == len(key)


def test_topography_case_removes_fluid_below_the_bed(root):
    from gsph.case import load_case

    case = load_case(root / "cases" / "testtopo.toml", ["sph.dp=0.4"])
    scene = build_scene(case)
    shape = make_shape(case.geometry[0], case)
    fluid = scene.state.posm[scene.state.kind == 0][:, :3].astype(float)
    assert len(fluid) > 0
    assert np.all(shape.height(fluid) > 0)


BAD = {
    "unknown shape": ({"shape": "pyramid", "fill": "solid", "center": [0.5] * 3}, ["geometry.0.shape", "'pyramid'", "torus"]),
    "negative radius": ({"shape": "sphere", "fill": "solid", "center": [0.5] * 3, "radius": -0.1}, ["geometry.0.radius", "-0.1"]),
    "missing radius": ({"shape": "sphere", "fill": "solid", "center": [0.5] * 3}, ["geometry.0", "'sphere' needs center+radius", "missing radius"]),
    "wrong size": ({"shape": "box", "fill": "solid", "center": [0.5] * 3, "size": [0.1, 0.2]}, ["geometry.0.size", "3 edge lengths"]),
    "zero edge": ({"shape": "box", "fill": "solid", "center": [0.5] * 3, "size": [0.1, 0.0, 0.2]}, ["geometry.0.size", "> 0"]),
    "param not for shape": ({"shape": "sphere", "fill": "solid", "center": [0.5] * 3, "radius": 0.1, "height": 0.2}, ["geometry.0.height", "does not apply", "'sphere'"]),
    "dem missing": ({"shape": "topography", "fill": "walls", "file": "nowhere/bed.asc"}, ["geometry.0.file", "'nowhere/bed.asc'", "not found"]),
    "surface as fluid": ({"shape": "rect", "fill": "fluid", "center": [0.5] * 3, "size": [0.1, 0.1]}, ["geometry.0.fill", "surface"]),
    "bad fill": ({"shape": "sphere", "fill": "water", "center": [0.5] * 3, "radius": 0.1}, ["geometry.0.fill", "'water'"]),
    "torus tube too fat": ({"shape": "torus", "fill": "solid", "center": [0.5] * 3, "radius": 0.1, "minor_radius": 0.2}, ["geometry.0.minor_radius"]),
    "bad motion": ({"shape": "box", "fill": "solid", "center": [0.5] * 3, "size": [0.1] * 3,
                    "motion": {"type": "piston_regular", "stroke": 0.1}}, ["geometry.0.motion.period", "required"]),
    "unknown motion": ({"shape": "box", "fill": "solid", "center": [0.5] * 3, "size": [0.1] * 3,
                        "motion": {"type": "wiggle"}}, ["geometry.0.motion.type", "'wiggle'"]),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_geometry_is_reported(name):
    geo, expected = BAD[name]
    with pytest.raises(CaseError) as err:
        case_from_dict(_case([geo]))
    text = str(err.value)
    for piece in expected:
        assert piece in text, text


def test_3d_only_shapes_in_2d():
    with pytest.raises(CaseError) as err:
        case_from_dict(_case([{"shape": "cylinder", "fill": "solid", "center": [0.5, 0.5], "radius": 0.1, "height": 0.2}], dim=2))
    assert "geometry.0.shape" in str(err.value) and "3D only" in str(err.value)
