"""QoS profiles of the contract topics (docs/design.md, Topics), chosen per topic."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Fields and spill state are latched: a late subscriber (a tool, a restarted agent) gets the
# current field at once instead of waiting for the next update period.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

# What the nodes that act on a latched field read it with: the same durability (so a late
# joiner still gets the current field), but a reader that keeps every field until taken.
# With depth 1 a second writer on the topic (a rogue one, even without the run's key) could
# overwrite the genuine field in the reader's queue before the node took it: a CI run lost the
# field of t = 4 s that way and stalled. Depth 16 only raised the burst that took it;
# KEEP_ALL, as STREAM_IN, takes none.
LATCHED_IN = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Per-step streams (odom, cmd_accel, status, metrics) as realtime nodes and the tools read them:
# reliable, the last 20 (a lagging reader skips to recent data). Lockstep nodes read STREAM_IN.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

# What the nodes read their step inputs with: the world the commands, an agent its
# odometry and radio links, the spill model its clock or deposits. KEEP_ALL: a KEEP_LAST queue
# is shared by every writer of the topic, so a burst from another process could push the
# genuine message out before the node took it. A CI run lost agent 0's command of t = 5.2 s
# under test_hostile's 20 forged ones (STREAM's 20): the world waited its step_timeout, held
# the agent and left the reference. Kept to the end, a forgery costs a check, never the
# genuine message; the node takes all it holds at every wait, so the queue stays short.
STREAM_IN = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def step_inputs(lockstep: bool) -> QoSProfile:
    """How a node reads its step inputs: STREAM_IN in lockstep, where a lost one costs a
    step_timeout; STREAM in realtime, where a lagging node should skip to recent data."""
    return STREAM_IN if lockstep else STREAM


# What the stream publishers offer: the same, with a writer history of 2 s at 50 Hz. A reliable
# KEEP_LAST writer keeps only `depth` samples for a reader that has not acknowledged them, so a
# recorder starved of CPU for longer than depth / rate lost messages (25 of 1501 once with 20);
# realtime subscribers keep depth 20 (step_inputs), so a lagging agent skips to recent data.
# Transient local for the recorder alone, which reads it so: discovery is two one-sided
# matches, and a writer that matches a reader after its first sample gives a volatile reader
# nothing older (eProsima/Fast-DDS#2641). The recorder cannot see the writer's side; a CI run's
# bag lacked two agents' first beacons that way. A transient local reader gets the writer's
# history on a late match. The nodes read volatile (STREAM): no history, as before.
STREAM_OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

# How a viewer that may join late reads the per-step streams (the live Rerun bridge):
# transient local, so a late match still gets the writers' history (STREAM_OUT keeps the last
# 100), as the recorder does. A volatile bridge that matched the agents' status writers after
# a short run had ended drew no UAV in the browser (two fresh-clone CI runs under load).
TOOL_IN = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The radio, as an agent reads it: every agent's beacon reaches every agent. KEEP_ALL, for
# STREAM_IN's reason: no burst of forged beacons displaces a genuine one.
RADIO = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)

# What a beacon writer offers: the same, transient local for the recorder as STREAM_OUT (a
# restarted agent still reads RADIO, volatile, and gets no stale beacons).
RADIO_OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)

# A lossy radio: best effort, so a lost beacon is never retransmitted (realtime mode; lockstep
# then degrades by its peer timeouts). Every agent of a run must use the same profile.
RADIO_BEST_EFFORT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                               reliability=ReliabilityPolicy.BEST_EFFORT,
                               durability=DurabilityPolicy.VOLATILE)

# Tiled beacons (tile_radio.py): transient local, so a reader created when its agent
# enters a tile still gets what its peers sent there just before. A writer keeps the last 10
# beacons (agents of a lockstep run are never more than one radio step apart; the recorder
# discovers a new tile within its discover_period); a reader keeps all it has not taken, as
# RADIO.
TILE_OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
TILE_IN = QoSProfile(history=HistoryPolicy.KEEP_ALL,  # as RADIO
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
