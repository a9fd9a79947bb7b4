#!/usr/bin/env bash
# The README's test command: installs what the tests need on a fresh Debian
# machine, then builds and runs every test. Run as root (or with sudo available).
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
/usr/bin/python3 -c "import vtk" 2>/dev/null || need_apt+=(python3-vtk9)
if [ ${#need_apt[@]} -gt 0 ]; then
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}"
fi

cargo build --release --all-targets
cargo test --release --workspace
