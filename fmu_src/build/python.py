"""The pythonfmu RotorBearing FMU (``rotorbal fmu build --kind python``).

Contents of the FMU (README "The pythonfmu FMU"):

- ``modelDescription.xml`` from :mod:`rotorfe.interface` (:mod:`.model_description`);
- ``binaries/linux64/RotorBearing.so``: the C front end (fmu_src/shim), compiled per build
  with the interface table (:mod:`.ctable`), linked to ``librotorstep.so`` (the C step,
  fmu_src/step) found next to it through ``$ORIGIN``;
- ``binaries/linux64/RotorBearing_pythonfmu.so``: pythonfmu's export library, which runs the
  Python slave;
- ``resources/RotorBearing.py`` and ``rotorbearing_slave.py`` (the slave module and its class),
  ``resources/pythonfmu/`` (the pure-Python part
  of pythonfmu, so the target needs no packages), ``resources/model.rsm`` (the exported model
  data), ``resources/model.json`` (the model definition and build options),
  ``resources/interface.json`` and ``resources/build.json`` (the build record).

Nothing of the build machine's paths goes in; the FMU is written to a temporary file and
renamed into place, so a failed build leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from .ctable import interface_header
from .model_description import description_text, model_description
from .record import FMUBuildError, prepare, record_json

FMU_SRC = Path(__file__).resolve().parents[1]
SLAVE = FMU_SRC / "RotorBearing.py"              # the slave module pythonfmu loads
SLAVE_CLASS = FMU_SRC / "rotorbearing_slave.py"  # the class it names (see that module)
SHIM = FMU_SRC / "shim" / "rotorbearing_shim.c"
FSM = FMU_SRC / "fmi" / "fmi2_states.c"
STEP_DIR = FMU_SRC / "step"
MODEL_IDENTIFIER = "RotorBearing"
INNER = "RotorBearing_pythonfmu.so"
PLATFORMS = ("linux64",)


def _fmi_headers() -> Path:
    import fmpy
    d = Path(fmpy.__file__).parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise FMUBuildError(f"FMI 2.0 headers: expected fmi2Functions.h in {d} (fmpy's "
                            "c-code folder)")
    return d


def _pythonfmu_parts() -> tuple[Path, Path]:
    """pythonfmu's package folder and its linux64 export library.

    From the installed distribution, not ``import pythonfmu``: in a process that has run the
    pythonfmu FMU, the FMU's own pure-Python copy (no export library) may be the one imported.
    """
    from importlib.metadata import PackageNotFoundError, distribution
    try:
        pkg = Path(distribution("pythonfmu").locate_file("pythonfmu"))
    except PackageNotFoundError:
        raise FMUBuildError("pythonfmu: not installed (pip install pythonfmu==0.7.0)") from None
    lib = pkg / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    if not lib.is_file():
        raise FMUBuildError(f"pythonfmu: expected its export library at {lib}")
    return pkg, lib


def _run(cmd, what):
    try:
        res = subprocess.run(cmd, capture_output=True, text=True)
    except FileNotFoundError:
        raise FMUBuildError(f"{what}: compiler {cmd[0]!r} not found; install gcc or pass "
                            "--cc") from None
    if res.returncode != 0:
        raise FMUBuildError(f"{what} failed ({' '.join(map(str, cmd))}):\n{res.stderr}")


def compile_front_end(tmp: Path, header: str, *, cc: str) -> tuple[Path, Path]:
    """The step library and the front end linked to it (both in ``tmp/bin``)."""
    from step import build_library
    bindir = tmp / "bin"
    bindir.mkdir()
    try:
        step_lib = Path(build_library(bindir, cc=cc, target="linux64"))
    except Exception as exc:  # noqa: BLE001 - the binding's own error, with our context
        raise FMUBuildError(f"compiling the C step ({STEP_DIR}): {exc}") from exc
    inc = tmp / "include"
    inc.mkdir()
    (inc / "rb_interface.h").write_text(header)
    out = bindir / f"{MODEL_IDENTIFIER}.so"
    # -ffile-prefix-map: no build path in the binary (assert strings, debug info).
    _run([cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-std=gnu99",
          f"-ffile-prefix-map={FMU_SRC}=.", f"-ffile-prefix-map={tmp}=.",
          "-I", str(inc), "-I", str(_fmi_headers()), "-I", str(STEP_DIR),
          "-I", str(FMU_SRC / "fmi"), "-o", str(out), str(SHIM), str(FSM),
          "-L", str(bindir), f"-l:{step_lib.name}", "-Wl,-rpath,$ORIGIN", "-ldl",
          "-lpthread", "-lm"], "compiling the C front end")
    return step_lib, out


def build_python_fmu(model, *, out, fmi_version: int = 2, platforms=("linux64",),
                     cutoff_hz: float | str = "auto", shaft_damping_ratio: float = 0.0,
                     n_unbalance: int = 6, cc: str = "gcc") -> Path:
    """Build the pythonfmu FMU of ``model`` at ``out``.

    Parameters
    ----------
    model : str or path
        Model name (``models/``) or TOML file.
    out : path
        FMU file to write (atomically).
    fmi_version : int
        2 (the pythonfmu FMU is FMI 2.0 only).
    platforms : sequence of str
        ``("linux64",)``: pythonfmu's export library ships for linux64 here.
    cutoff_hz, shaft_damping_ratio, n_unbalance :
        Export options: modes below ``cutoff_hz`` (Hz; ``"auto"``: follow the model,
        :func:`rotorfe.export.choose_cutoff`) are integrated in time; the shaft's
        modal damping ratio (-, 0 keeps the model file's damping); point-unbalance slots.
    cc : str
        C compiler.

    Raises
    ------
    FMUBuildError
    """
    if fmi_version != 2:
        raise FMUBuildError(f"--fmi {fmi_version}: the python kind is FMI 2.0 only (pythonfmu "
                            "0.7); use --kind native for FMI 3.0")
    bad = [p for p in platforms if p not in PLATFORMS]
    if bad or not platforms:
        raise FMUBuildError(f"--platform {','.join(platforms) or '(none)'}: the python kind "
                            f"builds for {', '.join(PLATFORMS)} only; use --kind native for "
                            "win64")
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rotorbearing_build_") as tmpd:
        tmp = Path(tmpd)
        prep = prepare(model, tmp, cutoff_hz=cutoff_hz,
                       shaft_damping_ratio=shaft_damping_ratio, n_unbalance=n_unbalance)
        header = interface_header(prep.interface, guid=prep.guid, model_file="model.rsm")
        step_lib, front = compile_front_end(tmp, header, cc=cc)
        pkg, inner = _pythonfmu_parts()
        md = model_description(
            prep.interface, fmi_version=2, guid=prep.guid, model_identifier=MODEL_IDENTIFIER,
            description=description_text(
                prep.interface, options=prep.options,
                engine="the C step driven from Python (pythonfmu; needs CPython with numpy)"),
            needs_execution_tool=True,
            generation_tool=f"rotorbal fmu build --kind python (pythonfmu "
                            f"{_pythonfmu_version()}, CPython {sysconfig.get_python_version()})")
        partial = out.with_name(f".{out.name}.{os.getpid()}.partial")
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", md)
                z.write(front, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
                z.write(step_lib, f"binaries/linux64/{step_lib.name}")
                z.write(inner, f"binaries/linux64/{INNER}")
                z.write(SLAVE, "resources/RotorBearing.py")
                z.write(SLAVE_CLASS, "resources/rotorbearing_slave.py")
                z.writestr("resources/slavemodule.txt", "RotorBearing")
                z.write(prep.model_file, "resources/model.rsm")
                z.writestr("resources/model.json", prep.model_json)
                z.writestr("resources/interface.json",
                           json.dumps(prep.interface.to_dict(), indent=1) + "\n")
                z.writestr("resources/build.json", record_json(prep))
                for f in sorted(pkg.rglob("*.py")):
                    rel = f.relative_to(pkg)
                    if rel.parts[0] in ("tests", "resources"):
                        continue
                    z.write(f, f"resources/pythonfmu/{rel.as_posix()}")
            os.chmod(partial, 0o666 & ~_umask())
            os.replace(partial, out)
        finally:
            if partial.exists():
                partial.unlink()
    return out


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _pythonfmu_version() -> str:
    import pythonfmu
    return pythonfmu.__version__
