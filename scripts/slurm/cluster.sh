#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for running and testing the workflow's SLURM profile.
#
#   scripts/slurm/cluster.sh start    install slurm-wlm and munge (apt-get) if missing, write slurm.conf,
#                                     start munged, slurmctld and slurmd
#   scripts/slurm/cluster.sh check    is it up? (sinfo, scontrol ping); exit 1 if not
#   scripts/slurm/cluster.sh stop     cancel its jobs, stop the daemons this script started, remove its
#                                     slurm.conf, and check with pgrep that none of them is left (exit 1
#                                     if one is)
#
# The state lives in one folder, $PPLC_SLURM_DIR (default /tmp/pplc-slurm): the daemons' logs, pid
# files and spool, and a copy of slurm.conf. The slurm.conf itself goes where every SLURM command
# looks for it, /etc/slurm/slurm.conf: SLURM_CONF is not enough, since the jobstep executor that
# runs each job inside its allocation drops SLURM_* variables before it calls srun. start refuses to
# overwrite a slurm.conf that it did not write; stop removes only its own.
#
# Root only (slurmd runs jobs as their user and munged needs its own user). The slurm.conf names this
# host (short name), its CPUs and memory as `slurmd -C` reports them, proctrack/linuxproc, task/none,
# no accounting (AccountingStorageType=accounting_storage/none, so `sacct` does not work: query job
# states with squeue, and keep finished jobs visible to it for MinJobAge seconds).
#
# A munged that is already running (answers `munge -n | unmunge`) is used and left running; a
# slurmctld or slurmd that this script did not start is never touched, and start refuses to run
# beside one. Environment: PPLC_SLURM_DIR, PPLC_SLURM_CTLD_PORT (6817), PPLC_SLURM_D_PORT (6818),
# PPLC_SLURM_MEM_MB (the node's RealMemory; default what slurmd -C reports).
set -euo pipefail

DIR="${PPLC_SLURM_DIR:-/tmp/pplc-slurm}"
CONF=/etc/slurm/slurm.conf
MARK="# Written by scripts/slurm/cluster.sh"
CTLD_PORT="${PPLC_SLURM_CTLD_PORT:-6817}"
D_PORT="${PPLC_SLURM_D_PORT:-6818}"
MUNGE_PIDFILE=/run/munge/munged.pid

say() { echo "slurm-cluster: $*"; }
die() { echo "slurm-cluster: ERROR: $*" >&2; exit 1; }

# The pid in a pid file, if that process is alive.
live_pid() {
  local file="$1" pid
  [ -s "$file" ] || return 1
  pid="$(cat "$file")"
  [[ "$pid" =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null && echo "$pid"
}

# Wait (up to $2 seconds) for a pid to exit; TERM first, then KILL.
stop_pid() {
  local pid="$1" name="$2" i
  kill -TERM "$pid" 2>/dev/null || return 0
  for i in $(seq 1 40); do
    kill -0 "$pid" 2>/dev/null || { say "stopped $name (pid $pid)"; return 0; }
    sleep 0.25
  done
  say "$name (pid $pid) did not stop on TERM; sending KILL"
  kill -KILL "$pid" 2>/dev/null || true
  sleep 0.5
}

install_if_missing() {
  local missing=0 cmd
  for cmd in slurmctld slurmd sbatch squeue scontrol sinfo munged munge unmunge; do
    command -v "$cmd" >/dev/null 2>&1 || missing=1
  done
  [ "$missing" = 0 ] && return 0
  command -v apt-get >/dev/null 2>&1 || die "SLURM or munge is missing and there is no apt-get: install slurm-wlm and munge"
  say "installing slurm-wlm and munge (apt-get)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
}

munge_works() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

start_munge() {
  rm -f "$DIR/munged.ours"
  if munge_works; then
    say "munged already running: using it (not ours, left running)"
    return 0
  fi
  if [ ! -s /etc/munge/munge.key ]; then
    say "creating /etc/munge/munge.key"
    mkdir -p /etc/munge
    if command -v mungekey >/dev/null 2>&1; then mungekey --create --keyfile=/etc/munge/munge.key --force >/dev/null
    else dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none; fi
  fi
  chown munge:munge /etc/munge /etc/munge/munge.key
  chmod 0700 /etc/munge
  chmod 0400 /etc/munge/munge.key
  mkdir -p /run/munge /var/lib/munge /var/log/munge
  chown munge:munge /run/munge /var/lib/munge /var/log/munge
  chmod 0755 /run/munge
  runuser -u munge -- /usr/sbin/munged --pid-file="$MUNGE_PIDFILE"
  local i
  for i in $(seq 1 40); do
    munge_works && break
    sleep 0.25
  done
  munge_works || die "munged did not come up (see /var/log/munge/munged.log)"
  cp "$MUNGE_PIDFILE" "$DIR/munged.ours"
  say "started munged (pid $(cat "$DIR/munged.ours"))"
}

write_conf() {
  local host node mem
  host="$(hostname -s)"
  # NodeName=<host> CPUs=.. Boards=.. SocketsPerBoard=.. CoresPerSocket=.. ThreadsPerCore=.. RealMemory=..
  node="$(slurmd -C 2>/dev/null | grep '^NodeName=' | head -1)"
  [ -n "$node" ] || die "slurmd -C printed no node line"
  if [ -n "${PPLC_SLURM_MEM_MB:-}" ]; then
    node="$(sed -E "s/RealMemory=[0-9]+/RealMemory=${PPLC_SLURM_MEM_MB}/" <<<"$node")"
  fi
  mem="$(sed -E 's/.*RealMemory=([0-9]+).*/\1/' <<<"$node")"
  mkdir -p "$DIR/spool/ctld" "$DIR/spool/d" /etc/slurm
  cat >"$CONF" <<EOF
$MARK (state in $DIR): a single-node cluster on $host, for PPLC's SLURM profile.
ClusterName=pplc
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$CTLD_PORT
SlurmdPort=$D_PORT
AuthType=auth/munge
StateSaveLocation=$DIR/spool/ctld
SlurmdSpoolDir=$DIR/spool/d
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
ReturnToService=2
MpiDefault=none
# squeue is the job-state query here (no accounting): finished jobs stay visible for 10 minutes.
MinJobAge=600
SlurmdTimeout=300
InactiveLimit=0
KillWait=10
$node State=UNKNOWN
PartitionName=pplc Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  cp "$CONF" "$DIR/slurm.conf"
  say "wrote $CONF (node $host, $(sed -E 's/.*CPUs=([0-9]+).*/\1/' <<<"$node") CPUs, $mem MB)"
}

wait_idle() {
  local host state i
  host="$(hostname -s)"
  for i in $(seq 1 120); do
    state="$(sinfo -h -n "$host" -o %T 2>/dev/null | head -1 || true)"
    case "$state" in
      idle*|mixed*|allocated*) say "node $host is $state"; return 0 ;;
      *drain*|down*|inval*)
        # a leftover state from an earlier run of this folder: resume the node
        scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true ;;
    esac
    sleep 0.5
  done
  sinfo >&2 || true
  die "node $host did not become idle (state '$state'); see $DIR/slurmctld.log and $DIR/slurmd.log"
}

cmd_start() {
  [ "$(id -u)" = 0 ] || die "run as root (slurmd and munged need it)"
  install_if_missing
  mkdir -p "$DIR"
  if live_pid "$DIR/slurmctld.pid" >/dev/null || live_pid "$DIR/slurmd.pid" >/dev/null; then
    say "a cluster from $DIR is still running: stopping it first"
    cmd_stop || true
  fi
  local other
  other="$(pgrep -x slurmctld || true) $(pgrep -x slurmd || true)"
  [ -z "${other// /}" ] || die "a slurmctld/slurmd not started from $DIR is running (pid $other): stop it first"
  if [ -e "$CONF" ] && ! head -1 "$CONF" | grep -qF "$MARK"; then
    die "$CONF exists and was not written by this script: move it away first"
  fi
  [ -z "${SLURM_CONF:-}" ] || die "SLURM_CONF is set ($SLURM_CONF): unset it, this cluster uses $CONF"
  start_munge
  write_conf
  rm -f "$DIR/slurmctld.log" "$DIR/slurmd.log"
  # -c: a clean start, no jobs or node state from an earlier run
  slurmctld -c -f "$CONF"
  local i
  for i in $(seq 1 60); do
    scontrol ping 2>/dev/null | grep -q "is UP" && break
    sleep 0.5
  done
  scontrol ping 2>/dev/null | grep -q "is UP" || die "slurmctld did not answer (see $DIR/slurmctld.log)"
  say "started slurmctld (pid $(cat "$DIR/slurmctld.pid"))"
  slurmd -f "$CONF"
  for i in $(seq 1 40); do live_pid "$DIR/slurmd.pid" >/dev/null && break; sleep 0.25; done
  live_pid "$DIR/slurmd.pid" >/dev/null || die "slurmd did not start (see $DIR/slurmd.log)"
  say "started slurmd (pid $(cat "$DIR/slurmd.pid"))"
  wait_idle
  say "up: partition pplc, node $(hostname -s); stop it with: $0 stop"
}

cmd_check() {
  [ -f "$CONF" ] || die "no $CONF: the cluster is not up"
  scontrol ping 2>/dev/null | grep -q "is UP" || die "slurmctld does not answer"
  sinfo
}

cmd_stop() {
  local pid ids left="" name i ours_munge=0
  if pid="$(live_pid "$DIR/slurmctld.pid")"; then
    ids="$(squeue -h -o %i 2>/dev/null || true)"
    if [ -n "$ids" ]; then
      say "cancelling jobs: $(echo $ids)"
      # shellcheck disable=SC2086
      scancel $ids 2>/dev/null || true
      # let slurmd end the jobs' slurmstepd processes
      for i in $(seq 1 60); do
        [ -z "$(squeue -h -t PD,R,CG -o %i 2>/dev/null || true)" ] && break
        sleep 0.5
      done
    fi
  fi
  if pid="$(live_pid "$DIR/slurmd.pid")"; then stop_pid "$pid" slurmd; fi
  if pid="$(live_pid "$DIR/slurmctld.pid")"; then stop_pid "$pid" slurmctld; fi
  if [ -f "$DIR/munged.ours" ]; then
    ours_munge=1
    if pid="$(live_pid "$DIR/munged.ours")"; then stop_pid "$pid" munged; fi
    rm -f "$DIR/munged.ours"
  fi
  if [ -f "$CONF" ] && head -1 "$CONF" | grep -qF "$MARK"; then rm -f "$CONF"; fi
  # slurmstepd processes end with their job; give them a moment
  for i in $(seq 1 20); do
    [ -z "$(pgrep -x slurmstepd || true)" ] && break
    sleep 0.5
  done
  local names="slurmctld slurmscriptd slurmd slurmstepd"
  [ "$ours_munge" = 0 ] || names="$names munged"
  for name in $names; do
    pid="$(pgrep -x "$name" | tr '\n' ' ' || true)"
    [ -z "$pid" ] || left="$left $name($pid)"
  done
  if [ -n "$left" ]; then
    echo "slurm-cluster: ERROR: left running:$left" >&2
    return 1
  fi
  say "stopped; pgrep finds no ${names// /, }"
}

case "${1:-}" in
  start) cmd_start ;;
  stop) cmd_stop ;;
  check) cmd_check ;;
  *) echo "usage: $0 start|check|stop" >&2; exit 2 ;;
esac
