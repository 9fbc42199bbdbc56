#!/usr/bin/env bash
# Stop the daemons scripts/slurm-up.sh started (by their PIDs in STATE_DIR/pids, newest first), cancel
# what is still queued, and remove the config files it wrote. Safe to run twice.
#   bash scripts/slurm-down.sh STATE_DIR
set -uo pipefail
STATE="${1:?usage: slurm-down.sh STATE_DIR}"
MARK="# written by granuflow scripts/slurm-up.sh"
[ -f "$STATE/pids" ] || exit 0
if grep -q "^slurmctld " "$STATE/pids" && command -v scancel >/dev/null; then
  scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
fi
tac "$STATE/pids" | while read -r name pid; do
  [ -n "$pid" ] || continue
  kill -TERM "$pid" 2>/dev/null || continue
  for _ in $(seq 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
  if kill -0 "$pid" 2>/dev/null; then
    echo "slurm-down: $name ($pid) ignored SIGTERM for 10 s; SIGKILL" >&2
    kill -KILL "$pid" 2>/dev/null || true
  fi
done
: > "$STATE/pids"
if [ -f "$STATE/dbdir" ]; then
  db="$(cat "$STATE/dbdir")"
  case "$db" in /tmp/granuflow-slurm-db.*) rm -rf "$db" ;; esac
  rm -f "$STATE/dbdir"
fi
for f in /etc/slurm/slurm.conf /etc/slurm/slurmdbd.conf; do
  [ -f "$f" ] && grep -qF "$MARK" "$f" && rm -f "$f"
done
exit 0
