#!/usr/bin/env bash
# The test suite, with the real LIGGGHTS engine on tiny scenes. Extra arguments go to pytest.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
python -m pytest -q "$@"
