#!/usr/bin/env bash
# The README's test command. On a fresh Debian 12 machine it installs what the
# tests need (python3-vtk9 to read the VTK output back, python3-numpy to run exported formulas; LAMMPS, Open MPI,
# libclang and fmt for the LAMMPS engine; LIGGGHTS for the LIGGGHTS engine; Chromium to load the reproduce
# report headless), then builds and runs every test: once with the default features (native engine only), then
# only the LAMMPS tests with `lammps`, then only the LIGGGHTS tests with `liggghts` (the rest of the suite does
# not change with either feature, and CI's time is nearly spent).
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
/usr/bin/python3 -c "import vtk, numpy" 2>/dev/null || need_apt+=(python3-vtk9 python3-numpy)
for pkg in liblammps-dev lammps libclang-dev libfmt-dev openmpi-bin libopenmpi-dev pkg-config liggghts libliggghts-dev chromium; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ]; then
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq "${need_apt[@]}"
fi

cargo build --release --all-targets
cargo test --release --workspace
# The second pass runs only what the feature adds: the unit tests of the LAMMPS
# engine and the test files gated on it. The native tests already ran above, and
# rerunning them would cost CI about five minutes for nothing.
lammps_tests=()
for f in tests/lammps_*.rs; do lammps_tests+=(--test "$(basename "$f" .rs)"); done
cargo test --release --features lammps --lib "${lammps_tests[@]}"
liggghts_tests=()
for f in tests/liggghts_*.rs; do liggghts_tests+=(--test "$(basename "$f" .rs)"); done
cargo test --release --features liggghts "${liggghts_tests[@]}"
