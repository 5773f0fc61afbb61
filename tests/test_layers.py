"""The layers of the project run one way: model ← ROS plumbing ← nodes ← bags and live view ←
graph runner and applications ← the ros2 stand-in (pcaif_ros2cli, which nothing imports). The model imports no plotting, progress bars, clusters, network or
command line, and a node process loads none of them."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

SRC = Path(__file__).resolve().parents[1] / "src"
NODES = ("visual_pcrnn_node", "motor_pcrnn_node", "arm_sim_node", "aif_controller_node")
# what each package may import of the project's own packages (itself always)
ALLOWED = {
    "pcaif_model": set(),
    "pcaif_ros": {"pcaif_model"},
    **{n: {"pcaif_model", "pcaif_ros"} for n in NODES},
    "pcaif_bag": {"pcaif_model", "pcaif_ros"},
    "pcaif_viz": {"pcaif_model", "pcaif_ros"},
    "pcaif_apps": {"pcaif_model", "pcaif_ros"},
    "pcaif_graph": {"pcaif_model", "pcaif_ros", "pcaif_bag", "pcaif_viz", "pcaif_apps", *NODES},
    # the ros2 stand-in: on top; nothing imports it
    "pcaif_ros2cli": {"pcaif_model", "pcaif_ros", "pcaif_bag", "pcaif_graph"},
}
APPLICATION_MODULES = ("matplotlib", "tqdm", "dask", "distributed", "urllib", "argparse", "http", "yaml")


def _imports(package: str) -> dict[str, set[str]]:
    """Every module a package's files import (module level and inside functions), by file."""
    out: dict[str, set[str]] = {}
    for py in (SRC / package / package).rglob("*.py"):
        names: set[str] = set()
        for node in ast.walk(ast.parse(py.read_text(), str(py))):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
        out[str(py.relative_to(SRC))] = names
    return out


def test_every_package_has_a_layer() -> None:
    packages = {p.name for p in SRC.iterdir() if (p / "setup.py").is_file()}
    assert packages == set(ALLOWED), f"packages without a layer in this test: {packages ^ set(ALLOWED)}"


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_run_down_the_layers(package: str) -> None:
    project = set(ALLOWED)
    wrong = {f: sorted(m for m in mods if m.split(".")[0] in project - ALLOWED[package] - {package})
             for f, mods in _imports(package).items()}
    wrong = {f: m for f, m in wrong.items() if m}
    assert not wrong, f"{package} may import only {sorted(ALLOWED[package])} of the project; found {wrong}"


def test_the_model_imports_no_application_module() -> None:
    found = {f: sorted(m for m in mods if m.split(".")[0] in APPLICATION_MODULES)
             for f, mods in _imports("pcaif_model").items()}
    found = {f: m for f, m in found.items() if m}
    assert not found, f"the model imports application modules: {found}"


@pytest.mark.parametrize("node", NODES)
def test_a_node_module_loads_no_application_package(node: str) -> None:
    code = (f"import sys, {node}.{node}\n"
            "print(' '.join(m for m in ('matplotlib', 'tqdm', 'dask', 'distributed', 'pcaif_apps', 'pcaif_graph', "
            "'scipy', 'mujoco') if m in sys.modules))")  # scipy, mujoco (body mujoco only): 0.4-0.6 s of CPU at every start
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "", f"importing {node} loads {proc.stdout.strip()}"
