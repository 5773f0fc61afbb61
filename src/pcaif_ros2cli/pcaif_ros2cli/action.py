"""``ros2 action list | info | send_goal``, as the real verbs (ros2action, Jazzy), for the graph's
``write`` action (or any action whose interface package is installed)::

    ros2 action send_goal /pcaif/write pcaif_interfaces/action/WriteLetter "{letter: a}" --feedback

``send_goal`` prints the goal, its id, each feedback (``--feedback``), the result and the final
status; Ctrl-C cancels the goal. It reads the feedback with a subscription of its own
(:mod:`pcaif_ros.goal_feedback`): rclpy's client forgets a goal's feedback once its result has
come, and a result with ``feedback_sent`` (WriteLetter's) is printed after that many feedback
messages, so every step's feedback is printed, once, before the result. Unlike ros2action (which exits 0 whatever the status), it exits 1
when the goal did not succeed (aborted, cancelled, rejected): the result's ``aborted_reason`` says
why."""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Sequence
from typing import Any

from action_msgs.msg import GoalStatus
from rclpy.action import (
    ActionClient,
    get_action_client_names_and_types_by_node,
    get_action_names_and_types,
    get_action_server_names_and_types_by_node,
)
from rclpy.qos import QoSProfile, ReliabilityPolicy

from pcaif_ros.goal_feedback import GoalFeedback, new_goal_id
from pcaif_ros2cli.direct import CliError, DirectNode, Verbs, add_direct_node_arguments
from pcaif_ros2cli.message import parse_values, set_message_fields
from pcaif_ros2cli.tools import to_yaml

__all__ = ["add_verbs", "get_action"]

STATUS = {GoalStatus.STATUS_SUCCEEDED: "SUCCEEDED", GoalStatus.STATUS_CANCELED: "CANCELED",
          GoalStatus.STATUS_ABORTED: "ABORTED", GoalStatus.STATUS_UNKNOWN: "UNKNOWN"}
FEEDBACK_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)  # every step's feedback


def get_action(identifier: str) -> Any:
    """The action class of 'pkg/action/Name' (ValueError naming the problem)."""
    parts = identifier.split("/")
    if len(parts) == 2:
        parts = [parts[0], "action", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "action":
        raise ValueError(f"The passed action type is invalid: '{identifier}' (expected pkg/action/Name)")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.action"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"The passed action type is invalid: no installed package has '{identifier}' "
                         "(scripts/build_ws.sh builds pcaif_interfaces)") from None


def _indented(msg: Any) -> str:
    return "".join(f"    {line}\n" for line in to_yaml(msg).splitlines())


def list_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    cli = DirectNode(args, ros_args)
    with cli as node:
        actions = sorted(get_action_names_and_types(node))
    if args.count_actions:
        print(len(actions))
        return 0
    for name, types in actions:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def info_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    """The action's clients and servers (their nodes), as ``ros2 action info``."""
    cli = DirectNode(args, ros_args)
    with cli as node:
        name = args.action_name
        types = cli.discover(lambda: dict(get_action_names_and_types(node)).get(name))
        if types is None:
            raise CliError(f"Unable to find action '{name}'")

        def endpoints() -> tuple[list[str], list[str]] | None:
            """(servers, clients) of the action by node, once at least one is known with its node."""
            servers: list[str] = []
            clients: list[str] = []
            for n, ns in node.get_node_names_and_namespaces():
                full = ns.rstrip("/") + "/" + n
                if any(a == name for a, _ in get_action_server_names_and_types_by_node(node, n, ns)):
                    servers.append(full)
                if any(a == name for a, _ in get_action_client_names_and_types_by_node(node, n, ns)):
                    clients.append(full)
            return (servers, clients) if servers or clients else None

        found: tuple[list[str], list[str]] = cli.discover(endpoints) or ([], [])
        servers, clients = found
    print(f"Action: {name}")
    for title, nodes in (("Action clients", clients), ("Action servers", servers)):
        print(f"{title}: {len(nodes)}")
        if not args.count:
            for n in sorted(nodes):
                print(f"    {n} [{', '.join(types)}]" if args.show_types else f"    {n}")
    return 0


def send_goal_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    try:
        action = get_action(args.action_type)
        values = parse_values(args.goal)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    goal = action.Goal()
    try:
        set_message_fields(goal, values)
    except Exception as exc:  # reported with its reason  # noqa: BLE001
        raise CliError(f"Failed to populate field: {exc}") from None
    cli = DirectNode(args, ros_args, signals=False)
    with cli as node:
        client = ActionClient(node, action, args.action_name, feedback_sub_qos_profile=FEEDBACK_QOS)
        # the feedback through a reader of its own: rclpy's client drops what comes after the result
        shown: list[Any] = []
        accepted = [False]

        def show() -> None:  # each feedback once, after the goal's acceptance is printed
            for msg in reader.received[len(shown):] if accepted[0] and args.feedback else ():
                print(f"Feedback:\n{_indented(msg)}")
                shown.append(msg)

        reader = GoalFeedback(node, action, args.action_name, FEEDBACK_QOS, lambda msg: show())
        print("Waiting for an action server to become available...")
        while not client.wait_for_server(timeout_sec=1.0) or reader.subscription.get_publisher_count() < 1:
            cli.spin_once(0.1)
        print(f"Sending goal:\n{_indented(goal)}")
        goal_id = new_goal_id()
        reader.follow(goal_id)
        future = client.send_goal_async(goal, goal_uuid=goal_id)
        cli.spin_until(future)
        handle = future.result()
        if not handle.accepted:
            print("Goal was rejected.")
            return 1
        print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n")
        accepted[0] = True
        show()
        result = handle.get_result_async()
        try:
            cli.spin_until(result)
        except KeyboardInterrupt:
            print("Canceling goal...")
            cancel = handle.cancel_goal_async()
            cli.spin_until(cancel, timeout=5.0)
            deadline = time.monotonic() + 5.0
            while not result.done() and time.monotonic() < deadline:
                cli.spin_once(0.1)
            if not result.done():
                print("Goal did not end after the cancel request", file=sys.stderr)
                return 1
        response = result.result()
        # a result that says how many feedback messages its server sent comes after all of them
        sent = getattr(response.result, "feedback_sent", None)
        if sent is not None:
            arrived = time.monotonic()
            while not reader.drained(sent, since=arrived):
                cli.spin_once(0.05)
            if reader.missing(sent):
                print(f"{reader.missing(sent)} of {sent} feedback messages did not arrive", file=sys.stderr)
        show()
        status = response.status
        print(f"Result:\n{_indented(response.result)}")
        print(f"Goal finished with status: {STATUS.get(status, status)}")
        return 0 if status == GoalStatus.STATUS_SUCCEEDED else 1


def add_verbs(sub: Verbs) -> None:
    p = sub.add_parser("list", help="Output a list of action names", description="Output a list of action names")
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the action type")
    p.add_argument("-c", "--count-actions", action="store_true", help="Only display the number of actions discovered")
    add_direct_node_arguments(p)
    p.set_defaults(main=list_main)
    p = sub.add_parser("info", help="Print information about an action", description="Print information about an action")
    p.add_argument("action_name", help="Name of the ROS action to get info (e.g. '/fibonacci')")
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the action type")
    p.add_argument("-c", "--count", action="store_true", help="Only display the number of action clients and servers")
    add_direct_node_arguments(p)
    p.set_defaults(main=info_main)
    p = sub.add_parser("send_goal", help="Send an action goal", description="Send an action goal")
    p.add_argument("action_name", help="Name of the ROS action (e.g. '/pcaif/write')")
    p.add_argument("action_type", help="Type of the ROS action (e.g. 'pcaif_interfaces/action/WriteLetter')")
    p.add_argument("goal", help="Goal request values in YAML format (e.g. '{letter: a}')")
    p.add_argument("-f", "--feedback", action="store_true", help="Echo feedback messages for the goal")
    add_direct_node_arguments(p, daemon=False)
    p.set_defaults(main=send_goal_main)
