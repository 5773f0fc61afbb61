#!/usr/bin/env python3
"""Benchmark of the graph's executor against rclpy's, in the same run: the CPU time of one
publish + wake-up + take + callback round, in one process, on a node shaped like the graph's
(one subscription being measured, six services as the parameter services, a 0.1 s timer).

    .venv/bin/python scripts/bench_executor.py [--rounds 3000] [--repeats 3] [--domain-id 9]

Prints the median CPU µs per round of each executor and the ratio to rclpy's
SingleThreadedExecutor; the rounds alternate between executors so that the machine's load of
the moment affects all of them alike. (scripts/bench_graph.py measures the whole graph.)
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "pcaif_ros"))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def cpu_us_per_round(executor_cls, context, rounds: int) -> float:
    import rclpy
    from rcl_interfaces.srv import ListParameters
    from std_msgs.msg import String

    node = rclpy.create_node("bench_executor", context=context)
    got: list[int] = []
    node.create_subscription(String, "ping", lambda msg: got.append(1), 100)
    for k in range(6):
        node.create_service(ListParameters, f"service_{k}", lambda request, response: response)
    node.create_timer(0.1, lambda: None)
    pub = node.create_publisher(String, "ping", 100)
    ex = executor_cls(context=context)
    ex.add_node(node)
    try:
        end = time.monotonic() + 10.0
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        msg = String(data="x")
        t0 = time.process_time()
        for _ in range(rounds):
            pub.publish(msg)
            before = len(got)
            while len(got) == before:
                ex.spin_once(timeout_sec=1.0)
        return (time.process_time() - t0) / rounds * 1e6
    finally:
        ex.shutdown()
        node.destroy_node()


def main(argv=None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from pcaif_ros.executor import LockstepExecutor

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--domain-id", type=int, default=9)
    a = ap.parse_args(argv)
    if a.rounds < 1 or a.repeats < 1:
        ap.error("--rounds and --repeats must be ≥ 1")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=a.domain_id)
    executors = {"rclpy SingleThreadedExecutor": SingleThreadedExecutor, "pcaif LockstepExecutor": LockstepExecutor}
    times: dict[str, list[float]] = {name: [] for name in executors}
    try:
        for _ in range(a.repeats):
            for name, cls in executors.items():
                times[name].append(cpu_us_per_round(cls, context, a.rounds))
    finally:
        rclpy.try_shutdown(context=context)
    base = statistics.median(times["rclpy SingleThreadedExecutor"])
    print(f"CPU per publish + wake-up + take + callback, one process ({a.rounds} rounds, median of {a.repeats}):")
    for name, t in times.items():
        med = statistics.median(t)
        print(f"  {name:30s} {med:7.1f} µs  ({base / med:.2f}× rclpy's speed; runs: "
              + ", ".join(f"{x:.1f}" for x in t) + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main())
