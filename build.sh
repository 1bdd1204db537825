#!/usr/bin/env bash
# rotorbal build driver.  Subcommands: setup | fmu | run | test | bench
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
venv="$here/.venv"
py="$venv/bin/python"

system_packages() {
    # Debian packages the native FMUs need (win64 cross-compiler, Wine to test the win64
    # binaries, readelf); installed only when missing, apt-get update only then.
    local missing=()
    command -v gcc >/dev/null 2>&1 || missing+=(gcc)
    command -v readelf >/dev/null 2>&1 || missing+=(binutils)
    command -v x86_64-w64-mingw32-gcc >/dev/null 2>&1 || missing+=(gcc-mingw-w64-x86-64)
    command -v wine >/dev/null 2>&1 || missing+=(wine)
    dpkg -s wine64 >/dev/null 2>&1 || missing+=(wine64)
    if [ "${#missing[@]}" -gt 0 ]; then
        local sudo=""
        if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
        echo "setup: installing ${missing[*]} (apt)" >&2
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
            "${missing[@]}" >/dev/null
    fi
}

setup() {
    system_packages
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
    # The default set for deepthikumar2013: the pythonfmu FMU (dist/RotorBearing.fmu), and the
    # native FMUs when this checkout has their builder (fmu_src/build/native.py).
    setup
    "$venv/bin/rotorbal" fmu build deepthikumar2013 --kind python --out dist/RotorBearing.fmu
    if [ -f fmu_src/build/native.py ]; then
        local platforms=linux64
        if command -v x86_64-w64-mingw32-gcc > /dev/null; then platforms=linux64,win64; fi
        "$venv/bin/rotorbal" fmu build deepthikumar2013 --kind native --fmi 2 \
            --platform "$platforms" --out dist/RotorBearing_native_fmi2.fmu
        "$venv/bin/rotorbal" fmu build deepthikumar2013 --kind native --fmi 3 \
            --platform "$platforms" --out dist/RotorBearing_native_fmi3.fmu
        # the pedestal of the multi-FMU example (README "Native FMUs")
        "$venv/bin/rotorbal" fmu build pedestal --kind native --fmi 2 \
            --platform "$platforms" --out dist/Pedestal_native_fmi2.fmu
    fi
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
