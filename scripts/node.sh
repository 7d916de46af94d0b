#!/usr/bin/env bash
# Run one node of the workspace, as `ros2 run PACKAGE EXECUTABLE [--ros-args ...]` would.
set -euo pipefail
usage() { echo "usage: scripts/node.sh PACKAGE EXECUTABLE [--ros-args ...]" >&2; exit 2; }
(($# >= 2)) || usage
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
pkg=$1 exe=$2; shift 2
dir="$SPILL_ROOT/install/$pkg/lib/$pkg"
if [[ ! -d "$dir" ]]; then
  echo "node.sh: unknown package '$pkg'; packages with executables: $(cd "$SPILL_ROOT/install" && ls -d */lib/*/ 2>/dev/null | cut -d/ -f1 | tr '\n' ' ')" >&2
  exit 2
fi
if [[ ! -x "$dir/$exe" ]]; then
  echo "node.sh: package '$pkg' has no executable '$exe'; it has: $(ls "$dir" | tr '\n' ' ')" >&2
  exit 2
fi
exec "$dir/$exe" "$@"
