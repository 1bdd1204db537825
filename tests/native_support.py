"""Helpers for the native-FMU tests: build each FMU once per test session, compile the C
host for Linux and win64, run it (win64 under Wine, prefix in a cache folder)."""

from __future__ import annotations

import atexit
import functools
import importlib.util
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[1]
_WORK = Path(tempfile.mkdtemp(prefix="rotorbal-native-tests-"))
atexit.register(shutil.rmtree, _WORK, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def native():
    """fmu_src/build/native.py (the fmu_src/build package as the CLI loads it)."""
    from rotorbal.commands.fmu import build_package
    return importlib.import_module(build_package().__name__ + ".native")


@functools.lru_cache(maxsize=None)
def built_fmu(model: str, fmi_version: int, platforms=("linux64", "win64")) -> Path:
    """The FMU built once per session (model name or path, FMI version)."""
    name = f"{Path(model).stem}-fmi{fmi_version}-{'-'.join(platforms)}.fmu"
    return native().build_native_fmu(model, fmi_version=fmi_version, platforms=platforms,
                                     out=_WORK / name)


@functools.lru_cache(maxsize=None)
def unzipped(fmu: Path, folder: str = "") -> Path:
    """The FMU extracted into a folder whose name holds a space, '%' and a non-ASCII letter
    (resource URIs and paths must cope)."""
    target = _WORK / f"{folder or fmu.stem} 100% ü"
    if not target.exists():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(target)
    return target


def variables(fmu: Path) -> dict:
    """name -> valueReference of an FMU."""
    return {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}


def token(fmu: Path) -> str:
    md = read_model_description(str(fmu))
    return md.guid if md.fmiVersion.startswith("2") else md.instantiationToken


@functools.lru_cache(maxsize=None)
def host(platform: str = "linux64") -> Path:
    """tests/c_host/native_host.c compiled for linux64 (gcc) or win64 (mingw-w64)."""
    src = ROOT / "tests/c_host/native_host.c"
    inc = f"-I{native().fmi_headers()}"
    if platform == "linux64":
        exe = _WORK / "native_host"
        cmd = ["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall", "-Werror", inc,
               "-o", str(exe), str(src), "-ldl", "-lm"]
    else:
        exe = _WORK / "native_host.exe"
        cmd = [native().compiler("win64"), "-std=c99", "-D__USE_MINGW_ANSI_STDIO=1", "-O2",
               "-Wall", "-Werror", inc, "-o",
               str(exe), str(src), "-lshell32"]
    subprocess.run(cmd, check=True)
    return exe


def wine_env() -> dict:
    """Environment for Wine: quiet, 64-bit, a prefix kept in a cache folder (created on the
    first run, ~10 s), no Mono/Gecko installers."""
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    cache.mkdir(parents=True, exist_ok=True)    # wine makes the prefix, not its parents
    env = dict(os.environ)
    env.update(WINEPREFIX=str(cache / "rotorbal-wine64"), WINEDEBUG="-all", WINEARCH="win64",
               WINEDLLOVERRIDES="mscoree,mshtml=")
    return env


def run_host(fmu: Path, fmi_version: int, n_steps: int, h: float, settings, *,
             platform: str = "linux64", folder: str = "", timeout: float = 300,
             wrapper=()):
    """Run the C host on the FMU (under ``wrapper``, e.g. valgrind, if given); returns
    (steps as list of float rows, info dict, logs)."""
    md = read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    d = unzipped(fmu, folder)
    args = [str(host(platform)), str(fmi_version), str(d), ident, token(fmu), str(n_steps),
            repr(h), *settings]
    env = None
    args = [*wrapper, *args]
    if platform == "win64":
        wine = shutil.which("wine") or shutil.which("wine64")
        assert wine, "wine is needed for the win64 tests (./build.sh setup installs it)"
        args = [wine] + args
        env = wine_env()
    res = subprocess.run(args, capture_output=True, timeout=timeout, env=env)
    out = res.stdout.decode("utf-8", errors="replace").replace("\r", "")
    assert res.returncode == 0, out + res.stderr.decode(errors="replace")
    lines = out.splitlines()
    steps = [[float(x) for x in line.split(",")[1:]] for line in lines
             if line.startswith("step,")]
    info = dict(line.split("=", 1) for line in lines
                if "=" in line and not line.startswith(("step,", "log,")))
    logs = [line for line in lines if line.startswith("log,")]
    return steps, info, logs
