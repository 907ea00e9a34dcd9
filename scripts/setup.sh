#!/usr/bin/env bash
# Idempotent workspace set-up shared by ./run.sh and ./test.sh.
#
# Creates $HEADCHAIR_VENV (default .venv) with python3.11, installs the pinned requirements, builds
# the headchair_msgs interfaces into the venv prefix (so `from headchair_msgs.msg import ...` needs
# no environment variables) and installs the ament_python packages in editable mode.
# A stamp written only after every step succeeded marks the venv complete; a second run with
# nothing changed only compares the stamp (well under 5 s).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${HEADCHAIR_VENV:-$ROOT/.venv}
PYTHON=${HEADCHAIR_PYTHON:-python3.11}
STAMP=$VENV/.headchair-setup-complete
PY_PACKAGES=(headchair_common headchair_vision headchair_fusion headchair_control headchair_driver headchair_sim headchair_link)

log() { printf '[setup] %s\n' "$*" >&2; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

# Everything the stamp depends on: a change to any of these re-runs the set-up.
fingerprint() {
  (
    cd "$ROOT"
    cat scripts/setup.sh requirements.lock
    find headchair_msgs vendor -type f \( -name '*.msg' -o -name '*.srv' -o -name 'CMakeLists.txt' -o -name 'package.xml' \) | sort | xargs cat
    for p in "${PY_PACKAGES[@]}"; do cat "$p/setup.py" "$p/setup.cfg" "$p/package.xml"; done
  ) | sha256sum | cut -d' ' -f1
}

check_tools() {
  local missing=()
  command -v "$PYTHON" >/dev/null 2>&1 || missing+=("python3.11 (apt-get install python3.11 python3.11-venv python3.11-dev)")
  command -v cmake >/dev/null 2>&1 || missing+=("cmake (apt-get install cmake)")
  command -v g++ >/dev/null 2>&1 || missing+=("g++ (apt-get install g++)")
  command -v make >/dev/null 2>&1 || missing+=("make (apt-get install make)")
  if command -v "$PYTHON" >/dev/null 2>&1 \
      && ! "$PYTHON" -c 'import os, sysconfig, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' 2>/dev/null; then
    missing+=("Python 3.11 headers (apt-get install python3.11-dev)")
  fi
  if command -v "$PYTHON" >/dev/null 2>&1 && ! "$PYTHON" -c 'import venv, ensurepip' 2>/dev/null; then
    missing+=("python3.11 venv module (apt-get install python3.11-venv)")
  fi
  if ((${#missing[@]})); then
    local m
    for m in "${missing[@]}"; do printf '[setup] ERROR: missing system tool: %s\n' "$m" >&2; done
    printf '[setup] ERROR: install them with: apt-get update && apt-get install -y' >&2
    for m in "${missing[@]}"; do printf ' %s' "$(sed -E 's/.*apt-get install ([^)]*)\)/\1/' <<<"$m")"; done >&2
    printf '\n' >&2
    exit 1
  fi
}

want=$(fingerprint)
if [[ -f $STAMP && $(cat "$STAMP") == "$want" && -x $VENV/bin/python ]]; then
  exit 0
fi

check_tools
# OpenCV's sample photos (messi5.jpg: a face of the 3D-head accuracy ground truth), from Debian.
if ! dpkg-query -W -f='${Status}' opencv-doc 2>/dev/null | grep -q 'install ok installed'; then
  log "installing opencv-doc (face photo of the accuracy ground truth)"
  { apt-get -o DPkg::Lock::Timeout=600 update -qq \
      && apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends opencv-doc; } >/dev/null \
    || log "WARNING: opencv-doc not installed; the 'messi' faces of the ground truth are unavailable"
fi
mkdir -p "$(dirname "$VENV")"
exec 9>"$VENV.setup.lock"
flock 9   # concurrent ./test.sh runs wait for one set-up instead of racing it
if [[ -f $STAMP && $(cat "$STAMP") == "$want" && -x $VENV/bin/python ]]; then
  exit 0
fi
rm -f "$STAMP"
trap 'printf "[setup] ERROR: set-up failed; %s is marked incomplete and will be rebuilt on the next run\n" "$VENV" >&2' ERR

if [[ ! -x $VENV/bin/python ]]; then
  log "creating $VENV with $PYTHON"
  "$PYTHON" -m venv "$VENV"
fi

log "installing pinned requirements (first run: a few minutes)"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check --upgrade 'pip>=24'
"$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.lock"

"$VENV/bin/python" "$ROOT/scripts/fix_wheel_cmake.py" "$VENV"
touch "$VENV/COLCON_IGNORE"
# tf2_msgs (no wheel ships it; /tf needs TFMessage) first, then headchair_msgs.
for SRC in "$ROOT/vendor/tf2_msgs" "$ROOT/headchair_msgs"; do
log "building $(basename "$SRC") into the venv"
BUILD=$VENV/_build/$(basename "$SRC")
mkdir -p "$BUILD"
(
  export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
  cmake -S "$SRC" -B "$BUILD" -DCMAKE_INSTALL_PREFIX="$VENV" \
    -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release >"$BUILD/cmake.log" 2>&1 \
    || { tail -n 30 "$BUILD/cmake.log" >&2; exit 1; }
  cmake --build "$BUILD" -j"$(nproc)" >"$BUILD/build.log" 2>&1 || { tail -n 30 "$BUILD/build.log" >&2; exit 1; }
  cmake --install "$BUILD" >"$BUILD/install.log" 2>&1 || { tail -n 30 "$BUILD/install.log" >&2; exit 1; }
)
done
"$VENV/bin/python" -c 'from headchair_msgs.msg import HeadAngles, FaceFeatures, ChairState; from tf2_msgs.msg import TFMessage' \
  || die "headchair_msgs or tf2_msgs was built but does not import"

log "installing the ament_python packages (editable)"
args=()
for p in "${PY_PACKAGES[@]}"; do args+=(-e "$ROOT/$p"); done
"$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation "${args[@]}" \
  >"$VENV/_build/pip-editable.log" 2>&1 || { tail -n 30 "$VENV/_build/pip-editable.log" >&2; exit 1; }

echo "$want" >"$STAMP"
trap - ERR
log "done: $VENV"
