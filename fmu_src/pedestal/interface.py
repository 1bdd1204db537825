"""The pedestal FMU's interface (fmu_src/pedestal/pedestal.c index spaces): a
mass-spring-damper, force in, displacement and velocity out; for a bearing's force, the
journal's velocity in as well (the rate of the force between samples).  Same
Variable/Interface types as the rotor (rotorfe.interface), so one modelDescription writer
and one C table serve both.  The journal inputs and the bearing parameter come last, so the
earlier variables keep their value references.
"""

from __future__ import annotations

from rotorfe.interface import Interface, Variable

MODEL_NAME = "Pedestal"
#: Units the pedestal adds to rotorfe.interface.UNIT_DEFINITIONS.
UNITS = {"kg": ({"kg": 1}, ()), "N/m": ({"kg": 1, "s": -2}, ()),
         "N.s/m": ({"kg": 1, "s": -1}, ())}


def pedestal_interface() -> Interface:
    """Variables in value-reference order: force inputs, outputs, parameters, then the
    journal inputs and the bearing parameter."""
    rows = []
    for j, a in enumerate("xy"):
        rows.append(dict(name=f"force_{a}", type="Real", causality="input",
                         variability="continuous", kind="input", index=j, unit="N",
                         start=0.0, description=f"Force on the pedestal mass, {a} direction "
                         "(N): the bearing force of the rotor; linear within the step with a "
                         "derivative; without, the step is predicted (when "
                         "bearing_stiffness > 0 from the bearing's rate r = "
                         "bearing_stiffness (journal_v - v) and, for the second derivative, "
                         "the backward difference of r; else along the secant of the last "
                         "two samples) and re-done with the quadratic through the next "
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
    for j, a in enumerate("xy"):
        rows.append(dict(name=f"journal_v{a}", type="Real", causality="input",
                         variability="continuous", kind="input", index=2 + j, unit="m/s",
                         start=0.0, description=f"Velocity of the journal whose bearing "
                         f"force is force_{a} (m/s): the rotor's bearing<k>_v{a}; with "
                         "bearing_stiffness > 0 it sets the force's rate and second "
                         "derivative in the predicted step"))
    rows.append(dict(name="bearing_stiffness", type="Real", causality="parameter",
                     variability="fixed", kind="param", index=3, unit="N/m", start=0.0,
                     min=0.0, description="Stiffness of the bearing whose force is force_x/_y "
                     "(N/m, x and y; the rotor model's): the predicted step continues the "
                     "force from its rate r = bearing_stiffness (journal_v - v) and the "
                     "backward difference of r instead of the secant of the last two "
                     "samples; 0 (default): the secant"))
    return Interface(model_name=MODEL_NAME, n_probes=0, n_bearings=0, n_unbalance=0,
                     n_nodes=0, probe_nodes=(),
                     variables=tuple(Variable(value_reference=vr, **r)
                                     for vr, r in enumerate(rows)))
