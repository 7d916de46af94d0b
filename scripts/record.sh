#!/usr/bin/env bash
# Record every contract topic (plus TOPIC... given as names or regular expressions) into a
# rosbag2 MCAP bag at OUT_BAG; Ctrl-C / SIGTERM closes the bag. Set AGENTS=N to subscribe to
# the N agents' topics at once instead of on discovery (DYNAMICS=single_integrator: their
# command topic is cmd_vel).
# usage: scripts/record.sh OUT_BAG [TOPIC...]
set -euo pipefail
(($# >= 1)) || { echo "usage: scripts/record.sh OUT_BAG [TOPIC...]" >&2; exit 2; }
out=$1; shift
[[ -e "$out" ]] && { echo "record.sh: '$out' already exists: choose a new directory" >&2; exit 2; }
# A double-quoted YAML scalar: rcl parses -p values as YAML, and a path may hold ' #' or ': '.
yq() { local s=${1//\\/\\\\}; s=${s//\"/\\\"}; printf '"%s"' "$s"; }
args=(-p "out:=$(yq "$(cd "$(dirname "$out")" && pwd)/$(basename "$out")")" -p "agents:=${AGENTS:-0}"
      -p "dynamics:=${DYNAMICS:-double_integrator}")
if (($#)); then
  t=(); for x in "$@"; do t+=("\"$x\""); done
  args+=(-p "topics:=[$(IFS=,; echo "${t[*]}")]")
fi
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
exec "$SPILL_ROOT/install/swarm_tools/lib/swarm_tools/recorder" --ros-args "${args[@]}"
