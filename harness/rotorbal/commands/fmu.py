"""``rotorbal fmu build``: build an FMU of any rotor model (python or native kind)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_PACKAGE = "rotorbal_fmu_build"


def cutoff_hz(text: str):
    """``--cutoff-hz``: "auto" or a number (checked by the build)."""
    return text if text == "auto" else float(text)


def register(sub) -> None:
    p = sub.add_parser("fmu", help="FMU builds of a rotor model")
    fsub = p.add_subparsers(dest="fmu_command", metavar="ACTION")
    fsub.required = True
    b = fsub.add_parser("build", help="build an FMU of a model (python: the pythonfmu FMU; "
                                      "native: standalone C, FMI 2.0/3.0, linux64/win64)")
    b.add_argument("model", nargs="?", default="deepthikumar2013",
                   help="model name (models/) or TOML file (default deepthikumar2013)")
    b.add_argument("--kind", choices=("python", "native"), default="python",
                   help="FMU kind (default python)")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    b.add_argument("--platform", default="linux64",
                   help="comma-separated platforms: linux64, win64 (default linux64)")
    b.add_argument("--cutoff-hz", type=cutoff_hz, default="auto",
                   help="modes below this frequency are integrated in time (Hz), the others "
                        "respond quasi-statically; default auto: at least 3000, raised until "
                        "the modes above carry at most 0.2 %% of the probes' and journals' "
                        "static response (rotorfe.export.choose_cutoff)")
    b.add_argument("--shaft-damping-ratio", type=float, default=0.0,
                   help="modal damping ratio of the free-free shaft modes (-, default 0: the "
                        "model file's damping)")
    b.add_argument("--unbalance-slots", type=int, default=6,
                   help="point-unbalance parameter slots (default 6)")
    b.add_argument("--out", required=True, metavar="FILE.fmu", help="FMU file to write")
    b.set_defaults(func=run)


def build_package():
    """fmu_src/build of this checkout, loaded under a private package name."""
    if _PACKAGE in sys.modules:
        return sys.modules[_PACKAGE]
    import rotorfe
    folder = Path(rotorfe.__file__).resolve().parents[1] / "build"
    init = folder / "__init__.py"
    if not init.is_file():
        from rotorbal.exceptions import RotorbalError
        raise RotorbalError(f"rotorbal fmu build needs the source checkout: expected "
                            f"{init} next to rotorfe")
    spec = importlib.util.spec_from_file_location(_PACKAGE, init,
                                                  submodule_search_locations=[str(folder)])
    pkg = importlib.util.module_from_spec(spec)
    sys.modules[_PACKAGE] = pkg
    spec.loader.exec_module(pkg)
    return pkg


def build_fmu(model, *, kind: str, fmi_version: int, platforms, out, **options) -> Path:
    """Build one FMU; the one entry point of the CLI and ./build.sh.

    Raises
    ------
    rotorbal.exceptions.FMUBuildFailed
        With the builder's message (unknown model, limits, platform, FMI version, compiler).
    """
    from rotorbal.exceptions import FMUBuildFailed
    build_package()
    record = importlib.import_module(f"{_PACKAGE}.record")
    try:
        if kind == "python":
            builder = importlib.import_module(f"{_PACKAGE}.python").build_python_fmu
            return builder(model, out=out, fmi_version=fmi_version, platforms=platforms,
                           **options)
        if kind == "native":
            if importlib.util.find_spec(f"{_PACKAGE}.native") is None:
                raise FMUBuildFailed("--kind native: fmu_src/build/native.py is not in this "
                                     "checkout (branch i9-native builds it)")
            native = importlib.import_module(f"{_PACKAGE}.native")
            return native.build_native_fmu(model, fmi_version=fmi_version,
                                           platforms=tuple(platforms), out=out, **options)
        raise FMUBuildFailed(f"--kind {kind!r}: expected python or native")
    except record.FMUBuildError as exc:
        raise FMUBuildFailed(str(exc)) from None


def run(args) -> int:
    platforms = tuple(p.strip() for p in args.platform.split(",") if p.strip())
    path = build_fmu(args.model, kind=args.kind, fmi_version=args.fmi, platforms=platforms,
                     out=args.out, cutoff_hz=args.cutoff_hz,
                     shaft_damping_ratio=args.shaft_damping_ratio,
                     n_unbalance=args.unbalance_slots)
    print(f"built {path}{_what_was_built(path, args.cutoff_hz)}")
    return 0


def _what_was_built(path, cutoff_arg) -> str:
    """': model M, cutoff C Hz (automatic), N modes' from the FMU's build record (the cost of
    a step grows with the modes); '' for an FMU without one (the pedestal)."""
    import json
    import zipfile
    with zipfile.ZipFile(path) as z:
        if "resources/build.json" not in z.namelist():
            return ""
        rec = json.loads(z.read("resources/build.json"))
    how = " (automatic)" if str(cutoff_arg) == "auto" else ""
    return (f": model {rec['model']}, cutoff {rec['options']['cutoff_hz']:g} Hz{how}, "
            f"{rec['n_modes']} modes below it")
