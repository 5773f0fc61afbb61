#!/usr/bin/env bash
# Set up (idempotent), then run the test suite. Extra arguments go to pytest (-m unit: the tests that
# need neither ROS nor the data set; -m 'not slow'; -m graph).
# Without the data set (no ../shared/data beside the clone, no $PCAIF_DATA, nothing in the user
# cache) it first tries `pcaif data fetch`; where that cannot download it (no network), the tests
# that need the data are skipped, each with the reason and the command that fixes it (tests/conftest.py),
# and every other test runs.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
# one BLAS thread per process: the graph tests run five numpy processes at once on this 2-core machine,
# and OpenBLAS threads that spin waiting for a busy core slow every process down several times
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# the tests run on one pytest-xdist worker per core and one more (each worker leases ROS domains of
# its own, tests/ros_domains.py), a test file at a time on a worker (--dist loadfile: a file's
# module-scoped fixtures, a graph or trained models, are made once), unless the arguments choose
# (-n N, -n 0 for one process, or -p no:xdist). A graph test mostly waits on discovery and its paced
# steps (the graph tests on two workers used 0.95 of a core), so the extra worker fills the wait.
workers=(-n "${PCAIF_TEST_WORKERS:-$(( $(nproc) + 1 ))}" --dist loadfile)
for a in "$@"; do
  case "$a" in -n|-n*|--numprocesses*|no:xdist) workers=() ;; esac
done
have_data() { "$ROOT/.venv/bin/python" -c 'from pcaif_model.data import resolve_data_path; resolve_data_path()' 2>/dev/null; }
if [ -z "${PCAIF_TEST_DATA:-}" ] && ! have_data; then
  echo "[test] the Character Trajectories data set is not here: trying pcaif data fetch" >&2
  if ! "$ROOT/.venv/bin/pcaif" data fetch --quiet --timeout "${PCAIF_FETCH_TIMEOUT:-20}" >&2; then
    echo "[test] pcaif data fetch could not get it: the tests that need the data set are skipped" \
         "(run .venv/bin/pcaif data fetch, or set PCAIF_DATA=FILE, to run them)" >&2
  fi
fi
# -rs: every skipped test with its reason
exec "$ROOT/.venv/bin/python" -m pytest -rs "${workers[@]}" "$@"
