"""Wake-ups that cost what is ready: see src/ready_queue.cpp and swarm_common/lean_executor.py."""
from swarm_wake._ready_queue import ReadyQueue

__all__ = ['ReadyQueue']
