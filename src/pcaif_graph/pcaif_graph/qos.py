"""QoS profiles of the graph, chosen for lockstep: nothing may be dropped.

- STEP: reliable, keep-last 100, volatile. In lockstep at most one message per topic and step is
  in flight (the arm does not tick step t + 1 before m*ₜ came back), so 100 is far more depth than
  a subscriber can fall behind while it is slow (e.g. while a recorder flushes); reliable makes
  the writer resend what the network lost. Volatile: late joiners do not get old steps.
- EVENT: episode start / begin / status: reliable, keep-last 100, volatile.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
