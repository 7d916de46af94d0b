# Sourced by every script: bootstrap on first use, then the venv + workspace environment.
# Keeps DDS discovery on this machine unless the user chose otherwise.
SPILL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PYTHONUNBUFFERED=1
# Fast DDS discovery tuned for a dozen processes starting at once (the file says why).
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$SPILL_ROOT/src/swarm_common/config/fastdds_profiles.xml}"
if [[ ! -f "$SPILL_ROOT/install/setup.bash" || ! -x "$SPILL_ROOT/.venv/bin/python" ]]; then
  bash "$SPILL_ROOT/scripts/setup.sh" >&2 || return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="$SPILL_ROOT/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
# setup.bash reads unset variables; relax nounset only around it.
_spill_u=$-; set +u
# shellcheck disable=SC1091
source "$SPILL_ROOT/install/setup.bash"
[[ $_spill_u == *u* ]] && set -u; unset _spill_u
