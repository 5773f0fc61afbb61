"""The ros2 CLI stand-in (scripts/ros2) used as a ROS user would while the nodes run: the four
nodes started with `ros2 run`, an episode started with `ros2 topic pub --once`, its sensory error
read with `ros2 topic echo` and compared with the in-process core; `topic hz`, `topic info -v`,
`node list`, `node info`, `interface show` against the running graph; bad input."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager, suppress
from pathlib import Path

import numpy as np
import pytest
import yaml

from graph_util import domain_id, reference

ROOT = Path(__file__).resolve().parents[1]
ROS2 = str(ROOT / "scripts" / "ros2")
INSTALL = ROOT / "ros_ws" / "install"
MODELS = ROOT / "models"
NS = "/pcaif"
STEPS, RATE = 100, 40.0  # the arm paces the episode at 40 Hz: 2.5 s, long enough for `topic hz`
NODES = ("visual_pcrnn", "motor_pcrnn", "aif_controller", "arm_sim")
SLACK = {"timeout": 10.0}  # a loaded machine must not abort the episode
PARAMS = {  # both pathways, causes inferred, scaling, rotation, perturbation: every number matters
    "visual_pcrnn": {"model": str(MODELS / "visual_abc.npz"), "mode": "infer", "inference": "gradient", "alpha_h": 0.05, "alpha_c": 0.5,
                     **SLACK},
    "motor_pcrnn": {"model": str(MODELS / "motor_abc.npz"), "alpha_h": 0.01, **SLACK},
    "aif_controller": {"alpha_m": 0.03, "scale": 0.8, "rotation": 0.3, "timeout": 8.0},
    "arm_sim": {"steps": STEPS, "sigma2": 0.4, "t0": 5, "seed": 7, "rate": RATE, **SLACK},
}


def ros2(env, *args, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([ROS2, *args], env=env, capture_output=True, text=True, timeout=timeout)


def _stop(proc: subprocess.Popen, sig=signal.SIGINT, wait=10.0) -> None:
    """Signal the process group (its own session), then kill what is left."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=wait)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    if proc.poll() is None:
        with suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


@contextmanager
def background(env, *args):
    """A `scripts/ros2 ...` process in its own session, stopped whatever happens."""
    proc = subprocess.Popen([ROS2, *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        yield proc
    finally:
        _stop(proc)


class Lines:
    """A background process's stdout read line by line as it comes (a thread), so a test can wait for output."""

    def __init__(self, proc: subprocess.Popen):
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc.stdout,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.lines.append(line)

    def count(self, pattern: str) -> int:
        return sum(1 for line in list(self.lines) if re.search(pattern, line))

    def text(self) -> str:
        """Everything it printed: call once the process has ended."""
        self._thread.join(timeout=10)
        return "".join(self.lines)


def poll(what, check, timeout=60.0):
    """Call check() until it returns something true; fail with `what` and the last value."""
    deadline = time.monotonic() + timeout
    while True:
        got = check()
        if got:
            return got
        assert time.monotonic() < deadline, f"{what}: {got!r}"
        time.sleep(0.3)


def _arg(value) -> str:
    return repr(value) if isinstance(value, float) else str(value).lower() if isinstance(value, bool) else str(value)


class Observer:
    """A participant of the test's domain that lives as long as the graph (what the ros2 daemon is to
    the real CLI): the test waits for the CLI's listeners through it, as a fresh CLI process may
    need seconds on a loaded machine to discover another fresh one."""

    def __init__(self, domain: int) -> None:
        import rclpy

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("_test_observer", context=self.context)

    def subscribers(self, topic: str) -> int:
        return self.node.count_subscribers(topic)

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """The four nodes started as a user would: `ros2 run <pkg> <exe> --ros-args -r __ns:=/pcaif
    --params-file <installed config> -p name:=value ...`, up when `ros2 node list` names them."""
    built = subprocess.run([str(ROOT / "scripts" / "build_ws.sh")], capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stderr
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    logs = tmp_path_factory.mktemp("ros2_cli_logs")
    procs = {}
    observer = Observer(int(env["ROS_DOMAIN_ID"]))
    try:
        for name in NODES:
            pkg = f"{name}_node"
            argv = [ROS2, "run", pkg, pkg, "--ros-args", "-r", f"__ns:={NS}",
                    "--params-file", str(INSTALL / pkg / "share" / pkg / "config" / f"{name}.yaml")]
            for key, value in PARAMS[name].items():
                argv += ["-p", f"{key}:={_arg(value)}"]
            with open(logs / f"{name}.log", "w") as log:
                procs[name] = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                               start_new_session=True)

        def up():
            dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
            assert not dead, f"nodes died: {dead}; {[(logs / f'{n}.log').read_text() for n in dead]}"
            listed = ros2(env, "node", "list").stdout.split()
            return listed if listed == sorted(f"{NS}/{n}" for n in NODES) else None

        poll("the four nodes in `ros2 node list`", up)
        yield env, observer
    finally:
        observer.close()
        for proc in procs.values():
            _stop(proc)


@pytest.mark.graph
def test_an_episode_started_with_topic_pub_matches_the_core(graph):
    env, observer = graph
    errors_topic, tick_topic = f"{NS}/controller/sensory_error_sq", f"{NS}/arm/disturbance"
    with background(env, "topic", "echo", errors_topic, "-n", str(STEPS), "--timeout", "90") as echo, \
            background(env, "topic", "hz", tick_topic) as hz:
        hz_out = Lines(hz)
        # both listeners subscribed before the episode starts (the controller also subscribes the tick)
        poll("echo subscribed", lambda: observer.subscribers(errors_topic) == 1)
        poll("hz subscribed", lambda: observer.subscribers(tick_topic) == 2)
        pub = ros2(env, "topic", "pub", "--once", f"{NS}/episode/start", "std_msgs/msg/String", "{data: a}")
        assert pub.returncode == 0, pub.stderr
        assert pub.stdout.splitlines()[-3:] == ["publisher: beginning loop",
                                                "publishing #1: std_msgs.msg.String(data='a')", ""], pub.stdout
        out, err = echo.communicate(timeout=90)
        assert echo.returncode == 0, err
        poll("an hz report", lambda: hz_out.count(r"window: ") >= 1 or hz.poll() is not None)
        _stop(hz)
        rates = hz_out.text()
    docs = [yaml.safe_load(d) for d in out.split("---\n") if d.strip()]
    assert len(docs) == STEPS and all(d["name"] == ["error_sq"] for d in docs)
    stamps = [d["header"]["stamp"]["sec"] * 10**9 + d["header"]["stamp"]["nanosec"] for d in docs]
    assert stamps == sorted(stamps) and len(set(stamps)) == STEPS  # one message per step, in order
    got = np.array([d["position"][0] for d in docs])
    want = reference(PARAMS, ["a"], STEPS)[0]["error_sq"].astype(np.float64)  # episode 0: the first start
    assert float(np.max(np.abs(got - want))) <= 1e-9, np.max(np.abs(got - want))
    assert hz.returncode == int(signal.SIGINT)  # Ctrl-C, as ros2cli returns it
    reports = re.findall(r"average rate: (\d+\.\d{3})\n\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s "
                         r"window: (\d+)\n", rates)
    assert reports, rates
    for rate, window in reports:  # the arm's pacing; a loaded machine may run a little slow, never fast
        assert 0.6 * RATE < float(rate) < 1.1 * RATE and 0 < int(window) < STEPS, rates


def _sections(text: str) -> dict[str, list[str]]:
    """`ros2 node info` output: section title -> its '    name: type' lines."""
    out, current = {}, None
    for line in text.splitlines()[1:]:
        if line.startswith("  ") and line.endswith(":") and not line.startswith("    "):
            current = out.setdefault(line.strip()[:-1], [])
        elif line.strip():
            current.append(line.strip())
    return out


@pytest.mark.graph
def test_node_topic_and_interface_verbs_describe_the_running_graph(graph):
    from pcaif_ros import topics

    env, _ = graph
    # a publisher with QoS options and a node name (seen by topic info -v), its rate by topic hz --window,
    # running while the graph is looked at
    test_topic = "/cli_test/qos"
    with background(env, "topic", "pub", "-r", "10", "-n", "cli_pub", "--qos-reliability", "best_effort",
                    "--qos-durability", "transient_local", "--qos-depth", "7", test_topic, "std_msgs/msg/String",
                    "data: hello") as pub, background(env, "topic", "hz", test_topic, "--window", "5") as hz:
        hz_out = Lines(hz)
        # node list: the four nodes and the named publisher (the CLI's own nodes are hidden), -c counts them
        names = sorted([f"{NS}/{n}" for n in NODES] + ["/cli_pub"])
        # node info: exactly the controller's topics of the project's topic table, plus the parameter services
        ctl = f"{NS}/aif_controller"
        table = {f"{topics.resolve(t.name, NS)}: {t.type}" for t in topics.TOPICS if "aif_controller" in t.publisher.split(", ")}
        # (the arm's pen and its sensor reading only with a learned forward model / the measured error, the
        # joint states only with the forward model through the dynamics)
        subs = {f"{topics.resolve(t.name, NS)}: {t.type}" for t in topics.TOPICS
                if "aif_controller" in t.subscribers and t.key not in ("pen", "pen_measured", "joint_states")}
        service = f"{ctl}/set_parameters: rcl_interfaces/srv/SetParameters"

        def node_info():  # the node's endpoints are discovered one by one: until all are there
            r = ros2(env, "node", "info", ctl)
            s = _sections(r.stdout)
            complete = (r.returncode == 0 and table <= set(s.get("Publishers", []))
                        and subs <= set(s.get("Subscribers", [])) and service in s.get("Service Servers", []))
            return (r.stdout.splitlines()[0], s) if complete else None

        # topic info: m* from the controller to the motor RNN and the arm, on the step QoS
        target = f"{NS}/motor/target"
        want = ["Type: sensor_msgs/msg/JointState", "Publisher count: 1", "Subscription count: 2"]
        ends = {("aif_controller", "PUBLISHER"), ("motor_pcrnn", "SUBSCRIPTION"), ("arm_sim", "SUBSCRIPTION")}

        def verbose():
            v = ros2(env, "topic", "info", "-v", target).stdout
            blocks = [b for b in v.split("\n\n") if b.startswith("Node name:")]
            got = {(re.search(r"Node name: (\S+)", b)[1], re.search(r"Endpoint type: (\S+)", b)[1]) for b in blocks}
            counts = re.findall(r"^(Publisher|Subscription) count: (\d+)$", v, re.M)
            return blocks if got == ends and counts == [("Publisher", "1"), ("Subscription", "2")] else None

        def hidden_ones(listed):  # -a adds the hidden nodes: at least the CLI's own
            extra = [n for n in listed if n not in names]
            return extra if set(names) <= set(listed) and any(n.startswith("/_ros2cli_") for n in extra) else None

        def pub_endpoint():
            r = ros2(env, "topic", "info", "-v", test_topic)
            return r.stdout if "Node name: cli_pub" in r.stdout else None

        # no daemon: a call shows what it discovered in --spin-time, which may be less on a loaded
        # machine; so each is polled, all at once
        checks = {
            "node list": lambda: ros2(env, "node", "list").stdout.split() == names,
            "node list -c": lambda: ros2(env, "node", "list", "-c").stdout.strip() == "5",
            "node list -a": lambda: hidden_ones(ros2(env, "node", "list", "-a").stdout.split()),
            "node info": node_info,
            "topic info": lambda: ros2(env, "topic", "info", target).stdout.splitlines() == want,
            "topic info -v": verbose,
            "topic info -v of the CLI's publisher": pub_endpoint,
        }
        with ThreadPoolExecutor(len(checks)) as pool:
            futures = {what: pool.submit(poll, what, check) for what, check in checks.items()}
            got = {what: f.result() for what, f in futures.items()}

        assert all(n.rsplit("/", 1)[1].startswith("_") for n in got["node list -a"]), got["node list -a"]
        first, s = got["node info"]
        assert first == ctl
        assert list(s) == ["Subscribers", "Publishers", "Service Servers", "Service Clients", "Action Servers",
                           "Action Clients"]
        assert set(s["Subscribers"]) == subs
        assert set(s["Publishers"]) - table == {"/parameter_events: rcl_interfaces/msg/ParameterEvent",
                                                "/rosout: rcl_interfaces/msg/Log"}
        assert s["Action Servers"] == [] and s["Action Clients"] == []
        for b in got["topic info -v"]:
            assert f"Node namespace: {NS}\nTopic type: sensor_msgs/msg/JointState\n" in b
            assert re.search(r"Topic type hash: RIHS01_[0-9a-f]{64}\n", b), b
            assert re.search(r"GID: ([0-9a-f]{2}\.){15}[0-9a-f]{2}\n", b), b
            assert "  Reliability: RELIABLE\n" in b and "  Durability: VOLATILE\n" in b
            assert "  Liveliness: AUTOMATIC\n" in b and "  Lifespan: Infinite\n" in b, b
            # Fast DDS does not announce a remote endpoint's history: UNKNOWN, as with the real CLI
            assert re.search(r"  History \(Depth\): (UNKNOWN|KEEP_LAST \(10000\))\n", b), b
        info = got["topic info -v of the CLI's publisher"]
        assert "Endpoint type: PUBLISHER" in info and "Reliability: BEST_EFFORT" in info
        assert "Durability: TRANSIENT_LOCAL" in info
        # hz reports about once a second once it has found the publisher: wait for three reports
        poll("three hz reports", lambda: hz_out.count(r"window: ") >= 3 or hz.poll() is not None)
        assert hz.poll() is None and pub.poll() is None
        _stop(hz)
        _stop(pub)
        rates = hz_out.text()
        published = pub.stdout.read()
    assert "publisher: beginning loop\npublishing #1: std_msgs.msg.String(data='hello')\n" in published
    reports = re.findall(r"average rate: (\d+\.\d{3})\n.*window: (\d+)\n", rates)
    assert reports and all(w == "5" for _, w in reports), rates  # --window 5: the last 5 intervals
    assert 8.0 < float(np.median([float(r) for r, _ in reports])) < 12.5, rates  # -r 10 (a window of 5 is jittery)

    # interface show: the .msg text, nested types expanded with tabs, comments at the top level only
    s = ros2(env, "interface", "show", "std_msgs/msg/String").stdout
    assert s.startswith("# This was originally provided as an example message.\n") and s.endswith("\nstring data\n")
    assert ros2(env, "interface", "show", "--no-comments", "std_msgs/msg/String").stdout == "string data\n"
    p = ros2(env, "interface", "show", "geometry_msgs/msg/PointStamped").stdout
    assert "std_msgs/Header header\n\tbuiltin_interfaces/Time stamp\n\t\tint32 sec\n\t\tuint32 nanosec\n" \
           "\tstring frame_id\nPoint point\n\tfloat64 x\n\tfloat64 y\n\tfloat64 z\n" in p


@pytest.mark.graph
def test_topic_pub_times_fills_nested_fields_and_stamps(graph):
    """`-t 3 -r 10` waits for the echo's subscription, sends three messages; arrays, `header: auto`."""
    env, _ = graph
    topic = "/cli_test/joints"
    with background(env, "topic", "echo", topic, "sensor_msgs/msg/JointState", "-n", "3", "--timeout", "60") as echo:
        t0 = time.time()
        pub = ros2(env, "topic", "pub", "-t", "3", "-r", "10", topic, "sensor_msgs/msg/JointState",
                   "{header: auto, name: [shoulder, elbow], position: [1, 2.5]}")
        out, err = echo.communicate(timeout=60)
    assert pub.returncode == 0 and echo.returncode == 0, pub.stderr + err
    printed = re.findall(r"^publishing #(\d+): sensor_msgs\.msg\.JointState\(header=std_msgs\.msg\.Header\("
                         r"stamp=builtin_interfaces\.msg\.Time\(sec=[1-9]", pub.stdout, re.M)
    assert printed == ["1", "2", "3"], pub.stdout
    docs = [yaml.safe_load(d) for d in out.split("---\n") if d.strip()]
    assert len(docs) == 3 and all(d["name"] == ["shoulder", "elbow"] and d["position"] == [1.0, 2.5] for d in docs)
    stamps = [d["header"]["stamp"]["sec"] + d["header"]["stamp"]["nanosec"] * 1e-9 for d in docs]
    assert all(t0 - 5 < s < time.time() + 5 for s in stamps) and stamps == sorted(stamps) and stamps[0] < stamps[2]


ERRORS = [  # (arguments, exit status, the one line on stderr)
    (["topic", "pub", "--once", "/x", "std_msgs/msg/Nope", "{}"], 1, "The passed message type is invalid"),
    (["topic", "pub", "--once", "/x", "std_msgs/msg/String", "{data: [a"], 1,
     "The passed value is not valid YAML: expected ',' or ']', but got '<stream end>' (line 1, column 10)"),
    (["topic", "pub", "--once", "/x", "std_msgs/msg/String", "{foo: 1}"], 1,
     "Failed to populate field: 'String' object has no attribute 'foo'"),
    (["topic", "pub", "--once", "/x", "geometry_msgs/msg/Point", "{x: abc}"], 1,
     "Failed to populate field: could not convert string to float: 'abc'"),
    (["topic", "pub", "--once", "/x", "std_msgs/msg/String", "[1, 2]"], 1,
     "The passed value needs to be a dictionary in YAML format"),
    (["topic", "pub", "-t", "1", "--max-wait-time-secs", "0.3", "/x", "std_msgs/msg/String"], 1,
     "Timed out waiting for subscribers: Expected 1 subscribers but only got 0 subscribers"),
    (["topic", "info", "/no/such/topic"], 1, "Unknown topic '/no/such/topic'"),
    (["node", "info", "/pcaif/no_such_node"], 1, "Unable to find node '/pcaif/no_such_node'"),
    (["interface", "show", "nope_msgs/msg/X"], 1, "Unknown package 'nope_msgs'"),
    (["interface", "show", "std_msgs/String"], 1,
     "Invalid name 'std_msgs/String'. Expected three parts separated by '/'"),
]


@pytest.mark.graph
def test_bad_input_is_one_clear_line_and_a_nonzero_exit():
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    procs = [subprocess.Popen([ROS2, *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True) for args, _, _ in ERRORS]
    try:
        results = [p.communicate(timeout=60) for p in procs]
    finally:
        for p in procs:
            _stop(p, signal.SIGKILL)
    for (args, code, line), p, (out, err) in zip(ERRORS, procs, results):
        assert (p.returncode, err.splitlines()[-1:]) == (code, [line]), (args, out, err)
        assert "Traceback" not in err and len(err.splitlines()) == 1, (args, err)
    bad = ros2(env, "topic", "bogus")
    assert bad.returncode == 2 and "invalid choice: 'bogus'" in bad.stderr


def test_set_message_fields_follows_rosidl_runtime_py():
    from geometry_msgs.msg import PointStamped
    from visualization_msgs.msg import Marker

    from pcaif_ros2cli.message import parse_values, set_message_fields

    p = PointStamped()
    assert set_message_fields(p, parse_values("{header: {frame_id: canvas, stamp: {sec: 3}}, point: {x: 1}}")) == []
    assert (p.header.frame_id, p.header.stamp.sec, p.point.x, p.point.y) == ("canvas", 3, 1.0, 0.0)
    m = Marker()
    setters = set_message_fields(m, parse_values("{header: auto, points: [{x: 1}, {y: 2}], action: 2}"),
                                 expand_header_auto=True)
    assert [(q.x, q.y) for q in m.points] == [(1.0, 0.0), (0.0, 2.0)] and m.action == 2 and len(setters) == 1
    from builtin_interfaces.msg import Time

    setters[0](Time(sec=5))
    assert m.header.stamp.sec == 5
    with pytest.raises(AttributeError):
        set_message_fields(Marker(), {"no_such_field": 1})
    with pytest.raises(TypeError):  # a nested message wants a mapping
        set_message_fields(PointStamped(), {"point": 3})


def _status_summaries(text: str) -> list[dict]:
    import json

    docs = [yaml.safe_load(d) for d in text.split("---\n") if d.strip()]
    events = [json.loads(d["data"]) for d in docs]
    return [e for e in events if e.get("event") == "summary"]


@pytest.mark.graph
def test_action_verbs_write_a_letter_through_the_episode_server(graph):
    """`ros2 run pcaif_graph episode_server` beside the hand-started nodes; `action list -t`, `action
    info`, `action send_goal --feedback` writes a letter (one feedback per step, the result's tracking
    error is the controller's summary on episode/status); a Ctrl-C cancels a running goal; bad goals
    end with the reason and exit 1."""
    env, observer = graph
    with background(env, "run", "pcaif_graph", "episode_server", "--ros-args", "-r", f"__ns:={NS}",
                    "-p", "letters:=abc") as server:
        poll("the write action in `ros2 action list -t`",
             lambda: server.poll() is None and ros2(env, "action", "list", "-t").stdout.splitlines()
             == [f"{NS}/write [pcaif_interfaces/action/WriteLetter]"])
        info = ros2(env, "action", "info", f"{NS}/write")
        assert info.returncode == 0 and info.stdout.splitlines() == [
            f"Action: {NS}/write", "Action clients: 0", "Action servers: 1", f"    {NS}/episode_server"], info.stdout
        with background(env, "topic", "echo", f"{NS}/episode/status", "std_msgs/msg/String") as status:
            echoed: list[str] = []  # what the listener printed, line by line
            threading.Thread(target=lambda: echoed.extend(status.stdout), daemon=True).start()
            poll("the status listener", lambda: observer.subscribers(f"{NS}/episode/status") >= 2)
            goal = ros2(env, "action", "send_goal", f"{NS}/write", "pcaif_interfaces/action/WriteLetter",
                        "{letter: b, steps: 12}", "--feedback", timeout=120)
            assert goal.returncode == 0, goal.stdout + goal.stderr
            out = goal.stdout
            assert "Goal accepted with ID: " in out and out.rstrip().endswith("Goal finished with status: SUCCEEDED")
            feedback = [yaml.safe_load(b.split("\n\n")[0]) for b in out.split("Feedback:\n")[1:]]
            assert [f["step"] for f in feedback] == list(range(12))
            result = yaml.safe_load(out.split("Result:\n")[1].split("\n\n")[0])
            assert result["steps"] == 12 == result["feedback_sent"] and result["aborted_reason"] == ""
            assert result["recognized"] in "abc"

            def goal_summaries() -> list[dict]:  # the controller's summaries of the goal's episode echoed so far
                text = "".join(echoed)
                whole = text[: text.rfind("---\n") + 4] if "---\n" in text else ""  # complete messages only
                return [e for e in _status_summaries(whole) if e.get("episode") == result["episode"]]

            summaries = poll("the controller's summary of the goal's episode on episode/status", goal_summaries)
        assert summaries[-1]["tracking_error"] == result["tracking_error"], summaries

        # a Ctrl-C cancels the running goal: the arm aborts the episode, the goal ends CANCELED
        with background(env, "action", "send_goal", f"{NS}/write", "pcaif_interfaces/action/WriteLetter",
                        "{letter: a, steps: 400}", "-f") as long:
            first = long.stdout.readline()
            assert first.startswith("Waiting for an action server"), first
            seen = ""
            while "Feedback:" not in seen:
                line = long.stdout.readline()
                assert line, seen
                seen += line
            os.killpg(long.pid, signal.SIGINT)
            rest, err = long.communicate(timeout=60)
        assert long.returncode == 1, rest + err
        assert "Canceling goal..." in rest and rest.rstrip().endswith("Goal finished with status: CANCELED"), rest
        assert "aborted_reason: " in rest and "cancelled" in rest.split("Result:")[1], rest

        # bad goals: the reason and exit 1; a type or a field that does not exist: one line, exit 1
        for values, why in (("{letter: z}", "is not among the letters the graph's models know (abc)"),
                            ("{letter: a, steps: 0}", "steps must be > 0, got 0")):
            bad = ros2(env, "action", "send_goal", f"{NS}/write", "pcaif_interfaces/action/WriteLetter", values)
            assert bad.returncode == 1 and bad.stdout.rstrip().endswith("Goal finished with status: ABORTED"), bad.stdout
            reason = yaml.safe_load(bad.stdout.split("Result:\n")[1].split("\n\n")[0])["aborted_reason"]
            assert reason.startswith("goal refused: ") and why in reason, reason
        for args, line in (
                (["pcaif_interfaces/action/Nope", "{letter: a}"],
                 "The passed action type is invalid: no installed package has 'pcaif_interfaces/action/Nope' "
                 "(scripts/build_ws.sh builds pcaif_interfaces)"),
                (["pcaif_interfaces/action/WriteLetter", "{lettr: a}"],
                 "Failed to populate field: 'WriteLetter_Goal' object has no attribute 'lettr'")):
            bad = ros2(env, "action", "send_goal", f"{NS}/write", *args)
            assert (bad.returncode, bad.stderr.splitlines()) == (1, [line]), bad.stderr
        assert server.poll() is None  # the server is still serving
    assert server.returncode in (0, -2), server.returncode  # it ended cleanly on Ctrl-C


@pytest.mark.graph
def test_topic_list_waits_for_discovery_to_settle(graph):
    """Ten calls at once (ten discoveries of the graph side by side) list the same topics, the
    subscribed-only ones included (episode/start and episode/cancel have only the arm as a reader
    when no runner is up)."""
    env, _ = graph
    procs = [subprocess.Popen([ROS2, "topic", "list"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True) for _ in range(10)]
    try:
        outs = [p.communicate(timeout=120) for p in procs]
    finally:
        for p in procs:
            _stop(p)
    assert all(p.returncode == 0 for p in procs), [err for _, err in outs]
    lists = [out for out, _ in outs]
    assert len(set(lists)) == 1, [len(x.splitlines()) for x in lists]
    names = lists[0].split()
    assert {f"{NS}/episode/start", f"{NS}/episode/cancel", f"{NS}/motor/target", f"{NS}/arm/pen"} <= set(names), names


@pytest.mark.parametrize("args", [["topic", "list", "--bogus"], ["topic", "echo", "/x", "--bogus"],
                                  ["param", "list", "/pcaif/arm_sim", "--bogus"], ["action", "list", "--bogus"],
                                  ["node", "list", "--bogus"], ["bag", "record", "--bogus"],
                                  ["launch", "pcaif_graph", "pcaif.launch.xml", "--bogus"]])
def test_unknown_flags_are_refused_with_the_usage(args):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    r = ros2(env, *args)
    assert r.returncode == 2 and r.stderr.startswith("usage: ros2 "), r.stderr
    assert r.stderr.rstrip().endswith("unrecognized arguments: --bogus"), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
