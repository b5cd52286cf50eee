# Sourced by ./run.sh and ./test.sh: make .venv (once) with the requirements and the
# five tsquad packages installed editable, then put it first on PATH.
# Needs only Python >= 3.10; on Debian/Ubuntu without the venv module it installs
# python3-venv when run as root, or says what to install. As root it also runs
# scripts/netns_setup.sh (what `tsquad launch --hosts netns` needs), never fatally.
set -euo pipefail
TSQUAD_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${TSQUAD_VENV:-$TSQUAD_ROOT/.venv}"
PY="${PYTHON:-python3}"

if ! command -v "$PY" >/dev/null 2>&1; then
  echo "tsquad: $PY not found; install Python >= 3.10 (e.g. apt-get install python3)" >&2; exit 1
fi
if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)'; then
  echo "tsquad: Python >= 3.10 needed, $PY is $("$PY" -V 2>&1)" >&2; exit 1
fi
if [ ! -x "$VENV/bin/python" ]; then
  if ! "$PY" -m venv "$VENV" >/dev/null 2>&1; then
    rm -rf "$VENV"
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      echo "tsquad: installing python3-venv (Debian/Ubuntu ship venv separately)" >&2
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
      "$PY" -m venv "$VENV"
    else
      echo "tsquad: '$PY -m venv' failed; install the venv module (sudo apt-get install python3-venv)" >&2; exit 1
    fi
  fi
fi
# Reinstall only when the requirements or a package's setup changed.
stamp="$VENV/.tsquad-installed"
want="$(cat "$TSQUAD_ROOT"/requirements*.txt "$TSQUAD_ROOT"/src/*/setup.py "$TSQUAD_ROOT"/src/*/package.xml | cksum)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "tsquad: installing requirements into $VENV (first run takes a minute)" >&2
  pipq() {  # pip, quiet; drops the machine-wide find-links notices ("WARNING: Location ...")
    "$VENV/bin/python" -m pip install -q "$@" 2>&1 | { grep -v "^WARNING: Location 'file:" || true; } >&2
  }
  pipq --upgrade pip setuptools wheel
  pipq -r "$TSQUAD_ROOT/requirements-dev.txt"
  # the venv's own setuptools builds the five (no isolated build env per package: 26 s -> 8 s);
  # its "Editable installation" notice (a folder named like a package in the working directory
  # would shadow it; none is: the packages are under src/) is silenced, one per package
  PYTHONWARNINGS="ignore:Editable installation" pipq --no-build-isolation --no-deps -e "$TSQUAD_ROOT/src/tsquad_msgs_py" -e "$TSQUAD_ROOT/src/tsquad_dynamics" \
    -e "$TSQUAD_ROOT/src/tsquad_controller" -e "$TSQUAD_ROOT/src/tsquad_formation" \
    -e "$TSQUAD_ROOT/src/tsquad_bringup"
  if [ "$(id -u)" = 0 ] && [ -x "$TSQUAD_ROOT/scripts/netns_setup.sh" ]; then
    # as root, also what `tsquad launch --hosts netns` needs (docs/network.md); never fatal
    TSQUAD_VENV="$VENV" "$TSQUAD_ROOT/scripts/netns_setup.sh" \
      || echo "tsquad: scripts/netns_setup.sh failed; --hosts netns will say what is missing" >&2
  fi
  echo "$want" > "$stamp"
fi
export PATH="$VENV/bin:$PATH"
export TSQUAD_CONFIG_DIR="${TSQUAD_CONFIG_DIR:-$TSQUAD_ROOT/config}"
