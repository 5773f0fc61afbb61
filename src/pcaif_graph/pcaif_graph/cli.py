"""``pcaif graph``: run the four-node graph (``run``), print the topic table (``topics``) and the
nodes' parameters (``params``).

``pcaif graph experiment perturbation|impairment`` runs a paper experiment in-process, through the
graph (recorded to a bag) and from the bag, and checks they give the same numbers
(:mod:`pcaif_graph.experiment`).

``pcaif graph run --letters a,b,c`` starts visual_pcrnn, motor_pcrnn, aif_controller and arm_sim as
separate processes (from ros_ws/install when built, else ``python -m``), waits until every topic
between them is matched, runs one episode per letter in order, writes the metrics JSON, and stops
the nodes with SIGINT. ``--nodes`` starts only some of them (the others run elsewhere, with the
same ``--run-id``; ``--serve`` keeps them up without a runner: a graph on two hosts,
docs/two_hosts.md). Exit status: 0 all episodes done; 1 an episode failed (timeout, abort) but
the graph stayed up; 3 a node died or refused to start; 2 bad arguments, parameters or outputs,
checked before anything starts (:func:`pcaif_graph.run_parameters.build_params`, :mod:`pcaif_graph.preflight`);
5 another graph already uses the namespace in this ROS domain (nothing was started; use
``--namespace``); 130 interrupted. ``--quiet`` silences progress, never a warning or an error.
``--foxglove [PORT]`` also serves every topic to the Foxglove app (:mod:`pcaif_graph.liveview`); a port
in use is refused before start (exit 2); one the bridge still cannot bind is a start-up failure
(exit 3, with the bridge's reason).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from arm_sim_node.parameters import ArmSimParameters
from pcaif_apps.experiments import RUNNER_EXPERIMENTS, Context
from pcaif_graph.cpu_placement import Placement
from pcaif_graph.node_parameters import NODE_PARAMETERS
from pcaif_graph.parameter_docs import markdown_table, markdown_tables
from pcaif_graph.preflight import DISCOVERY_WAIT
from pcaif_model.parameters import spec_of
from pcaif_ros import topics
from pcaif_ros.argtypes import Registrar, letters_argument
from pcaif_ros.node_parameters import NodeParameters, PCRNNNodeParameters
from pcaif_viz.defaults import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["register_commands", "add_arguments", "run"]


def register_commands(register: Registrar) -> None:
    register("graph", "run the ROS 2 node graph (four processes), print its topic table", add_arguments, run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="graph_command", required=True)
    r = sub.add_parser("run", help="run episodes through the four-node graph")
    r.add_argument("--letters", type=letters_argument,
                   help="letters to write in order, e.g. a,b,c (repeats allowed); required unless --serve")
    r.add_argument("--visual", help="visual model (.npz); default models/visual_abc.npz, or models/visual_all.npz "
                   "when the letters are not all among a, b, c")
    r.add_argument("--motor", help="motor model (.npz); default models/motor_abc.npz, or models/motor_all.npz "
                   "when the letters are not all among a, b, c")
    r.add_argument("--recognize", action="store_true",
                   help="the visual node recognises what the arm writes (mode infer) while the motor network "
                        "writes freely (no visual→motor correction); recognition metrics per episode")
    r.add_argument("--params", help="ROS params file (sections per node name, or /**) applied before the options")
    r.add_argument("--learn", choices=("none", "motor", "visual", "both"), default="none",
                   help="online learning in the graph: motor node, visual node (mode learn), or both")
    schedule = spec_of(PCRNNNodeParameters, "schedule")
    r.add_argument("--schedule", choices=schedule.range.choices,
                   help=f"learning schedule of the learning nodes (default: the nodes' {schedule.default})")
    r.add_argument("--save-motor", help="write the motor model learned in the graph here on shutdown")
    r.add_argument("--save-visual", help="write the visual model learned in the graph here on shutdown")
    r.add_argument("--steps", type=int, help=f"T, steps per episode (arm_sim steps; default "
                   f"{spec_of(ArmSimParameters, 'steps').default})")
    clock = spec_of(NodeParameters, "clock")
    r.add_argument("--clock", choices=clock.range.choices,
                   help=f"the nodes' clock (default {clock.default}): lockstep, every step waits for its inputs "
                        "(parity with the core); realtime, the steps follow the wall clock at the step period, the "
                        "body never waits, late steps are missed (counted, /diagnostics, the metrics)")
    prio = spec_of(NodeParameters, "thread_priority")
    r.add_argument("--thread-priority", type=int, metavar="N",
                   help=f"with --clock realtime: the four nodes' SCHED_FIFO priority, 1-{int(prio.range.hi or 99)} "
                        f"(ros2_control's controller_manager: 50), 0 the OS's default (default {prio.default}); "
                        "the nodes' thread_priority, lock_memory and cpu_affinity can also be --set")
    r.add_argument("--cpu-affinity", choices=[p.value for p in Placement],
                   help="spread: each node's process on one CPU, round robin over this process's CPUs "
                        "(controller and visual, arm and motor share one with two CPUs); none: where the kernel "
                        "puts them (default: spread with --clock lockstep, none in real time; a node's own "
                        "cpu_affinity from --set or --params is kept; pcaif_graph/cpu_placement.py)")
    r.add_argument("--step-period", type=float, metavar="S",
                   help=f"dt, the letter's rate: seconds per step (arm_sim step_period; default "
                        f"{spec_of(ArmSimParameters, 'step_period').default:.4g}; body mujoco: a whole number of "
                        "physics steps, e.g. 0.01)")
    r.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="any node parameter, e.g. aif_controller.alpha_m=0.1 (YAML value), repeatable; an unknown "
                        "node or parameter or a bad value is refused before anything starts (pcaif graph params "
                        "lists them)")
    r.add_argument("--metrics", help="metrics JSON to write")
    r.add_argument("--bag", help="record the run into this rosbag2 directory (the pcaif_bag recorder)")
    r.add_argument("--foxglove", nargs="?", type=_port, const=DEFAULT_PORT, metavar="PORT",
                   help=f"live view: serve every graph topic to the Foxglove app over WebSocket "
                        f"(ws://HOST:PORT, default port {DEFAULT_PORT}; docs/liveview.md)")
    r.add_argument("--foxglove-host", default=DEFAULT_HOST, metavar="HOST",
                   help=f"address the live view binds ({DEFAULT_HOST}: this machine only; 0.0.0.0: every interface)")
    r.add_argument("--namespace", default="/pcaif", help="namespace of the graph's nodes and topics (/pcaif)")
    r.add_argument("--discovery-wait", type=float, default=DISCOVERY_WAIT,
                   help=f"seconds of ROS discovery to find another graph in the namespace before starting (exit 5 "
                        f"if there is one; 0: no check; default {DISCOVERY_WAIT:g}: a node with Fast DDS's defaults "
                        "announces itself every 3 s)")
    r.add_argument("--episode-timeout", type=float, default=60.0, help="seconds an episode may take at most")
    r.add_argument("--startup-timeout", type=float, default=60.0, help="seconds for the nodes to come up")
    r.add_argument("--python", action="store_true", help="start the nodes with python -m even when built")
    r.add_argument("--log-dir", help="folder for the nodes' logs and the generated params file")
    r.add_argument("--listen", choices=("none", "metrics", "all"), default="metrics",
                   help="topics the runner subscribes to, to count lost messages: metrics (arm/pen, "
                        "controller/goal: also gives the pen error), all (every per-step topic), none (fastest)")
    r.add_argument("--nodes", type=lambda t: [n.strip() for n in t.split(",") if n.strip()],
                   help="start only these of the four nodes (comma-separated), e.g. aif_controller,arm_sim; the "
                        "others run in another process or on another host (docs/two_hosts.md); needs --run-id")
    r.add_argument("--run-id", help="the run id carried by every episode start (default: a fresh one); the same on "
                   "every part of a graph split with --nodes")
    r.add_argument("--serve", action="store_true",
                   help="start the --nodes and keep them up for a runner elsewhere (no episodes) until SIGINT/SIGTERM")
    r.add_argument("--quiet", action="store_true",
                   help="no progress lines (nodes starting, episodes); errors and refusals are still printed")
    e = sub.add_parser("experiment", help="run a paper experiment in-process, through the graph (recorded to a bag) "
                       "and from the bag, and check the three give the same numbers")
    e.add_argument("name", choices=RUNNER_EXPERIMENTS, help="the experiment (fig. 8 / fig. 12 / precision weighting)")
    e.add_argument("--out", required=True, help="output folder: inprocess/, graph/ (with the bag), from_bag/, "
                   "NAME_graph_check.json")
    e.add_argument("--quick", action="store_true", help="small sizes (CI), same code path")
    e.add_argument("--bag", help="the bag to record (default OUT/graph/bag)")
    e.add_argument("--visual", help="visual model (.npz); default: shipped (full) or trained here (--quick)")
    e.add_argument("--motor", help="motor model (.npz)")
    e.add_argument("--seeds", type=int, help="seeds / repetitions (default: the experiment's)")
    e.add_argument("--data", help="data set file (default: ../shared/data or $PCAIF_DATA)")
    e.add_argument("--tolerance", type=float, default=1e-9, help="largest accepted |difference| of any number")
    e.add_argument("--python", action="store_true", help="start the nodes with python -m even when built")
    pp = sub.add_parser("params", help="print the nodes' parameters (markdown: default, range, run time, meaning)")
    pp.add_argument("node", nargs="?", choices=tuple(NODE_PARAMETERS), help="only this node's")
    t = sub.add_parser("topics", help="print the topic table (markdown)")
    t.add_argument("--namespace", default="", help="resolve names under this namespace")


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a port is in [1, 65535], got {port}")
    return port


def run(args: argparse.Namespace) -> int:
    if args.graph_command == "topics":
        if args.namespace:
            for name, type_ in topics.graph_topics(args.namespace, include_teacher=True):
                print(f"{name}\t{type_}")
        else:
            print(topics.markdown_table())
        return 0
    if args.graph_command == "params":
        print(markdown_table(args.node) if args.node else markdown_tables())
        return 0
    if args.graph_command == "experiment":
        return run_graph_experiment(args)
    if args.serve:
        from pcaif_graph.serve import (
            serve_nodes,  # lazy: rclpy; pcaif loads this for every command
        )

        return serve_nodes(args)
    if not args.letters:
        raise ValueError("pcaif graph run needs --letters (or --serve to only keep --nodes up)")
    from pcaif_graph.run import (
        run_graph,  # lazy: rclpy; pcaif loads this for every command
    )

    return run_graph(args)


def run_graph_experiment(args: argparse.Namespace) -> int:
    """``pcaif graph experiment NAME``: exit 0 when the graph, the bag and the in-process run give
    the same numbers (within --tolerance), 1 when they differ."""
    from pcaif_graph.experiment import (
        run_experiment_through_graph,  # lazy: rclpy; pcaif loads this for every command
    )

    if args.seeds is not None and args.seeds < 1:
        raise ValueError(f"--seeds must be ≥ 1, got {args.seeds}")

    def context(out: Path) -> Context:
        return Context(out=out, quick=args.quick, visual=args.visual, motor=args.motor, seeds=args.seeds,
                       data=args.data)

    log = lambda s: print(f"pcaif graph experiment: {s}", file=sys.stderr, flush=True)  # noqa: E731
    report = run_experiment_through_graph(args.name, context, Path(args.out), bag=Path(args.bag) if args.bag else None,
                                          tolerance=args.tolerance, prefer_install=not args.python, log=log)
    g, b = report["graph_vs_inprocess"], report["bag_vs_graph"]
    print(f"{args.name}: {report['graph_episodes']} episodes through the graph in {report['graph_seconds']:.0f} s; "
          f"max |graph − in-process| = {g['max_abs_difference']:.3e} over {g['leaves']} numbers, "
          f"max |bag − graph| = {b['max_abs_difference']:.3e}; "
          + ("they agree" if report["agree"] else f"they DIFFER (mismatched: {g['mismatched'] + b['mismatched']})")
          + f"; bag {report['bag']}")
    return 0 if report["agree"] else 1


