#!/usr/bin/env bash
# The safety filter study: violations, separation, convergence and cost per controller, on and off.
# Options: --duration S (40) --jobs J (cores) --out DIR (docs)
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
export SPILL_ROOT
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/safety_study" "$@"
