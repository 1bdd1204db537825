"""The system-level example: the native rotor FMU on one pedestal FMU per bearing, coupled
force-out / displacement-in in libcosim (libcosimpy) through an OspSystemStructure.xml.

    rotor.bearing<k>_force_x/_y  ->  pedestal<k>.force_x/_y
    rotor.bearing<k>_vx/_vy      ->  pedestal<k>.journal_vx/_vy
    pedestal<k>.x/y/vx/vy        ->  rotor.bearing<k>_base_x/_y/_vx/_vy

with each pedestal's bearing_stiffness the rotor's bearing stiffness (:func:`bearing_stiffness`),
so that the pedestal's predicted step continues the force from the bearing's rate.

:func:`system_structure` writes the configuration, :func:`run_coupled` runs it with
libcosim's fixed-step master and returns the observed channels after every step.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

import numpy as np

OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
COUPLING = (("bearing{k}_force_x", "force_x", "rotor"), ("bearing{k}_force_y", "force_y", "rotor"),
            ("x", "bearing{k}_base_x", "pedestal"), ("y", "bearing{k}_base_y", "pedestal"),
            ("vx", "bearing{k}_base_vx", "pedestal"), ("vy", "bearing{k}_base_vy", "pedestal"),
            ("bearing{k}_vx", "journal_vx", "rotor"), ("bearing{k}_vy", "journal_vy", "rotor"))


def bearing_stiffness(rotor) -> list[float]:
    """The stiffness (N/m) of each bearing of a :class:`rotorfe.Rotor`, for the pedestals'
    bearing_stiffness; ValueError naming the bearing unless it is constant, the same in x
    and y and without cross terms (what the pedestal's scalar parameter represents)."""
    out = []
    for b in rotor.bearings:
        k = np.asarray(b.stiffness, float)
        if b.speed_dependent or k[0, 1] != 0.0 or k[1, 0] != 0.0 or k[0, 0] != k[1, 1]:
            raise ValueError(f"bearing {b.name!r} (node {b.node}): stiffness {k.tolist()} N/m: "
                             "expected a constant kxx = kyy without cross terms for the "
                             "pedestal's bearing_stiffness")
        out.append(float(k[0, 0]))
    return out


def _initial_values(parent, values: dict):
    iv = ET.SubElement(parent, "InitialValues")
    for name, value in values.items():
        e = ET.SubElement(iv, "InitialValue", {"variable": name})
        tag = ("Boolean" if isinstance(value, bool) else
               "Integer" if isinstance(value, int) else "Real")
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        ET.SubElement(e, tag, {"value": text})


def system_structure(folder, *, rotor_fmu, pedestal_fmu, pedestals, rotor_values: dict,
                     step: float, bearings=None) -> Path:
    """Write ``folder/OspSystemStructure.xml`` (and copy the FMUs next to it).

    Parameters
    ----------
    rotor_fmu, pedestal_fmu : path-like
        The native FMI 2.0 rotor and pedestal FMUs.
    pedestals : sequence of (mass kg, stiffness N/m, damping N s/m), one per bearing
    rotor_values : dict
        Rotor start values (speed, unbalance, ...), by variable name.
    step : float
        Communication step (s).
    bearings : sequence of float, one per pedestal, optional
        The rotor's bearing stiffness (N/m; :func:`bearing_stiffness`), each pedestal's
        bearing_stiffness; None: 0, the pedestals predict with the force's secant.
    """
    if bearings is not None and len(bearings) != len(pedestals):
        raise ValueError(f"bearings {list(bearings)!r}: expected one stiffness (N/m) per "
                         f"pedestal ({len(pedestals)})")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(rotor_fmu, folder / "RotorBearing.fmu")
    shutil.copy(pedestal_fmu, folder / "Pedestal.fmu")
    root = ET.Element("OspSystemStructure", {"xmlns": OSP_NS, "version": "0.1"})
    ET.SubElement(root, "StartTime").text = "0.0"
    ET.SubElement(root, "BaseStepSize").text = repr(step)
    ET.SubElement(root, "Algorithm").text = "fixedStep"
    sims = ET.SubElement(root, "Simulators")
    rotor = ET.SubElement(sims, "Simulator", {"name": "rotor", "source": "RotorBearing.fmu"})
    _initial_values(rotor, rotor_values)
    for k, (m, s, c) in enumerate(pedestals, start=1):
        ped = ET.SubElement(sims, "Simulator", {"name": f"pedestal{k}",
                                                "source": "Pedestal.fmu"})
        _initial_values(ped, {"mass": float(m), "stiffness": float(s), "damping": float(c),
                              "bearing_stiffness": 0.0 if bearings is None
                              else float(bearings[k - 1])})
    conns = ET.SubElement(root, "Connections")
    for k in range(1, len(pedestals) + 1):
        for out, inp, src in COUPLING:
            vc = ET.SubElement(conns, "VariableConnection")
            a, b = ("rotor", f"pedestal{k}") if src == "rotor" else (f"pedestal{k}", "rotor")
            ET.SubElement(vc, "Variable", {"simulator": a, "name": out.format(k=k)})
            ET.SubElement(vc, "Variable", {"simulator": b, "name": inp.format(k=k)})
    path = folder / "OspSystemStructure.xml"
    path.write_bytes(minidom.parseString(ET.tostring(root)).toprettyxml(
        indent="  ", encoding="UTF-8"))
    return path


def run_coupled(config: Path, *, n_steps: int, step: float, channels, speed=None) -> np.ndarray:
    """Run the system for n_steps base steps; (n_steps, len(channels)) values of
    ``(simulator, variable)`` channels after each step.  ``speed(t)`` (rad/s), if given,
    drives the rotor's speed input through a libcosim override manipulator, set before the
    step from t."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    execution = CosimExecution.from_osp_config_file(str(config))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)

    def ref(sim, var):
        index = execution.slave_index_from_instance_name(sim)
        return index, {v.name.decode(): v.reference for v in execution.slave_variables(index)}[var]

    refs = [ref(sim, var) for sim, var in channels]
    rotor, speed_vr = ref("rotor", "speed")
    rows = np.empty((n_steps, len(refs)))
    for i in range(n_steps):
        if speed is not None:
            manipulator.slave_real_values(rotor, [speed_vr], [float(speed(i * step))])
        assert execution.step(1), f"libcosim step {i + 1} failed"
        for j, (index, vr) in enumerate(refs):
            rows[i, j] = observer.last_real_values(index, [vr])[0]
    return rows
