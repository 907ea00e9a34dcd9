#!/usr/bin/env bash
# Start the headchair node graph, one process per node, as `ros2 run` would.
#
# Each node gets its package's parameter YAML (plus --params overlays). Uses `ros2 run` when that CLI
# is on PATH (native Jazzy install), else the venv's console scripts. Always loopback-only discovery,
# the Fast DDS shared-memory profile, and a domain id; with --part only link_node talks to the
# network (its own link domain, UDP-only profile; docs/two-hosts.md). On Ctrl-C / SIGTERM every child is stopped
# (SIGTERM, then SIGKILL of its whole process group): no orphans. When a node dies the
# script stops the others, names it, and exits non-zero; a node that finishes with status 0 (the
# camera at the end of a file) ends the graph cleanly with status 0.
set -uo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${HEADCHAIR_VENV:-$ROOT/.venv}

usage() {
  cat <<'EOF'
usage: scripts/graph.sh [options]

  --domain N          ROS_DOMAIN_ID for every node (default: $ROS_DOMAIN_ID or 0)
  --namespace NAME    run every node under /NAME (its topics and services then resolve there;
                      two graphs in two namespaces share a domain without seeing each other)
  --chair MODE        sim (sim_node), emulator (chair_emulator on a pseudo-terminal + driver_node),
                      serial:PATH (driver_node on a real port, e.g. serial:/dev/ttyUSB0), none
                      (default: sim)
  --params FILE       extra parameter YAML given to every node after its own (repeatable); keys
                      addressed per node (/**/NODE:), since a node refuses a key it does not declare
  --node-args N=ARGS  extra arguments for node N, e.g. --node-args 'camera_node=-p source:=render'
                      (ROS arguments go after the node's own --ros-args; repeatable)
  --only LIST         comma-separated node names to start (default: the whole graph)
  --extra CMD         also supervise this shell command as a child (repeatable; e.g. a recorder)
  --log-dir DIR       write each child's output to DIR/<name>.log instead of the terminal
  --run-dir DIR       where the emulator's pty link goes (default: a fresh temp dir)
  --panel HOST        also start headchair_panel (the caregiver's web page) bound to HOST
  --gesture           also start gesture_node (the user's eyes-closed arm/disarm gesture)
  --part P            all (default: one computer), vision (camera computer) or chair (chair
                      computer); a part also starts link_node, the authenticated relay to the other
  --split S           what crosses the link: angles (default: vision runs with the camera) or
                      images (JPEG frames cross, vision_node runs on the chair computer)
  --link-domain N     ROS_DOMAIN_ID of the link between the parts (default: --domain + 100)
  --link-peers LIST   static discovery on the link: ';'-separated addresses of the other computer
                      (networks without multicast); default: subnet (multicast) discovery
  --key-file FILE     pairing key of this installation (default: link_node's, see headchair_pair)
  --jpeg-quality Q    JPEG quality of the images split (default 80)
  -h, --help          this text

Nodes, in start order: camera_node vision_node fusion_node kinematic_node dynamic_node, then the chair,
then gesture_node with --gesture, and headchair_panel with --panel.
A node whose executable is not installed yet is skipped with a notice, except with a real chair:
--chair serial:PATH refuses to start unless every node is installed and none is left out by --only.
EOF
}

die() { printf 'graph: %s\n' "$*" >&2; exit 2; }

DOMAIN=${ROS_DOMAIN_ID:-0}
NAMESPACE=""
CHAIR=sim
PARAMS=()
declare -A NODE_ARGS=()
ONLY=""
EXTRAS=()
LOG_DIR=""
RUN_DIR=""
PANEL="" GESTURE=0
PART=all SPLIT=angles LINK_DOMAIN="" LINK_PEERS="" KEY_FILE="" JPEG=80
while (($#)); do
  case $1 in
    --domain) DOMAIN=${2:?}; shift 2 ;;
    --namespace) NAMESPACE=${2#/}; NAMESPACE=${NAMESPACE:?--namespace needs a name}; shift 2 ;;
    --chair) CHAIR=${2:?}; shift 2 ;;
    --params) PARAMS+=("$(realpath "${2:?}")"); shift 2 ;;
    --node-args) NODE_ARGS[${2%%=*}]+=" ${2#*=}"; shift 2 ;;
    --only) ONLY=",${2:?},"; shift 2 ;;
    --extra) EXTRAS+=("${2:?}"); shift 2 ;;
    --log-dir) LOG_DIR=${2:?}; shift 2 ;;
    --run-dir) RUN_DIR=${2:?}; shift 2 ;;
    --panel) PANEL=${2:?}; shift 2 ;;
    --gesture) GESTURE=1; shift ;;
    --part) PART=${2:?}; shift 2 ;;
    --split) SPLIT=${2:?}; shift 2 ;;
    --link-domain) LINK_DOMAIN=${2:?}; shift 2 ;;
    --link-peers) LINK_PEERS=${2:?}; shift 2 ;;
    --key-file) KEY_FILE=$(realpath "${2:?}"); shift 2 ;;
    --jpeg-quality) JPEG=${2:?}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; die "unknown option: $1" ;;
  esac
done
[[ $DOMAIN =~ ^[0-9]+$ && $DOMAIN -le 232 ]] || die "--domain must be 0..232, got $DOMAIN"
[[ -z $NAMESPACE || $NAMESPACE =~ ^[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$ ]] \
  || die "--namespace must be a ROS name (letters, digits, _ and /), got $NAMESPACE"
for f in "${PARAMS[@]}"; do [[ -r $f ]] || die "cannot read params file $f"; done
# Which nodes run on this computer: a part and its split (link_node only when split).
case $PART/$SPLIT in
  all/*) PART_NODES="" ;;
  vision/angles) PART_NODES=camera_node,vision_node ;;
  vision/images) PART_NODES=camera_node; NODE_ARGS[camera_node]+=" -p jpeg_quality:=$JPEG" ;;
  chair/angles) PART_NODES=fusion_node,kinematic_node,dynamic_node,sim_node,chair_emulator,driver_node ;;
  chair/images) PART_NODES=vision_node,fusion_node,kinematic_node,dynamic_node,sim_node,chair_emulator,driver_node
                NODE_ARGS[vision_node]+=" -p compressed_input:=true" ;;
  *) die "--part must be all, vision or chair and --split angles or images (got $PART, $SPLIT)" ;;
esac
[[ $PART == vision ]] && CHAIR=none
LINK_DOMAIN=${LINK_DOMAIN:-$((DOMAIN + 100))}
[[ $LINK_DOMAIN =~ ^[0-9]+$ && $LINK_DOMAIN -le 232 && $LINK_DOMAIN != "$DOMAIN" ]] \
  || die "--link-domain must be 0..232 and differ from --domain, got $LINK_DOMAIN"
in_part() { [[ -z $PART_NODES || ,$PART_NODES,link_node, == *",$1,"* ]]; }

export ROS_DOMAIN_ID=$DOMAIN
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_STATIC_PEERS
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$ROOT/scripts/fastdds_shm.xml}
export PYTHONUNBUFFERED=1
[[ -n $RUN_DIR ]] || RUN_DIR=${TMPDIR:-/tmp}/headchair-graph.$$.$RANDOM
mkdir -p "$RUN_DIR"
[[ -z $LOG_DIR ]] || mkdir -p "$LOG_DIR"

NAMES=()
PIDS=()

# Command line of a node: `ros2 run` on a native install, else the venv console script.
node_cmd() {
  local pkg=$1 exe=$2
  if command -v ros2 >/dev/null 2>&1; then
    printf 'ros2 run %q %q' "$pkg" "$exe"
  elif [[ -x $VENV/bin/$exe ]]; then
    printf '%q' "$VENV/bin/$exe"
  else
    return 1
  fi
}

# A real chair only runs with the whole chain: the gate, the controller and the driver's stop rules
# all take part in stopping it. A missing node is refused there, never skipped.
if [[ $CHAIR == serial:* ]]; then
  missing=()
  for pe in headchair_vision/camera_node headchair_vision/vision_node headchair_fusion/fusion_node \
            headchair_control/kinematic_node headchair_control/dynamic_node headchair_driver/driver_node; do
    pkg=${pe%/*} exe=${pe#*/}
    if [[ -n $ONLY && $ONLY != *",$exe,"* ]]; then
      missing+=("$exe (left out by --only)")
    elif command -v ros2 >/dev/null 2>&1; then
      prefix=$(ros2 pkg prefix "$pkg" 2>/dev/null) && [[ -x $prefix/lib/$pkg/$exe ]] \
        || missing+=("$pkg/$exe (not installed)")
    else
      [[ -x $VENV/bin/$exe ]] || missing+=("$pkg/$exe (not installed in $VENV)")
    fi
  done
  if ((${#missing[@]})); then
    printf 'graph: refusing to start a real chair (--chair %s) without the whole node chain; missing:\n' "$CHAIR" >&2
    printf 'graph:   %s\n' "${missing[@]}" >&2
    die "install every node (scripts/setup.sh) and start them all for a real chair"
  fi
fi

start_child() {  # name, shell command
  local name=$1 cmd=$2 out=/dev/stderr
  [[ -z $LOG_DIR ]] || out=$LOG_DIR/$name.log
  # setsid: each child leads its own process group, so stopping it also stops anything it spawned.
  setsid bash -c "$cmd" >>"$out" 2>&1 </dev/null &
  NAMES+=("$name")
  PIDS+=("$!")
  printf 'graph: started %s (pid %d)\n' "$name" "$!" >&2
}

start_node() {  # pkg, exe, extra ros args...
  local pkg=$1 exe=$2; shift 2
  [[ -z $ONLY || $ONLY == *",$exe,"* ]] || return 0
  in_part "$exe" || return 0
  local cmd
  if ! cmd=$(node_cmd "$pkg" "$exe"); then
    printf 'graph: %s/%s is not installed yet: skipped\n' "$pkg" "$exe" >&2
    return 0
  fi
  cmd+=" --ros-args"
  [[ -z $NAMESPACE ]] || cmd+=" -r __ns:=/$NAMESPACE"
  local yaml=$ROOT/$pkg/config/$exe.yaml
  [[ -f $yaml ]] && cmd+=" --params-file $(printf '%q' "$yaml")"
  local f
  for f in "${PARAMS[@]}"; do cmd+=" --params-file $(printf '%q' "$f")"; done
  (($#)) && cmd+=" $*"
  cmd+="${NODE_ARGS[$exe]:-}"
  # The relay alone talks to the network: UDP only, no shared memory (see the profile).
  local env=""
  [[ $exe == link_node ]] && env="FASTRTPS_DEFAULT_PROFILES_FILE=$(printf '%q' "$ROOT/scripts/fastdds_link.xml") "
  start_child "$exe" "${env}exec $cmd"
}

stop_all() {
  local i sig
  # SIGTERM first: background children of a script start with SIGINT ignored (POSIX), and rclpy,
  # the emulator and the recorder all stop cleanly on SIGTERM.
  for sig in TERM KILL; do
    local alive=0
    for i in "${!PIDS[@]}"; do
      if kill -0 "${PIDS[$i]}" 2>/dev/null; then
        alive=1
        kill "-$sig" -- "-${PIDS[$i]}" 2>/dev/null || kill "-$sig" "${PIDS[$i]}" 2>/dev/null
      fi
    done
    ((alive)) || break
    local t
    for t in $(seq 50); do
      local any=0
      for i in "${!PIDS[@]}"; do kill -0 "${PIDS[$i]}" 2>/dev/null && any=1; done
      ((any)) || break
      sleep 0.1
    done
  done
  # Reap, and stop anything left in the children's process groups.
  for i in "${!PIDS[@]}"; do kill -KILL -- "-${PIDS[$i]}" 2>/dev/null; wait "${PIDS[$i]}" 2>/dev/null; done
  [[ $RUN_DIR == */headchair-graph.* ]] && rm -rf "$RUN_DIR"
}

STOPPING=0
FAILED=0   # set once a node died: a signal arriving while we stop must not turn that into success
on_signal() {
  ((STOPPING)) && return
  STOPPING=1
  printf 'graph: %s received, stopping %d children\n' "$1" "${#PIDS[@]}" >&2
  stop_all
  exit "$FAILED"
}
trap 'on_signal SIGINT' INT
trap 'on_signal SIGTERM' TERM
trap 'on_signal SIGHUP' HUP

start_node headchair_vision camera_node
start_node headchair_vision vision_node
start_node headchair_fusion fusion_node
start_node headchair_control kinematic_node
start_node headchair_control dynamic_node
case $CHAIR in
  sim) start_node headchair_sim sim_node ;;
  emulator)
    link=$RUN_DIR/chair.pty
    if [[ -z $ONLY || $ONLY == *",chair_emulator,"* ]] && in_part chair_emulator && cmd=$(node_cmd headchair_sim chair_emulator); then
      start_child chair_emulator "exec $cmd --link $(printf '%q' "$link")"
      for _ in $(seq 100); do [[ -e $link ]] && break; sleep 0.05; done
      [[ -e $link ]] || { stop_all; die "chair_emulator did not create $link"; }
    fi
    start_node headchair_driver driver_node -p "port:=$link"
    ;;
  serial:*) start_node headchair_driver driver_node -p "port:=${CHAIR#serial:}" ;;
  none) ;;
  *) stop_all; die "--chair must be sim, emulator, serial:PATH or none (got $CHAIR)" ;;
esac
((GESTURE)) && start_node headchair_panel gesture_node
[[ -n $PANEL ]] && start_node headchair_panel headchair_panel -p "host:=$PANEL"
if [[ $PART != all ]]; then
  link_args=(-p "role:=$PART" -p "split:=$SPLIT" -p "link_domain:=$LINK_DOMAIN")
  [[ -n $LINK_PEERS ]] && link_args+=(-p link_discovery:=static -p "link_peers:=$(printf '%q' "$LINK_PEERS")")
  [[ -n $KEY_FILE ]] && link_args+=(-p "key_file:=$(printf '%q' "$KEY_FILE")")
  start_node headchair_link link_node "${link_args[@]}"
fi
for i in "${!EXTRAS[@]}"; do start_child "extra$i" "${EXTRAS[$i]}"; done
((${#PIDS[@]})) || die "no node to start"

# Supervise: the first child to exit ends the graph.
while :; do
  wait -n -p done_pid "${PIDS[@]}"
  rc=$?
  ((STOPPING)) && exit 0
  [[ -n ${done_pid:-} ]] || continue
  name=?
  for i in "${!PIDS[@]}"; do [[ ${PIDS[$i]} == "$done_pid" ]] && name=${NAMES[$i]}; done
  if ((rc == 0)); then
    printf 'graph: %s finished; stopping the graph\n' "$name" >&2
    STOPPING=1
    stop_all
    exit 0
  fi
  FAILED=1
  printf 'graph: ERROR: node %s died (exit %d); stopping the graph\n' "$name" "$rc" >&2
  STOPPING=1
  stop_all
  exit 1
done
