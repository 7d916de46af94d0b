#!/usr/bin/env bash
# Every test of the project; non-zero on any failure or when no test ran. Extra args go to pytest.
#   scripts/test.sh            the unit tests on every core, then the integration tests in turn
#   scripts/test.sh --quick    the unit tests of the pure modules alone (no ROS process)
#   scripts/test.sh ARGS...    pytest ARGS (paths, -k, -m ...) in one run
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh"
cd "$SPILL_ROOT"
# The helper processes the tests spawn import these modules: bytecode once, not at every spawn.
python -m compileall -q test >/dev/null || true
quick=0
args=()
for a in "$@"; do
  if [[ $a == --quick ]]; then quick=1; else args+=("$a"); fi
done
common=(-p no:cacheprovider -q -rfEs --durations=15)
# The unit tests share nothing and start no process: pytest-xdist spreads them over the cores.
# The integration tests run one at a time: they time real processes that need the cores.
workers=$(nproc 2>/dev/null || echo 2)
set +e
if ((${#args[@]})); then
  targets=(test)
  for a in "${args[@]}"; do [[ $a != -* ]] && targets=(); done
  if ((quick)); then args+=(-m 'unit and not slow'); fi
  python -m pytest "${targets[@]}" "${common[@]}" "${args[@]}"
  rc=$?
elif ((quick)); then
  python -m pytest test "${common[@]}" -n "$workers" -m 'unit and not slow'
  rc=$?
else
  # Three phases: the unit tests, then the integration tests side by side (lockstep runs: the
  # load changes their speed, not their bits; one module per worker, so a module-scoped run
  # is flown once), then those marked serial alone (they time real processes).
  phases=('-n|'"$workers"'|-m|unit' '-n|'"$workers"'|--dist|loadfile|-m|integration and not serial'
          '-m|serial')
  rc=5
  for phase in "${phases[@]}"; do
    IFS='|' read -r -a extra <<<"$phase"
    echo "[test.sh] pytest ${extra[*]}"
    python -m pytest test "${common[@]}" "${extra[@]}"
    r=$?
    # 5 is pytest's "no test ran" (a phase may be empty): the first failure wins, then a
    # phase that passed.
    if ((r != 0 && r != 5)); then ((rc == 0 || rc == 5)) && rc=$r; elif ((r == 0 && rc == 5)); then rc=0; fi
  done
fi
set -e
if ((rc == 5)); then echo "test.sh: no test ran" >&2; exit 1; fi
exit $rc
