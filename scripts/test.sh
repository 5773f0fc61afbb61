#!/usr/bin/env bash
# Set up (idempotent), then run the test suite. Extra arguments go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
# one BLAS thread per process: the graph tests run five numpy processes at once on this 2-core machine,
# and OpenBLAS threads that spin waiting for a busy core slow every process down several times
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
exec "$ROOT/.venv/bin/python" -m pytest "$@"
