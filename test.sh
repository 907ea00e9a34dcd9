#!/usr/bin/env bash
# Run every test: sets the workspace up first if needed (idempotent), then pytest.
# Extra arguments go to pytest, e.g. ./test.sh -k fusion -x
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
"$ROOT/scripts/setup.sh"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
if (($#)); then
  exec "$ROOT/.venv/bin/python" -m pytest "$@"
fi
exec "$ROOT/.venv/bin/python" -m pytest
