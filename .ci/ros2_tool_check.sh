#!/usr/bin/env bash
# The ROS 2 tool check (docs/ros2.md, docs/ros2_tools.md): standalone tsquad nodes driven by the real ROS 2 CLI.
#   usage: .ci/ros2_tool_check.sh ROS2_ENV_SH        (the env.sh that ../shared/ros2-jazzy/setup.sh printed)
# Starts dynamics_node, controller_node and formation_node of /quad1 on the standalone runtime (the
# project's .venv) and, when the ROS venv has tsquad installed, formation_node of /quad2 on rclpy; then runs
# ros2 param list/get/set/describe/dump, ros2 service list -t / call, ros2 topic echo /rosout and /tf against
# them and checks what they print (describe: ranges, read-only flags, constraints on both runtimes).
# Loopback only; every node is stopped at exit.
set -uo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
ROS_ENV="$1"
VPY="${TSQUAD_VENV:-$ROOT/.venv}/bin/python"
LOG="$(mktemp -d -t tsquad_ros2check_XXXXXX)"
DOMAIN="$("$VPY" -c 'from tsquad_msgs_py.domain import claim_domain; print(claim_domain(150, 199))')"
export ROS_DOMAIN_ID="$DOMAIN"
pids=()
# `ros2 service call` and `ros2 topic echo` start the ros2 daemon (they have no --no-daemon): stop it
# too, or it outlives the run (and the ROS 2 tree the stage unpacked)
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done
            command -v ros2 > /dev/null && timeout 20 ros2 daemon stop > /dev/null 2>&1; sleep 1
            for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done; rm -rf "$LOG"; }
trap cleanup EXIT
C="$ROOT/config"
start() {  # name module args...
  local name="$1"; shift
  ( unset PYTHONPATH AMENT_PREFIX_PATH CYCLONEDDS_URI; cd "$ROOT"
    TSQUAD_RUNTIME=standalone exec "$VPY" -m "$@" ) > "$LOG/$name.log" 2>&1 &
  pids+=("$!")
}
start dynamics tsquad_dynamics.dynamics_node --ros-args -r __ns:=/quad1 --params-file "$C/quadrotor.yaml" \
  --params-file "$C/fleet.yaml" --params-file "$C/nodes/dynamics.yaml" -p "initial_position:=[0.5, -1.4, 2.0]"
start controller tsquad_controller.controller_node --ros-args -r __ns:=/quad1 --params-file "$C/quadrotor.yaml" \
  --params-file "$C/controller.yaml" --params-file "$C/fleet.yaml" --params-file "$C/nodes/controller.yaml"
start formation tsquad_formation.formation_node --ros-args -r __ns:=/quad1 --params-file "$C/fleet.yaml" \
  --params-file "$C/nodes/formation.yaml" -p scenario:=x -p index:=1
set +u; source "$ROS_ENV"; set -u
# the same formation node on rclpy (/quad2), when the ROS venv has tsquad (the ROS 2 stage installs it first)
rclpy_node=0
if python -c "import rclpy, tsquad_formation" 2>/dev/null; then
  ( cd "$ROOT"; TSQUAD_RUNTIME=rclpy exec python -m tsquad_formation.formation_node --ros-args -r __ns:=/quad2 \
      --params-file "$C/fleet.yaml" --params-file "$C/nodes/formation.yaml" -p scenario:=x -p index:=2 ) \
    > "$LOG/formation_rclpy.log" 2>&1 &
  pids+=("$!"); rclpy_node=1
else
  echo "note: tsquad is not installed in the ROS venv: the rclpy node's describe is not checked"
fi
fail=0
check() {  # description, expected text, command...
  local what="$1" want="$2"; shift 2
  local out
  out="$(timeout 60 "$@" 2>&1)"
  if grep -qF -- "$want" <<<"$out"; then echo "ok   $what"; else
    echo "FAIL $what: expected '$want' in:"; sed 's/^/     /' <<<"$out" | head -20; fail=1; fi
}
# wait for the nodes (event: the node list has them), at most 120 s
for _ in $(seq 120); do
  n="$(timeout 20 ros2 node list --no-daemon 2>/dev/null | grep -c '^/quad[12]/')" || true
  [ "${n:-0}" -ge $((3 + rclpy_node)) ] && break; sleep 1
done
check "ros2 node list"               "/quad1/formation"       ros2 node list --no-daemon
check "ros2 param list"              "radius_m"               ros2 param list --no-daemon /quad1/formation
check "ros2 param get"               "Double value is: 1.0"   ros2 param get --no-daemon /quad1/formation k_att
# a parameter reads the value in force (the x scenario's R), and describe shows its range and flags
check "ros2 param get (value in force)" "Double value is: 1.5" ros2 param get --no-daemon /quad1/formation radius_m
check "ros2 param describe (range)"  "Max value: 1000.0"      ros2 param describe --no-daemon /quad1/formation radius_m
check "ros2 param describe (flight)" "may change in flight"   ros2 param describe --no-daemon /quad1/formation radius_m
check "ros2 param describe (r/o)"    "Read only: true"        ros2 param describe --no-daemon /quad1/formation index
check "ros2 param describe (choices)" "one of: none, predict" ros2 param describe --no-daemon /quad1/formation \
                                                              delay_compensation
check "ros2 param set out of range"  "Setting parameter failed: Parameter radius_m out of range Min: 0.01, Max: 1000.0" \
                                                              ros2 param set --no-daemon /quad1/formation radius_m 5000.0
check "ros2 param set read-only"     "Trying to set a read-only parameter: index." \
                                                              ros2 param set --no-daemon /quad1/formation index 2
check "ros2 param set not in flight" "rate_hz cannot change in flight" \
                                                              ros2 param set --no-daemon /quad1/formation rate_hz 25.0
check "ros2 param set (no gain)"     "eigenvalue 0"           ros2 param set --no-daemon /quad1/controller \
                                     controller.Q_diag "[10.0, 0.5, 10.0, 0.5, 50.0, 1.0, 0.0, 5.0, 6.0, 5.0, 6.0, 5.0]"
check "ros2 param set (retune)"     "Set parameter successful" ros2 param set --no-daemon /quad1/controller \
                                                              controller.R_diag "[2.0, 4.0, 4.0, 2000.0]"
if [ "$rclpy_node" = 1 ]; then
  check "rclpy: ros2 param get"      "Double value is: 1.5"   ros2 param get --no-daemon /quad2/formation radius_m
  check "rclpy: ros2 param describe" "Min value: 0.01"        ros2 param describe --no-daemon /quad2/formation radius_m
  check "rclpy: describe (r/o)"      "Read only: true"        ros2 param describe --no-daemon /quad2/formation index
  check "rclpy: set out of range"    "Setting parameter failed: Parameter radius_m out of range Min: 0.01, Max: 1000.0" \
                                                              ros2 param set --no-daemon /quad2/formation radius_m 5000.0
  check "rclpy: set not in flight"   "rate_hz cannot change in flight" \
                                                              ros2 param set --no-daemon /quad2/formation rate_hz 25.0
fi
check "ros2 param set"               "Set parameter successful" ros2 param set --no-daemon /quad1/formation radius_m 2.0
check "ros2 param get (after set)"   "Double value is: 2.0"   ros2 param get --no-daemon /quad1/formation radius_m
check "ros2 param set refused"       "Setting parameter failed" ros2 param set --no-daemon /quad1/formation radius_m -1.0
check "ros2 param describe"          "potential field"        ros2 param describe --no-daemon /quad1/formation k_rep
check "ros2 param dump"              "Q_diag"                 ros2 param dump --no-daemon /quad1/controller
check "ros2 service list -t"         "/quad1/controller/set_parameters [rcl_interfaces/srv/SetParameters]" \
                                                              ros2 service list --no-daemon -t
check "ros2 service call"            "double_value=1.0"       ros2 service call /quad1/formation/get_parameters \
                                                              rcl_interfaces/srv/GetParameters "{names: [k_rep]}"
# /rosout keeps records 10 s (lifespan): listen first, then make the formation node log one
timeout 60 ros2 topic echo --once /rosout > "$LOG/rosout.txt" 2>&1 &
echo_pid=$!
sleep 3   # the echo's subscription must exist before the record is written (no event to await from bash)
timeout 60 ros2 param set --no-daemon /quad1/formation radius_m 1.5 > /dev/null 2>&1
wait "$echo_pid"
check "ros2 topic echo /rosout"      "name: quad1.formation"  cat "$LOG/rosout.txt"
check "ros2 topic echo /tf"          "child_frame_id: quad1/base_link" ros2 topic echo --once /tf
[ "$fail" = 0 ] && echo "ros2 tool check: OK" || { echo "ros2 tool check: FAILED"; for f in "$LOG"/*.log; do echo "== $f"; tail -n 5 "$f"; done; }
exit "$fail"
