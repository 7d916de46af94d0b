#!/usr/bin/env bash
# Figures, metrics.csv and summary.json of a run, rebuilt from its bag alone; or, with --study,
# a study's table and figures rebuilt from its Parquet rows.
# usage: scripts/report.sh RUN_DIR|BAG_DIR [--out DIR]
#        scripts/report.sh --study STUDY_DIR [--name NAME]
set -euo pipefail
(($# >= 1)) || { echo "usage: scripts/report.sh RUN_DIR|BAG_DIR [--out DIR] | --study DIR" >&2; exit 2; }
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
if [[ "$1" == "--study" ]]; then
  shift
  exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/study_report" "$@"
fi
exec "$SPILL_ROOT/install/swarm_tools/lib/swarm_tools/report" "$@"
