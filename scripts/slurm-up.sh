#!/usr/bin/env bash
# A real single-node SLURM on localhost, for tests (root on Debian 12):
#   bash scripts/slurm-up.sh STATE_DIR     # slurm-wlm + munge + libpmix, and sacct (mariadb + slurmdbd)
#   GRANUFLOW_SLURM_ACCOUNTING=0 bash scripts/slurm-up.sh STATE_DIR   # no accounting: sacct fails, use squeue
#   bash scripts/slurm-down.sh STATE_DIR   # stops exactly the daemons this script started
# Installs the packages if missing (apt-get; no package may start a service), writes /etc/slurm/slurm.conf
# (refuses to touch one it did not write), keeps state, logs and the PIDs of what it started under STATE_DIR
# (the database in a mysql-owned /tmp/granuflow-slurm-db.*), and starts munged (unless one runs), mariadbd,
# slurmdbd, slurmctld and slurmd as background processes in the foreground mode, PIDs in STATE_DIR/pids.
# Prints `ready: partition <name>, <cpus> CPUs, <mem> MB` once the node is idle. Exit 2: not root, no
# apt-get, or a foreign slurm.conf; exit 3: a SLURM controller already answers here.
# Measured (2 cores, Debian 12): ~45 s apt install on a fresh machine, 3-10 s start; teardown ~10 s.
set -euo pipefail
trap 'echo "slurm-up: failed at line $LINENO: $BASH_COMMAND (logs in ${STATE:-?}/log)" >&2' ERR
STATE="${1:?usage: slurm-up.sh STATE_DIR}"
ACCOUNTING="${GRANUFLOW_SLURM_ACCOUNTING:-1}"
PARTITION="${GRANUFLOW_SLURM_PARTITION:-debug}"
CLUSTER=granuflow
MARK="# written by granuflow scripts/slurm-up.sh"

[ "$(id -u)" -eq 0 ] || { echo "slurm-up: needs root (installs packages, writes /etc/slurm)" >&2; exit 2; }
command -v apt-get >/dev/null || { echo "slurm-up: needs apt-get (Debian)" >&2; exit 2; }
if [ -f /etc/slurm/slurm.conf ] && ! grep -qF "$MARK" /etc/slurm/slurm.conf; then
  echo "slurm-up: /etc/slurm/slurm.conf exists and is not ours; not touching a real cluster's config" >&2
  exit 2
fi
mkdir -p "$STATE"
STATE="$(cd "$STATE" && pwd)"
: > "$STATE/pids"

packages=(slurm-wlm munge libpmix-dev)
[ "$ACCOUNTING" = 1 ] && packages+=(slurmdbd mariadb-server)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  t0=$SECONDS
  # No package may start its service at install: every daemon here is started (and stopped) by PID.
  policy=""
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d && chmod +x /usr/sbin/policy-rc.d
    policy=/usr/sbin/policy-rc.d
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  [ -n "$policy" ] && rm -f "$policy"
  echo "slurm-up: installed ${missing[*]} in $((SECONDS - t0)) s" >&2
fi

if command -v scontrol >/dev/null && timeout 5 scontrol ping >/dev/null 2>&1; then
  echo "slurm-up: a SLURM controller already answers here; not starting a second one" >&2
  exit 3
fi
host="$(hostname -s)"
mkdir -p "$STATE/ctld" "$STATE/d" "$STATE/log"
# started NAME PID: record a daemon we started (slurm-down.sh stops exactly these)
started() { echo "$1 $2" >> "$STATE/pids"; }
wait_for() {  # wait_for SECONDS WHAT CMD...: poll CMD until it succeeds
  local limit=$1 what=$2; shift 2
  for _ in $(seq $((limit * 4))); do "$@" >/dev/null 2>&1 && return 0; sleep 0.25; done
  echo "slurm-up: $what did not come up in ${limit} s; logs in $STATE/log" >&2
  tail -n 20 "$STATE"/log/*.log >&2 || true
  return 1
}

# munge: the cluster's authentication (the key was created at install)
if ! munge -n </dev/null >/dev/null 2>&1; then
  install -d -o munge -g munge -m 0755 /run/munge
  setpriv --reuid munge --regid munge --init-groups /usr/sbin/munged --foreground >"$STATE/log/munged.log" 2>&1 &
  started munged $!
  wait_for 10 munged munge -n
fi

read -r cpus boards sockets cores threads mem < <(slurmd -C | head -1 | tr ' ' '\n' |
  awk -F= '/^CPUs=/{c=$2} /^Boards=/{b=$2} /^SocketsPerBoard=/{s=$2} /^CoresPerSocket=/{k=$2}
           /^ThreadsPerCore=/{t=$2} /^RealMemory=/{m=$2} END{print c, b, s, k, t, m}')
avail=$(awk '/^MemAvailable:/{print int($2 / 1024)}' /proc/meminfo)
# below what is free: a node that reports less memory than configured is drained
mem=$(( (avail < mem ? avail : mem) * 3 / 4 ))

accounting="AccountingStorageType=accounting_storage/none"
if [ "$ACCOUNTING" = 1 ]; then
  accounting="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=6819
AccountingStoreFlags=job_comment
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=30"
fi

mkdir -p /etc/slurm
cat > /etc/slurm/slurm.conf <<EOF
$MARK
ClusterName=$CLUSTER
SlurmctldHost=$host(127.0.0.1)
AuthType=auth/munge
SlurmUser=root
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1000
MpiDefault=pmix
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
ReturnToService=2
MinJobAge=300
KillWait=10
OverTimeLimit=0
InactiveLimit=0
$accounting
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus Boards=$boards SocketsPerBoard=$sockets CoresPerSocket=$cores ThreadsPerCore=$threads RealMemory=$mem State=UNKNOWN
PartitionName=$PARTITION Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

if [ "$ACCOUNTING" = 1 ]; then
  # mariadb on 127.0.0.1 only
  # data, socket, pid and error log in a directory of the mysql user's own (STATE may not be open to it,
  # e.g. under pytest's 0700 tmp dirs); slurm-down.sh removes it
  db="$(mktemp -d /tmp/granuflow-slurm-db.XXXXXX)"
  echo "$db" > "$STATE/dbdir"
  chown mysql:mysql "$db"
  if [ ! -d "$db/data/mysql" ]; then
    install -d -o mysql -g mysql "$db/data"
    mariadb-install-db --no-defaults --user=mysql --datadir="$db/data" --auth-root-authentication-method=socket \
      >"$STATE/log/mariadb-install.log" 2>&1
  fi
  /usr/sbin/mariadbd --no-defaults --user=mysql --datadir="$db/data" --socket="$db/mysqld.sock" \
    --pid-file="$db/mariadbd.pid" --bind-address=127.0.0.1 --port=3306 --skip-name-resolve \
    --innodb-buffer-pool-size=32M --log-error="$db/error.log" >"$STATE/log/mariadbd.log" 2>&1 &
  started mariadbd $!
  wait_for 30 mariadb mariadb --socket="$db/mysqld.sock" -e "select 1"
  mariadb --socket="$db/mysqld.sock" -e "create database if not exists slurm_acct_db;
    create user if not exists 'slurm'@'127.0.0.1' identified by 'granuflow-test';
    grant all on slurm_acct_db.* to 'slurm'@'127.0.0.1'; flush privileges;"
  cat > /etc/slurm/slurmdbd.conf <<EOF
$MARK
AuthType=auth/munge
DbdHost=localhost
DbdAddr=127.0.0.1
DbdPort=6819
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=3306
StorageUser=slurm
StoragePass=granuflow-test
StorageLoc=slurm_acct_db
LogFile=$STATE/log/slurmdbd.log
PidFile=$STATE/slurmdbd.pid
EOF
  chmod 600 /etc/slurm/slurmdbd.conf
  /usr/sbin/slurmdbd -D >>"$STATE/log/slurmdbd.log" 2>&1 &
  started slurmdbd $!
  wait_for 30 slurmdbd sacctmgr -n list cluster
  sacctmgr -i add cluster "$CLUSTER" >/dev/null 2>&1 || true
fi

/usr/sbin/slurmctld -D -i >>"$STATE/log/slurmctld.log" 2>&1 &
started slurmctld $!
wait_for 30 slurmctld scontrol ping
/usr/sbin/slurmd -D >>"$STATE/log/slurmd.log" 2>&1 &
started slurmd $!
idle() { sinfo -h -n "$host" -o %t | grep -qx idle; }
wait_for 60 "node $host" idle
echo "ready: partition $PARTITION, $cpus CPUs, $mem MB"
