#!/usr/bin/env bash
# Every test of the project; non-zero on any failure or when no test ran. Extra args go to pytest.
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh"
cd "$SPILL_ROOT"
# The helper processes the tests spawn import these modules: bytecode once, not at every spawn.
python -m compileall -q test >/dev/null || true
set +e
# --quick: the unit tests of the pure modules alone (no ROS process), for a fast loop.
args=()
quick=()
for a in "$@"; do
  if [[ $a == --quick ]]; then quick=(-m 'unit and not slow'); else args+=("$a"); fi
done
targets=(test)
for a in "${args[@]}"; do [[ $a != -* ]] && targets=(); done
python -m pytest "${targets[@]}" -p no:cacheprovider -q -rfEs --durations=25 "${quick[@]}" \
  "${args[@]}"
rc=$?
set -e
if ((rc == 5)); then echo "test.sh: no test ran" >&2; exit 1; fi
exit $rc
