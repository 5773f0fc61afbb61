"""The workspace and the commands: colcon build of ros_ws (idempotent), the install layout that
`ros2 run` uses, the scripts/ros2 shim (run, topic list, topic echo), `pcaif graph run` from the
install space with its metrics, `--bag`, and start-up errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from graph_util import domain_id, make_models

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "ros_ws" / "install"
NODE_PKGS = ["visual_pcrnn_node", "motor_pcrnn_node", "arm_sim_node", "aif_controller_node"]
MODELS = ROOT / "models"


def _env():
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


@pytest.fixture(scope="module")
def built():
    p = subprocess.run([str(ROOT / "scripts" / "build_ws.sh")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return p


def test_build_is_idempotent_and_installs_what_ros2_run_needs(built):
    t0 = time.monotonic()
    again = subprocess.run([str(ROOT / "scripts" / "build_ws.sh")], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "up to date" in again.stderr
    assert time.monotonic() - t0 < 5.0
    for pkg in NODE_PKGS:
        exe = INSTALL / pkg / "lib" / pkg / pkg
        assert exe.is_file() and os.access(exe, os.X_OK), exe
        assert (INSTALL / pkg / "share" / pkg / "package.xml").is_file()
        assert list((INSTALL / pkg / "share" / pkg / "config").glob("*.yaml")), pkg
        assert (INSTALL / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()
    for pkg in ("pcaif_apps", "pcaif_graph"):
        assert (INSTALL / pkg / "share" / pkg / "package.xml").is_file(), pkg


def test_ros2_shim_runs_a_node_from_the_install_space_and_echoes_its_topic(built, tmp_path):
    env = _env()
    ros2 = str(ROOT / "scripts" / "ros2")
    arm = subprocess.Popen([ros2, "run", "arm_sim_node", "arm_sim_node", "--ros-args", "-p", "steps:=5",
                            "-p", "timeout:=30.0"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    echo = None
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from pcaif_ros.qos import EVENT_QOS

    context = rclpy.Context()  # its own: a failure here must not leave a default context to later tests
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("test_starter", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        pub = node.create_publisher(String, "/episode/start", EVENT_QOS)
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline and arm.poll() is None, "arm_sim did not come up"
            executor.spin_once(timeout_sec=0.1)
        for _ in range(10):  # discovery takes longer on a loaded machine
            listing = subprocess.run([ros2, "topic", "list", "-t", "--wait", "2"], env=env, capture_output=True,
                                     text=True, timeout=60)
            if "/arm/disturbance [sensor_msgs/msg/JointState]" in listing.stdout:
                break
        assert "/arm/disturbance [sensor_msgs/msg/JointState]" in listing.stdout, listing.stdout + listing.stderr
        assert "/episode/start [std_msgs/msg/String]" in listing.stdout
        echo = subprocess.Popen([ros2, "topic", "echo", "/arm/disturbance", "--once", "--timeout", "30"], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while node.count_subscribers("/arm/disturbance") < 1:
            assert time.monotonic() < deadline and echo.poll() is None, "echo did not subscribe"
            executor.spin_once(timeout_sec=0.1)
        pub.publish(String(data="a 0"))
        out, err = echo.communicate(timeout=40)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        arm.terminate()
        arm_out = arm.communicate(timeout=20)[0]
        if echo and echo.poll() is None:
            echo.kill()
    assert echo.returncode == 0, err
    assert "name:\n- shoulder\n- elbow\n- wrist" in out and "position:" in out, out
    assert arm.returncode == 0, arm_out  # SIGTERM: clean shutdown


def test_ros2_param_shim_sets_gets_and_describes_a_running_nodes_parameters(built):
    env = _env()
    ros2 = str(ROOT / "scripts" / "ros2")
    ctl = subprocess.Popen([ros2, "run", "aif_controller_node", "aif_controller_node", "--ros-args", "-r",
                            "__ns:=/pcaif"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def param(*args):
        return subprocess.run([ros2, "param", *args, "--timeout", "20"], env=env, capture_output=True, text=True,
                              timeout=60)

    try:
        node = "/pcaif/aif_controller"
        listed = param("list", node)
        assert listed.returncode == 0 and "  alpha_m" in listed.stdout.splitlines(), listed.stdout + listed.stderr
        ok = param("set", node, "alpha_m", "0.02")
        assert ok.returncode == 0 and "Set parameter successful" in ok.stdout, ok.stderr
        assert "Double value is: 0.02" in param("get", node, "alpha_m").stdout
        bad = param("set", node, "alpha_m", "-3")
        assert bad.returncode == 1 and "out of range" in bad.stderr and "alpha_m" in bad.stderr, bad.stderr
        assert param("set", node, "alpha_m", "1").returncode == 0  # an integer, stored as the double it means
        assert "Double value is: 1.0" in param("get", node, "alpha_m").stdout
        fixed = param("set", node, "timeout", "3.0")
        assert fixed.returncode == 1 and "read-only" in fixed.stderr
        described = param("describe", node, "alpha_m")
        assert "Type: double" in described.stdout and "Read only: false" in described.stdout, described.stdout
        assert "Read only: true" in param("describe", node, "timeout").stdout
        assert param("get", "/pcaif/no_such_node", "x").returncode == 2
    finally:
        ctl.terminate()
        out = ctl.communicate(timeout=20)[0]
    assert "parameters changed: alpha_m=0.02" in out and ctl.returncode == 0, out
    assert "refused parameter change" not in out  # rclpy refused the out-of-range double itself


def test_ros2_param_dump_writes_a_params_file_that_load_applies(built, tmp_path):
    """`ros2 param dump` prints the node's parameters as ros2 writes them (a --params-file a node
    starts with); `ros2 param load` sets a file's section for the node, one line per parameter,
    exit 1 naming what the node refused; a file without the node's section is refused at once."""
    env = _env()
    ros2 = str(ROOT / "scripts" / "ros2")
    node = "/pcaif/aif_controller"
    ctl = subprocess.Popen([ros2, "run", "aif_controller_node", "aif_controller_node", "--ros-args", "-r",
                            "__ns:=/pcaif", "-p", "alpha_m:=0.03"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)

    def param(*args):
        return subprocess.run([ros2, "param", *args, "--timeout", "20"], env=env, capture_output=True, text=True,
                              timeout=60)

    try:
        dump = param("dump", node)
        assert dump.returncode == 0, dump.stderr
        doc = yaml.safe_load(dump.stdout)
        assert list(doc) == [node] and list(doc[node]) == ["ros__parameters"]
        values = doc[node]["ros__parameters"]
        assert values["alpha_m"] == 0.03 and values["use_sim_time"] is False and "timeout" in values
        assert dump.stdout.startswith(f"{node}:\n  ros__parameters:\n"), dump.stdout[:80]
        # a file with a changed dynamic gain and the /** section: applied, each parameter reported
        good = tmp_path / "good.yaml"
        good.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"iterations": 2}},
                                        node: {"ros__parameters": {"alpha_m": 0.05}}}))
        loaded = param("load", node, str(good))
        assert loaded.returncode == 0, loaded.stdout + loaded.stderr
        assert loaded.stdout.splitlines() == ["Set parameter iterations successful", "Set parameter alpha_m successful"]
        assert "Double value is: 0.05" in param("get", node, "alpha_m").stdout
        # the whole dump loaded back: the read-only parameters are refused by name, the rest applied
        full = tmp_path / "dump.yaml"
        full.write_text(dump.stdout)
        back = param("load", node, str(full))
        assert back.returncode == 1 and "Set parameter timeout failed: " in back.stdout, back.stdout
        assert "Set parameter alpha_m successful" in back.stdout
        assert "Double value is: 0.03" in param("get", node, "alpha_m").stdout
        other = tmp_path / "other.yaml"
        other.write_text(yaml.safe_dump({"/pcaif/arm_sim": {"ros__parameters": {"sigma2": 0.1}}}))
        refused = param("load", node, str(other))
        assert refused.returncode == 1 and refused.stderr.strip() == (
            f"ros2 param load: {other}: no section for {node} (nor /**); it has /pcaif/arm_sim"), refused.stderr
        missing = param("load", node, str(tmp_path / "none.yaml"))
        assert missing.returncode == 1 and "No such file or directory" in missing.stderr
    finally:
        ctl.terminate()
        out = ctl.communicate(timeout=20)[0]
    assert ctl.returncode == 0, out


def test_graph_run_from_install_writes_metrics(built, tmp_path):
    metrics = tmp_path / "m.json"
    p = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a,b,a",
                        "--metrics", str(metrics), "--steps", "40"], env=_env(), capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    m = json.loads(metrics.read_text())
    assert set(m["nodes_started_from"].values()) == {"install"}
    assert m["episodes"] == 3 and m["episodes_ok"] == 3 and m["steps"] == 120
    assert m["steps_per_second"] > 0 and {"p50", "p90", "p99", "max"} <= set(m["latency_ms"])
    assert set(m["tracking_error"]) == {"a", "b"} and m["lost_messages"] == 0
    curve = m["tracking_error_curve"]
    assert curve[0] == curve[2]  # the same letter, the same models, no learning: the same episode
    assert m["params"]["visual_pcrnn"]["model"] == str(MODELS / "visual_abc.npz")
    assert all(code == 0 for code in m["node_exit_codes"].values())


def test_graph_run_records_a_bag(built, tmp_path):
    pytest.importorskip("rosbags")
    bag = tmp_path / "bag"
    p = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "c,a", "--steps", "25",
                        "--bag", str(bag), "--metrics", str(tmp_path / "m.json")], env=_env(), capture_output=True,
                       text=True, timeout=180, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["recorder_exit_code"] == 0
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/pcaif/arm/pen"] == 50 and counts["/pcaif/visual/prediction"] == 50
    assert counts["/pcaif/episode/begin"] == 2
    again = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a", "--bag", str(bag)],
                           env=_env(), capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert again.returncode == 2 and "exists already" in again.stderr  # before anything starts (test_graph_preflight)


def test_graph_run_reports_a_node_that_refuses_to_start(tmp_path):
    vp, mp = make_models(tmp_path)
    p = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a", "--visual", str(vp),
                        "--motor", str(mp), "--set", "visual_pcrnn.alpha_c=0.5", "--python"],
                       env=_env(), capture_output=True, text=True, timeout=120)
    # a value in range that only the node can refuse (α_c without mode infer); one out of range is
    # refused before anything starts (tests/test_parameters.py)
    assert p.returncode == 3
    assert "node visual_pcrnn refused to start" in p.stderr and "alpha_c: is only used in mode 'infer'" in p.stderr, \
        p.stderr
    bad = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a",
                          "--visual", str(tmp_path / "missing.npz"), "--motor", str(mp)],
                         env=_env(), capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "model file not found" in bad.stderr


def test_ctrl_c_stops_the_graph_cleanly(tmp_path):
    """Also when the runner inherited SIGINT ignored, as a job started in the background of a script does."""
    import signal

    vp, mp = make_models(tmp_path)
    metrics = tmp_path / "m.json"
    logs = tmp_path / "logs"
    argv = [sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a,b", "--visual", str(vp),
            "--motor", str(mp), "--steps", "5000", "--set", "arm_sim.rate=200", "--metrics", str(metrics), "--python",
            "--log-dir", str(logs)]
    # the shell ignores SIGINT and execs the runner, which inherits that
    proc = subprocess.Popen(["sh", "-c", "trap '' INT; exec \"$@\"", "sh", *argv], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not ((logs / "arm_sim.log").exists() and "episode 0" in (logs / "arm_sim.log").read_text()):
            assert time.monotonic() < deadline and proc.poll() is None, "graph did not start"
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted, stopping the nodes" in err
    m = json.loads(metrics.read_text())
    assert m["interrupted"] is True and m["exit_code"] == 130
    assert all(code == 0 for code in m["node_exit_codes"].values()), m["node_exit_codes"]
