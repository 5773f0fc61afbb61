"""The graph's topic table: the single source of truth for the nodes, the README table, the
``pcaif graph`` launcher and the bag tools.

Names are relative (no leading slash): they resolve under the nodes' namespace (``/pcaif`` by
default with ``pcaif graph run``), so ``--ros-args -r __ns:=/left`` or per-topic remapping works.

Message types are standard ones only (std_msgs, geometry_msgs, sensor_msgs, visualization_msgs,
diagnostic_msgs):

- ros2_control's two topics keep their own types: ``joint_states`` (sensor_msgs/JointState with
  name, position, velocity and effort) and ``forward_position_controller/commands``
  (std_msgs/Float64MultiArray, joint positions θ, no header);

- planar quantities (points and differences in the visual plane) are ``geometry_msgs/PointStamped``
  with z = 0 and ``header.frame_id`` = :data:`FRAME_ID`;
- joint-space vectors, hidden causes and stamped scalars are ``sensor_msgs/JointState``: the
  header stamp, one ``name`` per component (joint names, the model's letters, or the scalar's
  name) and the float64 values in ``position`` (``velocity`` and ``effort`` stay empty). It is the
  standard stamped, named float64 vector that PlotJuggler and Foxglove plot per name;
- episode control and status are ``std_msgs/String`` (status and begin carry one JSON object).

Lockstep: every message of step t of an episode carries the same ``header.stamp``,
stamp0 + t·dt, where the arm simulator (the owner of time) chose stamp0 and dt and announced them
on ``episode/begin``. The arm's ``arm/disturbance`` (pₜ) is the tick that gates step t.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Topic",
    "TOPICS",
    "BY_KEY",
    "FRAME_ID",
    "DEFAULT_NAMESPACE",
    "JOINT_NAMES",
    "topic",
    "published_by",
    "resolve",
    "graph_topics",
    "step_topics",
    "markdown_table",
    "Action",
    "WRITE",
    "ACTIONS",
]

FRAME_ID = "canvas"  # the visual plane in which letters are written (arm base at (−6, −6))
DEFAULT_NAMESPACE = "/pcaif"
JOINT_NAMES = ("shoulder", "elbow", "wrist")  # the 3-DoF arm; more links → joint3, joint4, …


@dataclass(frozen=True)
class Topic:
    key: str  # short identifier used in code and in traces
    name: str  # relative topic name
    type: str  # ROS type, "pkg/msg/Name"
    publisher: str  # node that publishes it
    subscribers: tuple[str, ...]  # nodes (and tools) that subscribe
    symbol: str  # the paper's symbol
    meaning: str
    trace: str | None = None  # the signal's name in pcaif_model.episode.TRACE_SIGNALS, if any
    per_step: bool = True  # one message per step of an episode (False: per episode / event)
    event: bool = False  # an episode event (start, begin, status): pcaif_ros.qos.EVENT_QOS, else STEP_QOS
    stamped: bool = True  # the message has a header stamped with its step (False: ros2_control's commands)

    @property
    def pkg(self) -> str:
        return self.type.split("/")[0]

    @property
    def msg(self) -> str:
        return self.type.split("/")[-1]


POINT = "geometry_msgs/msg/PointStamped"
JSTATE = "sensor_msgs/msg/JointState"
STRING = "std_msgs/msg/String"
MARKER = "visualization_msgs/msg/Marker"
FLOATS = "std_msgs/msg/Float64MultiArray"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"

V, M, A, C, R = "visual_pcrnn", "motor_pcrnn", "arm_sim", "aif_controller", "graph runner"

TOPICS: tuple[Topic, ...] = (
    # -- episodes --------------------------------------------------------------------------------
    Topic("start", "episode/start", STRING, R, (A,), "",
          "starts an episode: the letter, optionally followed by the episode index and the runner's run id "
          "(\"b\", \"b 4\" or \"b 4 run=ID\"), and steps=N for an episode of N steps; the index seeds the "
          "perturbation; an arm with a run_id acts only on starts carrying it", per_step=False, event=True),
    Topic("cancel", "episode/cancel", STRING, R, (A,), "",
          "cancels a running episode: its index, optionally the run id (\"4\" or \"4 run=ID\"); the arm aborts it "
          "(an aborted status with reason 'cancelled')", per_step=False, event=True),
    Topic("begin", "episode/begin", STRING, A, (V, M, C, R), "",
          "the arm announces the episode it starts: JSON {episode, letter, steps, stamp0_ns, dt_ns, run_id}; "
          "step t of the episode is stamped stamp0 + t·dt", per_step=False, event=True),
    Topic("status", "episode/status", STRING, f"{A}, {V}, {M}, {C}", (R,), "",
          "JSON events {node, event, wall_ns, run_id, ...}: begin / done / summary / aborted (with the reason) / "
          "error / rejected / parameters (run-time changes) / endpoints (matched peers); wall_ns: the node's "
          "system clock; defined in pcaif_ros/status.py", per_step=False, event=True),
    # -- visual PC-RNN ------------------------------------------------------------------------------
    Topic("o_v", "visual/prediction", POINT, V, (C,), "oᵛₜ",
          "visual prediction, prior of the visual PC-RNN (the visual→motor pathway starts here)", "o_v"),
    Topic("eps_v", "visual/error", POINT, V, (), "εᵛₜ", "visual prediction error oᵛₜ − target", "eps_v"),
    Topic("c_v", "visual/causes", JSTATE, V, (), "cᵛₜ",
          "visual hidden causes after the posterior, one name per letter", "c_v"),
    Topic("recognized", "visual/recognized", JSTATE, V, (), "argmax cᵛₜ",
          "the letter the visual PC-RNN believes it sees: name = the letter of the largest cause, "
          "position = that cause (its probability in mode 'infer')"),
    Topic("visual_marker", "visual/prediction_marker", MARKER, V, (), "oᵛ₀..ₜ",
          "LINE_STRIP of the visual prediction so far in the episode (RViz / Foxglove)"),
    Topic("teacher", "visual/teacher", POINT, "bag / teacher", (V,), "x*ₜ",
          "demonstration used as the visual target when visual_pcrnn's target_source is 'teacher'"),
    # -- motor PC-RNN -------------------------------------------------------------------------------
    Topic("m", "motor/prediction", JSTATE, M, (C,), "mₜ", "motor prediction, prior of the motor PC-RNN", "m"),
    Topic("m_star", "motor/target", JSTATE, C, (M, A), "m*ₜ",
          "corrected motor command: the motor PC-RNN's target and the command the arm executes "
          "(end of the visual→motor pathway)", "m_star"),
    Topic("eps_m", "motor/error", JSTATE, M, (), "εᵐₜ", "motor prediction error mₜ − m*ₜ", "eps_m"),
    Topic("c_m", "motor/causes", JSTATE, M, (), "cᵐₜ", "motor hidden causes after the posterior", "c_m"),
    # -- controller ---------------------------------------------------------------------------------
    Topic("o_m", "controller/motor_prediction", POINT, C, (), "oᵐₜ",
          "motor prediction seen through the forward model, f(mₜ + pₜ)", "o_m"),
    Topic("visual_target", "visual/target", POINT, C, (V,), "T⁻¹(oᵐₜ)",
          "oᵐₜ in the visual model's frame: the visual PC-RNN's target (the motor→visual pathway)"),
    Topic("goal", "controller/goal", POINT, C, (R,), "T(oᵛₜ)",
          "visual prediction after the scaling / rotation of the experiments: the controller's goal", "goal"),
    Topic("error", "controller/sensory_error", POINT, C, (), "eₜ", "sensory prediction error oᵐₜ − T(oᵛₜ)", "error"),
    Topic("error_sq", "controller/sensory_error_sq", JSTATE, C, (R,), "‖eₜ‖²",
          "squared norm of the sensory error (free-energy proxy); name 'error_sq'", "error_sq"),
    Topic("active", "controller/control_active", JSTATE, C, (), "",
          "intermittent control fired this step (1) or not (0); name 'active'", "active"),
    Topic("precision", "controller/precision", JSTATE, C, (), "Πₜ",
          "precisions (inverse variances) of the sensory, visual and motor errors before step t, names "
          "sensory_x … motor_y (pcaif_model/precision.py)", "precision"),
    Topic("trust", "controller/pathway_weights", JSTATE, C, (), "w_v, w_m",
          "trust of the visual→motor and the motor→visual pathway from those precisions (applied with weighting "
          "'precision'), names visual_to_motor, motor_to_visual", "trust"),
    # -- arm ----------------------------------------------------------------------------------------
    Topic("p", "arm/disturbance", JSTATE, A, (C,), "pₜ",
          "disturbance added to the motor output (0 for t ≤ t₀); the step tick: the arm sends p_t+1 "
          "once it has executed m*ₜ", "p"),
    Topic("joints", "arm/joint_states", JSTATE, A, (), "θₜ", "executed joint angles (rad)", "joints"),
    Topic("pen", "arm/pen", POINT, A, (C, R), "f(uₜ)", "pen position of the executed command (the controller "
          "subscribes when its forward_model is learned, and learns f̂ from it)", "pen"),
    Topic("pen_measured", "arm/pen_measured", POINT, A, (C,), "yₛ = f(uₛ) + σξₛ",
          "the pen as a sensor reads it: noise N(0, σ²) (sensor_sigma, seeded by [sensor_seed, episode]), "
          "published sensor_delay = k steps late, at step s + k, stamped with step s it belongs to (the "
          "controller's sensory error with sensory_source measured; it subscribes only then)", per_step=False),
    Topic("pen_marker", "arm/pen_trace", MARKER, A, (), "f(u₀..ₜ)", "LINE_STRIP of what the arm wrote so far"),
    # -- ros2_control's topics (joint_state_broadcaster, forward_command_controller) -------------------
    Topic("joint_states", "joint_states", JSTATE, A, (C,), "θₜ, θ̇ₜ, τₜ",
          "ros2_control's joint_state_broadcaster topic: the body's joints after step t, name, position (rad), "
          "velocity (rad/s) and effort (N·m) (the kinematic body: the change of θ over the step period, effort 0), "
          "stamped with step t's stamp, and the body at rest at each episode's begin, stamped one step period "
          "before step 0 (real time: at each boundary, at the control rate and at rest, stamped with the body's "
          "clock); the controller subscribes when its forward_model is dynamics", per_step=False),
    Topic("commands", "forward_position_controller/commands", FLOATS, C, (), "θ(m*ₜ)",
          "ros2_control's forward_command_controller topic: the joint position set-points θ = offset + "
          "s·tanh(m*ₜ) (rad, in the joints' order) of the command m*ₜ, for a body behind ros2_control; no "
          "header: one message per step, in step order", stamped=False),
    # -- real time (clock realtime) -------------------------------------------------------------------
    Topic("diagnostics", "/diagnostics", DIAGNOSTICS, f"{A}, {V}, {M}, {C}", (R,), "",
          "clock realtime: the ROS convention's diagnostics (absolute name, not under the namespace): the arm's "
          "status 'arm_sim: step deadlines' per step (values episode, step, latency_ms from the step's tick "
          "with the measured state to its command, missed 0/1, misses, late_commands; level WARN on a miss), "
          "and each network node's and the controller's '<node>: step deadlines' at the end of each episode "
          "(values episode, steps, misses; WARN when some were missed)", per_step=False),
)



@dataclass(frozen=True)
class Action:
    """An action of the graph (relative name, resolved under the namespace like the topics)."""

    name: str
    type: str  # "pkg/action/Name"
    server: str
    meaning: str

    @property
    def feedback_topic(self) -> str:
        """The relative name of its feedback topic (what a recorder or a live view reads)."""
        return f"{self.name}/_action/feedback"

    @property
    def feedback_type(self) -> str:
        return f"{self.type}_FeedbackMessage"


WRITE = Action("write", "pcaif_interfaces/action/WriteLetter", "episode_server",
               "write one letter: an episode (goal: letter, steps, episode, recognise; feedback per step: step, ‖eₜ‖, "
               "recognised letter and probability; result: tracking error, recognised letter, probability, first "
               "right step, aborted reason); the server drives episode/start and episode/cancel")
ACTIONS: tuple[Action, ...] = (WRITE,)

BY_KEY: dict[str, Topic] = {t.key: t for t in TOPICS}
assert len(BY_KEY) == len(TOPICS), "duplicate topic keys"


def topic(key: str) -> Topic:
    try:
        return BY_KEY[key]
    except KeyError:
        raise KeyError(f"unknown topic key {key!r}; known: {', '.join(BY_KEY)}") from None


def published_by(node: str) -> list[Topic]:
    """The topics a node of the graph publishes (``A``, ``C``, …: its name in the table)."""
    return [t for t in TOPICS if node in (p.strip() for p in t.publisher.split(","))]


def resolve(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """Absolute name of a relative topic under ``namespace`` ('/pcaif' + 'arm/pen' → '/pcaif/arm/pen')."""
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"


def graph_topics(namespace: str = DEFAULT_NAMESPACE, include_teacher: bool = False) -> list[tuple[str, str]]:
    """(absolute name, type) of every topic the graph publishes (the teacher stream is an input
    published by a bag or a teacher, left out unless asked)."""
    return [(resolve(t.name, namespace), t.type) for t in TOPICS if include_teacher or t.key != "teacher"]


def step_topics() -> list[Topic]:
    """Topics with one message per step whose stamps are the step's stamp."""
    return [t for t in TOPICS if t.per_step and t.stamped and t.key != "teacher"]


def markdown_table() -> str:
    rows = ["| topic | type | publisher → subscribers | symbol | meaning |", "|---|---|---|---|---|"]
    for t in TOPICS:
        subs = ", ".join(t.subscribers) if t.subscribers else "(observers)"
        rows.append(f"| `{t.name}` | `{t.type}` | {t.publisher} → {subs} | {t.symbol} | {t.meaning} |")
    return "\n".join(rows)
