#!/usr/bin/env bash
# The main job: set up (idempotent), then write a, b and c with the shipped models, in-process and
# through the ROS 2 node graph recorded to a bag; then the whole alphabet: the motor network writes
# all 20 letters of the data set through the graph and the visual network recognises each from what
# the arm wrote; then the MuJoCo arm writes six letters, kinematic, open loop and corrected through
# its learned dynamics side by side. Figures and numbers in demo_out/ (override with DEMO_OUT=DIR). No data set needed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
OUT="${DEMO_OUT:-$ROOT/demo_out}"
mkdir -p "$OUT"
PCAIF="$ROOT/.venv/bin/pcaif"

echo "== 1. the shipped models write a, b, c (in-process core)"
"$PCAIF" plot --visual models/visual_abc.npz --motor models/motor_abc.npz \
  --metrics models/visual_abc.json models/motor_abc.json --out "$OUT/models"
# the visual network recognises what the arm writes (no data set needed); with the data set
# (pcaif data fetch), `pcaif infer --visual models/visual_abc.npz` recognises its test letters
"$PCAIF" infer --visual models/visual_abc.npz --source arm --motor models/motor_abc.npz \
  --metrics "$OUT/models/recognition.json"

echo "== 2. the ROS 2 node graph (four processes) writes a, b, c, recorded to a rosbag2 bag (MCAP); inspect and plot the bag"
# a bag is never overwritten: the demo's own previous bag is removed first
rm -rf "$OUT/bag"
mkdir -p "$OUT/bag"
ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}" \
  "$PCAIF" graph run --letters a,b,c --bag "$OUT/bag/abc" --metrics "$OUT/bag/graph_metrics.json" --quiet
"$PCAIF" bag info "$OUT/bag/abc" | tee "$OUT/bag/info.txt"
"$PCAIF" bag plot "$OUT/bag/abc" --out "$OUT/bag/abc.png"
"$PCAIF" bag export "$OUT/bag/abc" --format csv --out "$OUT/bag/csv" > /dev/null
echo "   bag: $OUT/bag/abc   figure: $OUT/bag/abc.png   CSV per topic: $OUT/bag/csv"

echo "== 3. the whole alphabet through the graph: the motor network writes each letter freely, the visual network recognises it from what the arm wrote"
rm -rf "$OUT/alphabet"
mkdir -p "$OUT/alphabet"
ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}" \
  "$PCAIF" graph run --letters all --recognize --bag "$OUT/alphabet/bag" --metrics "$OUT/alphabet/metrics.json"
"$PCAIF" bag plot-recognition "$OUT/alphabet/bag" --out "$OUT/alphabet/recognition.png"
echo "   figure: $OUT/alphabet/recognition.png"

echo "== 4. a body with dynamics: the MuJoCo arm (position servos kp 100, 10 ms a step) writes six letters open loop and with the correction through its dynamics, learned by babbling on it first"
"$PCAIF" write-body --letters a,b,c,d,e,g --kp 100 --step-period 0.01 --out "$OUT/body"
echo "   figure: $OUT/body/write_body.png"

echo "== 5. real time: the MuJoCo arm runs on the wall clock (20 ms a step) and never waits; the networks and the controller keep its pace, and a late step is missed and counted (per step on /diagnostics)"
# 20 ms, not the data set's 10 ms: the recorder reads every topic, so every node sends all of its
# topics (~20 messages a step instead of 5), which a shared 2-core machine cannot do in 10 ms (docs/graph.md#real-time)
rm -rf "$OUT/realtime"
mkdir -p "$OUT/realtime"
ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}" \
  "$PCAIF" graph run --letters a,b,c,d,e,g --recognize --clock realtime --step-period 0.02 --set arm_sim.body=mujoco \
  --bag "$OUT/realtime/bag" --metrics "$OUT/realtime/metrics.json"
"$PCAIF" bag plot "$OUT/realtime/bag" --out "$OUT/realtime/realtime.png"
echo "   figure: $OUT/realtime/realtime.png   metrics (deadline_misses, latency_ms, writing_error, pen_recognition): $OUT/realtime/metrics.json"

echo "== done: figures and metrics in $OUT"
