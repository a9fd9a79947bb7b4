#!/usr/bin/env bash
# The README's test command. On a fresh Debian 12 machine it installs what the
# tests need (python3-vtk9 to read the VTK output back, python3-numpy to run exported formulas; LAMMPS, Open MPI,
# libclang and fmt for the LAMMPS engine; LIGGGHTS for the LIGGGHTS engine), then builds and runs every test:
# once with the default features (native engine only), once with `lammps`, and
# a third pass of only the LIGGGHTS tests (the rest of the suite does not change
# with the `liggghts` feature, and CI's time is nearly spent).
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
/usr/bin/python3 -c "import vtk, numpy" 2>/dev/null || need_apt+=(python3-vtk9 python3-numpy)
for pkg in liblammps-dev lammps libclang-dev libfmt-dev openmpi-bin libopenmpi-dev pkg-config liggghts libliggghts-dev; do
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
cargo test --release --workspace --features lammps
cargo test --release --features liggghts --test liggghts_crosscheck --test liggghts_ut_crosscheck
