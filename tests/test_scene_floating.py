"""Floating rigid bodies: mass properties, the rigid-body integrator, fluid forces on both
backends, a box floating in still water."""

import math
import os

import numpy as np
import pytest

from gsph import backend as backends
from gsph.case import case_from_dict
from gsph.scene import geometry as G
from gsph.scene.floating import RigidBody, mass_properties, quat_matrix, wall_normals
from gsph.simulation import Simulation


def _fl(**kw):
    from gsph.case import Floating

    return Floating.model_validate(kw)


def test_mass_properties_of_shapes():
    M, com, I = mass_properties(G.Box(3, [0.2, 0.1, 0.3], [1.0, 2.0, 3.0], G.rotation_matrix(3, 90.0, [0, 0, 1])), 0.01, 3, _fl(density=500.0))
    assert abs(M - 500 * 0.006) < 1e-12
    assert np.allclose(com, [1, 2, 3], atol=1e-9)
    # rotated 90 deg about z: the x and y extents swap
    a, b, c = 0.1, 0.2, 0.3
    want = M / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    assert np.allclose(np.diag(I), want, rtol=0.02) and np.allclose(I - np.diag(np.diag(I)), 0, atol=1e-12 * M)
    M, com, I = mass_properties(G.Sphere(3, 0.05, [0.0, 0.0, 0.0]), 0.005, 3, _fl(density=600.0))
    assert abs(M - 600 * 4 / 3 * math.pi * 0.05 ** 3) < 1e-12
    assert np.allclose(np.diag(I), 0.4 * M * 0.05 ** 2, rtol=0.03)
    M, com, I = mass_properties(G.Cone(3, 0.08, 0.0, 0.2, [0.0, 0.0, 0.0]), 0.004, 3, _fl(mass=2.0))
    assert abs(com[2] - 0.05) < 0.002          # a sharp cone's centroid: a quarter of its height
    M, com, I = mass_properties(G.Box(2, [0.2, 0.1], [0.4, 0.3]), 0.005, 2, _fl(density=500.0))
    assert abs(M - 10.0) < 1e-12 and abs(I[2, 2] / (M * (0.04 + 0.01) / 12) - 1) < 0.02


def test_wall_normals_of_a_body():
    """mDBC's geometry of a body's particles: the outward normal of the nearest face and the
    depth below it, turned with the shape."""
    dp = 0.01
    for deg in (0.0, 30.0):
        box = G.Box(2, [0.2, 0.1], [0.4, 0.3], G.rotation_matrix(2, deg))
        pts = box.fill_solid(dp, 3)
        g = wall_normals(box, pts)
        R = box.R
        local = box.to_local(pts)
        bottom = local[:, 1] < -0.05 + dp
        inner = np.abs(local[:, 0]) < 0.1 - 3 * dp
        assert np.allclose(g[bottom & inner, :2], R @ [0.0, -1.0]) and np.allclose(g[bottom & inner, 3], 0.5 * dp)
        assert np.allclose(g[:, 2], 0.0) and np.allclose(np.linalg.norm(g[:, :2], axis=1), 1.0)
        assert g[:, 3].max() == pytest.approx(2.5 * dp)
    s = G.Sphere(3, 0.05, [0.0, 0.0, 0.0])
    pts = s.fill_solid(dp, 2)
    g = wall_normals(s, pts)
    r = np.linalg.norm(pts, axis=1)
    assert np.allclose(g[:, :3], pts / r[:, None]) and np.allclose(g[:, 3], 0.05 - r)


class _Body:
    def __init__(self, dim, I, vel=None):
        self.mass = 2.0
        self.inertia = I
        self.com = np.array([0.1, 0.2, 0.0 if dim == 2 else 0.3])
        self.floating = _fl(mass=2.0, velocity=vel)


def test_rigid_body_integrator():
    # free fall: semi-implicit Euler, exact velocity, position to O(dt)
    rb = RigidBody(_Body(3, np.diag([1.0, 2.0, 3.0]), vel=[1.0, 0.0, 0.0]), 3, (0.0, 0.0, -9.81))
    dt, n = 1e-4, 2000
    for _ in range(n):
        rb.advance(dt, np.zeros(3), np.zeros(3))
    t = dt * n
    assert np.allclose(rb.V, [1.0, 0.0, -9.81 * t])
    assert np.allclose(rb.X, [0.1 + t, 0.2, 0.3 - 0.5 * 9.81 * t * t], atol=2 * 9.81 * t * dt)
    # a force through the centre of mass: no rotation
    assert np.allclose(rb.q, [1, 0, 0, 0])
    # torque-free spin about a principal axis: constant rate, unit quaternion, the right angle
    rb = RigidBody(_Body(3, np.diag([1.0, 2.0, 3.0])), 3, (0.0, 0.0, 0.0))
    rb.w = np.array([0.0, 0.0, 2.0])
    for _ in range(1000):
        rb.advance(1e-3, np.zeros(3), np.zeros(3))
    assert abs(np.linalg.norm(rb.q) - 1) < 1e-12
    assert np.allclose(rb.w, [0, 0, 2.0])
    assert np.allclose(quat_matrix(rb.q) @ [1, 0, 0], [math.cos(2.0), math.sin(2.0), 0], atol=2e-3)
    # a torque spins it up: I dw/dt = tau
    rb = RigidBody(_Body(2, np.diag([1.0, 1.0, 0.5])), 2, (0.0, -9.81))
    rb.advance(0.01, np.array([0.0, 2 * 9.81, 0.0]), np.array([0.0, 0.0, 1.0]))
    assert np.allclose(rb.V, 0.0) and abs(rb.w[2] - 0.02) < 1e-15
    assert abs(rb.euler_deg()[2] - math.degrees(0.01 * 0.02)) < 1e-9


def floating_box_case(dp, t_end, density=500.0, tilt=0.0, release_time=0.0, com_dx=0.0, boundary="dynamic"):
    """A 2D box B x H = 0.2 x 0.1 m of the given density in a tank of still water 0.3 m deep,
    placed at its draft (density / rho_w) H."""
    d, B, H = 0.3, 0.2, 0.1
    draft = density / 1000.0 * H
    fl = {"density": density, "release_time": release_time}
    if com_dx:
        fl["center_of_mass"] = [0.4 + com_dx, d - draft + 0.5 * H]
    return case_from_dict({
        "schema_version": 1, "case": {"name": "float2d"}, "domain": {"dim": 2},
        "tank": {"lo": [0.0, 0.0], "hi": [0.8, 0.6]}, "fluid": [{"lo": [0.0, 0.0], "hi": [0.8, d]}],
        "geometry": [{"name": "box", "shape": "box", "fill": "solid", "center": [0.4, d - draft + 0.5 * H],
                      "size": [B, H], "rotation": {"angle_deg": tilt}, "floating": fl}],
        "sph": {"dp": dp}, "time": {"t_end": t_end},
        "physics": {"precision": "double", "diffusion": "molteni", "alpha": 0.05, "boundary": boundary}})


def still_water_level(sim, dp, x_body=0.4, clear=0.2):
    """The free surface away from the body: the top fluid particle of each dp-wide column more
    than `clear` from the body's centre, plus dp/2, averaged over the columns."""
    h = sim.host_state()
    m = h.kind == 0
    x, y = h.posm[m, 0].astype(float), h.posm[m, 1].astype(float)
    col = np.floor(x / dp).astype(np.int64)
    far = np.abs(x - x_body) > clear
    tops = [y[far & (col == c)].max() for c in np.unique(col[far])]
    return float(np.mean(tops)) + 0.5 * dp


@pytest.mark.parametrize("boundary", ["dynamic", "mdbc"])
def test_fluid_force_on_a_body_same_on_both_backends(boundary):
    """Sum of the fluid's force and torque on a body: CPU njit and CUDA (simulator) agree
    (mDBC: the body's densities from its ghost nodes, its normals placed on the backend)."""
    case = floating_box_case(0.05, 0.01, boundary=boundary)
    sums = []
    for b in (backends.CPU(), backends.CUDA()):
        sim = Simulation(case, backend=b, write_output=False, log=lambda m: None)
        sim.sort()
        mot = sim.callbacks[0]
        mot.start(sim)
        wgeo = b.to_host(sim.ws.wgeo) if boundary == "mdbc" else None
        com = np.array([mot.rigid[0].X])
        sums.append(mot.forces.sums_per_body(sim, com)[0])
    if boundary == "mdbc":
        body = sim.scene.bodies[0]
        rows = wgeo[body.pid_start:body.pid_start + body.count]
        assert np.all(rows[:, 3] > 0) and np.allclose(np.linalg.norm(rows[:, :3], axis=1), 1.0)
    assert np.allclose(sums[0], sums[1], rtol=1e-9, atol=1e-9)
    # at rest at its draft the hydrostatic pressure carries it, and no torque
    W = 10.0 * 9.81
    assert abs(sums[0][1] / W - 1) < 0.5 and abs(sums[0][0]) < 0.1 * W and abs(sums[0][5]) < 0.05 * W * 0.1


def test_floating_box_draft_within_5_percent(single_thread):
    """Issue 5: a box of density 0.5 rho_w in still water (H = 8 dp) settles at half its height,
    draft within 5 % of the still-water level measured away from it, and its roll stays bounded.

    Held at its draft while the fluid settles (floating.release_time; the start-up pressure waves
    would kick it), the fluid carries rho g V_submerged (within 3 %); released, the box heaves
    (period ~0.7 s) about its draft. Its centre of mass lies 0.002 m (0.16 dp) off the centreline:
    a box with a metacentric height GM = B^2 / (12 T) - (H - T) / 2 = 0.042 m heels by about
    e / GM = 2.7 deg and no more."""
    dp, H, B, T = 0.0125, 0.1, 0.2, 0.05
    case = floating_box_case(dp, 1.0, release_time=0.25, com_dx=0.002)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    rb = sim.callbacks[0].rigid[0]
    rows, levels = [], []

    class Rec:
        def start(self, sim):
            pass

        def after_step(self, sim):
            rows.append((sim.t, rb.X[1], rb.force[1], rb.euler_deg()[2]))
            if len(rows) % 20 == 0:
                levels.append((sim.t, still_water_level(sim, dp)))

        def finish(self, sim):
            pass

    sim.callbacks.append(Rec())
    sim.run(progress=False)
    o, L = np.array(rows), np.array(levels)

    def window(a, b):
        return (o[:, 0] > a) & (o[:, 0] <= b), L[(L[:, 0] > a) & (L[:, 0] <= b), 1].mean()

    # held at its draft: the fluid's force is the weight of the water it displaces
    held, level = window(0.1, 0.25)
    assert np.all(o[held, 1] == rb.X0[1])
    assert abs(o[held, 2].mean() / (1000.0 * 9.81 * B * (level - (0.3 - T))) - 1) < 0.03
    # released: its mean draft over the last half second against the still-water level then
    free, level = window(0.5, 1.0)
    draft = level - (o[free, 1].mean() - 0.5 * H)
    assert abs(draft / T - 1) < 0.05, draft / T
    assert abs(level - 0.3) < 0.2 * dp            # the water stayed put (no leak, no collapse)
    roll = o[o[:, 0] > 0.25, 3]
    assert np.max(np.abs(roll)) < 6.0, np.max(np.abs(roll))
    GM = B * B / (12 * T) - (H - T) / 2
    heel = -roll[len(roll) // 2:].mean()            # the +x side goes down: clockwise
    assert abs(heel / math.degrees(0.002 / GM) - 1) < 0.2, heel
    # the particles follow the body
    h = sim.host_state()
    m = h.kind == 2
    assert np.allclose(h.posm[m, :2].mean(axis=0), rb.X[:2] - [0.002, 0.0], atol=0.5 * dp)


def _drop_case(dp, t_end, gap, stack=False):
    """A heavy 2D box (density 2000) released `gap` above the floor of a tank (with `stack`, a
    second one, density 1500, released `gap` above the first); the small pool at the far end
    reaches them after t = 0.3 s."""
    H = 0.04
    boxes = [{"name": "box", "shape": "box", "fill": "solid", "center": [0.45, 0.5 * H + gap],
              "size": [0.08, H], "floating": {"density": 2000.0}}]
    if stack:
        boxes.append({"name": "top", "shape": "box", "fill": "solid", "center": [0.45, 1.5 * H + 2 * gap],
                      "size": [0.06, H], "floating": {"density": 1500.0}})
    return case_from_dict({
        "schema_version": 1, "case": {"name": "drop2d"}, "domain": {"dim": 2},
        "tank": {"lo": [0.0, 0.0], "hi": [0.6, 0.3]}, "fluid": [{"lo": [0.0, 0.0], "hi": [0.05, 0.03]}],
        "geometry": boxes,
        "sph": {"dp": dp}, "time": {"t_end": t_end}, "physics": {"precision": "double"}})


def test_body_contact_force_same_on_both_backends():
    """A body touching the floor: the contact (and fluid) sums agree on the CPU and in the CUDA
    simulator, and the floor pushes the body up."""
    case = _drop_case(0.02, 0.01, -0.004)           # pressed 0.2 dp into the floor's range
    sums = []
    for b in (backends.CPU(), backends.CUDA()):
        sim = Simulation(case, backend=b, write_output=False, log=lambda m: None)
        sim.sort()
        mot = sim.callbacks[0]
        sums.append(mot.forces.sums_per_body(sim, np.array([mot.rigid[0].X]))[0])
    assert np.allclose(sums[0], sums[1], rtol=1e-9, atol=1e-9)
    assert sums[0][1] > 0 and abs(sums[0][0]) < 1e-6 * sums[0][1]


def test_heavy_body_rests_on_the_floor(single_thread):
    """Issue 5, body-wall and body-body contact: a body of density 2000 dropped 2 dp onto a dry
    floor comes to rest on it instead of falling through it (without contact the run stops when
    the body's particles leave the domain), and a second body dropped on it rests on it."""
    dp = 0.01
    case = _drop_case(dp, 0.25, 2 * dp, stack=True)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    low, top = sim.callbacks[0].rigid[0], sim.callbacks[0].rigid[1]
    sim.run(progress=False)
    # resting: the lower box's centre within 0.5 dp of H / 2 above the floor, the upper one H
    # above it (body-body contact), both at rest and not tilted
    assert abs(low.X[1] - 0.02) < 0.5 * dp, low.X
    assert abs(top.X[1] - low.X[1] - 0.04) < 0.5 * dp, (low.X, top.X)
    for rb in (low, top):
        assert np.linalg.norm(rb.V) < 0.02, rb.V
        assert abs(rb.euler_deg()[2]) < 1.0


SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long physics validation (set GSPH_TEST_SLOW=1)")


@SLOW
@pytest.mark.slow
def test_tilted_floating_box_draft_within_5_percent(single_thread):
    """The same box at H = 10 dp, tilted 2 deg: its particle layers cross the fluid lattice
    (the fluid fills up to its face, dp/2 off it on average). Draft within 5 % over 0.5-1.5 s;
    the roll stays within a few degrees (at this resolution the centre of buoyancy is resolved
    to ~0.1 dp, the shift a 2 deg heel gives it: the box need not right itself, docs/scenes.md)."""
    dp, H, T = 0.01, 0.1, 0.05
    case = floating_box_case(dp, 1.5, tilt=2.0, release_time=0.3)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    rb = sim.callbacks[0].rigid[0]
    rows, levels = [], []

    class Rec:
        def start(self, sim):
            pass

        def after_step(self, sim):
            rows.append((sim.t, rb.X[1], rb.euler_deg()[2]))
            if len(rows) % 20 == 0:
                levels.append((sim.t, still_water_level(sim, dp)))

        def finish(self, sim):
            pass

    sim.callbacks.append(Rec())
    sim.run(progress=False)
    o, L = np.array(rows), np.array(levels)
    free = o[:, 0] > 0.5
    level = L[L[:, 0] > 0.5, 1].mean()
    draft = level - (o[free, 1].mean() - 0.5 * H)
    assert abs(draft / T - 1) < 0.05, draft / T
    assert np.max(np.abs(2.0 + o[:, 2])) < 5.0, np.max(np.abs(2.0 + o[:, 2]))
