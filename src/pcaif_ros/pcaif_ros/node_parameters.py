"""The parameters every node of the graph declares (``run_id``) and those the two PC-RNN nodes
share (model, letters, learning schedule, timeout, where to save a learned model), as config
dataclasses of :mod:`pcaif_model.parameters`: each node's own set (``<node>/parameters.py``)
extends one of them. No ROS import: the runner, the generator of the ``config/*.yaml`` files and
the docs read them without rclpy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pcaif_model.parameters import parameter
from pcaif_model.paths import SHIPPED_LETTERS

__all__ = ["NodeParameters", "PCRNNNodeParameters", "NODE_PARAMETERS_OF_RCLPY"]

# declared by rclpy itself for every node: valid in params files and --set, never in our tables
NODE_PARAMETERS_OF_RCLPY = ("use_sim_time", "start_type_description_service")


@dataclass(frozen=True)
class NodeParameters:
    """``renamed``: old parameter names a node refuses at start-up, with the new spelling."""

    renamed: ClassVar[dict[str, str]] = {}

    run_id: str = parameter("", "the run this node belongs to: it acts only on episode/start and episode/begin "
                            "messages carrying this id (set by pcaif graph run); empty: accept any")
    parameter_services: bool = parameter(True, "serve the parameter services (ros2 param, pcaif graph experiment's "
                                         "run-time changes); false saves their share of each step's CPU "
                                         "(scripts/bench_graph.py --no-param-services)")
    publisher_events: bool = parameter(False, "rclpy's default QoS-event handlers on every publisher and "
                                       "subscription (each is one more waitable per wake-up); false: only the "
                                       "incompatible-QoS warning of the subscriptions")
    clock: str = parameter("lockstep", "lockstep: every step waits for its inputs (exact parity with the core); "
                           "realtime: the steps follow the wall clock at the arm's step_period, the body never "
                           "waits, a step whose inputs come after its deadline (the next step's stamp) is missed: "
                           "counted, on /diagnostics, the body holds its last command (all four nodes alike)",
                           choices=("lockstep", "realtime"))
    thread_priority: int = parameter(50, "clock realtime: SCHED_FIFO priority (1-99) of every thread of the node's "
                                     "process, as ros2_control's controller_manager runs its loop (the same default); "
                                     "0: the OS's default scheduler. When the OS refuses (no CAP_SYS_NICE, ulimit -r), "
                                     "the node warns naming what failed and runs on (pcaif_ros/realtime_scheduling.py)",
                                     lo=0, hi=99)
    lock_memory: bool = parameter(False, "clock realtime: lock the process's memory in RAM (mlockall), so that no step "
                                  "waits for a page fault; refused by the OS: a warning")
    cpu_affinity: str = parameter("", "the CPUs the node's process may run on, comma-separated ('1', '0,1'), in "
                                  "both clocks; empty: all it has (pcaif graph run fills it in the lockstep: "
                                  "--cpu-affinity); refused by the OS: a warning")
    profile_dir: str = parameter("", "write the cProfile of the node's spin to PROFILE_DIR/<node>.prof on shutdown "
                                 "(scripts/bench_graph.py --profile); empty: no profile")


@dataclass(frozen=True)
class PCRNNNodeParameters(NodeParameters):
    model: str = parameter("", "model file (.npz); empty: the shipped model that knows `letters`", dynamic=True)
    letters: str = parameter("", f"letters this node must know ('abc', 'a,d,z', 'all'); with an empty `model`: the "
                             f"shipped {SHIPPED_LETTERS} model when they are all among {', '.join(SHIPPED_LETTERS)} "
                             "(or none is given), else the 20-letter one")
    schedule: str = parameter("online", "learning schedule in mode 'learn': online (every step) or episode",
                              choices=("online", "episode"))
    timeout: float = parameter(2.0, "seconds to wait for a step's target before aborting the episode", lo=0.0,
                               hi=3600.0, open_low=True)
    save_model: str = parameter("", "write the learned model here on shutdown (mode 'learn')")
