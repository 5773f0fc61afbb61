#!/usr/bin/env bash
# The main job: set up (idempotent), then write a, b and c with the shipped models and save the
# figures and numbers in demo_out/ (override with DEMO_OUT=DIR).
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
"$PCAIF" infer --visual models/visual_abc.npz --metrics "$OUT/models/inference.json"

echo "== done: figures and metrics in $OUT"
