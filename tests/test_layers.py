"""Which way the imports point (../shared/design/LAYOUT.md's layer rules), read from the
sources with ``ast`` and the C preprocessor lines, so that a change that breaks a layer fails
here rather than in a user's build:

* the FE core (``fmu_src/rotorfe``) is numpy/scipy and the standard library only;
* the C time step knows no FMI and no Python; the FMI glue knows no Python;
* the balancing solver and the acceptance criteria work on phasors and models: no FMU
  access (fmpy, ``rotorbal.fmu_access``/``runup``), no Dask, no plotting.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(folder: Path) -> dict[str, set[str]]:
    """Absolute imports (module path -> files importing it) of every .py under folder."""
    out: dict[str, set[str]] = {}
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            else:
                continue
            for name in names:
                out.setdefault(name, set()).add(path.relative_to(ROOT).as_posix())
    return out


def _includes(folder: Path) -> dict[str, list[str]]:
    return {p.relative_to(ROOT).as_posix(): re.findall(r'#\s*include\s+[<"]([^>"]+)[>"]',
                                                       p.read_text())
            for p in sorted(folder.glob("*.[ch]"))}


def test_the_fe_core_is_numpy_scipy_and_the_standard_library():
    found = _imports(ROOT / "fmu_src" / "rotorfe")
    allowed = set(sys.stdlib_module_names) | {"numpy", "scipy"}
    bad = {m: sorted(f) for m, f in found.items() if m.split(".")[0] not in allowed}
    assert not bad, bad
    assert "numpy" in {m.split(".")[0] for m in found}     # the walk saw the imports


def test_the_c_step_knows_no_fmi_and_no_python_and_the_glue_no_python():
    step = _includes(ROOT / "fmu_src" / "step")
    glue = {**_includes(ROOT / "fmu_src" / "fmi"), **_includes(ROOT / "fmu_src" / "pedestal")}
    assert "fmu_src/step/rotorstep.c" in step and "fmu_src/fmi/fmu_core.c" in glue
    for path, incs in step.items():
        assert not [i for i in incs if i.startswith("fmi") or i in ("model.h", "Python.h")], \
            (path, incs)
    for path, incs in glue.items():
        assert "Python.h" not in incs, (path, incs)


def test_the_balancing_solver_and_the_criteria_never_touch_an_fmu():
    forbidden = ("fmpy", "pythonfmu", "dask", "distributed", "matplotlib",
                 "rotorbal.fmu_access", "rotorbal.fmu_info", "rotorbal.runup",
                 "rotorbal.campaign", "rotorbal.plots")
    for sub in ("balancing", "acceptance"):
        found = _imports(ROOT / "harness" / "rotorbal" / sub)
        assert found, sub
        bad = {m: sorted(f) for m, f in found.items()
               if any(m == x or m.startswith(x + ".") for x in forbidden)}
        assert not bad, (sub, bad)
