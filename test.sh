#!/usr/bin/env bash
# ./test.sh [PYTEST ARGS...] — the project's test command (README Quick start; .ci/run runs it).
# Creates the venv on first use, lints (ruff, ruff.toml), runs the whole pytest suite, then the colcon
# workspace check.
source "$(dirname "$0")/scripts/env.sh"
cd "$TSQUAD_ROOT"
python -m ruff check --quiet . || { echo "test.sh: ruff's findings above (ruff check --fix sorts imports)"; exit 1; }
# the whole suite, or what the arguments name (`./test.sh tests/msgs/test_x.py -k y` runs only that)
paths=(tests)
for a in "$@"; do case "$a" in tests*|./tests*) paths=();; esac; done
python -m pytest -q -p no:cacheprovider "${paths[@]}" "$@"
if [ -x .ci/colcon_check.sh ] && [ "$#" -eq 0 ] && [ -z "${TSQUAD_SKIP_COLCON:-}" ]; then
  .ci/colcon_check.sh
fi
