"""Where the runner puts the nodes' processes (``pcaif_graph.cpu_placement``): the lockstep's
nodes spread one CPU each (controller with visual, arm with motor on two CPUs), the real-time
ones left to the kernel unless asked, a node's own ``cpu_affinity`` kept. The graph's processes
pinned for real: ``tests/test_graph_parity.py``."""

from __future__ import annotations

import pytest

from pcaif_graph.cpu_placement import (
    SPREAD_ORDER,
    Placement,
    place,
    placement_of,
    spread,
)

pytestmark = pytest.mark.unit

FOUR = {n: {} for n in SPREAD_ORDER}


def test_spread_pairs_the_controller_with_the_visual_node_and_the_arm_with_the_motor_node_on_two_cpus():
    assert spread([0, 1]) == {"aif_controller": 0, "arm_sim": 1, "visual_pcrnn": 0, "motor_pcrnn": 1}
    assert spread([7, 3]) == {"aif_controller": 3, "arm_sim": 7, "visual_pcrnn": 3, "motor_pcrnn": 7}


def test_spread_gives_every_node_its_own_cpu_when_there_are_enough():
    got = spread(list(range(8)))
    assert sorted(got.values()) == [0, 1, 2, 3]
    three = spread([0, 1, 2])
    assert three["aif_controller"] != three["arm_sim"] != three["visual_pcrnn"] != three["aif_controller"]


def test_a_part_of_a_split_graph_deals_its_own_nodes_and_another_domain_mirrors_the_pairing():
    assert spread([0, 1], names=("visual_pcrnn", "motor_pcrnn")) == {"visual_pcrnn": 0, "motor_pcrnn": 1}
    assert spread([0, 1], names=("aif_controller", "visual_pcrnn")) == {"aif_controller": 0, "visual_pcrnn": 1}
    assert spread([0, 1], first=1) == {"aif_controller": 1, "arm_sim": 0, "visual_pcrnn": 1, "motor_pcrnn": 0}
    assert spread([0, 1, 2, 3], first=6) == {"aif_controller": 2, "arm_sim": 3, "visual_pcrnn": 0, "motor_pcrnn": 1}
    part = place({"arm_sim": {}, "aif_controller": {}}, None, cpus=[0, 1], names=("arm_sim", "aif_controller"))
    assert part == {"arm_sim": {"cpu_affinity": "1"}, "aif_controller": {"cpu_affinity": "0"}}


def test_spread_refuses_no_cpu():
    with pytest.raises(ValueError, match="no CPU"):
        spread([])


def test_the_default_pins_the_lockstep_and_leaves_real_time_to_the_kernel():
    lockstep = place(FOUR, None, cpus=[0, 1])
    assert {n: v["cpu_affinity"] for n, v in lockstep.items()} == {
        "aif_controller": "0", "arm_sim": "1", "visual_pcrnn": "0", "motor_pcrnn": "1"}
    realtime = place({n: {"clock": "realtime"} for n in SPREAD_ORDER}, None, cpus=[0, 1])
    assert all("cpu_affinity" not in v for v in realtime.values())
    asked = place({n: {"clock": "realtime"} for n in SPREAD_ORDER}, Placement.SPREAD, cpus=[0, 1])
    assert asked["arm_sim"]["cpu_affinity"] == "1"


def test_a_nodes_own_cpus_are_kept_and_none_places_nothing():
    own = place({**FOUR, "arm_sim": {"cpu_affinity": "0,1"}}, None, cpus=[0, 1])
    assert own["arm_sim"]["cpu_affinity"] == "0,1" and own["motor_pcrnn"]["cpu_affinity"] == "1"
    assert place(FOUR, Placement.NONE, cpus=[0, 1]) == FOUR
    assert place(FOUR, None, cpus=[0]) == FOUR  # one CPU: nothing to spread
    assert place({"pcaif_recorder": {}}, None, cpus=[0, 1]) == {"pcaif_recorder": {}}  # not a node of the graph
    assert {n: {} for n in SPREAD_ORDER} == FOUR  # the input is not changed


def test_the_runner_option():
    class Args:
        cpu_affinity = "none"

    assert placement_of(Args()) is Placement.NONE
    Args.cpu_affinity = None
    assert placement_of(Args()) is None
