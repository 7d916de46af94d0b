#!/usr/bin/env bash
# A Fast DDS Discovery Server for runs that span hosts (issue 14): discovery_server.sh ADDR[:PORT].
# Every node of the run then needs ROS_DISCOVERY_SERVER=ADDR:PORT and ROS_SUPER_CLIENT=TRUE
# (mission.sh --discovery-server sets both for the nodes it starts, and starts a server itself).
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/discovery_server" "$@"
