"""The output callbacks a case asks for, in the order they run after each step."""

from __future__ import annotations


def output_callbacks(case) -> list:
    from .fields import Fields, WaveMeans
    from .series import series_callbacks
    from .vtk import VTKSnapshots

    out = series_callbacks(case)
    if case.output.forces.bodies:
        from .forces import BodyForces

        out.append(BodyForces(case))
    if case.output.energy.dt > 0:
        from .energy import EnergyBudget

        out.append(EnergyBudget(case))
    if case.output.fields.dt > 0:
        out.append(Fields(case))
    if case.output.mean.spin_up is not None:
        out.append(WaveMeans(case))
    if case.output.vtk.dt > 0:
        out.append(VTKSnapshots(case))
    return out


def needs_cells(callbacks) -> bool:
    """Whether a callback samples the particles through the cell lists at the start."""
    from .fields import Fields, WaveMeans
    from .series import SeriesCallback

    return any(isinstance(cb, (SeriesCallback, Fields, WaveMeans)) for cb in callbacks)
