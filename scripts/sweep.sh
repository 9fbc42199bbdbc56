#!/usr/bin/env bash
# The main job: a small real sweep end to end (fill -> granulate -> granules by every method -> sieve).
#   bash scripts/sweep.sh                      # config/smoke.yaml on all cores
#   bash scripts/sweep.sh config/config.yaml   # the study (hours: see README)
# Extra arguments go to snakemake.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
config="${1:-config/smoke.yaml}"
shift || true
granuflow check "$config"
snakemake --configfile "$config" --profile workflow/profiles/local "$@"
