"""QoS profiles of the graph, chosen for lockstep: nothing may be dropped.

- STEP: reliable, keep-last 10000, volatile. On the lockstep's own paths at most one message per
  topic is in flight (the arm does not tick step t + 1 before m*ₜ came back). Observers (the bag
  recorder, a listener, PlotJuggler) get every step topic without holding the lockstep back, so a
  slow one falls behind; a writer keeps its last 10000 messages per topic (≈ 166 episodes of 60
  steps, ≈ 2 MB) for it, and reliable makes it resend what it missed. A sample dropped on the way
  (e.g. a full shared-memory queue at a busy recorder) is asked for again only after the writer's
  next heartbeat (Fast DDS: every 3 s), so the history must outlast a few seconds of the graph's
  fastest rate: with 100, a runner listening to all 15 step topics at load 8 lost messages in a
  long experiment; with 1000 (3 s at 330 messages/s), the recorder lost 4 of 388,800 on one topic
  in the 6,480-episode perturbation experiment. Volatile: late joiners do not get old steps.
  The graph runner's processes run with 0.1 s heartbeats (``dds_profile``). A resend needs the
  writer alive: a stopping node first waits for its reliable readers to acknowledge
  (``node_base.flush_publishers``) and the runner stops the recorder after the nodes.
- EVENT: episode start / begin / status: reliable, keep-last 100, volatile.
- FEEDBACK: the ``write`` action's feedback (one per step), as STEP: rclpy's default for action
  feedback (keep-last 10) drops steps when a busy client reads a burst late.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pcaif_ros.topics import Topic

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
FEEDBACK_QOS = STEP_QOS
EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)


def qos_of(t: Topic) -> QoSProfile:
    """The QoS of a topic of the table: EVENT for the episode events, STEP for the rest."""
    return EVENT_QOS if t.event else STEP_QOS
