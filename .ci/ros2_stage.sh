#!/usr/bin/env bash
# The ROS 2 stage of CI: against the real ROS 2 Jazzy core built for these machines, when it lies
# beside the clone as ../shared/ros2-jazzy (a user's clone has none: then this says skipped, and why).
#  1. the ROS 2 tool check (.ci/ros2_tool_check.sh): ros2 param / service / topic echo against
#     standalone tsquad nodes (and ros2 param describe / set against an rclpy one);
#  2. the rclpy variants of tests/msgs and tests/graph (TSQUAD_TEST_RUNTIME=rclpy), the project's
#     requirements installed into the ROS venv first (numpy < 2, as Jazzy's generated code needs); the
#     tests marked standalone_only (no runtime, or the standalone one pinned: codec fuzz, netns
#     flights) skip there, since the standalone run above ran them;
#  3. the fuzz corpus against an rclpy controller_node, thrown by a standalone peer.
# Everything it unpacks goes to a temporary directory that is removed at exit.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SHARED="$(cd "$ROOT/.." && pwd)/shared/ros2-jazzy"
if [ ! -f "$SHARED/setup.sh" ]; then
  echo "== ROS 2 stage skipped: no ROS 2 Jazzy build at $SHARED (rclpy tests and ros2 CLI checks need one;"
  echo "   see docs/ros2.md) =="
  exit 0
fi
TMP="$(mktemp -d -t tsquad_ros2_XXXXXX)"
trap 'rm -rf "$TMP"' EXIT
echo "== ROS 2 stage: setting up $SHARED in $TMP =="
ENV_SH="$(bash "$SHARED/setup.sh" "$TMP/jazzy" 2>"$TMP/setup.log" | tail -n 1)" \
  || { tail -20 "$TMP/setup.log"; echo "ROS 2 setup failed"; exit 1; }
echo "== the project's requirements and packages into the ROS venv =="
(
  set +u; source "$ENV_SH"; set -u
  pip() { python -m pip "$@" 2>&1 | { grep -v "^WARNING: Location 'file:" || true; }; }
  pip install -q "numpy<2" -r "$ROOT/requirements-dev.txt" >/dev/null
  PYTHONWARNINGS="ignore:Editable installation" pip install -q --no-build-isolation --no-deps -e "$ROOT/src/tsquad_msgs_py" -e "$ROOT/src/tsquad_dynamics" -e "$ROOT/src/tsquad_controller" \
      -e "$ROOT/src/tsquad_formation" -e "$ROOT/src/tsquad_bringup" >/dev/null
)
echo "== ROS 2 tool check =="
"$ROOT/.ci/ros2_tool_check.sh" "$ENV_SH"
echo "== rclpy variants of tests/msgs and tests/graph =="
(
  set +u; source "$ENV_SH"; set -u
  unset CYCLONEDDS_URI           # the tests force the project's loopback configuration
  cd "$ROOT"
  TSQUAD_TEST_RUNTIME=rclpy PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 TSQUAD_CONFIG_DIR="$ROOT/config" \
    python -m pytest -q -p pytest_timeout -p no:cacheprovider tests/msgs tests/graph
  echo "== the malformed-input corpus against an rclpy controller_node (junk from a standalone peer) =="
  TSQUAD_TEST_RUNTIME=standalone TSQUAD_FUZZ_RCLPY_NODES=1 PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 \
    TSQUAD_CONFIG_DIR="$ROOT/config" python -m pytest -q -p pytest_timeout -p no:cacheprovider \
    tests/msgs/test_fuzz_e2e.py -k rclpy
)
