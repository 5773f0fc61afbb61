#!/usr/bin/env bash
# Idempotent colcon build of ros_ws/ (every package under src/) with the
# venv's Python. Skipped when no file of src/ changed since the last successful build (a hash of
# the sources, without build artefacts, is kept in ros_ws/install/.pcaif-src.sha256). One build at
# a time: concurrent callers (pytest-xdist workers) wait on ros_ws/.build.lock, then find it built.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="$ROOT/ros_ws"
log() { printf '[build_ws] %s\n' "$*" >&2; }

[ -e "$WS/src" ] || ln -s ../src "$WS/src"
exec 9>"$WS/.build.lock"
flock 9
hash_src() {
  (cd "$ROOT/src" && find -L . \( -name __pycache__ -o -name '*.egg-info' -o -name build -o -name .pytest_cache \) -prune \
      -o -type f \( -name '*.py' -o -name '*.xml' -o -name '*.cfg' -o -name '*.yaml' -o -name '*.txt' -o -name '*.msg' -o -name '*.action' -o -path '*/resource/*' \) -print \
    | LC_ALL=C sort | xargs sha256sum | sha256sum | cut -d' ' -f1)
}
stamp="$WS/install/.pcaif-src.sha256"
want=$(hash_src)
if [ "${1:-}" != "--force" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] \
    && [ -f "$VENV/lib/libpcaif_interfaces__rosidl_typesupport_c.so" ]; then
  log "ros_ws up to date"
  exit 0
fi
log "colcon build in $WS"
cd "$WS"
mkdir -p "$WS/log"
export PATH="$VENV/bin:$PATH"
# The ROS 2 wheels install their CMake packages and the ament index under the venv's prefix: the
# interface package (src/pcaif_interfaces, ament_cmake + rosidl) finds them there, and builds its
# Python bindings for the venv's Python.
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
# colcon-ros builds ament_python packages with the Python that runs colcon: the venv's
"$VENV/bin/python" -m colcon build --base-paths src --event-handlers console_direct- summary- \
  --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
  > "$WS/log/build_ws.log" 2>&1 || { tail -n 40 "$WS/log/build_ws.log" >&2; log "colcon build failed (log: $WS/log/build_ws.log)"; exit 1; }
# The interface package is installed into the venv too, as the ROS wheels are: its libraries into
# .venv/lib (on the library path of every venv Python: ros_wheels_bootstrapper), its Python
# bindings into site-packages, its definitions into share/ (the ament index). Then the runner, the
# tools and nodes started with `python -m` load pcaif_interfaces like std_msgs.
for pkg in pcaif_interfaces; do
  cmake --install "$WS/build/$pkg" --prefix "$VENV" > "$WS/log/install_$pkg.log" 2>&1 \
    || { tail -n 20 "$WS/log/install_$pkg.log" >&2; log "installing $pkg into $VENV failed"; exit 1; }
done
echo "$want" > "$stamp"
log "built: $(ls "$WS/install" | grep -v -E '^(setup|local_setup|_local_setup|COLCON_IGNORE)' | tr '\n' ' ')"
