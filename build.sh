#!/usr/bin/env bash
# rotorbal build driver.  Subcommands: setup | fmu | run | test | bench
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
venv="$here/.venv"
py="$venv/bin/python"

setup() {
    # Idempotent: create the venv once, (re)install only when pyproject.toml changed.
    if [ ! -x "$py" ]; then
        python3 -m venv "$venv"
    fi
    local stamp="$venv/.rotorbal-installed"
    if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
        "$py" -m pip install --quiet --upgrade pip
        "$py" -m pip install --quiet -e ".[test]"
        touch "$stamp"
    fi
}

fmu() {
    setup
    "$py" fmu_src/build_fmu.py --out dist/RotorBearing.fmu
}

fmu_if_stale() {
    # Rebuild dist/RotorBearing.fmu when missing or older than anything that goes into it.
    local target=dist/RotorBearing.fmu
    if [ ! -f "$target" ] || [ -n "$(find fmu_src models -newer "$target" -type f -not -path '*/__pycache__/*' | head -n 1)" ]; then
        fmu
    fi
}

cmd="${1:-}"
shift || true
case "$cmd" in
    setup) setup ;;
    fmu) fmu ;;
    run)
        setup
        if [ -f fmu_src/build_fmu.py ]; then fmu_if_stale; fi
        "$venv/bin/rotorbal" main "$@"
        ;;
    test)
        setup
        if [ -f fmu_src/build_fmu.py ]; then fmu_if_stale; fi
        "$py" -m pytest "$@"
        ;;
    bench)
        setup
        if [ -f fmu_src/build_fmu.py ]; then fmu_if_stale; fi
        "$venv/bin/rotorbal" bench "$@"
        ;;
    *)
        echo "usage: ./build.sh {setup|fmu|run|test|bench} [args...]" >&2
        exit 2
        ;;
esac
