"""Build the RotorBearing FMU (FMI 2.0 co-simulation).

``python fmu_src/build_fmu.py --out dist/RotorBearing.fmu`` (``./build.sh fmu`` runs this):

1. stages the FE core (``fmu_src/rotorfe``), the model files (``models/*.toml``) and
   ``python_env.txt`` (libpython, Python home and site directories of this interpreter, for
   hosts that are not Python processes) and runs the pythonfmu builder on
   ``fmu_src/RotorBearing.py``;
2. completes the modelDescription.xml that pythonfmu 0.7 leaves incomplete: unit definitions
   with display units (rpm and Hz for speed, um for displacement, ...) and the
   InitialUnknowns of the outputs;
3. compiles the small C front end ``fmu_src/shim/rotorbearing_shim.c`` (gcc) as the FMU
   binary and keeps pythonfmu's library next to it (see the C file for why);
4. writes the FMU atomically (a temporary file renamed into place), so a failed build never
   leaves a half-written FMU.
"""

from __future__ import annotations

import argparse
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCRIPT = HERE / "RotorBearing.py"
SHIM = HERE / "shim" / "rotorbearing_shim.c"
MODEL_IDENTIFIER = "RotorBearing"
INNER = "RotorBearing_pythonfmu.so"


class BuildError(RuntimeError):
    """The FMU could not be built."""


def python_env() -> str:
    """``key=value`` lines describing this interpreter, for hosts without Python loaded."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    lib = libdir / soname
    if not (soname and lib.is_file()):
        raise BuildError(f"libpython: expected a shared libpython (INSTSONAME) in {libdir}, "
                         f"got {soname!r}; the FMU binary needs Python built with "
                         "--enable-shared")
    lines = [f"libpython={lib}", f"home={sys.base_prefix}"]
    lines += [f"site={d}" for d in site.getsitepackages()]
    return "\n".join(lines) + "\n"


def stage(tmp: Path) -> list[Path]:
    """Copy the files the FMU embeds into ``tmp``; return them as pythonfmu project files."""
    core = tmp / "rotorfe"
    shutil.copytree(HERE / "rotorfe", core,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    models = tmp / "models"
    models.mkdir()
    tomls = sorted((ROOT / "models").glob("*.toml"))
    if not tomls:
        raise BuildError(f"models: expected model files in {ROOT / 'models'}, found none")
    for f in tomls:
        shutil.copy2(f, models / f.name)
    env = tmp / "python_env.txt"
    env.write_text(python_env())
    return [core, models, env]


def compile_shim(tmp: Path, cc: str) -> Path:
    out = tmp / f"{MODEL_IDENTIFIER}.so"
    cmd = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-o", str(out),
           str(SHIM), "-ldl", "-lpthread"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise BuildError(f"compiling {SHIM} failed ({' '.join(cmd)}):\n{res.stderr}")
    return out


def patch_model_description(xml: bytes, unit_definitions: dict) -> bytes:
    """Add UnitDefinitions and InitialUnknowns to a pythonfmu modelDescription."""
    root = ET.fromstring(xml)
    for el in root.iter():   # drop pythonfmu's pretty-printing whitespace
        if el.text is not None and not el.text.strip():
            el.text = None
        el.tail = None
    variables = root.find("ModelVariables")
    used = []
    for sv in variables:
        real = sv.find("Real")
        if real is not None and real.get("unit") and real.get("unit") not in used:
            used.append(real.get("unit"))
    missing = [u for u in used if u not in unit_definitions]
    if missing:
        raise BuildError(f"UNIT_DEFINITIONS: no definition for unit(s) {missing}")
    units = ET.Element("UnitDefinitions")
    for name in used:
        base, displays = unit_definitions[name]
        unit = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in base.items() if v})
        for dname, factor in displays:
            ET.SubElement(unit, "DisplayUnit", name=dname, factor=f"{factor:.16g}")
    cosim = root.find("CoSimulation")
    root.insert(list(root).index(cosim) + 1, units)

    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    for tag in ("InitialUnknowns",):
        old = structure.find(tag)
        if old is not None:
            structure.remove(old)
    if outputs is not None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for unknown in outputs:
            ET.SubElement(initial, "Unknown", index=unknown.get("index"))
    root.set("generationTool", root.get("generationTool", "") + " + rotorbal build_fmu.py")
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def build(out: Path, *, cc: str = "gcc") -> Path:
    """Build the FMU at ``out``; return its path.

    Raises
    ------
    BuildError
        When a step fails; ``out`` is then left as it was.
    """
    from pythonfmu import FmuBuilder

    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    import RotorBearing  # noqa: E402  (the slave: its unit table)

    with tempfile.TemporaryDirectory(prefix="rotorbearing_build_") as tmpd:
        tmp = Path(tmpd)
        staged = tmp / "stage"
        staged.mkdir()
        project = stage(staged)
        raw = FmuBuilder.build_FMU(
            SCRIPT, dest=tmp / "raw.fmu", project_files=project,
            needsExecutionTool=False, canHandleVariableCommunicationStepSize=True,
            canGetAndSetFMUstate=True, canSerializeFMUstate=True,
            canBeInstantiatedOnlyOncePerProcess=False)
        shim = compile_shim(tmp, cc)
        partial = out.with_name(out.name + ".partial")
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(partial, "w",
                                                          zipfile.ZIP_DEFLATED) as zout:
            for info in zin.infolist():
                name = info.filename
                data = zin.read(info)
                if name.startswith("binaries/") and not name.startswith("binaries/linux64/"):
                    continue   # other platforms would lack the front end and python_env
                if name == f"binaries/linux64/{MODEL_IDENTIFIER}.so":
                    zout.writestr(f"binaries/linux64/{INNER}", data)
                    continue
                if name == "modelDescription.xml":
                    data = patch_model_description(data, RotorBearing.UNIT_DEFINITIONS)
                zout.writestr(name, data)
            zout.write(shim, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
        os.replace(partial, out)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "dist" / "RotorBearing.fmu",
                        help="FMU file to write (default: dist/RotorBearing.fmu)")
    parser.add_argument("--cc", default=os.environ.get("CC", "gcc"),
                        help="C compiler for the FMU binary (default: $CC or gcc)")
    args = parser.parse_args(argv)
    try:
        path = build(args.out, cc=args.cc)
    except BuildError as exc:
        print(f"build_fmu: {exc}", file=sys.stderr)
        return 1
    print(f"built {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
