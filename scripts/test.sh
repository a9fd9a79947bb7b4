#!/usr/bin/env bash
# The README's test command. On a fresh Debian 12 machine it installs what the
# tests need (python3-vtk9 to read the VTK output back, python3-numpy to run exported formulas; LAMMPS, Open MPI,
# libclang and fmt for the LAMMPS engine; LIGGGHTS for the LIGGGHTS engine; Chromium to load the reproduce
# report headless), then builds and runs every test with the default features (native engine only), then only
# the LAMMPS and LIGGGHTS tests with `lammps,liggghts` (the rest of the suite does not change with either
# feature, and CI's time is nearly spent).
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
# The second pass runs only what the engine features add: the library's unit
# tests with both engines built, and the test files gated on them. The native
# tests already ran above, and rerunning them would cost CI about eight minutes
# for nothing; one build with both features (they coexist: LIGGGHTS runs in its
# own worker binary) saves a third compile of the crate.
engine_tests=()
for f in tests/lammps_*.rs tests/liggghts_*.rs; do engine_tests+=(--test "$(basename "$f" .rs)"); done
cargo test --release --features lammps,liggghts --lib "${engine_tests[@]}"
