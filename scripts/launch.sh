#!/usr/bin/env bash
# Run the ROS 2 node graph once: start planner, preshaper, controller, plant and evaluator,
# wait until the evaluator reports the motion complete (with --repeat N: N motions), print its
# summary, stop every node.
# Ctrl-C at any moment stops all nodes within 2 s and exits 0.
set -euo pipefail

usage() {
  cat <<'EOF'
usage: scripts/launch.sh [--mode pd|preshape|preshape-friction|trapezoid] [--torque-limit NM]
                         [--plant ideal|friction|full] [--real-time] [--out DIR]
                         [--summary FILE] [--timeout S] [--repeat N] [--no-record] [--no-fork]
                         [--robot NAME]

  --mode          preshaper stages / profile, as `toc-ros simulate --mode` (default preshape-friction)
  --torque-limit  planning limits +-NM (default: the config's +-10 N m)
  --plant         plant level (default: the config's, full)
  --real-time     plant and controller on the wall clock at 1 kHz (default: lock-step)
  --out DIR       node logs, params.yaml, summary.json and run.csv (default: out/launch)
  --summary FILE  also write the end-of-motion summary there (JSON, `toc-ros simulate --json` keys)
  --timeout S     give up when no summary comes within S seconds (default 120)
  --no-record     do not record the run's topics to DIR/run.mcap (the recorder node costs loop speed)
  --no-fork       start each node as its own executable (`ros2 run toc_ros <node>`, or the console
                  script toc-ros-<node>), not forked from one process that imported them all
  --robot NAME    a serial arm instead of the five-bar: its packaged config/NAME.yaml (ur5,
                  ur5_direct, panda) as every node's config_file; modes pd, preshape,
                  preshape-friction, plant ideal or friction (direct drives also full; default:
                  the config's), one motion; the summary in joint space (rad)
  --repeat N      run the motion N times, each after its return along the reversed path, the
                  preshaper learning its reference from every repetition; one line per repetition,
                  then their table (--timeout then counts per repetition)
EOF
}

repo=$(cd "$(dirname "$0")/.." && pwd)
mode=preshape-friction torque="" plant="" timing=lockstep out="" summary="" timeout=120 record=1 repeat=1 robot=""
fork=1
while [ $# -gt 0 ]; do
  case "$1" in
    --mode) mode=${2:?--mode needs a value}; shift 2 ;;
    --torque-limit) torque=${2:?--torque-limit needs a value}; shift 2 ;;
    --plant) plant=${2:?--plant needs a value}; shift 2 ;;
    --real-time) timing=realtime; shift ;;
    --out) out=${2:?--out needs a value}; shift 2 ;;
    --summary) summary=${2:?--summary needs a value}; shift 2 ;;
    --timeout) timeout=${2:?--timeout needs a value}; shift 2 ;;
    --no-record) record=0; shift ;;
    --no-fork) fork=0; shift ;;
    --repeat) repeat=${2:?--repeat needs a value}; shift 2 ;;
    --robot) robot=${2:?--robot needs a value}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "launch: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done

# Ctrl-C / SIGTERM only set a flag; helper commands run in a session of their own (setsid -w)
# so that the terminal's SIGINT cannot cut them short (no half-done install, no traceback),
# and the flag is acted on between steps.
interrupted=0
trap 'interrupted=1' INT TERM
quit_if_interrupted() { if [ $interrupted = 1 ]; then echo "[launch] interrupted" >&2; exit 0; fi; }

if [ "${TOC_ROS_SKIP_SETUP:-0}" != 1 ]; then
  setsid -w bash "$repo/scripts/setup_venv.sh"
  # what setup_venv.sh exports when sourced
  export AMENT_PREFIX_PATH="$repo/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export PATH="$repo/.venv/bin:$PATH"
fi
quit_if_interrupted
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
out=${out:-$repo/out/launch}
mkdir -p "$out/logs"
pushd "$out" >/dev/null; out=$PWD; popd >/dev/null  # (an absolute path, in this shell)
rm -f "$out/summary.json" "$out/summaries.jsonl"

pids=()
names=()
forker_pid=""
start() {  # start node $1 with the extra arguments after it
  local node=$1 cmd
  shift
  : > "$out/logs/$node.log"
  if [ "$runner" = fork ]; then
    # (each forked node leads a session of its own, as below, and ends when the server does)
    local IFS=$'\t'
    echo "$node	$out/logs/$node.log	--ros-args	--params-file	$out/params.yaml${*:+	$*}" >&"$forker_in"
    forker_answer started
    pids+=("$answer")
    names+=("$node")
    return 0
  fi
  if [ "$runner" = "toc-ros-" ]; then cmd=("toc-ros-$node"); else cmd=(ros2 run toc_ros "$node"); fi
  # setsid: each node leads its own process group, so a signal to the group also reaches the
  # child of `ros2 run` (which does not forward signals), and Ctrl-C reaches only this script.
  setsid "${cmd[@]}" --ros-args --params-file "$out/params.yaml" "$@" >> "$out/logs/$node.log" 2>&1 &
  pids+=($!)
  names+=("$node")
}

forker_answer() {  # the fork server's next line of the kind $1 ("ready", "started"): into $answer
  local line
  answer=""
  while [ -z "$answer" ]; do
    if read -r -t 0.1 line <&"$forker_out"; then
      if [[ $line =~ \"$1\":\ ([0-9]+)(,\ \"package\":\ \"([^\"]*)\")? ]]; then
        answer=${BASH_REMATCH[1]} package=${BASH_REMATCH[3]}
      fi
    elif ! kill -0 "$forker_pid" 2>/dev/null; then
      echo "[launch] the node fork server ended; its log ($out/logs/forker.log):" >&2
      tail -n 20 "$out/logs/forker.log" >&2
      exit 1
    fi
    quit_if_interrupted
  done
}

alive() { kill -0 -- "-$1" 2>/dev/null; }

stop_all() {
  local p t
  # (a node just forked may not lead its session yet: then the signal goes to it alone)
  for p in "${pids[@]}"; do kill -TERM -- "-$p" 2>/dev/null || kill -TERM "$p" 2>/dev/null || true; done
  for ((t = 0; t < 15 && ${#pids[@]} > 0; t++)); do
    local any=0
    for p in "${pids[@]}"; do alive "$p" && any=1; done
    [ $any = 0 ] && break
    sleep 0.1 || true  # (a Ctrl-C ends the sleep; the flag is checked next)
  done
  for p in "${pids[@]}"; do kill -KILL -- "-$p" 2>/dev/null || true; done
  if [ -n "$forker_pid" ]; then  # (the nodes it forked get SIGTERM when it ends)
    kill -TERM "$forker_pid" 2>/dev/null || true
    forker_pid=""
  fi
  wait 2>/dev/null || true
}

trap stop_all EXIT  # whatever ends this script (an error included) ends the nodes too
export TOC_ROS_LAUNCHER_PID=$$  # a node ends when this script dies, even by SIGKILL (toc_ros/nodes)
args=(params --mode "$mode" --timing "$timing" --out "$out" --repeat "$repeat")
# Fast DDS discovery timing of toc_ros.nodes.graph.DDS_PROFILE (participants announced every
# 0.2 s: nodes that start seconds apart on a busy host find each other at once), unless the
# environment names a profiles file of its own
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]; then
  args+=(--dds-profile "$out/fastdds.xml")
  export FASTRTPS_DEFAULT_PROFILES_FILE="$out/fastdds.xml"
fi
[ -n "$torque" ] && args+=(--torque-limit "$torque")
[ -n "$plant" ] && args+=(--plant "$plant")
[ -n "$robot" ] && args+=(--robot "$robot")
if [ $fork = 1 ]; then
  # The nodes are forked from one process that imports numpy, numba, rclpy and the nodes once and
  # loads their compiled kernels (toc_ros/nodes/forker.py), started here to import while the
  # parameters are written. Its requests: node, log, arguments, tab-separated.
  runner=fork
  : > "$out/logs/forker.log"
  coproc FORKER { exec setsid python -P -m toc_ros.nodes.forker 2>>"$out/logs/forker.log"; }
  forker_pid=$FORKER_PID forker_in=${FORKER[1]} forker_out=${FORKER[0]}
fi

setsid -w python -m toc_ros.nodes.launch_tools "${args[@]}" > "$out/params.yaml"
quit_if_interrupted

if [ $fork = 1 ]; then
  forker_answer ready
  echo "[launch] nodes forked from $package (python -m toc_ros.nodes.forker)" >&2
elif command -v ros2 >/dev/null 2>&1; then
  runner="ros2 run toc_ros"
  # where `ros2 run` finds the package: the first prefix of AMENT_PREFIX_PATH that has it
  prefix=$(setsid -w python -c "from ament_index_python.packages import get_package_prefix as p; print(p('toc_ros'))" \
           2>/dev/null || echo "? (toc_ros not in AMENT_PREFIX_PATH)")
  echo "[launch] nodes from $prefix (ros2 run toc_ros <node>)" >&2
else
  runner="toc-ros-"
  # (no command substitution here: a Ctrl-C that ends one would end this script with 130)
  exe="?/bin/toc-ros-plant (not on PATH)"
  hash toc-ros-plant 2>/dev/null && exe=${BASH_CMDS[toc-ros-plant]}
  bin=${exe%/*}
  echo "[launch] nodes from ${bin%/*} (console scripts $bin/toc-ros-<node>)" >&2
fi
quit_if_interrupted

echo "[launch] logs in $out/logs" >&2
rm -f "$out/run.mcap"
gate=()
if [ $record = 1 ]; then
  start recorder -p "output:=$out/run.mcap"  # every topic of the run, to MCAP
  gate=(-p wait_for_subscribers:=2)  # plant and controller wait for the recorder as for the evaluator
fi
# (-p names go to the node itself, which refuses one it does not declare: the gate only to these two)
start evaluator
start plant "${gate[@]}"
start controller "${gate[@]}"
start preshaper
start planner

code=0
start_s=$SECONDS
shown=0  # repetitions printed
count_scored() {  # motions scored so far, into $scored (in this shell: no subshell that a Ctrl-C could kill)
  local _
  scored=0
  if [ -f "$out/summaries.jsonl" ]; then
    while IFS= read -r _; do scored=$((scored + 1)); done < "$out/summaries.jsonl"
  fi
}
show_scored() {  # print the repetitions scored since the last call (with --repeat)
  [ "$repeat" -gt 1 ] || return 0
  while [ "$shown" -lt "$scored" ]; do
    shown=$((shown + 1))
    setsid -w python -m toc_ros.nodes.launch_tools repetition "$out/summaries.jsonl" "$shown"
    start_s=$SECONDS  # the timeout counts per repetition
  done
}
while count_scored; [ "$scored" -lt "$repeat" ]; do
  show_scored
  if [ $interrupted = 1 ]; then
    echo "[launch] interrupted: stopping the nodes" >&2
    stop_all
    exit 0
  fi
  for i in "${!pids[@]}"; do
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      # a Ctrl-C that lands while a node is still being started can end it before its setsid:
      # that is the interruption, not a failure (its flag is set by the time the next step runs)
      sleep 0.1 || true
      [ $interrupted = 1 ] && continue 2
      echo "[launch] the ${names[$i]} node ended early; its log:" >&2
      tail -n 20 "$out/logs/${names[$i]}.log" >&2
      code=1
      break 2
    fi
  done
  if [ $((SECONDS - start_s)) -ge "$timeout" ]; then
    echo "[launch] no summary after ${timeout} s; see $out/logs" >&2
    code=1
    break
  fi
  sleep 0.1 || true  # (a Ctrl-C ends the sleep; the flag is checked next)
done

if [ $code = 0 ]; then
  if [ "$repeat" -gt 1 ]; then
    show_scored
    setsid -w python -m toc_ros.nodes.launch_tools repetitions "$out/summaries.jsonl"
    echo "[launch] the last repetition:" >&2
  fi
  setsid -w python -m toc_ros.nodes.launch_tools summary "$out/summary.json"
  [ -n "$summary" ] && cp "$out/summary.json" "$summary"
fi
stop_all
[ -f "$out/run.mcap" ] && echo "[launch] every topic of the run recorded to $out/run.mcap" >&2
exit $code
