"""`Physics`: the frozen record of model choices a scene needs (the key of the kernel cache).

Only choices live here (kernel, viscosity, diffusion, boundary model, Shepard, dim, precision,
the EOS exponent that decides how the power is computed); numbers that change from case to case
(h, c0, rho0, alpha, ...) travel in a small parameter array, so that one compiled kernel serves
every case with the same choices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Physics:
    dim: int = 2
    precision: str = "double"
    kernel: str = "wendland_c2"
    viscosity: str = "artificial"
    diffusion: str = "none"
    shepard: bool = False
    boundary: str = "dynamic"
    gamma: float = 7.0

    @property
    def float_type(self):
        return np.float32 if self.precision == "single" else np.float64

    def describe(self) -> str:
        return (f"{self.dim}D {self.precision}, kernel {self.kernel}, viscosity {self.viscosity}, "
                f"diffusion {self.diffusion}, shepard {'on' if self.shepard else 'off'}, "
                f"boundary {self.boundary}, Tait gamma {self.gamma:g}")

    @classmethod
    def from_case(cls, case) -> "Physics":
        p = case.physics
        return cls(dim=case.domain.dim, precision=p.precision, kernel=case.sph.kernel,
                   viscosity=p.viscosity, diffusion=p.diffusion, shepard=p.shepard,
                   boundary=p.boundary, gamma=float(p.gamma))
