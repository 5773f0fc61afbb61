"""A screenshot-like picture of the live view's arm (docs/figures/liveview/arm_scene.png): the
``foxglove.SceneUpdate`` messages the bridge would send for a recorded run, drawn with matplotlib
from the decoded primitives, seen from above as the layout's 3D panel shows them.

The joint states and episode begins come from a graph bag (``pcaif graph run --bag``); each goes
through the bridge's own code (:class:`pcaif_viz.arm_scene.ArmScene`, :func:`scene_update`); each
SceneUpdate is encoded by the Foxglove SDK and decoded back with protobuf from the schema the SDK
advertises, and only what was decoded is drawn: line strips with their thickness and colour,
spheres as discs of their size. The numbers drawn go beside the PNG (.json)::

    .venv/bin/pcaif graph run --letters a,b,c --bag /tmp/abc
    .venv/bin/python scripts/render_arm_scene.py /tmp/abc docs/figures/liveview/arm_scene.png [--at 0.6]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
from foxglove.messages import SceneUpdate
from google.protobuf import (
    descriptor_pb2,
    descriptor_pool,
    message_factory,
)
from matplotlib.patches import Circle

from pcaif_bag.bagio import Bag, episodes
from pcaif_model.jsonio import write_json
from pcaif_ros import topics
from pcaif_viz.arm_scene import ArmScene, scene_update
from pcaif_viz.bridge import BridgeSettings


def _scene_class() -> Any:
    schema = SceneUpdate.get_schema()
    pool = descriptor_pool.DescriptorPool()
    pending = list(descriptor_pb2.FileDescriptorSet.FromString(schema.data).file)
    added: set[str] = set()
    while pending:  # dependencies first
        for f in [f for f in pending if set(f.dependency) <= added]:
            pool.Add(f)
            added.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def _rgba(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("bag")
    p.add_argument("out")
    p.add_argument("--at", type=float, default=0.6, help="the instant drawn, as a fraction of each episode (0.6)")
    args = p.parse_args(argv)
    matplotlib.use("Agg")  # headless
    settings = BridgeSettings()
    scene = ArmScene(settings.arm, topics.JOINT_NAMES)
    decode = _scene_class()
    js_name = topics.resolve(topics.topic("joint_states").name)
    with Bag(args.bag) as bag:
        eps = episodes(bag)
        states = [bag.deserialize(m) for m in bag.messages([js_name])]
    picks = []
    for e in eps:
        scene.begin(e["stamp0"])
        want = e["stamp0"] + round(args.at * (e["steps"] - 1)) * e["dt_ns"]
        for s in states:
            stamp = s.header.stamp.sec * 10**9 + s.header.stamp.nanosec
            if e["stamp0"] <= stamp <= want:
                posture = scene.update(list(s.name), list(s.position), stamp)
        picks.append((e, decode.FromString(scene_update(posture, topics.FRAME_ID).encode())))
    fig, axes = plt.subplots(1, len(picks), figsize=(3.3 * len(picks), 3.6), squeeze=False, constrained_layout=True)
    drawn = []
    for ax, (e, msg) in zip(axes[0], picks):
        ax.set_facecolor("#f4f4f6")
        ents = {ent.id: ent for ent in msg.entities}
        record: dict[str, Any] = {"letter": e["letter"], "episode": e["episode"]}
        for name in ("pen_trace", "arm"):  # the trace under the arm
            for line in ents[name].lines:
                xy = [(q.x, q.y) for q in line.points]
                ax.plot(*zip(*xy), color=_rgba(line.color), lw=line.thickness * 18, solid_capstyle="round")
                record[f"{name}_points"] = xy
            for sphere in ents[name].spheres:
                ax.add_patch(Circle((sphere.pose.position.x, sphere.pose.position.y), sphere.size.x / 2,
                                    color=_rgba(sphere.color), zorder=3))
        stamp = ents["arm"].timestamp
        ax.set_title(f"{e['letter']}: step {round(args.at * (e['steps'] - 1))} of {e['steps']}", fontsize=9)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (frame canvas)", fontsize=8)
        ax.set_ylabel("y (frame canvas)", fontsize=8)
        record["stamp_ns"] = stamp.seconds * 10**9 + stamp.nanos
        drawn.append(record)
    pts = [xy for r in drawn for k in ("arm_points", "pen_trace_points") for xy in r[k]]
    lo = [min(q[i] for q in pts) - 1.0 for i in (0, 1)]
    hi = [max(q[i] for q in pts) + 1.0 for i in (0, 1)]
    for ax in axes[0]:  # the same view in every panel, all of every arm in it
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    fig.suptitle("Live view, 3D panel from above: /pcaif/arm/scene (links, joints, pen, the episode's pen trace)",
                 fontsize=9)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    write_json(out.with_suffix(".json"), {"bag": str(args.bag), "at": args.at, "scenes": drawn})
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
