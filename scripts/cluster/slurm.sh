#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for mjvar's cluster tests and for trying the
# paper's sweeps through `hydra/launcher=submitit_slurm` on a laptop.
#
#   scripts/cluster/slurm.sh start     # install what is missing, configure, start, wait for the node
#   scripts/cluster/slurm.sh status    # sinfo of this cluster (exit 1 when it is not up)
#   scripts/cluster/slurm.sh stop      # stop exactly the daemons started here (by their PID files)
#   scripts/cluster/slurm.sh stop-accounting | start-accounting   # slurmdbd alone (tests: accounting lost)
#   eval "$(scripts/cluster/slurm.sh env)"   # SLURM_CONF for sbatch/squeue/sacct/scancel in your shell
#
# Debian's packages (slurmctld slurmd munge, and for accounting slurmdbd mariadb-server)
# are installed when missing (as root, or with sudo); nothing of the system's own
# configuration is used or changed: every file lives in the state folder
# ${MJVAR_CLUSTER_DIR:-<checkout>/.cluster}/slurm (config, spool, logs, PID files, the
# MUNGE socket, the accounting database), and the daemons listen on their own ports, so a
# system Slurm or MUNGE on the machine is left alone. Without systemd or cgroups:
# proctrack/linuxproc, task/none. MJVAR_SLURM_ACCOUNTING=0 starts the cluster without
# slurmdbd (sacct then fails, as on clusters without accounting).
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
state=${MJVAR_CLUSTER_DIR:-$here/.cluster}/slurm
accounting=${MJVAR_SLURM_ACCOUNTING:-1}
port=${MJVAR_SLURM_PORT:-6917}          # slurmctld; slurmd +1, slurmdbd +2, mariadb +3
conf=$state/slurm.conf
SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"

say() { echo "slurm.sh: $*"; }

install_missing() {
  local debs="slurmctld slurmd slurm-client munge"
  [ "$accounting" = 1 ] && debs="$debs slurmdbd mariadb-server"
  local missing=""
  for p in $debs; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
  [ -z "$missing" ] && return
  say "installing Debian packages:$missing"
  # the packages' scripts must not start the system's own services: a policy-rc.d that
  # denies them, for the install only, unless the machine already has one
  local policy=""
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    policy=/usr/sbin/policy-rc.d
    printf '#!/bin/sh\nexit 101\n' | $SUDO tee $policy >/dev/null; $SUDO chmod +x $policy
  fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
  [ -n "$policy" ] && $SUDO rm -f "$policy"
  return 0
}

# shellcheck source=lib.sh
. "$here/scripts/cluster/lib.sh"   # alive, short_dir

# MUNGE's folder (its socket, PID, log and seed): munged runs as the munge user, which must
# reach it. Under the checkout when it can; when a parent folder is closed to other users
# (a clone inside `mktemp -d`'s 0700 folder, a private home), a folder of its own in /tmp
# named after this cluster's state folder, so start and stop find the same one.
pick_munge_dir() {
  munge_dir=$state/munge
  mkdir -p "$state"
  if id munge >/dev/null 2>&1 && ! runuser -u munge -- test -x "$state" 2>/dev/null; then
    munge_dir=$(short_dir munge)
  fi
}

write_config() {
  local host cpus mem
  host=$(hostname -s)
  cpus=$(nproc)
  mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
  mkdir -p "$state"/{ctld,spool,log} "$munge_dir"
  local acct="AccountingStorageType=accounting_storage/none"
  if [ "$accounting" = 1 ]; then
    acct="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=$((port + 2))
AccountingStoragePass=$munge_dir/munge.socket.2"
  fi
  cat > "$conf" <<EOF
# written by scripts/cluster/slurm.sh: a one-node cluster, everything under $state
ClusterName=mjvar
SlurmctldHost=$host
SlurmUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
# a requeued job (a time limit reached, submitit's checkpoint) may start again after 10 s
AuthInfo=socket=$munge_dir/munge.socket.2,cred_expire=10
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
# look at pending jobs every 5 s (default 60/30 s): a requeued job starts soon after it may
SchedulerParameters=sched_interval=5,bf_interval=5
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdTimeout=30
KillWait=5
MinJobAge=600
JobAcctGatherType=jobacct_gather/none
$acct
JobCompType=jobcomp/none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  if [ "$accounting" = 1 ]; then
    cat > "$state/slurmdbd.conf" <<EOF
AuthType=auth/munge
AuthInfo=socket=$munge_dir/munge.socket.2
DbdHost=localhost
DbdPort=$((port + 2))
SlurmUser=root
PidFile=$state/slurmdbd.pid
LogFile=$state/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$((port + 3))
StorageUser=slurm
StoragePass=mjvar
StorageLoc=slurm_acct_db
EOF
    chmod 600 "$state/slurmdbd.conf"
  fi
}

wait_for() {   # wait_for SECONDS WHAT COMMAND...
  local t=$1 what=$2; shift 2
  for _ in $(seq $((t * 5))); do "$@" >/dev/null 2>&1 && return 0; sleep 0.2; done
  say "$what did not come up in $t s; see $state/log"; exit 1
}

start_munge() {
  alive "$munge_dir/munged.pid" && return
  chown munge:munge "$munge_dir"
  runuser -u munge -- munged --socket="$munge_dir/munge.socket.2" --pid-file="$munge_dir/munged.pid" \
    --log-file="$munge_dir/munged.log" --seed-file="$munge_dir/munged.seed"
  wait_for 10 munged munge -S "$munge_dir/munge.socket.2" -n
}

start_mariadb() {
  alive "$state/mariadb.pid" && return
  local db=$state/mysql
  if [ ! -d "$db/mysql" ]; then
    mariadb-install-db --user=root --datadir="$db" --auth-root-authentication-method=socket \
      --skip-test-db >"$state/log/mariadb-install.log" 2>&1
  fi
  # own datadir, socket and port, bound to 127.0.0.1 only
  mariadbd --no-defaults --user=root --datadir="$db" --socket="$state/mysql.sock" \
    --port=$((port + 3)) --bind-address=127.0.0.1 --pid-file="$state/mariadb.pid" \
    --log-error="$state/log/mariadb.log" --innodb-buffer-pool-size=64M >/dev/null 2>&1 &
  wait_for 30 mariadb mariadb --no-defaults -S "$state/mysql.sock" -u root -e "SELECT 1"
  mariadb --no-defaults -S "$state/mysql.sock" -u root -e "
    CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'mjvar';
    CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY 'mjvar';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
    GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"
}

start_slurmdbd() {
  alive "$state/slurmdbd.pid" && return
  SLURM_CONF=$conf slurmdbd   # reads slurmdbd.conf beside $SLURM_CONF
  wait_for 60 slurmdbd env SLURM_CONF="$conf" sacctmgr -n list cluster
}

nodes_idle() { SLURM_CONF=$conf sinfo -h -o %T | grep -qx idle; }

start() {
  install_missing
  pick_munge_dir
  write_config
  start_munge
  if [ "$accounting" = 1 ]; then
    start_mariadb
    start_slurmdbd
  fi
  alive "$state/slurmctld.pid" || SLURM_CONF=$conf slurmctld -f "$conf"
  alive "$state/slurmd.pid" || SLURM_CONF=$conf slurmd -f "$conf"
  wait_for 60 "the node (sinfo idle)" nodes_idle
  if [ "$accounting" = 1 ]; then
    # slurmctld registers the cluster in the database; without that sacct shows nothing
    wait_for 30 "the cluster's accounting" bash -c \
      "SLURM_CONF='$conf' sacctmgr -n list cluster format=cluster | grep -qw mjvar"
  fi
  say "up: $(SLURM_CONF=$conf sinfo -h -o '%P %D %c %T') (accounting: $([ "$accounting" = 1 ] && echo slurmdbd || echo none))"
  say "use it with: export SLURM_CONF=$conf"
}

stop_one() {   # stop_one NAME|/PID/FILE: SIGTERM by PID file, then wait for the process to go
  local pidfile=$state/$1.pid pid
  case "$1" in /*) pidfile=$1 ;; esac
  [ -f "$pidfile" ] || return 0
  pid=$(cat "$pidfile")
  if kill -0 "$pid" 2>/dev/null; then
    kill "$pid"
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -9 "$pid"
  fi
  rm -f "$pidfile"
}

stop() {
  # nothing started here: say so and leave no state folder behind
  [ -d "$state" ] || { say "stopped (nothing to stop: no $state)"; return 0; }
  # the jobs first (their steps are children of slurmd's slurmstepd), then the daemons
  if alive "$state/slurmctld.pid"; then
    SLURM_CONF=$conf scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
  fi
  pick_munge_dir
  for d in slurmd slurmctld slurmdbd mariadb "$munge_dir/munged.pid"; do stop_one "$d"; done
  say "stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) SLURM_CONF=$conf sinfo ;;
  env) echo "export SLURM_CONF=$conf" ;;
  stop-accounting) stop_one slurmdbd ;;
  start-accounting) start_slurmdbd ;;
  *) echo "usage: $0 start|stop|status|env|stop-accounting|start-accounting" >&2; exit 2 ;;
esac
