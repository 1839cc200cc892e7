#!/usr/bin/env bash
# A Ray cluster of N nodes on this machine (a head and N-1 workers, each its own raylet
# with --num-cpus ${MJVAR_RAY_CPUS:-1}), for mjvar's cluster tests and for trying
# `parallel.backend=ray` as on many machines.
#
#   scripts/cluster/ray.sh start 3    # head + 2 workers; prints the address to give mjvar
#   scripts/cluster/ray.sh address    # the head's address (parallel.address=...)
#   scripts/cluster/ray.sh kill I     # node I (1..N-1; 0 is the head) dies as a lost machine would
#                                     # (returns once the cluster counts it dead: 15-30 s)
#   scripts/cluster/ray.sh stop       # stop exactly the nodes started here
#   eval "$(scripts/cluster/ray.sh env)"   # the cluster's token for drivers in your shell
#
# Everything lives in ${MJVAR_CLUSTER_DIR:-<checkout>/.cluster}/ray: each node's own
# --temp-dir (in /tmp when that path would be too long for Ray's sockets), its log, the PID
# of its `ray start --block` (the leader of the node's own process group). Stopping kills
# those process groups, never `ray stop` (which stops every Ray on the machine). Node I
# carries the custom resource mjvar_node_I=1, so a test can tell which node an actor runs
# on. The head listens on 127.0.0.1:${MJVAR_RAY_PORT:-6390}.
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
state=${MJVAR_CLUSTER_DIR:-$here/.cluster}/ray
port=${MJVAR_RAY_PORT:-6390}
cpus=${MJVAR_RAY_CPUS:-1}
RAY=${RAY:-$here/.venv/bin/ray}
address=127.0.0.1:$port
# Ray's token authentication (on by default): the cluster's own token, which every node and
# every driver (mjvar, a test) reads through RAY_AUTH_TOKEN_PATH
export RAY_AUTH_TOKEN_PATH=$state/auth_token

say() { echo "ray.sh: $*"; }
# shellcheck source=lib.sh
. "$here/scripts/cluster/lib.sh"   # alive, short_dir

# A node's --temp-dir: Ray puts its sockets at <temp-dir>/session_<date>_<time>_<us>_<pid>/
# sockets/plasma_store, and a Unix socket's path has at most 107 bytes, so a temp dir longer
# than 40 characters (a clone inside `mktemp -d`: /tmp/tmp.XXXXXXXXXX/mjvar/.cluster/ray/
# node0/tmp is 44) fails the head's start. Such a checkout gets a short folder of its own in
# /tmp, named after this cluster's state folder.
temp_dir() {   # temp_dir I
  local t=$state/node$1/tmp
  if [ ${#t} -gt 40 ]; then
    t=$(short_dir ray)/node$1
  fi
  echo "$t"
}

start_node() {   # start_node I [ray start options...]
  local i=$1; shift
  local dir=$state/node$i
  mkdir -p "$dir"
  if alive "$dir/pid"; then return; fi
  # setsid: the node is its own process group (its raylet, object store and workers), so
  # `kill I` and `stop` reach all of it and nothing else
  setsid "$RAY" start --block --node-ip-address=127.0.0.1 --num-cpus="$cpus" --num-gpus=0 \
    --resources="{\"mjvar_node_$i\": 1}" --object-store-memory=$((150 * 1024 * 1024)) \
    --temp-dir="$(temp_dir "$i")" --disable-usage-stats "$@" >"$dir/log" 2>&1 &
  echo $! > "$dir/pid"
}

wait_nodes() {   # wait_nodes exact N | wait_nodes gone I: wait up to 90 s until the alive
  # nodes are exactly 0..N-1, once each | until node I is no longer alive. A killed node stays
  # alive in Ray's table until its health check, some 30 s, marks it dead: `kill` waits for
  # that, so that a node started again afterwards is never confused with the lost one.
  timeout 120 "$here/.venv/bin/python" - "$address" "$1" "$2" <<'EOF' >/dev/null 2>&1
import sys, time, ray
ray.init(address=sys.argv[1], log_to_driver=False, logging_level="ERROR")
mode, n, deadline = sys.argv[2], int(sys.argv[3]), time.time() + 90
while True:
    alive = sorted(int(k.rsplit("_", 1)[1]) for node in ray.nodes() if node["Alive"]
                   for k in node["Resources"] if k.startswith("mjvar_node_"))
    if (alive == list(range(n))) if mode == "exact" else (n not in alive):
        sys.exit(0)
    if time.time() > deadline:
        sys.exit(1)
    time.sleep(0.5)
EOF
}

start() {
  local n=${1:?usage: ray.sh start N}
  [ "$n" -ge 1 ] || { echo "ray.sh: N must be >= 1" >&2; exit 2; }
  [ -x "$RAY" ] || { echo "ray.sh: no $RAY: run scripts/setup.sh (it installs mjvar[ray])" >&2; exit 1; }
  mkdir -p "$state"
  if [ ! -s "$RAY_AUTH_TOKEN_PATH" ]; then
    (umask 077; "$here/.venv/bin/python" -c "import secrets; print(secrets.token_hex(32))" > "$RAY_AUTH_TOKEN_PATH")
  fi
  start_node 0 --head --port="$port" --include-dashboard=false --ray-client-server-port=$((port + 1))
  for _ in $(seq 600); do grep -q "Ray runtime started" "$state/node0/log" 2>/dev/null && break
    alive "$state/node0/pid" || { say "the head failed: $state/node0/log"; exit 1; }; sleep 0.2; done
  grep -q "Ray runtime started" "$state/node0/log" || { say "the head did not start in 120 s: $state/node0/log"; exit 1; }
  for i in $(seq 1 $((n - 1))); do start_node "$i" --address="$address"; done
  wait_nodes exact "$n" || { say "the cluster did not reach nodes 0..$((n - 1)) alive, once each, in 90 s; see $state/node*/log"; exit 1; }
  echo "$address" > "$state/address"
  echo "$n" > "$state/nodes"   # how many nodes this cluster has (a test restarts the ones it killed)
  say "up: $n nodes x $cpus CPU at $address"
  say "use it with: export RAY_AUTH_TOKEN_PATH=$RAY_AUTH_TOKEN_PATH; python -m mjvar.train parallel.backend=ray parallel.address=$address"
}

kill_node() {   # the node's whole process group, at once and without warning; returns once
  # the cluster counts it dead (up to 90 s)
  local pidfile=$state/node$1/pid
  alive "$pidfile" || { say "node $1 is not running"; exit 1; }
  kill -KILL -- -"$(cat "$pidfile")"
  rm -f "$pidfile"
  wait_nodes gone "$1" || { say "node $1 was killed but the cluster still counted it alive after 90 s"; exit 1; }
}

stop_node() {
  local pidfile=$state/node$1/pid pgid
  [ -f "$pidfile" ] || return 0
  pgid=$(cat "$pidfile")
  kill -TERM -- -"$pgid" 2>/dev/null || true
  for _ in $(seq 50); do kill -0 -- -"$pgid" 2>/dev/null || break; sleep 0.2; done
  kill -KILL -- -"$pgid" 2>/dev/null || true
  rm -f "$pidfile"
}

stop() {
  local d
  for d in $(ls -d "$state"/node* 2>/dev/null | sort -r); do stop_node "${d##*/node}"; done
  rm -f "$state/address" "$state/nodes"
  say "stopped"
}

case "${1:-}" in
  start) start "${2:-}" ;;
  stop) stop ;;
  kill) kill_node "${2:?usage: ray.sh kill I}" ;;
  address) cat "$state/address" ;;
  env) echo "export RAY_AUTH_TOKEN_PATH=$RAY_AUTH_TOKEN_PATH" ;;
  *) echo "usage: $0 start N|stop|kill I|address|env" >&2; exit 2 ;;
esac
