#!/usr/bin/env bash
# The controller comparison study: smc vs lloyd vs tvd over seeds and conditions.
# Options: --seeds N (5) --duration S (312) --agents N (10) --controllers smc,lloyd,tvd
#          --conditions 'paper,no disturbance,drift x2' --runtime reference|nodes --jobs J --out DIR
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
export SPILL_ROOT
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/study" "$@"
