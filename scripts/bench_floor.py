#!/usr/bin/env python3
"""The floor of the lockstep graph's throughput on this machine: four rclpy processes with the
graph's topology, message types and QoS, that do nothing but pass the messages on.

Per step, as in the graph: the controller publishes m*ₜ (sensor_msgs/JointState, read by the motor
network and the arm) and the visual target (geometry_msgs/PointStamped, read by the visual
network); the visual process answers oᵛₜ₊₁ (PointStamped), the motor process mₜ₊₁ (JointState) and
the arm pₜ₊₁ (JointState), each stamped with the step; the controller starts the next step when
all three have come. No model, no join bookkeeping, no validation: what is left is rclpy's and
Fast DDS's cost per message (construction, serialisation, the shared-memory hop, the wake-up, the
take) with the executor the nodes spin with (``--executor``). ``--raw`` publishes pre-serialised
messages and takes them as bytes (rclpy's ``raw=True``): the transport alone.

The graph (``scripts/bench_graph.py``) cannot run faster than this floor, so the ratio of the
floor to a baseline's graph rate, measured in the same run, bounds what any implementation of the
nodes in rclpy can reach here.

    .venv/bin/python scripts/bench_floor.py --steps 6000 [--raw] [--executor rclpy] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROLES = ("controller", "visual", "motor", "arm")
JOINTS = ["shoulder", "elbow", "wrist"]


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as fh:
        f = fh.read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def child(role: str, steps: int, raw: bool, executor_kind: str, namespace: str) -> int:
    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from pcaif_ros.executor import make_executor
    from pcaif_ros.qos import STEP_QOS

    rclpy.init()
    node = Node(f"floor_{role}", namespace=namespace)  # with the parameter services, as the nodes have
    executor = SingleThreadedExecutor() if executor_kind == "rclpy" else make_executor()
    executor.add_node(node)

    def joint_state(stamp, values) -> JointState:
        msg = JointState(name=JOINTS)
        msg.header.stamp = stamp
        msg.position = values
        return msg

    def point(stamp, x: float, y: float) -> PointStamped:
        msg = PointStamped()
        msg.header.stamp, msg.header.frame_id = stamp, "canvas"
        msg.point.x, msg.point.y = x, y
        return msg

    blank_js = serialize_message(joint_state(JointState().header.stamp, [0.1, 0.2, 0.3]))
    blank_pt = serialize_message(point(JointState().header.stamp, 0.1, 0.2))
    done = [False]

    def reply(topic_in: str, msg_type, topic_out: str, make) -> None:
        pub = node.create_publisher(msg_type, topic_out, STEP_QOS)
        blank = blank_js if msg_type is JointState else blank_pt
        if raw:
            node.create_subscription(msg_type, topic_in, lambda _b: pub.publish(blank), STEP_QOS, raw=True)
        else:
            node.create_subscription(msg_type, topic_in, lambda m: pub.publish(make(m.header.stamp)), STEP_QOS)

    if role == "visual":
        reply("visual/target", PointStamped, "visual/prediction", lambda s: point(s, 0.5, 0.5))
    elif role == "motor":
        reply("motor/target", JointState, "motor/prediction", lambda s: joint_state(s, [0.1, 0.2, 0.3]))
    elif role == "arm":
        reply("motor/target", JointState, "arm/disturbance", lambda s: joint_state(s, [0.0, 0.0, 0.0]))
    else:
        pub_m = node.create_publisher(JointState, "motor/target", STEP_QOS)
        pub_t = node.create_publisher(PointStamped, "visual/target", STEP_QOS)
        state = {"step": 0, "got": 0, "t0": 0.0}

        def send() -> None:
            if raw:
                pub_m.publish(blank_js)
                pub_t.publish(blank_pt)
                return
            stamp = node.get_clock().now().to_msg()
            pub_m.publish(joint_state(stamp, [0.1, 0.2, 0.3]))
            pub_t.publish(point(stamp, 0.5, 0.5))

        def on_reply(_msg) -> None:
            state["got"] += 1
            if state["got"] < 3:
                return
            state["got"], state["step"] = 0, state["step"] + 1
            if state["step"] == steps:
                wall = time.perf_counter() - state["t0"]
                print(json.dumps({"steps": steps, "wall_s": wall}), flush=True)
                done[0] = True
                return
            send()

        for name, t in (("visual/prediction", PointStamped), ("motor/prediction", JointState),
                        ("arm/disturbance", JointState)):
            node.create_subscription(t, name, on_reply, STEP_QOS, raw=raw)
        deadline = time.monotonic() + 30
        while min(pub_m.get_subscription_count(), 2) + min(pub_t.get_subscription_count(), 1) < 3 or \
                sum(node.count_publishers(f"{namespace}/{n}") for n in
                    ("visual/prediction", "motor/prediction", "arm/disturbance")) < 3:
            if time.monotonic() > deadline:
                print(json.dumps({"error": "the other three processes did not match in 30 s"}), flush=True)
                return 1
            executor.spin_once(timeout_sec=0.05)
        time.sleep(0.5)  # every process matched every endpoint both ways
        executor.spin_once(timeout_sec=0.05)
        state["t0"] = time.perf_counter()
        send()
    try:
        while rclpy.ok() and not done[0]:
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # the parent stops the followers with SIGTERM once the controller has reported
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--raw", action="store_true", help="pre-serialised messages, taken as bytes")
    p.add_argument("--executor", choices=("lockstep", "rclpy"), default="lockstep")
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "73")))
    p.add_argument("--json", help="write the results here")
    p.add_argument("--role", choices=ROLES, help=argparse.SUPPRESS)
    p.add_argument("--namespace", default=f"/floor{os.getpid()}", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.steps < 1:
        p.error(f"--steps must be at least 1, not {a.steps}")
    if a.role:
        return child(a.role, a.steps, a.raw, a.executor, a.namespace)
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain_id), OPENBLAS_NUM_THREADS="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    base = [sys.executable, str(Path(__file__).resolve()), "--steps", str(a.steps), "--executor", a.executor,
            "--namespace", a.namespace] + (["--raw"] if a.raw else [])
    followers = [subprocess.Popen(base + ["--role", r], env=env) for r in ROLES[1:]]
    ctrl = subprocess.Popen(base + ["--role", "controller"], env=env, stdout=subprocess.PIPE, text=True)
    procs = dict(zip(ROLES[1:], followers)) | {"controller": ctrl}
    try:
        line = ctrl.stdout.readline() if ctrl.stdout else ""
        cpu = {n: cpu_seconds(pr.pid) for n, pr in procs.items() if pr.poll() is None}
    finally:
        for pr in followers:
            pr.terminate()
        for pr in procs.values():
            try:
                pr.wait(10)
            except subprocess.TimeoutExpired:
                pr.kill()
    res = json.loads(line) if line.strip() else {"error": f"the controller exited with {ctrl.returncode}"}
    if "error" in res:
        print(res["error"], file=sys.stderr)
        return 1
    out = {"steps": a.steps, "raw": a.raw, "executor": a.executor, "steps_per_second": a.steps / res["wall_s"],
           "cpu_ms_per_step_whole_run": {n: 1000 * c / a.steps for n, c in cpu.items()}}
    print(f"floor ({'raw bytes' if a.raw else 'messages'}, {a.executor} executor): "
          f"{out['steps_per_second']:.0f} steps/s over {a.steps} steps; CPU ms per step (start-up included): "
          + ", ".join(f"{n} {v:.2f}" for n, v in out["cpu_ms_per_step_whole_run"].items()))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
