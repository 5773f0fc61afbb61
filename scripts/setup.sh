#!/usr/bin/env bash
# Idempotent set-up: .venv with pinned dependencies (ROS 2 Jazzy wheels included), every package
# installed editable, and the colcon workspace ros_ws/ built. Safe to run again: steps whose
# inputs did not change are skipped.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3}"
VENV="$ROOT/.venv"

log() { printf '[setup] %s\n' "$*" >&2; }

if ! "$PY" -c 'import sys; sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 13) else 1)'; then
  log "Python 3.10 to 3.13 is needed (the ROS 2 Jazzy wheels); $PY is $("$PY" --version 2>&1)"
  exit 1
fi
if [ -x "$VENV/bin/python" ] && ! "$VENV/bin/python" -m pip --version >/dev/null 2>&1; then
  log "$VENV has no pip (an interrupted set-up left it half-made): making it again"
  rm -rf "$VENV"
fi
if [ ! -x "$VENV/bin/python" ]; then
  log "creating $VENV"
  "$PY" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check -q)

stamp="$VENV/.pcaif-requirements.sha256"
want=$(cat requirements.txt constraints.txt | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  log "installing pinned dependencies"
  "${PIP[@]}" install -r requirements.txt -c constraints.txt 2> >(grep -v "^WARNING: Location" >&2)
  echo "$want" > "$stamp"
fi
# Every package under src/ installed editable into the venv (so `pcaif graph ...`, `pcaif bag ...`
# are found through their entry points). Re-installed only when its setup.py / setup.cfg changed.
for pkg_dir in src/*/; do
  pkg=$(basename "$pkg_dir")
  [ -f "$pkg_dir/setup.py" ] || continue
  pstamp="$VENV/.pcaif-editable-$pkg.sha256"
  pwant=$(find "$pkg_dir" -maxdepth 1 \( -name setup.py -o -name setup.cfg \) -exec cat {} + | sha256sum | cut -d' ' -f1)
  if [ ! -f "$pstamp" ] || [ "$(cat "$pstamp")" != "$pwant" ] || ! "$VENV/bin/python" -c "import $pkg" 2>/dev/null; then
    log "installing $pkg (editable)"
    # built with the venv's own setuptools and wheel (pinned in requirements.txt)
    "${PIP[@]}" install --no-deps --no-build-isolation -e "$pkg_dir" 2> >(grep -v "^WARNING: Location" >&2)
    echo "$pwant" > "$pstamp"
  fi
done
if [ -x scripts/build_ws.sh ]; then
  scripts/build_ws.sh
fi
log "ready: $VENV"
