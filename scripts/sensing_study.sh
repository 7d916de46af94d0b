#!/usr/bin/env bash
# What omniscience was worth: lehr1984_realistic on the truth, on forecasts 0, 10 and 30 % off in
# drift and with no forecast, every controller, with the aircraft aimed at the truth and at the
# forecast. Options: --duration S (900) --jobs J (cores) --controllers a,b --out DIR (docs)
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
export SPILL_ROOT
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/sensing_study" "$@"
