#!/usr/bin/env bash
# Write the example forecast file of the forecast_example scenario (a generated CF-NetCDF grid).
# usage: scripts/example_forecast.sh [OUT.nc]   (default runs/example_forecast.nc)
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
cd "$SPILL_ROOT"
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/example_forecast" "$@"
