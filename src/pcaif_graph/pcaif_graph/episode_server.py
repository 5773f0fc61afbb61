"""episode_server node: the graph's ``write`` action (``pcaif_interfaces/action/WriteLetter``).

A goal is one episode. The server checks it (a letter the graph's models know, steps > 0, with
``recognise`` a visual node in mode infer, a graph that is up), then drives the topic protocol the
four nodes speak: it publishes ``episode/start`` (letter, episode index, run id, steps), follows
the arm's ``episode/begin`` for the episode's stamps, sends one feedback per step once the
controller's ‖eₜ‖² and the visual causes of that step have arrived (a step whose numbers have not
come ``FEEDBACK_GRACE_S`` after the episode finished is left out, with a warning), and ends with the result
(:mod:`pcaif_graph.write_episode` makes both; the result's ``feedback_sent`` says how many
feedback messages were sent, and the client holds the result back until that many arrived,
:mod:`pcaif_ros.goal_feedback`). A cancel publishes ``episode/cancel``; the arm aborts the
episode and the goal ends cancelled. A goal the graph cannot run is accepted and aborted at once with the
reason in ``aborted_reason`` (a rejection could not say why). One goal runs at a time; another
one meanwhile is aborted naming the running one.

The topic protocol stays what lockstep replay and bags use; this node is a client of it, as the
runner is (``pcaif graph run`` sends its episodes as goals to this server).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from rclpy.utilities import get_default_context
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from pcaif_graph.write_episode import (
    FEEDBACK_GRACE_S,
    WriteEpisode,
    empty_result,
    goal_problem,
)
from pcaif_interfaces.action import WriteLetter
from pcaif_model.parameters import parameter
from pcaif_model.preprocessing import parse_letters
from pcaif_ros import topics
from pcaif_ros.convert import stamp_ns
from pcaif_ros.episodes import CancelRequest, EpisodeInfo, StartRequest, check_run_id
from pcaif_ros.params import Params, StartupError
from pcaif_ros.process import STOP_PARENT, RosProcess
from pcaif_ros.qos import EVENT_QOS, FEEDBACK_QOS, STEP_QOS
from pcaif_ros.status import StatusError, StatusMessage

__all__ = ["ACTION_NAME", "EpisodeServer", "EpisodeServerParameters", "main"]

ACTION_NAME = topics.WRITE.name  # relative: <namespace>/write
POLL_S = 0.01


@dataclass(frozen=True)
class EpisodeServerParameters:
    run_id: str = parameter("", "run id of the graph's nodes: starts carry it, events of other runs are ignored ('' for "
                            "nodes started without one)")
    letters: str = parameter("", "letters the graph's models know ('abc', 'a,d,z', 'all'; goals for others are "
                             "refused); '': any letter of the data set (the motor node then refuses those it does not "
                             "know)")
    ready_timeout: float = parameter(10.0, "seconds a goal waits for the graph to be up (an arm, a controller and a "
                                     "visual node matched) before it is aborted", lo=0.0, hi=3600.0, open_low=True)
    episode_timeout: float = parameter(30.0, "seconds an episode may take before its goal is aborted", lo=0.0,
                                       hi=86400.0, open_low=True)


class EpisodeServer(Node):
    node_name = "episode_server"

    def __init__(self) -> None:
        super().__init__(self.node_name)
        P = Params(self)
        v = P.read(EpisodeServerParameters)
        self.run_id = v.run_id
        self.letters = ""
        try:
            self.letters = "".join(parse_letters(v.letters)) if v.letters.strip() else ""
        except ValueError as exc:
            P.fail("letters", str(exc))
        self.ready_timeout, self.episode_timeout = v.ready_timeout, v.episode_timeout
        try:
            check_run_id(self.run_id)
        except ValueError as exc:
            P.fail("run_id", str(exc))
        P.check()
        group = ReentrantCallbackGroup()
        self._lock = threading.Lock()
        self._busy = threading.Lock()  # held by the running goal
        self._ep: WriteEpisode | None = None
        self.stopping = threading.Event()  # set on shutdown: a running goal ends at once
        self.pub_start = self.create_publisher(String, topics.topic("start").name, EVENT_QOS)
        self.pub_cancel = self.create_publisher(String, topics.topic("cancel").name, EVENT_QOS)
        self.sub_begin = self.create_subscription(String, topics.topic("begin").name, self._on_begin, EVENT_QOS,
                                                  callback_group=group)
        self.sub_status = self.create_subscription(String, topics.topic("status").name, self._on_status, EVENT_QOS,
                                                   callback_group=group)
        self.sub_error = self.create_subscription(JointState, topics.topic("error_sq").name, self._on_error_sq,
                                                  STEP_QOS, callback_group=group)
        self.sub_causes = self.create_subscription(JointState, topics.topic("c_v").name, self._on_causes, STEP_QOS,
                                                   callback_group=group)
        self._visual_params = AsyncParameterClient(self, "visual_pcrnn")
        self.server = ActionServer(self, WriteLetter, ACTION_NAME, execute_callback=self._execute,
                                   goal_callback=lambda goal: GoalResponse.ACCEPT,
                                   cancel_callback=lambda handle: CancelResponse.ACCEPT, callback_group=group,
                                   feedback_pub_qos_profile=FEEDBACK_QOS)
        self.get_logger().info(f"serving {self.resolve_topic_name(ACTION_NAME)} (pcaif_interfaces/action/WriteLetter)"
                               f"; letters {self.letters or 'any'}")

    # -- what the graph publishes ------------------------------------------------------------------
    def _on_begin(self, msg: String) -> None:
        try:
            info = EpisodeInfo.from_json(msg.data)
        except ValueError:
            return
        with self._lock:
            if self._ep is not None:
                self._ep.on_begin(info, self.run_id)

    def _on_status(self, msg: String) -> None:
        try:
            ev = StatusMessage.from_json(msg.data)
        except StatusError:
            return
        with self._lock:
            if self._ep is not None:
                self._ep.on_status(ev, self.run_id)

    def _on_error_sq(self, msg: JointState) -> None:
        with self._lock:
            if self._ep is not None and len(msg.position):
                self._ep.error_sq[stamp_ns(msg.header.stamp)] = float(msg.position[0])

    def _on_causes(self, msg: JointState) -> None:
        with self._lock:
            if self._ep is not None:
                self._ep.causes[stamp_ns(msg.header.stamp)] = (list(msg.name), [float(v) for v in msg.position])

    # -- goals ---------------------------------------------------------------------------------------
    def _graph_missing(self) -> list[str]:
        """What of the graph this server has not matched yet (empty: it is up)."""
        missing = []
        # every reader of episode/start seen (the arm, a recorder, a live view) has matched, so none misses a start
        readers = max(1, self.count_subscribers(self.pub_start.topic_name))
        if self.pub_start.get_subscription_count() < readers:
            missing.append(f"{self.pub_start.get_subscription_count()} of {readers} readers of {self.pub_start.topic_name} "
                           "matched (is arm_sim running?)")
        for sub, who in ((self.sub_begin, "arm"), (self.sub_error, "controller"), (self.sub_causes, "visual node")):
            if sub.get_publisher_count() < 1:
                missing.append(f"no {who} writes {sub.topic_name}")
        return missing

    def _visual_mode(self, timeout: float) -> str:
        """The visual node's ``mode`` parameter ('' if it does not answer within ``timeout`` s)."""
        if not self._visual_params.wait_for_services(timeout_sec=timeout):
            return ""
        future = self._visual_params.get_parameters(["mode"])
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(POLL_S)
        return str(future.result().values[0].string_value) if future.done() else ""

    def _execute(self, handle: ServerGoalHandle) -> WriteLetter.Result:
        goal = handle.request
        if not self._busy.acquire(blocking=False):
            with self._lock:
                ep = self._ep
            running = f"episode {ep.info.episode} ('{ep.letter}')" if ep is not None and ep.info else "another goal"
            return self._end(handle, None, f"goal refused: {running} is running (one goal at a time)")
        try:
            return self._run(handle, goal)
        finally:
            with self._lock:
                self._ep = None
            self._busy.release()

    def _run(self, handle: ServerGoalHandle, goal: WriteLetter.Goal) -> WriteLetter.Result:
        problem = goal_problem(goal, self.letters)
        if problem:
            return self._end(handle, None, f"goal refused: {problem}")
        deadline = time.monotonic() + self.ready_timeout
        while self._graph_missing():
            if self.stopping.is_set():
                return self._end(handle, None, "the episode server is shutting down")
            if time.monotonic() > deadline:
                return self._end(handle, None, f"goal refused: the graph in {self.get_namespace()} is not up after "
                                 f"{self.ready_timeout} s ({'; '.join(self._graph_missing())})")
            time.sleep(POLL_S)
        if goal.recognise:
            mode = self._visual_mode(min(5.0, self.ready_timeout))
            if mode != "infer":
                why = f"runs in mode {mode!r}" if mode else "does not answer on its parameter services"
                return self._end(handle, None, f"goal refused: recognise needs the visual node in mode 'infer'; it {why} "
                                 "(pcaif graph run --recognize, or -p mode:=infer)")
        ep = WriteEpisode(goal.letter)
        with self._lock:
            self._ep = ep
        episode = None if goal.episode < 0 else int(goal.episode)
        self.pub_start.publish(String(data=StartRequest(goal.letter, episode, self.run_id, int(goal.steps)).to_text()))
        t0 = time.monotonic()
        cancelled_at = finished_at = None
        while True:
            with self._lock:
                info, aborted, finished = ep.info, ep.aborted, ep.finished
            self._feed(handle, ep)
            if handle.is_cancel_requested and cancelled_at is None:
                cancelled_at = time.monotonic()
                if info is not None:
                    self.pub_cancel.publish(String(data=CancelRequest(info.episode, self.run_id).to_text()))
            if cancelled_at is not None and (aborted or info is None or time.monotonic() - cancelled_at > 2.0):
                return self._end(handle, ep, aborted or "cancelled before the arm began the episode", cancel=True)
            if aborted:
                return self._end(handle, ep, aborted)
            if self.stopping.is_set() or not self.context.ok():
                return self._end(handle, ep, "the episode server is shutting down")
            if finished and info is not None:
                finished_at = finished_at if finished_at is not None else time.monotonic()
                if ep.fed < info.steps and time.monotonic() - finished_at > FEEDBACK_GRACE_S:
                    self._feed(handle, ep, give_up=True)
                    if ep.skipped:  # (none if the last numbers came in just now)
                        self.get_logger().warning(f"episode {info.episode}: no sensory error or causes for step(s) "
                                                  f"{ep.skipped} within {FEEDBACK_GRACE_S:g} s of its end: their "
                                                  "feedback is left out")
                if ep.fed == info.steps:
                    return self._end(handle, ep, "")
            if time.monotonic() - t0 > self.episode_timeout:
                if info is not None:
                    self.pub_cancel.publish(String(data=CancelRequest(info.episode, self.run_id).to_text()))
                return self._end(handle, ep, f"the episode did not finish within {self.episode_timeout} s "
                                 f"({'no begin from the arm' if info is None else f'{ep.fed} of {info.steps} steps'})")
            time.sleep(POLL_S)

    def _feed(self, handle: ServerGoalHandle, ep: WriteEpisode, give_up: bool = False) -> None:
        """Feedback for every next step whose ‖eₜ‖² and causes have arrived, in step order
        (``give_up``: past the steps whose numbers will not come)."""
        while True:
            with self._lock:
                fb = ep.next_feedback(give_up)
            if fb is None:
                return
            handle.publish_feedback(fb)

    def _end(self, handle: ServerGoalHandle, ep: WriteEpisode | None, reason: str,
             cancel: bool = False) -> WriteLetter.Result:
        if ep is None:
            result = empty_result(reason)
        else:
            with self._lock:
                result = ep.result(reason)
        try:
            if cancel:
                handle.canceled()
            elif reason:
                handle.abort()
            else:
                handle.succeed()
        except Exception as exc:  # reported with its reason  # noqa: BLE001
            self.get_logger().warning(f"goal '{handle.request.letter}' could not be ended ({exc})")
            return result
        if reason:
            self.get_logger().warning(f"goal '{handle.request.letter}' {'cancelled' if cancel else 'aborted'}: {reason}")
        else:
            self.get_logger().info(f"episode {result.episode} '{handle.request.letter}': {result.steps} steps, tracking "
                                   f"error {result.tracking_error:.4f}, recognised '{result.recognized}' "
                                   f"(p = {result.recognized_prob:.2f})")
        return result


def main(args: list[str] | None = None) -> int:
    """Serve until Ctrl-C / SIGTERM / the graph runner that started it is gone (exit 0); exit 2 on
    bad parameters (the reason is logged). One process harness (:mod:`pcaif_ros.process`) with a
    multi-threaded executor: a goal waits for its episode while the topics keep coming."""
    proc = RosProcess(args, context=get_default_context(),
                      executor=lambda context: MultiThreadedExecutor(num_threads=3, context=context))
    node = None
    code = 0
    try:
        node = proc.add(EpisodeServer())
        why = proc.spin()
        if why == STOP_PARENT:
            node.get_logger().warning("the graph runner that started this server is gone: shutting down")
    except StartupError as exc:
        rclpy.logging.get_logger(EpisodeServer.node_name).error(f"refusing to start: {exc}")
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.stopping.set()
        proc.close()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
