#!/usr/bin/env bash
# Benchmarks (not tests): step time of the distributed runtime vs null agents and the
# in-process reference, paper-mission real-time factor, agent compute and RSS, core call time.
# Options: --sim S (sim seconds per step-time run, default 6) --no-paper --work DIR
# --scale-only (N = 10, 30, 100 with one beacon topic and with tiles, and N = 300 with tiles
#   for 60 s; ~35 min)
# --safety-only (the safety filter: us per call, agent-step with and without it)
# --realtime-only (that, and realtime quality: stale commands and step lateness, N = 10, 50
#   and 100)
# --core-only (the coverage core: ours beside CoverageControl's C++ core on one field)
# --floor-only (where a step's CPU goes: ready queue, wait set, null agents; the defaults three
#   times, each beside a reference run of its own; and the CPU per agent-step at N = 10 and
#   100 in lehr1984_realistic, radio 60 m; ~4 min;
#   --floor-sizes 10,100,300 adds N = 300, ~3 min more)
# --wake-only (one wake-up's CPU at K = 10, 50, 150 nodes, wait set against ready queue; and
#   what a flood costs a sealed reader per message)
# --fanout-only (a step's inputs to 10 agents in 2 containers, one message each against one
#   batch all read: round time and the sender's CPU, four interleaved pairs; ~1 min)
# --sensing-only (lehr1984_realistic N = 10 for 60 s on the truth and on a forecast with every
#   UAV's sensor and belief: CPU per agent-step of each, their ratio; ~4 min)
# --sweep-only (the study engine on Dask: a 64-run reference study's cores-busy fraction, the
#   same command again, a worker SIGKILLed mid-study; ~4 min)
set -euo pipefail
# shellcheck source=scripts/_env.sh
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
bash "$SPILL_ROOT/scripts/setup.sh" >/dev/null
export SPILL_ROOT
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
exec "$SPILL_ROOT/install/swarm_mission/lib/swarm_mission/bench" "$@"
