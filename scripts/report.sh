#!/usr/bin/env bash
# Figures, metrics.csv and summary.json of a run, rebuilt from its bag alone.
# usage: scripts/report.sh RUN_DIR|BAG_DIR [--out DIR]
set -euo pipefail
(($# >= 1)) || { echo "usage: scripts/report.sh RUN_DIR|BAG_DIR [--out DIR]" >&2; exit 2; }
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
exec "$SPILL_ROOT/install/swarm_tools/lib/swarm_tools/report" "$@"
