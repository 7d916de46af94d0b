"""Which per-step path a node runs: SPILL_STEP_PATH. Pure.

'compiled' (the default): an agent's plain control steps run in swarm_wake's AgentPath, and
the world reads its commands (CommandIntake) and sends its odometries (OdometryFanout) in
compiled code. 'python': every step and message goes through the nodes' Python, as before
0.26.0; the same trajectories to the bit, for measuring what the compiled path is worth
(bench.sh --floor-only) and for ruling it out when something looks wrong.
"""
from __future__ import annotations

from swarm_common.node_env import env_choice

ENV = 'SPILL_STEP_PATH'
STEP_PATHS = ('compiled', 'python')


def step_path() -> str:
    """SPILL_STEP_PATH, checked: ConfigError names a value that is neither."""
    return env_choice(ENV, STEP_PATHS)
