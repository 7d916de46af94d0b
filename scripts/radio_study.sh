#!/usr/bin/env bash
# Issue 14's radio study: coverage cost and convergence against radio range and loss (N = 30).
# Options: --agents N (30) --duration S (60) --seed K (1) --jobs J (cores) --out DIR (docs)
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
export SPILL_ROOT
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/radio_study" "$@"
