"""The Foxglove layout of the live view (``docs/foxglove/pcaif.json``), made from the topic table:

- the canvas: what the arm wrote (``arm/pen``) and the visual prediction (``visual/prediction``)
  as y against x, with the controller's goal T(oᵛₜ); beside it the 3D panel, seen from above, in
  frame ``canvas``: the arm itself, its links, joints and pen with the pen's trace of the episode
  (the bridge's ``arm/scene`` SceneUpdate, :mod:`pcaif_viz.arm_scene`), and the two LINE_STRIP
  markers (``arm/pen_trace``, ``visual/prediction_marker``);
- the errors over time: the visual error εᵛ, the motor error εᵐ (per joint), the sensory error e
  and its squared norm ‖e‖²;
- the causes as bars: the visual and motor hidden causes against the letter's index in the latest
  message (the Plot panel's array-index x-axis, drawn in steps: the Foxglove app has no bar
  chart panel), and the recognised letter and the control's firing as state transitions.

The panels' configurations are the Foxglove SDK's typed ones (:mod:`foxglove.layouts`, so panel
types and field names are those the app reads); they are arranged in the app's layout file format
(``configById`` + the ``layout`` tree of splits), the format of the app's "Import from file…".
``python -m pcaif_viz.layout [FILE] [--namespace NS]`` writes it (default: stdout); the shipped
file is checked against this module by tests/test_viz.py."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

import foxglove.layouts as fl

from pcaif_ros import topics
from pcaif_viz.arm_scene import SCENE_TOPIC

__all__ = ["build_layout", "main"]

Tree = str | dict[str, Any]


def _config(model: Any, title: str) -> dict[str, Any]:
    cfg: dict[str, Any] = json.loads(model.to_json())
    cfg["foxglovePanelTitle"] = title
    return cfg


def _split(direction: str, first: Tree, second: Tree, percent: float) -> dict[str, Any]:
    return {"direction": direction, "first": first, "second": second, "splitPercentage": percent}


def build_layout(namespace: str = topics.DEFAULT_NAMESPACE) -> dict[str, Any]:
    """The layout for a graph under ``namespace`` (a JSON-ready dict)."""

    def path(key: str, field: str) -> str:
        return topics.resolve(topics.topic(key).name, namespace) + "." + field

    def series(key: str, field: str, label: str, color: str | None = None, **kw: Any) -> fl.PlotSeries:
        return fl.PlotSeries(value=path(key, field), label=label, color=color, **kw)

    def xy(key: str, label: str, color: str) -> fl.PlotSeries:
        return series(key, "point.y", label, color, x_value_path=path(key, "point.x"), time_range="all",
                      show_line=True)

    def over_time(paths: Sequence[fl.PlotSeries], y_label: str) -> fl.PlotConfig:
        return fl.PlotConfig(paths=list(paths), x_axis_val="timestamp", y_axis_label=y_label, show_legend=True,
                             legend_display="top", time_window_mode="automatic")

    def bars(key: str, color: str) -> fl.PlotConfig:
        return fl.PlotConfig(paths=[series(key, "position[:]", topics.topic(key).symbol, color,
                                           line_interpolation="step")],
                             x_axis_val="index", x_axis_label="letter (index in the model's letters)",
                             min_y_value=0.0, max_y_value=1.0, show_legend=True, legend_display="top")

    joints = topics.JOINT_NAMES
    three_d: dict[str, fl.BaseRendererTopicSettings] = {  # the arm (the bridge's scene), then the graph's markers
        topics.resolve(SCENE_TOPIC, namespace): fl.BaseRendererSceneUpdateTopicSettings(visible=True)}
    for k in ("pen_marker", "visual_marker"):
        three_d[topics.resolve(topics.topic(k).name, namespace)] = fl.BaseRendererRosMarkerTopicSettings(visible=True)
    panels: dict[str, dict[str, Any]] = {
        "Plot!canvas": _config(fl.PlotConfig(
            paths=[xy("pen", "pen (what the arm wrote)", "#e6331a"), xy("o_v", "visual prediction oᵛ", "#1f77b4"),
                   xy("goal", "goal T(oᵛ)", "#9467bd")],
            x_axis_val="custom", x_axis_label="x (canvas)", y_axis_label="y (canvas)", time_range="all",
            show_legend=True, legend_display="top"), "Canvas: pen and visual prediction"),
        "3D!canvas": _config(fl.ThreeDeeConfig(
            follow_tf=topics.FRAME_ID, fixed_frame=topics.FRAME_ID,
            camera_state=fl.ThreeDeeCameraState(perspective=False, distance=20.0, phi=0.0, theta_offset=0.0,
                                                target=(-3.0, -3.0, 0.0)),  # the arm from its base (−6, −6) to the letters
            topics=three_d), "The arm, its pen trace and oᵛ (3D, frame canvas)"),
        "Plot!visual_error": _config(over_time(
            [series("eps_v", "point.x", "εᵛ x"), series("eps_v", "point.y", "εᵛ y")], "visual error"),
            "Visual prediction error εᵛ"),
        "Plot!motor_error": _config(over_time(
            [series("eps_m", f"position[{i}]", f"εᵐ {j}") for i, j in enumerate(joints)], "motor error (rad)"),
            "Motor prediction error εᵐ"),
        "Plot!sensory_error": _config(over_time(
            [series("error", "point.x", "e x"), series("error", "point.y", "e y"),
             series("error_sq", "position[0]", "‖e‖²")], "sensory error"), "Sensory prediction error e"),
        "Plot!visual_causes": _config(bars("c_v", "#2ca02c"), "Visual causes cᵛ"),
        "Plot!motor_causes": _config(bars("c_m", "#ff7f0e"), "Motor causes cᵐ"),
        "StateTransitions!recognition": _config(fl.StateTransitionsConfig(paths=[
            fl.StateTransitionsSeries(value=path("recognized", "name[0]"), label="recognised letter"),
            fl.StateTransitionsSeries(value=path("active", "position[0]"), label="control active")],
            show_legend=True), "Recognised letter, control"),
    }
    canvas = _split("column", "Plot!canvas", "3D!canvas", 60)
    errors = _split("column", "Plot!visual_error", _split("column", "Plot!motor_error", "Plot!sensory_error", 50), 33)
    causes = _split("column", "Plot!visual_causes", _split("column", "Plot!motor_causes",
                                                            "StateTransitions!recognition", 60), 40)
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": {"speed": 1.0},
        "layout": _split("row", canvas, _split("row", errors, causes, 55), 40),
    }


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="write the live view's Foxglove layout (JSON)")
    p.add_argument("file", nargs="?", help="output file (default: stdout)")
    p.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE, help="the graph's namespace (/pcaif)")
    args = p.parse_args(argv)
    text = json.dumps(build_layout(args.namespace), indent=2, ensure_ascii=False) + "\n"
    if args.file:
        with open(args.file, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
