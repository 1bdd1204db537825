"""Native FMUs (no Python at run time): FMI 2.0 or 3.0 co-simulation, linux64 and win64.

:func:`build_native_fmu` writes modelDescription.xml from the interface definition
(:mod:`rotorfe.interface` for a rotor, ``fmu_src/pedestal/interface.py`` for the pedestal),
the model data in ``resources/`` (:mod:`rotorfe.export`), and compiles the FMI glue
(``fmu_src/fmi``) with the model (``fmu_src/step`` over ``fmu_src/fmi/rotor_model.c``, or
``fmu_src/pedestal/pedestal.c``) for each platform: gcc for linux64, mingw-w64 for win64.
The FMI headers come from fmpy's ``c-code`` folder.  The FMU is written to a temporary file
and renamed (nothing half-written).  The model side (loading, limits, export, GUID, build
record) is fmu_src/build/record.py's, shared with the pythonfmu build.  Imported as part of
the fmu_src/build package (``rotorbal.commands.fmu.build_package()``).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from rotorfe import interface as rif
from step import OPT_FLAGS
from step import SOURCES as STEP_SOURCES
from step import WIN64_FLAGS as STEP_WIN64_FLAGS

from . import model_description as md
from .record import MODEL_FILE, FMUBuildError, prepare, record_json

SRC = Path(__file__).resolve().parents[1]           # fmu_src
FMI_DIR = SRC / "fmi"
STEP_DIR = SRC / "step"
PEDESTAL_DIR = SRC / "pedestal"
FMI_VERSIONS = (2, 3)
#: platform -> (compiler, library suffix, extra flags)
PLATFORMS = {
    "linux64": ("gcc", ".so", ["-fPIC", "-fvisibility=hidden", "-D_POSIX_C_SOURCE=200809L"]),
    "win64": ("x86_64-w64-mingw32-gcc", ".dll", ["-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1",
                                                 *STEP_WIN64_FLAGS]),
}
#: binaries/ folder of a platform: FMI 2 names, FMI 3 platform tuples
BINARY_DIRS = {2: {"linux64": "linux64", "win64": "win64"},
               3: {"linux64": "x86_64-linux", "win64": "x86_64-windows"}}
_PACKAGES = {"gcc": "gcc", "x86_64-w64-mingw32-gcc": "gcc-mingw-w64-x86-64"}
GENERATION_TOOL = "rotorbal native FMU build (fmu_src/build/native.py)"


class NativeBuildError(FMUBuildError, ValueError):
    """A native FMU cannot be built (bad argument, missing compiler, failed compile)."""


# ------------------------------------------------------------------------------ models
def _pedestal_module():
    spec = importlib.util.spec_from_file_location("_rotorbal_pedestal_interface",
                                                  PEDESTAL_DIR / "interface.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def fmi_headers() -> Path:
    """fmpy's folder of the FMI 2.0 / 3.0 C headers."""
    import fmpy
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise NativeBuildError(f"FMI headers: expected fmi2Functions.h and fmi3Functions.h "
                               f"in {path} (fmpy's c-code folder)")
    return path


def _sources_hash(paths) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()


class _Plan:
    """What goes into one FMU: interface, units, C sources, resources, description."""

    def __init__(self, model, workdir: Path, *, cutoff_hz, shaft_damping_ratio, n_unbalance):
        self.resources: dict[str, Path] = {}
        if str(model) == "pedestal":
            ped = _pedestal_module()
            self.iface = ped.pedestal_interface()
            self.units = {**rif.UNIT_DEFINITIONS, **ped.UNITS}
            self.identifier = "Pedestal"
            self.sources = [PEDESTAL_DIR / "pedestal.c"]
            data_hash = _sources_hash(self.sources)
            self.description = (
                "Pedestal: mass-spring-damper in x and y (m x'' + c x' + k x = F), force in, "
                "displacement and velocity out, at rest at 0 initially; exact step for a "
                "force linear within the step (derivative given), else linear between the samples "
                "(predicted with the last slope, corrected at the next sample). Couples to the "
                "rotor FMU: bearing<k>_force_x/_y -> force_x/_y, x/y/vx/vy -> "
                "bearing<k>_base_x/_y/_vx/_vy.")
            self.resource_file = ""
            self.guid = rif.guid(data_hash, self.iface.fingerprint())
            self.record = None
        else:
            try:     # the model side every FMU kind shares (fmu_src/build/record.py)
                prep = prepare(model, workdir, cutoff_hz=cutoff_hz,
                               shaft_damping_ratio=shaft_damping_ratio,
                               n_unbalance=n_unbalance)
            except FMUBuildError as exc:
                raise NativeBuildError(str(exc)) from None
            self.iface = prep.interface
            self.units = dict(rif.UNIT_DEFINITIONS)
            self.identifier = "RotorBearing"
            step_c = [STEP_DIR / name for name in STEP_SOURCES]
            missing = [str(p) for p in step_c if not p.exists()]
            if missing:
                raise NativeBuildError(f"the C time step: missing {missing}")
            self.sources = step_c + [FMI_DIR / "rotor_model.c"]
            self.resources[MODEL_FILE] = prep.model_file
            self.resource_file = MODEL_FILE
            self.record = record_json(prep)
            self.guid = prep.guid
            self.description = md.description_text(self.iface, options=prep.options,
                                                   engine="native C step (no Python)")



# ------------------------------------------------------------------- modelDescription
def model_description(plan, fmi_version: int, *, step_size=1e-3, stop_time=10.0) -> bytes:
    """modelDescription.xml (UTF-8) of the native FMU, FMI 2.0 or 3.0 co-simulation."""
    return md.model_description(plan.iface, fmi_version=fmi_version, guid=plan.guid,
                                model_identifier=plan.identifier,
                                description=plan.description, needs_execution_tool=False,
                                generation_tool=GENERATION_TOOL, units=plan.units,
                                step_size=step_size, stop_time=stop_time)


# ------------------------------------------------------------------------- C table
def _c_str(text: str) -> str:
    return json.dumps(text, ensure_ascii=True)


def _c_num(x, default: str) -> str:
    if x is None:
        return default
    x = float(x)
    if not math.isfinite(x):
        raise NativeBuildError(f"C table: expected a finite number, got {x!r}")
    return repr(x)


def variable_table(plan, fmi_version: int) -> str:
    """C source of fmu_vars.c (see fmu_src/fmi/model.h)."""
    kinds = {"input": "i", "output": "o", "param": "p"}
    rows = []
    for v in plan.iface.variables:
        start = 0.0 if v.start is None else float(v.start)
        rows.append(f"    {{{v.value_reference}u, {_c_str(v.name)}, '{v.type[0]}', "
                    f"'{kinds[v.kind]}', {v.index}, {_c_num(v.min, '-HUGE_VAL')}, "
                    f"{_c_num(v.max, 'HUGE_VAL')}, {_c_num(start, '0.0')}}},")
    if fmi_version == 3:
        for d in md.derivative_inputs(plan.iface):
            rows.append(f"    {{{d['value_reference']}u, {_c_str(d['name'])}, 'R', 'd', "
                        f"{d['of'].index}, -HUGE_VAL, HUGE_VAL, 0.0}},")
        tvr = md.time_value_reference(plan.iface)
        rows.append(f"    {{{tvr}u, \"time\", 'R', 't', 0, -HUGE_VAL, "
                    "HUGE_VAL, 0.0},")
    return "\n".join([
        "/* Generated by fmu_src/build/native.py from the interface definition. */",
        "#include <math.h>", '#include "model.h"',
        "const fmu_var fmu_vars[] = {", *rows, "};",
        f"const int fmu_n_vars = {len(rows)};",
        f"const char fmu_token[] = {_c_str(plan.guid)};",
        f"const char fmu_model_identifier[] = {_c_str(plan.identifier)};",
        f"const char fmu_resource_file[] = {_c_str(plan.resource_file)};", ""])


# --------------------------------------------------------------------------- compile
def compiler(platform: str) -> str:
    """The compiler of a platform, checked to exist."""
    cc = PLATFORMS[platform][0]
    if shutil.which(cc) is None:
        raise NativeBuildError(f"platform {platform}: compiler {cc} not found on PATH; install "
                               f"the Debian package {_PACKAGES[cc]} (./build.sh setup does)")
    return cc


def compile_binary(plan, fmi_version: int, platform: str, table_c: Path, out: Path) -> Path:
    cc = compiler(platform)
    _, _, flags = PLATFORMS[platform]
    glue = [FMI_DIR / f"fmi{fmi_version}_glue.c", FMI_DIR / f"fmi{fmi_version}_states.c",
            FMI_DIR / "fmu_core.c"]
    cmd = [cc, "-std=c99", *OPT_FLAGS, "-shared", "-Wall", *flags, f"-I{fmi_headers()}",
           f"-I{FMI_DIR}", f"-I{STEP_DIR}", f"-I{PEDESTAL_DIR}", "-o", str(out),
           *map(str, glue + list(plan.sources)), str(table_c)]
    if platform == "linux64":
        # export the FMI functions only, and bind the library's own calls inside it: another
        # copy of the C step in the process (the pythonfmu FMU's, a ctypes binding) must not
        # interpose on rs_* (it did: a segfault)
        script = table_c.with_name("exports.map")
        script.write_text("{ global: fmi2*; fmi3*; local: *; };\n")
        cmd += [f"-Wl,--version-script={script}", "-Wl,-Bsymbolic", "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise NativeBuildError(f"compiling the {platform} binary failed ({' '.join(cmd)}):\n"
                               + res.stderr[-4000:])
    return out


# ------------------------------------------------------------------------------ build
def build_native_fmu(model, *, fmi_version: int = 2, platforms=("linux64",), out,
                     cutoff_hz: float | str = "auto", shaft_damping_ratio: float = 0.0,
                     n_unbalance: int = rif.DEFAULT_UNBALANCE_SLOTS) -> Path:
    """Build a native co-simulation FMU.

    Parameters
    ----------
    model : str or path-like
        A rotor model (name in models/ or TOML path) or ``"pedestal"``.
    fmi_version : {2, 3}
    platforms : sequence of {"linux64", "win64"}
    out : path-like
        The .fmu to write (atomically).
    cutoff_hz, shaft_damping_ratio, n_unbalance
        Rotor model-data export options (rotorfe.export; ``cutoff_hz="auto"`` follows the
        model: rotorfe.export.choose_cutoff); ignored for the pedestal.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    NativeBuildError
        (an FMUBuildError) Unsupported FMI version or platform, missing compiler, unknown
        model, model beyond the interface limits, bad options, failed compile.
    """
    if fmi_version not in FMI_VERSIONS:
        raise NativeBuildError(f"fmi_version: expected 2 or 3, got {fmi_version!r}")
    platforms = tuple(platforms)
    bad = [p for p in platforms if p not in PLATFORMS]
    if bad or not platforms:
        raise NativeBuildError(f"platforms: expected some of {sorted(PLATFORMS)}, got "
                               f"{list(platforms)!r}")
    for p in platforms:
        compiler(p)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rotorbal-native-") as tmp:
        work = Path(tmp)
        plan = _Plan(model, work, cutoff_hz=cutoff_hz, shaft_damping_ratio=shaft_damping_ratio,
                     n_unbalance=n_unbalance)
        table = work / "fmu_vars.c"
        table.write_text(variable_table(plan, fmi_version))
        binaries = {}
        for p in platforms:
            lib = work / f"{p}{PLATFORMS[p][1]}"
            folder = BINARY_DIRS[fmi_version][p]
            binaries[f"binaries/{folder}/{plan.identifier}{PLATFORMS[p][1]}"] = compile_binary(
                plan, fmi_version, p, table, lib)
        xml = model_description(plan, fmi_version)
        fd, tmp_fmu = tempfile.mkstemp(dir=out.parent, prefix=out.name + ".", suffix=".tmp")
        os.close(fd)
        try:
            with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", xml)
                for arc, path in binaries.items():
                    z.write(path, arc)
                for name, path in plan.resources.items():
                    z.write(path, f"resources/{name}")
                z.writestr("resources/interface.json",
                           json.dumps(plan.iface.to_dict(), indent=1))
                if plan.record:
                    z.writestr("resources/build.json", plan.record)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp_fmu, 0o666 & ~umask)
            os.replace(tmp_fmu, out)
        except BaseException:
            Path(tmp_fmu).unlink(missing_ok=True)
            raise
    return out
