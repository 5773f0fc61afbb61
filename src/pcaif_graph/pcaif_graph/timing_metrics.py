"""The metrics of a run that depend on its clock and its body (``pcaif graph run``'s JSON):

- :func:`deadline_metrics`: with ``--clock realtime``, the deadline misses each node reported in
  its episodes' ``done`` / ``summary`` events (the arm: steps with no command in their window and
  commands that came late; the networks: steps run without their target; the controller: steps
  run on the latest inputs), summed over the run, and the latency from each step's tick (with the
  measured state) to its command;
- :func:`writing_metrics`: what the body wrote (arm/pen) against the kinematic writing of the
  motor network's commands, f(θ(mₜ + pₜ)) from motor/prediction and arm/disturbance through the
  controller's arm (what ``pcaif experiment dynamics`` calls the distance to the kinematic writing:
  with α_m = 0 it is oᵐₜ; with the correction through the body's dynamics oᵐₜ is that prediction
  instead, and the pen should come close to f(θ(mₜ + pₜ)) because of it), and the letter
  the visual model's calibrated recognition (:func:`pcaif_model.recognition.recognize`) reads from
  the pen trajectory, per episode and in all.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.models import ModelFile, calibration_of
from pcaif_model.recognition import recognize
from pcaif_ros.status import StatusEvent

__all__ = ["deadline_metrics", "writing_metrics", "TIMING_NODES", "WRITING_KEYS"]

TIMING_NODES = ("arm_sim", "visual_pcrnn", "motor_pcrnn", "aif_controller")


def deadline_metrics(results: Sequence[Any], clock: str) -> dict[str, Any]:
    """{"clock", "deadline_misses": {node: steps missed}, "late_commands", "steps_missed_fraction",
    "per_episode_timing": [{episode, missed: {node: n}, late_commands, on_time, latency_ms_max}]}."""
    misses = dict.fromkeys(TIMING_NODES, 0)
    late = 0
    per = []
    for r in results:
        ep: dict[str, Any] = {"episode": r.episode, "missed": {}, "late_commands": 0, "on_time": len(r.latency_us),
                              "latency_ms_max": max(r.latency_us) / 1000.0 if r.latency_us else None}
        for ev in r.events:
            if ev.node in misses and ev.event in (StatusEvent.DONE, StatusEvent.SUMMARY) and "missed" in ev.fields \
                    and ev.episode == r.episode:
                misses[ev.node] += int(ev.fields["missed"])
                ep["missed"][ev.node] = int(ev.fields["missed"])
                if ev.node == "arm_sim":
                    ep["late_commands"] = int(ev.fields.get("late_commands") or 0)
                    late += ep["late_commands"]
        per.append(ep)
    steps = sum(r.steps for r in results if r.ok)
    return {"clock": clock, "deadline_misses": misses, "late_commands": late,
            "steps_missed_fraction": misses["arm_sim"] / steps if steps else None, "per_episode_timing": per}


WRITING_KEYS = ("pen", "m", "p")  # what the runner listens to for writing_metrics


def writing_metrics(results: Sequence[Any], visual: ModelFile, arm: Arm) -> dict[str, Any]:
    """{"writing_error": mean ‖pen − f(θ(m + p))‖ over the episodes' steps, "pen_recognition": per
    episode, "pen_recognition_accuracy"} from the listened :data:`WRITING_KEYS` of the episodes that
    have every step of each (the others are left out and counted in ``writing_episodes_left_out``)."""
    rows = [r for r in results if r.ok and r.steps > 0
            and all(len(r.signals.get(k, ())) == r.steps for k in WRITING_KEYS)]
    out: dict[str, Any] = {"writing_episodes_left_out": len(results) - len(rows)}
    if not rows:
        return out
    kinematic = [arm.pen(arm.joint_map.to_theta(r.signals["m"] + r.signals["p"])) for r in rows]
    errors = [float(np.mean(np.linalg.norm(r.signals["pen"] - k, axis=1))) for r, k in zip(rows, kinematic)]
    out["writing_error"] = float(np.mean(errors))
    per = []
    for r, err in zip(rows, errors):
        belief = recognize(visual.model, r.signals["pen"][None].astype(np.float64), calibration_of(visual))[0, -1]
        k = int(np.argmax(belief))
        per.append({"episode": r.episode, "letter": r.letter, "recognized": visual.letters[k],
                    "recognized_prob": float(belief[k]), "writing_error": err})
    out["pen_recognition"] = per
    out["pen_recognition_accuracy"] = float(np.mean([p["recognized"] == p["letter"] for p in per]))
    return out
