#!/usr/bin/env bash
# Installs the Debian packages the build and tests need, only those that are missing:
#   libclang-dev  - bindgen in the `fmi` dev-dependency (cargo test)
#   python3-venv  - only when `python3 -m venv` cannot work (no ensurepip/venv module)
#   valgrind      - memcheck tests (tests/hardening_valgrind.rs, scripts/tests/test_valgrind_fmpy.py)
#   libxml2-utils - xmllint, to validate the modelDescription against the FMI 2.0 XSD
# Runs apt-get directly as root, through sudo otherwise (when available); idempotent.
set -euo pipefail

missing=()
if command -v dpkg >/dev/null 2>&1; then
    dpkg -s libclang-dev >/dev/null 2>&1 || missing+=(libclang-dev)
    command -v valgrind >/dev/null 2>&1 || missing+=(valgrind)
    command -v xmllint >/dev/null 2>&1 || missing+=(libxml2-utils)
else
    echo "install_system_deps: no dpkg; assuming libclang is installed" >&2
fi
if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
    missing+=(python3-venv)
fi

if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
    SUDO=()
elif command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
else
    echo "install_system_deps: missing ${missing[*]}; run as root: apt-get install -y ${missing[*]}" >&2
    exit 1
fi

echo "install_system_deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -q
"${SUDO[@]}" apt-get install -y -q "${missing[@]}"
