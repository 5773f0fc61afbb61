#!/usr/bin/env bash
# Set up (idempotent), then run the test suite. Extra arguments go to pytest (-m unit: the tests that
# need neither ROS nor the data set; -m 'not slow'; -m graph).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
# one BLAS thread per process: the graph tests run five numpy processes at once on this 2-core machine,
# and OpenBLAS threads that spin waiting for a busy core slow every process down several times
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# the tests run on one worker per core (pytest-xdist; each worker leases ROS domains of its own,
# tests/ros_domains.py; the graph tests are one group, run one at a time on one worker) unless the
# arguments choose (-n N, -n 0 for one process, or -p no:xdist)
workers=(-n "${PCAIF_TEST_WORKERS:-auto}" --dist loadgroup)
for a in "$@"; do
  case "$a" in -n|-n*|--numprocesses*|no:xdist) workers=() ;; esac
done
exec "$ROOT/.venv/bin/python" -m pytest "${workers[@]}" "$@"
