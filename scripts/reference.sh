#!/usr/bin/env bash
# Run a scenario in the in-process reference simulator (no ROS traffic); writes a run folder.
# Options as mission.sh: --scenario NAME|FILE --agents N --controller C --duration S --seed N --out DIR
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/reference_sim" "$@"
