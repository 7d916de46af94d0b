"""Wake-ups that cost what is ready (src/ready_queue.cpp, swarm_common/lean_executor.py), and
the compiled message path: serialized takes, the run's message code, an agent's plain
control steps, the world's odometry of a step and its command intake (src/fast_path.cpp)."""
from swarm_wake._fast_path import (AgentPath, CommandIntake, Mac, OdometryFanout,
                                   take_serialized)
from swarm_wake._ready_queue import ReadyQueue

__all__ = ['AgentPath', 'CommandIntake', 'Mac', 'OdometryFanout', 'ReadyQueue', 'take_serialized']
