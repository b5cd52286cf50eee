#!/usr/bin/env bash
# Build the workspace with colcon (colcon-common-extensions from PyPI) in a temporary
# directory, check that every node executable lands in install/<pkg>/lib/<pkg>/ (so that
# `ros2 run <pkg> <node>` finds it) and that every package.xml declares what its code imports.
# No ROS installation needed: colcon-ros builds ament_python packages with setuptools.
#   usage: .ci/colcon_check.sh [REPO_ROOT]      (env: PYTHON=python3, KEEP=1 keeps the temp dir)
set -euo pipefail
ROOT="$(cd "${1:-$(dirname "$0")/..}" && pwd)"
PY="${PYTHON:-python3}"
TMP="$(mktemp -d -t tsquad_colcon_XXXXXX)"
cleanup() { if [ "${KEEP:-0}" != "1" ]; then rm -rf "$TMP"; else echo "kept $TMP"; fi; }
trap cleanup EXIT

echo "== colcon venv in $TMP"
"$PY" -m venv "$TMP/venv"
"$TMP/venv/bin/pip" install -q --upgrade pip setuptools wheel >/dev/null
"$TMP/venv/bin/pip" install -q colcon-common-extensions
mkdir -p "$TMP/ws/src"
for pkg in "$ROOT"/src/*/; do
  name="$(basename "$pkg")"
  # copy the sources only (no egg-info / caches from editable dev installs)
  rsync -a --exclude '*.egg-info' --exclude '__pycache__' --exclude 'build' "$pkg" "$TMP/ws/src/$name/" 2>/dev/null \
    || { mkdir -p "$TMP/ws/src/$name"; (cd "$pkg" && tar --exclude='*.egg-info' --exclude='__pycache__' -cf - .) | (cd "$TMP/ws/src/$name" && tar -xf -); }
done

# the workspace root is the repository root: config/ sits beside src/ (setup.py installs it)
cp -r "$ROOT/config" "$TMP/ws/config"

echo "== colcon build"
(cd "$TMP/ws" && "$TMP/venv/bin/colcon" build --event-handlers console_direct- summary+ \
   > "$TMP/build.log" 2>&1) || { tail -50 "$TMP/build.log"; echo "FAIL: colcon build"; exit 1; }
tail -3 "$TMP/build.log"

echo "== executables in install/<pkg>/lib/<pkg>/"
fail=0
check() {  # pkg exe
  local f="$TMP/ws/install/$1/lib/$1/$2"
  if [ -x "$f" ]; then echo "ok   $1/$2"; else echo "MISSING $f"; fail=1; fi
}
check tsquad_dynamics dynamics_node
check tsquad_controller controller_node
for exe in leader_node formation_node markers_node; do check tsquad_formation "$exe"; done
for exe in clock_node composed_node tsquad; do check tsquad_bringup "$exe"; done
# every console script declared in a setup.py must be installed there too
for setup in "$TMP"/ws/src/*/setup.py; do
  pkg="$(basename "$(dirname "$setup")")"
  for exe in $("$PY" - "$setup" <<'PYEOF'
import ast, sys
tree = ast.parse(open(sys.argv[1]).read())
for node in ast.walk(tree):
    if isinstance(node, ast.keyword) and node.arg == "entry_points":
        d = ast.literal_eval(node.value)
        for s in d.get("console_scripts", []):
            print(s.split("=")[0].strip())
PYEOF
); do check "$pkg" "$exe"; done
done
# the installed package resources (ament index + package.xml) ros2 pkg / ros2 run rely on
for pkg in "$TMP"/ws/src/*/; do
  name="$(basename "$pkg")"
  for f in "share/ament_index/resource_index/packages/$name" "share/$name/package.xml"; do
    [ -e "$TMP/ws/install/$name/$f" ] || { echo "MISSING install/$name/$f"; fail=1; }
  done
done

# the params files, for installs without --symlink-install
[ -f "$TMP/ws/install/tsquad_bringup/share/tsquad_bringup/config/quadrotor.yaml" ] \
  || { echo "MISSING install/tsquad_bringup/share/tsquad_bringup/config/"; fail=1; }
[ -f "$TMP/ws/install/tsquad_bringup/share/tsquad_bringup/config/scenarios/x.yaml" ] \
  || { echo "MISSING install/tsquad_bringup/share/tsquad_bringup/config/scenarios/"; fail=1; }
# the launch file, for `ros2 launch tsquad_bringup formation.launch.py`
[ -f "$TMP/ws/install/tsquad_bringup/share/tsquad_bringup/launch/formation.launch.py" ] \
  || { echo "MISSING install/tsquad_bringup/share/tsquad_bringup/launch/formation.launch.py"; fail=1; }

echo "== package.xml declares what the code imports"
"$PY" "$ROOT/.ci/check_package_deps.py" "$ROOT" || fail=1

[ "$fail" = 0 ] && echo "colcon check: OK" || echo "colcon check: FAILED"
exit "$fail"
