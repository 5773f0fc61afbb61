"""A publisher process for the bag tests: N topics of standard types, deterministic content.

    python tests/bag_publisher.py --topics 15 --count 1000 --rate 1000 [--wait-subscribers 1]

Message i of topic j is :func:`make_message` (j, i), so a test can rebuild what was published.
Topics cycle through JointState, PointStamped, String and Marker; their names are /bagtest/t<j>.
Before publishing it waits until every topic has the requested number of subscriptions; after
publishing it waits until they acknowledged everything (reliable), then prints one JSON line:
{"published": {topic: count}, "seconds": s, "rate": msgs/s}.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

TYPES = ("sensor_msgs/msg/JointState", "geometry_msgs/msg/PointStamped", "std_msgs/msg/String",
         "visualization_msgs/msg/Marker")


def topic_name(j: int) -> str:
    return f"/bagtest/t{j}"


def topic_type(j: int) -> str:
    return TYPES[j % len(TYPES)]


def make_message(j: int, i: int):
    """Message i of topic j (rclpy classes), reproducible."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point, PointStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header, String
    from visualization_msgs.msg import Marker

    stamp = Time(sec=1000 + i // 1000, nanosec=(i % 1000) * 1_000_000)
    header = Header(stamp=stamp, frame_id=f"f{j}")
    kind = topic_type(j)
    x = (j + 1) * 0.001 * i + 1.0 / (i + 3)
    if kind.endswith("JointState"):
        return JointState(header=header, name=["a", "b", "c"], position=[x, -x, x * x])
    if kind.endswith("PointStamped"):
        return PointStamped(header=header, point=Point(x=x, y=-2 * x, z=0.0))
    if kind.endswith("String"):
        return String(data=f"topic {j} message {i} {x!r}")
    return Marker(header=header, ns="trace", id=j, type=Marker.LINE_STRIP,
                  points=[Point(x=float(k), y=x, z=0.0) for k in range(i % 5 + 1)])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--topics", type=int, default=4)
    ap.add_argument("--count", type=int, default=100, help="messages per topic")
    ap.add_argument("--rate", type=float, default=1000.0, help="messages per second per topic (0: as fast as possible)")
    ap.add_argument("--wait-subscribers", type=int, default=1)
    ap.add_argument("--wait-only", type=int, default=None, help="wait for subscribers on the first N topics only")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--transient-local", action="store_true", help="offer transient-local durability")
    ap.add_argument("--depth", type=int, default=1000)
    ap.add_argument("--linger", type=float, default=0.0, help="seconds to keep running after publishing")
    args = ap.parse_args()

    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from pcaif_bag.typesupport import msg_class

    rclpy.init()
    node = Node("bag_test_publisher")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL if args.transient_local else DurabilityPolicy.VOLATILE)
    pubs = [node.create_publisher(msg_class(topic_type(j)), topic_name(j), qos) for j in range(args.topics)]
    deadline = time.monotonic() + args.timeout
    watched = pubs[: args.wait_only] if args.wait_only is not None else pubs
    while any(p.get_subscription_count() < args.wait_subscribers for p in watched):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "no subscribers"}), flush=True)
            return 1
        rclpy.spin_once(node, timeout_sec=0.02)
    prebuilt = args.count * args.topics <= 50_000  # else build each message when it is sent
    msgs = [[make_message(j, i) for i in range(args.count)] for j in range(args.topics)] if prebuilt else None
    t0 = time.perf_counter()
    period = 1.0 / args.rate if args.rate > 0 else 0.0
    for i in range(args.count):
        if period:
            wait = t0 + i * period - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        for j, p in enumerate(pubs):
            p.publish(msgs[j][i] if prebuilt else make_message(j, i))
    seconds = time.perf_counter() - t0
    for p in watched:  # reliable: wait until every subscriber has everything
        p.wait_for_all_acked(rclpy.duration.Duration(seconds=args.timeout))
    print(json.dumps({"published": {topic_name(j): args.count for j in range(args.topics)},
                      "seconds": seconds, "rate": args.topics * args.count / max(seconds, 1e-9)}), flush=True)
    end = time.monotonic() + args.linger
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
