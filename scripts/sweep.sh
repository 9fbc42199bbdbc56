#!/usr/bin/env bash
# The main job: a small real sweep end to end (fill -> granulate -> granules by every method -> sieve).
#   bash scripts/sweep.sh                      # config/smoke.yaml on all cores
#   bash scripts/sweep.sh config/config.yaml   # the study (hours: see README)
#   bash scripts/sweep.sh -n                   # a flag first: config/smoke.yaml, every argument to snakemake
# Arguments after the config go to snakemake.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
config="config/smoke.yaml"
if [ $# -gt 0 ] && [[ "$1" != -* ]]; then
  config="$1"
  shift
fi
granuflow check "$config"
snakemake --configfile "$config" --profile workflow/profiles/local "$@"
