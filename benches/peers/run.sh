#!/usr/bin/env bash
# Peer benchmark for gepdem's symbolic regression (see README.md beside this file).
# Usage: bash benches/peers/run.sh [compare.py options], e.g. --seconds 60
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="${PEERS_VENV:-/tmp/gepdem-peers-venv}"

# 1. A venv of its own, so the peers' pins never touch the system Python.
#    Debian's python3 ships venv/ensurepip in a separate package.
if [ ! -x "$venv/bin/python" ]; then
    if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
        apt-get update -q
        apt-get install -y -q python3-venv
    fi
    python3 -m venv "$venv"
fi

# 2. The peers. The symbolic-regression libraries are pinned to the versions
#    compare.py was written against (its pyoperon float32 work-around is
#    specific to 0.6.2); the numeric stack takes whatever pip resolves.
"$venv/bin/python" -m pip install -q --disable-pip-version-check \
    gplearn==0.4.3 geppy==0.1.3 deap==1.4.4 sympy pyoperon==0.6.2 \
    numpy pandas scikit-learn

# 3. gepdem itself.
(cd "$repo" && cargo build --release)

# 4. The comparison.
exec "$venv/bin/python" "$here/compare.py" "$@"
