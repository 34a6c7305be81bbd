"""`Physics`: the frozen record of model choices a scene needs (the key of the kernel cache).

Only choices live here (kernel, viscosity, diffusion, boundary model, Shepard, dim, precision,
the EOS exponent that decides how the power is computed, density re-initialisation, XSPH, shifting,
periodic axes); numbers that change from case to case (h, c0, rho0, alpha, nu, ...) travel in a
small parameter array, so that one compiled kernel serves every case with the same choices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


# sph.cell_size -> the cells the neighbour loop searches on either side of a particle's cell
CELL_REACH = {"2h": 1, "h": 2}


@dataclass(frozen=True)
class Physics:
    dim: int = 2
    precision: str = "double"
    kernel: str = "wendland_c2"
    viscosity: str = "artificial"      # artificial | laminar | sps | none
    diffusion: str = "none"            # none | molteni | ferrari | fourtakas | antuono
    shepard: bool = False
    boundary: str = "dynamic"          # dynamic | mdbc | lennard_jones | monaghan_kajtar
    gamma: float = 7.0
    wall_slip: str = "no_slip"         # no_slip | free_slip: viscous coupling with wall particles
    mdbc_continuity: str = "impermeable"  # mdbc no-slip: the wall velocity the continuity equation sees
    density_reinit: str = "none"       # none | shepard | mls (a pass every N steps)
    xsph: bool = False                 # XSPH velocity correction of the positions
    shifting: bool = False             # particle shifting after every step (a pass of its own)
    periodic_x: bool = False
    periodic_y: bool = False
    planes: int = 0                    # analytic planes ([[geometry]] fill = "analytic"): a loop of this length
    wall_mirror: bool = True           # repulsive walls and planes fill the fluid's kernel (gsph.physics.boundaries)
    cell_reach: int = 1                # cells searched on either side: 1 (cells of 2h) or 2 (cells of h)

    @property
    def float_type(self):
        """The float type of the arithmetic and of every particle array but the positions."""
        return np.float64 if self.precision == "double" else np.float32

    @property
    def pos_type(self):
        """The float type of the positions (posm: x, y, z, mass): float64 in mixed precision."""
        return np.float32 if self.precision == "single" else np.float64

    @property
    def laminar(self) -> bool:
        return self.viscosity in ("laminar", "sps")

    @property
    def repulsive_walls(self) -> bool:
        return self.boundary in ("lennard_jones", "monaghan_kajtar")

    def describe(self) -> str:
        periodic = "".join(a for a, on in (("x", self.periodic_x), ("y", self.periodic_y)) if on)
        return (f"{self.dim}D {self.precision}, kernel {self.kernel}, viscosity {self.viscosity}, "
                f"diffusion {self.diffusion}, shepard {'on' if self.shepard else 'off'}, "
                f"boundary {self.boundary} ({self.wall_slip.replace('_', '-')}"
                + ("; continuity with the no-slip mirror" if self.mdbc_continuity == "no_slip" else "") + "), "
                + ("wall mirror on, " if self.wall_mirror and self.repulsive_walls else "")
                + f"Tait gamma {self.gamma:g}, "
                f"density re-init {self.density_reinit}, xsph {'on' if self.xsph else 'off'}, "
                + ("particle shifting, " if self.shifting else "") +
                f"periodic {periodic or 'none'}"
                + (f", analytic planes {self.planes}{' (mirror)' if self.wall_mirror else ''}" if self.planes else "")
                + (", cells of h (5^dim searched)" if self.cell_reach == 2 else ""))

    @classmethod
    def from_case(cls, case) -> "Physics":
        p = case.physics
        periodic = set(case.domain.periodic)
        return cls(dim=case.domain.dim, precision=p.precision, kernel=case.sph.kernel,
                   viscosity=p.viscosity, diffusion=p.diffusion, shepard=p.shepard,
                   boundary=p.boundary, gamma=float(p.gamma), wall_slip=p.wall_slip,
                   # one compiled variant where the choice does not apply
                   mdbc_continuity=(p.mdbc_continuity if p.boundary == "mdbc" and p.wall_slip == "no_slip"
                                    else "impermeable"),
                   density_reinit=p.density_reinit, xsph=p.xsph > 0, shifting=p.shifting > 0,
                   periodic_x="x" in periodic, periodic_y="y" in periodic,
                   planes=sum(g.fill == "analytic" for g in case.geometry), wall_mirror=p.wall_mirror,
                   cell_reach=CELL_REACH[case.sph.cell_size])
