#!/usr/bin/env bash
# ./run.sh COMMAND [ARGS...]  — runs `tsquad COMMAND ARGS...` in the project's venv
# (created on first use). Example: ./run.sh launch --scenario x --out out/x
source "$(dirname "$0")/scripts/env.sh"
exec tsquad "$@"
