"""QoS profiles of the graph, chosen for lockstep: nothing may be dropped.

- STEP: reliable, keep-last 1000, volatile. On the lockstep's own paths at most one message per
  topic is in flight (the arm does not tick step t + 1 before m*ₜ came back). Observers (the bag
  recorder, a listener, PlotJuggler) get every step topic without holding the lockstep back, so a
  slow one falls behind; a writer keeps its last 1000 messages per topic (≈ 16 episodes of 60
  steps) for it, and reliable makes it resend what it missed. (With 100, a runner listening to all
  15 step topics on a machine at load 8 lost messages in a long experiment.) Volatile: late
  joiners do not get old steps.
- EVENT: episode start / begin / status: reliable, keep-last 100, volatile.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
