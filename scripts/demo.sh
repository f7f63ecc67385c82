#!/usr/bin/env bash
# The main job: the end-to-end demo through the service (see
# scripts/demo_e2e.sh for the steps and options: --quick, --kitchen [DATA],
# --model FILE).
exec "$(dirname "$0")/demo_e2e.sh" "$@"
