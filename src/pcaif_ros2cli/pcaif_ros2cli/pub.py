"""``ros2 topic pub``: publish a message given as YAML, once (``-1/--once``), N times (``-t``) or
until Ctrl-C, at ``-r`` Hz (default 1). With ``--once`` / ``--times`` it first waits for one
matching subscription (``-w N`` to choose how many, ``--max-wait-time-secs`` to give up), and at
the end for reliable subscriptions to acknowledge what was sent. Prints
``publisher: beginning loop`` and ``publishing #N: <the message's repr>`` as the real verb."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from rclpy.duration import Duration

from pcaif_ros2cli.direct import (
    CliError,
    DirectNode,
    add_direct_node_arguments,
    get_message,
    nonnegative_int,
    positive_float,
)
from pcaif_ros2cli.message import parse_values, set_message_fields
from pcaif_ros2cli.qos import add_qos_arguments, qos_profile_from_args

__all__ = ["add_arguments", "main"]

WAIT_STEP = 0.1  # seconds between checks for matching subscriptions
ACK_TIMEOUT = 10.0  # seconds to wait, after the last of N messages, for reliable subscriptions to acknowledge


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("topic_name", help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument("message_type", help="Type of the ROS message (e.g. 'std_msgs/String')")
    values = p.add_mutually_exclusive_group()
    values.add_argument("values", nargs="?", default="{}",
                        help="Values to fill the message with in YAML format (e.g. 'data: Hello World'), "
                             "otherwise the message will be published with default values")
    values.add_argument("--stdin", action="store_true", help="Read values from standard input")
    p.add_argument("-r", "--rate", metavar="N", type=positive_float, default=1.0,
                   help="Publishing rate in Hz (default: 1)")
    p.add_argument("-p", "--print", metavar="N", type=int, default=1,
                   help="Only print every N-th published message (default: 1)")
    times = p.add_mutually_exclusive_group()
    times.add_argument("-1", "--once", action="store_true", help="Publish one message and exit")
    times.add_argument("-t", "--times", type=nonnegative_int, default=0,
                       help="Publish this number of times and then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=nonnegative_int, default=None,
                   help='Wait until finding the specified number of matching subscriptions. Defaults to 1 when '
                        'using "-1"/"--once"/"--times", otherwise defaults to 0.')
    p.add_argument("--max-wait-time-secs", type=positive_float, default=None,
                   help="The maximum wait time in seconds for the matching subscriptions (default: forever)")
    p.add_argument("--keep-alive", metavar="N", type=positive_float, default=0.1,
                   help="Keep publishing node alive for N seconds after the last msg (default: 0.1)")
    p.add_argument("-n", "--node-name", help="Name of the created publishing node")
    add_qos_arguments(p, "publish", "default")
    add_direct_node_arguments(p, daemon=False)


def main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = int(times != 0)
    if wait_for == 0 and args.max_wait_time_secs is not None:
        raise CliError("--max-wait-time-secs option is only effective with --wait-matching-subscriptions, "
                       "--once or --times")
    try:
        cls = get_message(args.message_type)
    except ValueError:
        raise CliError("The passed message type is invalid") from None
    try:
        values = parse_values(sys.stdin.read() if args.stdin else args.values)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    msg = cls()
    try:  # before any waiting: a bad field is reported at once
        stamp_setters = set_message_fields(msg, values, expand_header_auto=True, expand_time_now=True)
    except Exception as exc:  # reported with its reason  # noqa: BLE001
        raise CliError(f"Failed to populate field: {exc}") from None
    qos = qos_profile_from_args(args)

    cli = DirectNode(args, ros_args, node_name=args.node_name)
    with cli as node:
        pub = node.create_publisher(cls, args.topic_name, qos)
        waited, ticks = 0.0, 0
        while pub.get_subscription_count() < wait_for:
            if ticks % 10 == 0:
                print(f"Waiting for at least {wait_for} matching subscription(s)...")
            if args.max_wait_time_secs is not None and waited >= args.max_wait_time_secs:
                raise CliError(f"Timed out waiting for subscribers: Expected {wait_for} subscribers but only got "
                               f"{pub.get_subscription_count()} subscribers")
            ticks += 1
            time.sleep(WAIT_STEP)
            waited += WAIT_STEP
        print("publisher: beginning loop")
        count = 0

        def publish() -> None:
            nonlocal count
            now = node.get_clock().now().to_msg()
            for setter in stamp_setters:
                setter(now)
            count += 1
            if args.print and count % args.print == 0:
                print(f"publishing #{count}: {msg!r}\n")
            pub.publish(msg)

        publish()
        if times != 1:
            timer = node.create_timer(1.0 / args.rate, publish)
            while times == 0 or count < times:
                cli.spin_once(0.1)
            node.destroy_timer(timer)
        # A reliable subscription that the publisher matched may not yet have matched the publisher
        # back (discovery is not symmetric): its first samples then arrive only by retransmission,
        # which needs this process alive. Best-effort publishers return at once.
        if times != 0 and not pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT)):
            print(f"ros2 topic pub: not every subscription acknowledged the messages within {ACK_TIMEOUT:g} s",
                  file=sys.stderr)
        time.sleep(args.keep_alive)  # let the last message reach the wire
    return 0
