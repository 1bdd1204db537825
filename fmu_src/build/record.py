"""What every FMU build shares: the model, its exported data, the interface and the GUID.

:func:`prepare` loads the model, checks it against the interface limits, exports the model
data the C step reads (:func:`rotorfe.export.export_model`) and returns a :class:`Prepared`
with the interface, the hashes, the GUID and the build record (``resources/build.json``),
which the harness compares with the model it is told (:mod:`rotorbal.fmu_model`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from rotorfe.interface import (DEFAULT_UNBALANCE_SLOTS, INTERFACE_VERSION, export_model_data,
                               file_sha256, guid, interface_for, model_definition_json)

MODEL_FILE = "model.rsm"
MODEL_JSON = "model.json"


class FMUBuildError(RuntimeError):
    """An FMU cannot be built (bad model, option, platform, missing tool)."""


@dataclass(frozen=True)
class Prepared:
    """The model side of one FMU build.

    Attributes
    ----------
    interface : rotorfe.interface.Interface
    model_file : pathlib.Path
        The exported model data (to be stored as ``resources/model.rsm``).
    model_json : str
        The model definition and options (``resources/model.json``, hashed into the GUID).
    record : dict
        The build record (``resources/build.json``).
    guid : str
    """

    interface: object
    model_file: Path
    model_json: str
    record: dict
    guid: str

    @property
    def options(self) -> dict:
        return self.record["options"]


def build_options(*, cutoff_hz: float | str, shaft_damping_ratio: float,
                  n_unbalance: int) -> dict:
    """The export options, checked (FMUBuildError naming the option); ``cutoff_hz`` may be
    ``"auto"`` (:func:`rotorfe.export.choose_cutoff`; :func:`prepare` records the number)."""
    from rotorfe.export import cutoff_problem
    problems = [p for p in (cutoff_problem(cutoff_hz),) if p]
    if not (isinstance(shaft_damping_ratio, (int, float)) and 0 <= shaft_damping_ratio < 1):
        problems.append(f"shaft_damping_ratio: expected 0 <= ratio < 1, got "
                        f"{shaft_damping_ratio!r}")
    if isinstance(n_unbalance, bool) or not isinstance(n_unbalance, int) or n_unbalance < 1:
        problems.append(f"n_unbalance: expected a whole number >= 1, got {n_unbalance!r}")
    if problems:
        raise FMUBuildError("; ".join(problems))
    return {"cutoff_hz": cutoff_hz if isinstance(cutoff_hz, str) else float(cutoff_hz),
            "shaft_damping_ratio": float(shaft_damping_ratio),
            "n_unbalance": int(n_unbalance)}


def load_rotor(model):
    """A rotor from a model name or TOML path (FMUBuildError when unknown or invalid)."""
    from rotorfe import ModelError, load_model
    try:
        return load_model(str(model))
    except ModelError as exc:
        raise FMUBuildError(f"model {str(model)!r}: {exc}") from None


def prepare(model, workdir: Path, *, cutoff_hz: float | str = "auto",
            shaft_damping_ratio: float = 0.0,
            n_unbalance: int = DEFAULT_UNBALANCE_SLOTS) -> Prepared:
    """Load, check and export ``model`` into ``workdir``; the interface, hashes and GUID.

    Raises
    ------
    FMUBuildError
        Unknown or invalid model, counts beyond the interface limits, bad options.
    """
    from rotorfe.exceptions import ExportError
    from rotorfe.export import decode, resolve_cutoff
    from rotorfe.interface import InterfaceError
    options = build_options(cutoff_hz=cutoff_hz, shaft_damping_ratio=shaft_damping_ratio,
                            n_unbalance=n_unbalance)
    rotor = load_rotor(model)
    # the record, the description and the hashes hold the cutoff used ("auto" resolved), so
    # the same build with that number gives the same FMU
    options["cutoff_hz"] = resolve_cutoff(rotor, options["cutoff_hz"])
    try:
        iface = interface_for(rotor, n_unbalance=options["n_unbalance"])
    except InterfaceError as exc:
        raise FMUBuildError(str(exc)) from None
    try:
        model_file = export_model_data(rotor, Path(workdir) / MODEL_FILE, **options)
    except ExportError as exc:
        raise FMUBuildError(f"model {str(model)!r}: {exc}") from None
    n_modes = int(decode(model_file.read_bytes())["counts"][4])
    model_json = model_definition_json(rotor, options)
    model_sha = hashlib.sha256(model_json.encode()).hexdigest()
    data_sha = file_sha256(model_file)
    iface_sha = iface.fingerprint()
    g = guid(model_sha, data_sha, iface_sha, version=INTERFACE_VERSION)
    source = str(model) if Path(str(model)).suffix != ".toml" else Path(str(model)).name
    record = {"model": rotor.name, "model_source": source, "model_sha256": model_sha,
              "data_sha256": data_sha, "interface_sha256": iface_sha,
              "version": INTERFACE_VERSION, "guid": g, "options": options,
              "n_probes": iface.n_probes, "n_bearings": iface.n_bearings,
              "n_nodes": iface.n_nodes, "probe_nodes": list(iface.probe_nodes),
              "n_modes": n_modes}
    return Prepared(interface=iface, model_file=model_file, model_json=model_json,
                    record=record, guid=g)


def record_json(prepared: Prepared) -> str:
    return json.dumps(prepared.record, indent=2, sort_keys=True) + "\n"
