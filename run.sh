#!/usr/bin/env bash
# headchair: drive a (simulated) wheelchair from a face, record the experiment, report it.
#
# With no arguments: set up if needed, then run the whole graph (scripts/graph.sh) on the
# built-in rendered driving sequence -> vision -> fusion -> control -> driver -> chair emulator
# over a pseudo-terminal, calibrate and enable automatically (demo only), stop at the end of the
# input, record every topic, write the report and print where the bag and report are.
set -uo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
VENV=${HEADCHAIR_VENV:-$ROOT/.venv}
PY=$VENV/bin/python

usage() {
  cat <<'EOF'
usage: ./run.sh [options]

  --input SRC        /dev/videoN (webcam), a video file, an image folder, or a rosbag2 folder
                     to replay (its /camera/image_raw); default: the built-in rendered drive
  --chair MODE       sim (simulated chair), emulator (serial chair emulator on a pseudo-
                     terminal + driver_node), serial:PATH (a real chair, e.g. serial:/dev/ttyUSB0)
                     (default: emulator)
  --duration S       stop after S seconds (default: at the end of a file input; a webcam runs
                     until Ctrl-C)
  --out DIR          where the bag, report and logs go (default: out/<timestamp>/)
  --no-record        do not record (and so no report)
  --params FILE      extra parameter YAML for every node (e.g. per-user gains), keys addressed
                     per node (/**/kinematic_node: ...; a key no node declares stops it); repeatable
  --auto-enable      calibrate on the first still seconds of the input, then enable the chair.
                     Default for the rendered demo and for recorded inputs (video, folder, bag)
                     driving the simulated chair or the emulator; NEVER the default for a webcam
                     or a real chair, where a person decides when the chair may move
  --no-auto-enable   never calibrate or enable automatically
  --domain N         ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)
  --panel            also serve the caregiver's web panel on http://127.0.0.1:8080/
  --panel-host ADDR  serve the panel on ADDR instead (e.g. 0.0.0.0 for a tablet on the chair's
                     own network); its controls then need the token it prints at start
  --gesture          also run gesture_node (the user's eyes-closed arm/disarm gesture); off by
                     default: a long loss of both eyes can still read as a closed-eye gesture
                     (docs/people.md), so a person chooses to turn it on
  --part P           all (default), vision (this is the camera computer: camera, and vision in
                     the angles split, no recording) or chair (the chair computer: the rest,
                     recorded; the camera runs on the other computer). See docs/two-hosts.md
  --split S, --link-domain N, --link-peers LIST, --key-file FILE
                     the link between the parts, as scripts/graph.sh takes them
  --namespace NAME   run the whole graph, recorder and status line under /NAME (the bag keeps
                     the contract's names, so its report reads the same)
  -h, --help         this text

Keys (on a terminal): c calibrate (hold the head still, looking straight), e enable, d disable,
space or Esc E-STOP (latched), x release the E-stop, q quit. Ctrl-C also stops the graph; the
bag is still closed properly and the report written.
EOF
}

die() { printf 'run: %s\n' "$*" >&2; exit 2; }

INPUT="" CHAIR=emulator DURATION="" OUT="" RECORD=1 AUTO="" DOMAIN=${ROS_DOMAIN_ID:-0} NS=""
PANEL="" GESTURE=0
PARAMS=()
PART=all LINK_ARGS=()
while (($#)); do
  case $1 in
    --input) INPUT=${2:?--input needs a value}; shift 2 ;;
    --chair) CHAIR=${2:?--chair needs a value}; shift 2 ;;
    --duration) DURATION=${2:?--duration needs a value}; shift 2 ;;
    --out) OUT=${2:?--out needs a value}; shift 2 ;;
    --no-record) RECORD=0; shift ;;
    --params) PARAMS+=(--params "$(realpath "${2:?--params needs a file}")"); shift 2 ;;
    --auto-enable) AUTO=1; shift ;;
    --no-auto-enable) AUTO=0; shift ;;
    --domain) DOMAIN=${2:?--domain needs a value}; shift 2 ;;
    --panel) PANEL=${PANEL:-127.0.0.1}; shift ;;
    --panel-host) PANEL=${2:?--panel-host needs an address}; shift 2 ;;
    --gesture) GESTURE=1; shift ;;
    --no-gesture) GESTURE=0; shift ;;
    --part) PART=${2:?--part needs a value}; shift 2 ;;
    --split|--link-domain|--link-peers) LINK_ARGS+=("$1" "${2:?$1 needs a value}"); shift 2 ;;
    --key-file) LINK_ARGS+=(--key-file "$(realpath "${2:?--key-file needs a file}")"); shift 2 ;;
    --namespace) NS=${2#/}; NS=${NS:?--namespace needs a name}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; die "unknown option: $1" ;;
  esac
done
case $CHAIR in sim|emulator|serial:?*) ;; *) die "--chair must be sim, emulator or serial:PATH" ;; esac
case $PART in all) ;; vision) RECORD=0 AUTO=0 ;; chair) ;; *) die "--part must be all, vision or chair" ;; esac
[[ $PART != all ]] && LINK_ARGS=(--part "$PART" "${LINK_ARGS[@]}")
[[ -z $NS || $NS =~ ^[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$ ]] \
  || die "--namespace must be a ROS name (letters, digits, _ and /), got $NS"
# Every ROS process of the run resolves its names under /NS; READY names are absolute.
NS_ARGS=() NSP=""
[[ -z $NS ]] || { NS_ARGS=(-r "__ns:=/$NS"); NSP=/$NS; }
if [[ -n $DURATION ]] && ! [[ $DURATION =~ ^[0-9]+([.][0-9]+)?$ ]]; then
  die "--duration must be a number of seconds, got $DURATION"
fi

"$ROOT/scripts/setup.sh" >/dev/null || die "set-up failed (run scripts/setup.sh to see why)"

read -r KIND TOTAL REPLAY_TOPICS < <("$PY" -m headchair_sim.experiments.inputs ${INPUT:+"$INPUT"}) \
  || die "cannot use --input ${INPUT:-<render>}"
[[ -n ${KIND:-} ]] || exit 2
if [[ -z $AUTO ]]; then
  AUTO=0
  [[ $KIND != webcam && $CHAIR != serial:* ]] && AUTO=1
fi
if ((AUTO)) && [[ $CHAIR == serial:* ]]; then
  printf 'run: WARNING: --auto-enable with a real chair: it will move by itself\n' >&2
fi

OUT=${OUT:-$ROOT/out/$(date +%Y%m%d_%H%M%S)}
[[ -e $OUT/bag ]] && die "$OUT/bag exists already: choose another --out"
mkdir -p "$OUT/logs" || die "cannot create $OUT"
OUT=$(realpath "$OUT")

export ROS_DOMAIN_ID=$DOMAIN
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_STATIC_PEERS
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$ROOT/scripts/fastdds_shm.xml}
export PYTHONUNBUFFERED=1

# The graph without its camera starts first; camera_node (render, webcam, video, folder) starts
# in a second graph.sh once vision, fusion, control and the recorder listen, so no frame of a
# file input is lost to a node still starting (the demo calibrates on its first 2 s). A bag is
# replayed by headchair_replay instead, which itself waits for its subscribers.
MAIN_NODES=vision_node,fusion_node,kinematic_node,dynamic_node,sim_node,chair_emulator,driver_node
((GESTURE)) && MAIN_NODES+=,gesture_node
[[ -n $PANEL ]] && MAIN_NODES+=,headchair_panel
MAIN_NODES+=,link_node
GRAPH_ARGS=(--domain "$DOMAIN" --chair "$CHAIR" --log-dir "$OUT/logs" --only "$MAIN_NODES" "${LINK_ARGS[@]}")
CAMERA_ARGS=(--domain "$DOMAIN" --chair none --log-dir "$OUT/logs" --only camera_node "${LINK_ARGS[@]}")
((GESTURE)) && GRAPH_ARGS+=(--gesture)
[[ -n $PANEL ]] && GRAPH_ARGS+=(--panel "$PANEL" --node-args "vision_node=-p debug_image_rate:=10.0")
[[ -z $NS ]] || { GRAPH_ARGS+=(--namespace "$NS"); CAMERA_ARGS+=(--namespace "$NS"); }
# Recorded inputs under auto-enable (nobody in a chair: render, video, folder, or a bag of them)
# get the demo's shorter calibration window; a webcam never does.
if [[ $KIND != webcam ]] && ((AUTO)); then
  GRAPH_ARGS+=(--params "$ROOT/headchair_sim/config/demo.yaml")
fi
GRAPH_ARGS+=("${PARAMS[@]}")
CAMERA_ARGS+=("${PARAMS[@]}")
case $KIND in
  render) CAMERA_ARGS+=(--node-args "camera_node=-p source:=render -p exit_at_end:=true") ;;
  webcam) CAMERA_ARGS+=(--node-args "camera_node=-p source:=$INPUT") ;;
  video|folder)
    CAMERA_ARGS+=(--node-args "camera_node=-p source:=$(printf '%q' "$(realpath "$INPUT")") -p exit_at_end:=true") ;;
  bag)
    # The user's calibration recorded in the bag, if any: vision starts with it, no guessing.
    if "$PY" -m headchair_vision.core.offline_calibration "$INPUT" "$OUT/calibration.npz" \
         >>"$OUT/logs/calibration.log" 2>&1; then
      GRAPH_ARGS+=(--node-args "vision_node=-p calibration_file:=$(printf '%q' "$OUT/calibration.npz")")
    fi
    GRAPH_ARGS+=(--extra "exec $(printf '%q ' "$VENV/bin/headchair_replay" "$(realpath "$INPUT")" \
                   --topics ${REPLAY_TOPICS//,/ } --wait-subscribers 30 \
                   --wait-for "/camera/image_raw:$((1 + RECORD))" --ros-args "${NS_ARGS[@]}")")
    ;;
esac
# camera_node also waits until it has matched them itself, so DDS discovery costs no frame.
[[ $KIND == bag ]] || CAMERA_ARGS+=(--node-args "camera_node=-p wait_for_subscribers:=$((1 + RECORD))")
# Who must be listening before the camera starts (the recorder counts where it records).
READY=("$NSP/camera/image_raw:$((1 + RECORD))" "$NSP/headchair/pose/homography:$((1 + RECORD))"
       "$NSP/headchair/head:$((2 + RECORD + AUTO))" "$NSP/headchair/cmd_vel_ref_stamped:1")
# A part waits for what runs on its own computer only; the chair computer starts no camera.
if [[ $PART == vision ]]; then
  READY=("$NSP/headchair/pose/homography:1")
  [[ " ${LINK_ARGS[*]} " == *" --split images "* ]] && READY=("$NSP/camera/image_raw/compressed:1")
fi

CHILDREN=()
start() {  # name, command...: own process group, output to the log
  local name=$1; shift
  setsid "$@" >>"$OUT/logs/$name.log" 2>&1 </dev/null &
  CHILDREN+=("$!")
  eval "PID_$name=$!"
}
stop() {  # pid, signal: stop a child's process group and wait for it (up to 15 s)
  local pid=$1 sig=${2:-INT} t
  kill -0 "$pid" 2>/dev/null || { wait "$pid" 2>/dev/null; return 0; }
  kill "-$sig" -- "-$pid" 2>/dev/null
  for t in $(seq 150); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && kill -KILL -- "-$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
}

if ((RECORD)); then
  # The recorder starts first and subscribes to the topic contract before any node publishes.
  start record "$VENV/bin/headchair_record" -o "$OUT/bag" --ros-args "${NS_ARGS[@]}" \
    --params-file "$ROOT/headchair_sim/config/headchair_record.yaml"
  for _ in $(seq 100); do
    grep -q 'recording into' "$OUT/logs/record.log" 2>/dev/null && break
    kill -0 "$PID_record" 2>/dev/null || die "recorder failed: $(tail -3 "$OUT/logs/record.log")"
    sleep 0.1
  done
fi

# The status line goes to the terminal (its log lines to the bag's /rosout only, so they do not
# break the line); without a terminal, a line every 2 s goes to logs/status.log.
STATUS_ARGS=(--total-frames "${TOTAL:-0}")
((AUTO)) && STATUS_ARGS+=(--auto-enable)
# A helper at the terminal presses the gate's buttons with keys; q ends this run (SIGTERM).
STTY_SAVED=""
if [[ -t 0 && -t 2 ]]; then
  STATUS_ARGS+=(--keys --quit-pid $$)
  STTY_SAVED=$(stty -g 2>/dev/null)
fi
if [[ -t 2 ]]; then
  "$VENV/bin/headchair_status" "${STATUS_ARGS[@]}" --ros-args "${NS_ARGS[@]}" --disable-stdout-logs \
    >>"$OUT/logs/status.log" </dev/null &
else
  "$VENV/bin/headchair_status" "${STATUS_ARGS[@]}" --ros-args "${NS_ARGS[@]}" \
    >>"$OUT/logs/status.log" 2>&1 </dev/null &
fi
PID_status=$!

printf 'run: %s input, chair %s, domain %s, auto-enable %s; logs in %s/logs\n' \
  "$KIND" "$CHAIR" "$DOMAIN" "$( ((AUTO)) && echo on || echo off)" "$OUT" >&2
setsid "$ROOT/scripts/graph.sh" "${GRAPH_ARGS[@]}" 2>>"$OUT/logs/graph.log" </dev/null &
PID_graph=$!
PID_camera=""
INTERRUPTED=0
stop_graphs() { kill -TERM -- "-$PID_graph" 2>/dev/null; [[ -n $PID_camera ]] && kill -TERM -- "-$PID_camera" 2>/dev/null; }
trap 'INTERRUPTED=1; stop_graphs' INT TERM HUP   # HUP: the terminal was closed
# The chair computer starts no camera: its frames or angles come over the link.
if [[ $KIND != bag && $PART != chair ]]; then
  "$VENV/bin/headchair_status" --wait-for "${READY[@]}" --timeout 90 >>"$OUT/logs/status.log" 2>&1 &
  PID_ready=$!
  while kill -0 "$PID_ready" 2>/dev/null && kill -0 "$PID_graph" 2>/dev/null; do sleep 0.1; done
  if ! kill -0 "$PID_graph" 2>/dev/null || ! wait "$PID_ready"; then
    kill "$PID_ready" 2>/dev/null
    ((INTERRUPTED)) || printf 'run: the graph did not come up: see %s/logs/graph.log\n' "$OUT" >&2
    stop_graphs
  elif ((!INTERRUPTED)); then
    setsid "$ROOT/scripts/graph.sh" "${CAMERA_ARGS[@]}" 2>>"$OUT/logs/camera_graph.log" </dev/null &
    PID_camera=$!
  fi
fi
if [[ -n $PANEL ]] && ((!INTERRUPTED)); then   # where the panel is, and its control token
  for _ in $(seq 300); do
    grep -q 'control token' "$OUT/logs/headchair_panel.log" 2>/dev/null && break
    kill -0 "$PID_graph" 2>/dev/null || break
    sleep 0.1
  done
  grep -h '^headchair_panel:' "$OUT/logs/headchair_panel.log" >&2 2>/dev/null \
    || printf 'run: the panel did not start: see %s/logs/headchair_panel.log\n' "$OUT" >&2
fi
if [[ -n $DURATION ]]; then
  ( sleep "$DURATION"; kill -TERM "$PID_graph" ${PID_camera:+"$PID_camera"} 2>/dev/null ) &
  PID_timer=$!
fi
# The first graph to end (camera: end of input; main: a node died) ends the run.
wait -n "$PID_graph" ${PID_camera:+"$PID_camera"}
while kill -0 "$PID_graph" 2>/dev/null && { [[ -z $PID_camera ]] || kill -0 "$PID_camera" 2>/dev/null; }; do
  wait -n "$PID_graph" ${PID_camera:+"$PID_camera"}
done
stop_graphs
wait "$PID_graph"; GRAPH_RC=$?
if [[ -n $PID_camera ]]; then wait "$PID_camera"; CAMERA_RC=$?; ((GRAPH_RC)) || GRAPH_RC=$CAMERA_RC; fi
trap - INT TERM HUP
[[ -n ${PID_timer:-} ]] && kill "$PID_timer" 2>/dev/null

# Stop the listeners, then close the bag (SIGINT: the recorder drains its queue first).
kill -INT "$PID_status" 2>/dev/null; wait "$PID_status" 2>/dev/null
[[ -n $STTY_SAVED ]] && stty "$STTY_SAVED" 2>/dev/null   # the keys' cbreak mode, whatever happened
RC=0
if ((GRAPH_RC != 0 && !INTERRUPTED)); then
  printf 'run: the graph failed (exit %d): %s\n' "$GRAPH_RC" "$(cat "$OUT"/logs/*graph.log | grep ERROR | tail -1)" >&2
  RC=1
fi
if ((RECORD)); then
  stop "$PID_record" INT
  grep -h 'headchair_record:' "$OUT/logs/record.log" | tail -1 >&2
  if [[ -f $OUT/bag/metadata.yaml ]] && "$VENV/bin/headchair_report" "$OUT/bag" -o "$OUT/report" >>"$OUT/logs/report.log" 2>&1; then
    printf 'bag:    %s\nreport: %s\n' "$OUT/bag" "$OUT/report/summary.md"
  else
    printf 'run: no report: %s\n' "$(tail -1 "$OUT/logs/report.log" 2>/dev/null)" >&2
    RC=1
  fi
fi
printf 'logs:   %s\n' "$OUT/logs"
exit $RC
