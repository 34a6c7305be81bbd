"""Analytic solutions of the validation cases (shared by gsph.sweep.references and the tests).

    poiseuille, couette, film   start-up of plane channel flows (Morris, Fox & Zhu 1997)
    sloshing_mode               first sloshing mode of a rectangular tank (linear theory)
    biesel_height               wave height of a regular piston/flap wavemaker (Biesel 1951)
"""

from __future__ import annotations

import math

import numpy as np


def poiseuille(y, t, F, nu, L, terms=200):
    """Start-up of plane Poiseuille flow driven by a body force F between plates at 0 and L."""
    u = F / (2 * nu) * y * (L - y)
    for k in range(terms):
        m = 2 * k + 1
        u -= 4 * F * L**2 / (nu * math.pi**3 * m**3) * np.sin(math.pi * y * m / L) * math.exp(-(m * math.pi) ** 2 * nu * t / L**2)
    return u


def couette(y, t, U, nu, L, terms=200):
    """Start-up of plane Couette flow: the plate at L moves at U from t = 0."""
    u = U * y / L
    for n in range(1, terms + 1):
        u += 2 * U / (n * math.pi) * (-1) ** n * np.sin(n * math.pi * y / L) * math.exp(-nu * (n * math.pi) ** 2 * t / L**2)
    return u


def film(y, g_along, nu, H):
    """Steady laminar film of depth H down a slope: u = g sin(theta) / nu (H y - y^2 / 2)."""
    return g_along / nu * (H * y - y * y / 2)


def sloshing_period(length: float, depth: float, g: float = 9.81, mode: int = 1) -> float:
    """Period of sloshing mode n of a rectangular tank (a standing wave of wavelength 2 L / n):
    omega^2 = g k tanh(k h), k = n pi / L."""
    k = mode * math.pi / length
    return 2.0 * math.pi / math.sqrt(g * k * math.tanh(k * depth))


def biesel_height(stroke: float, period: float, depth: float, kind: str = "piston", g: float = 9.81) -> float:
    """Wave height H of a regular wavemaker of peak-to-peak stroke S (flap: S at the still-water
    surface) in water of `depth`: H = S * H/S(kh), the Biesel transfer function of gsph.scene.motion."""
    from ..scene.motion import biesel_flap, biesel_piston, wavenumber

    kh = wavenumber(2.0 * math.pi / period, depth, g) * depth
    ratio = biesel_piston(kh) if kind == "piston" else biesel_flap(kh)
    return stroke * ratio
