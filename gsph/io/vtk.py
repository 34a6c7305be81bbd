"""VTK output for ParaView: vtk/particles_NNNNNN.vtu (VTK XML UnstructuredGrid, one vertex cell
per particle, base64 binary arrays) and vtk/particles.pvd, the time index of the snapshots
(rewritten after each snapshot). Open particles.pvd in ParaView to get the time series."""

from __future__ import annotations

import base64
import os
import struct
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

VTK_VERTEX = 1
_TYPES = {np.dtype("float32"): "Float32", np.dtype("float64"): "Float64", np.dtype("int64"): "Int64",
          np.dtype("uint8"): "UInt8", np.dtype("int32"): "Int32"}


def _array_xml(name, data, ncomp=1):
    data = np.ascontiguousarray(data)
    raw = data.tobytes()
    blob = base64.b64encode(struct.pack("<Q", len(raw)) + raw).decode("ascii")
    return (f'<DataArray type="{_TYPES[data.dtype]}" Name={quoteattr(name)} NumberOfComponents="{ncomp}" '
            f'format="binary">{blob}</DataArray>')


def write_vtu(path, state, t: float, case) -> Path:
    """Particles of a host ParticleState (sorted by id) with velocity, rho, p, kind and id."""
    from ..physics.eos import tait_B

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    order = np.argsort(state.pid, kind="stable")
    posm = np.asarray(state.posm)[order]
    velr = np.asarray(state.velr)[order]
    n = len(order)
    d = case.domain.dim
    pts = np.zeros((n, 3), np.float32)
    vel = np.zeros((n, 3), np.float32)
    pts[:, :d] = posm[:, :d]
    vel[:, :d] = velr[:, :d]
    rho = velr[:, 3].astype(np.float64)
    rho0 = case.physics.rho0
    p = tait_B(rho0, case.c0, case.physics.gamma) * ((rho / rho0) ** case.physics.gamma - 1.0)
    parts = [
        '<?xml version="1.0"?>',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "<UnstructuredGrid>",
        f'<FieldData>{_array_xml("TimeValue", np.array([t], np.float64))}</FieldData>',
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">',
        "<PointData Scalars=\"rho\" Vectors=\"velocity\">",
        _array_xml("velocity", vel, 3),
        _array_xml("rho", rho.astype(np.float32)),
        _array_xml("p", p.astype(np.float32)),
        _array_xml("mass", posm[:, 3].astype(np.float32)),
        _array_xml("kind", np.asarray(state.kind)[order].astype(np.uint8)),
        _array_xml("id", np.asarray(state.pid)[order].astype(np.int64)),
        "</PointData>",
        f"<Points>{_array_xml('Points', pts, 3)}</Points>",
        "<Cells>",
        _array_xml("connectivity", np.arange(n, dtype=np.int64)),
        _array_xml("offsets", np.arange(1, n + 1, dtype=np.int64)),
        _array_xml("types", np.full(n, VTK_VERTEX, np.uint8)),
        "</Cells>",
        "</Piece>",
        "</UnstructuredGrid>",
        "</VTKFile>",
    ]
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text("\n".join(parts) + "\n")
    os.replace(tmp, path)
    return path


def write_pvd(path, entries) -> Path:
    """entries: [(t, relative file name)]."""
    path = Path(path)
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "<Collection>"]
    lines += [f'<DataSet timestep="{t!r}" group="" part="0" file={quoteattr(name)}/>' for t, name in entries]
    lines += ["</Collection>", "</VTKFile>"]
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
    return path


def read_vtu_array(path, name) -> np.ndarray:
    """Decode one DataArray of a .vtu written by write_vtu (for tests and quick looks)."""
    import xml.etree.ElementTree as ET

    inv = {v: k for k, v in _TYPES.items()}
    for el in ET.parse(path).iter("DataArray"):
        if el.get("Name") == name:
            raw = base64.b64decode(el.text.strip())
            (nbytes,) = struct.unpack("<Q", raw[:8])
            a = np.frombuffer(raw[8:8 + nbytes], dtype=inv[el.get("type")])
            nc = int(el.get("NumberOfComponents", "1"))
            return a.reshape(-1, nc) if nc > 1 else a
    raise KeyError(name)


class VTKSnapshots:
    """Simulation callback: a .vtu at t = 0 and every output.vtk.dt, and the .pvd index."""

    name = "vtk"

    def __init__(self, case):
        from .series import Schedule

        self.schedule = Schedule(case.output.vtk.dt)
        self.entries = []

    def _write(self, sim):
        # under MPI host_state gathers the particles on rank 0 (every rank calls it; None elsewhere)
        state = sim.host_state()
        if sim.is_root and state is not None:
            name = f"particles_{len(self.entries):06d}.vtu"
            write_vtu(sim.out_dir / "vtk" / name, state, sim.t, sim.case)
            self.entries.append((sim.t, name))
            write_pvd(sim.out_dir / "vtk" / "particles.pvd", self.entries)
        self.schedule.advance(sim.t)

    def start(self, sim):
        self._write(sim)

    def restore(self, sim, state):
        self.entries = [(float(t), n) for t, n in state["entries"]]
        self.schedule.k = int(state["k"])
        if sim.is_root:
            write_pvd(sim.out_dir / "vtk" / "particles.pvd", self.entries)

    def state(self):
        return {"entries": self.entries, "k": self.schedule.k}

    def after_step(self, sim):
        if self.schedule.due(sim.t):
            self._write(sim)

    def finish(self, sim):
        pass
