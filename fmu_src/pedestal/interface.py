"""The pedestal FMU's interface (fmu_src/pedestal/pedestal.c index spaces): a
mass-spring-damper, force in, displacement and velocity out.  Same Variable/Interface types
as the rotor (rotorfe.interface), so one modelDescription writer and one C table serve both.
"""

from __future__ import annotations

from rotorfe.interface import Interface, Variable

MODEL_NAME = "Pedestal"
#: Units the pedestal adds to rotorfe.interface.UNIT_DEFINITIONS.
UNITS = {"kg": ({"kg": 1}, ()), "N/m": ({"kg": 1, "s": -2}, ()),
         "N.s/m": ({"kg": 1, "s": -1}, ())}


def pedestal_interface() -> Interface:
    """Variables in value-reference order: inputs, outputs, parameters."""
    rows = []
    for j, a in enumerate("xy"):
        rows.append(dict(name=f"force_{a}", type="Real", causality="input",
                         variability="continuous", kind="input", index=j, unit="N",
                         start=0.0, description=f"Force on the pedestal mass, {a} direction "
                         "(N): the bearing force of the rotor; linear within the step with a "
                         "derivative; without, the step is predicted with the secant of the "
                         "last two samples and re-done with the quadratic through the next "
                         "sample and the two before it"))
    for j, a in enumerate("xy"):
        rows.append(dict(name=f"{a}", type="Real", causality="output",
                         variability="continuous", kind="output", index=j, unit="m",
                         display_unit="um", description=f"Pedestal displacement, {a} (m)"))
    for j, a in enumerate("xy"):
        rows.append(dict(name=f"v{a}", type="Real", causality="output",
                         variability="continuous", kind="output", index=2 + j, unit="m/s",
                         description=f"Pedestal velocity, {a} (m/s)"))
    for j, (name, unit, start, lo, what) in enumerate((
            ("mass", "kg", 50.0, 1e-12, "Pedestal mass (kg)"),
            ("stiffness", "N/m", 1e7, 0.0, "Stiffness to ground, x and y (N/m)"),
            ("damping", "N.s/m", 0.0, 0.0, "Viscous damping to ground, x and y (N s/m)"))):
        rows.append(dict(name=name, type="Real", causality="parameter", variability="fixed",
                         kind="param", index=j, unit=unit, start=start, min=lo,
                         description=what))
    return Interface(model_name=MODEL_NAME, n_probes=0, n_bearings=0, n_unbalance=0,
                     n_nodes=0, probe_nodes=(),
                     variables=tuple(Variable(value_reference=vr, **r)
                                     for vr, r in enumerate(rows)))
