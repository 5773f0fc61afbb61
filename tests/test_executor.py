"""The graph's LockstepExecutor (pcaif_ros/executor.py) behaves as rclpy's single-threaded
executor does for what the nodes use: subscriptions in order, services, timers, entities
created and destroyed while spinning, shutdown. In one process, on a ROS domain of its own."""

from __future__ import annotations

import time

import pytest

from graph_util import domain_id

pytestmark = pytest.mark.graph


@pytest.fixture
def ros():
    import rclpy

    from pcaif_ros.executor import LockstepExecutor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id())
    node = rclpy.create_node("executor_test", context=ctx)
    ex = LockstepExecutor(context=ctx)
    ex.add_node(node)
    yield node, ex
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def spin_until(ex, done, seconds: float = 10.0) -> None:
    end = time.monotonic() + seconds
    while not done() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    assert done(), "timed out"


def test_subscriptions_get_every_message_in_order(ros):
    from std_msgs.msg import String

    node, ex = ros
    got, info = [], []
    node.create_subscription(String, "words", lambda m: got.append(m.data), 100)
    node.create_subscription(String, "words", lambda m, i: info.append(i["source_timestamp"]), 100)  # with info
    pub = node.create_publisher(String, "words", 100)
    spin_until(ex, lambda: pub.get_subscription_count() == 2)
    for k in range(50):
        pub.publish(String(data=str(k)))
    spin_until(ex, lambda: len(got) == 50 and len(info) == 50)
    assert got == [str(k) for k in range(50)]
    assert info == sorted(info) and info[0] > 0
    assert ex._ws is not None  # the fast path ran, on the cached wait set


def test_services_timers_and_entities_made_while_spinning(ros):
    from rcl_interfaces.srv import ListParameters
    from std_msgs.msg import String

    node, ex = ros
    ticks, got = [], []
    node.create_timer(0.02, lambda: ticks.append(1))
    node.declare_parameter("gain", 0.5)
    # the node's own parameter service (what `ros2 param` and GraphClient.set_parameters call)
    client = node.create_client(ListParameters, "executor_test/list_parameters")
    spin_until(ex, client.service_is_ready)
    future = client.call_async(ListParameters.Request())
    spin_until(ex, future.done)
    assert "gain" in future.result().result.names
    spin_until(ex, lambda: len(ticks) >= 3)
    # a subscription created and one destroyed between spins: the wait set follows
    sub = node.create_subscription(String, "late", lambda m: got.append(m.data), 10)
    pub = node.create_publisher(String, "late", 10)
    spin_until(ex, lambda: pub.get_subscription_count() == 1)
    pub.publish(String(data="x"))
    spin_until(ex, lambda: got == ["x"])
    node.destroy_subscription(sub)
    pub.publish(String(data="y"))
    for _ in range(10):
        ex.spin_once(timeout_sec=0.02)
    assert got == ["x"]


def test_a_callback_error_surfaces_from_spin_once(ros):
    from std_msgs.msg import String

    node, ex = ros

    def boom(msg):
        raise RuntimeError(f"bad message {msg.data}")

    node.create_subscription(String, "boom", boom, 10)
    pub = node.create_publisher(String, "boom", 10)
    spin_until(ex, lambda: pub.get_subscription_count() == 1)
    pub.publish(String(data="z"))
    with pytest.raises(RuntimeError, match="bad message z"):
        for _ in range(100):
            ex.spin_once(timeout_sec=0.05)


def test_the_nodes_spin_with_it_and_rclpys_executor_on_request(ros, monkeypatch):
    from rclpy.executors import SingleThreadedExecutor

    from pcaif_ros.executor import LockstepExecutor, make_executor

    node, _ = ros
    monkeypatch.delenv("PCAIF_EXECUTOR", raising=False)
    assert type(make_executor(node.context)) is LockstepExecutor
    monkeypatch.setenv("PCAIF_EXECUTOR", "rclpy")
    assert type(make_executor(node.context)) is SingleThreadedExecutor


def test_without_the_private_wait_set_the_nodes_fall_back_to_rclpys_executor(ros, monkeypatch):
    """The one private rclpy name (implementation_singleton's WaitSet): when it is not there, or is
    not the WaitSet this executor knows, make_executor gives rclpy's own executor, which works."""
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from pcaif_ros import executor

    node, _ = ros
    monkeypatch.delenv("PCAIF_EXECUTOR", raising=False)
    assert executor.private_wait_set() is not None  # this rclpy (the pinned Jazzy wheels) has it
    monkeypatch.setattr(executor, "_WaitSet", None)
    ex = executor.make_executor(node.context)
    assert type(ex) is SingleThreadedExecutor
    got: list[str] = []
    sub = node.create_subscription(String, "fallback", lambda m: got.append(m.data), 10)
    pub = node.create_publisher(String, "fallback", 10)
    ex.add_node(node)
    try:
        spin_until(ex, lambda: pub.get_subscription_count() == 1)
        pub.publish(String(data="a"))
        spin_until(ex, lambda: got == ["a"])
    finally:
        ex.shutdown()
        node.destroy_subscription(sub)
        node.destroy_publisher(pub)


def test_a_writer_serialises_only_while_a_reader_is_matched(ros, monkeypatch):
    """The nodes' writers (node_base.Writer) skip a message no reader is matched for (it would
    reach nobody: volatile QoS) and deliver every message once one is."""
    from std_msgs.msg import String

    from pcaif_ros.qos import STEP_QOS
    from pcaif_ros.writer import Writer

    node, ex = ros
    w = Writer(node.create_publisher(String, "observed", STEP_QOS))
    handed: list[str] = []
    real = w.pub.publish
    monkeypatch.setattr(w.pub, "publish", lambda msg: (handed.append(msg.data), real(msg)))
    assert not w.heard
    w.publish(String(data="nobody"))
    assert handed == []
    got: list[str] = []
    node.create_subscription(String, "observed", lambda m: got.append(m.data), STEP_QOS)
    spin_until(ex, lambda: w.heard)
    for k in range(5):
        w.publish(String(data=str(k)))
    spin_until(ex, lambda: len(got) == 5)
    assert got == handed == ["0", "1", "2", "3", "4"]
