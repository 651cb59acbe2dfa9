# A throw-away single-node Slurm cluster on localhost for tests (sourced, not run): munged,
# slurmctld and slurmd as root in the foreground (-D) with every file under one directory,
# ports picked from the PID so parallel test runs do not collide. Uses: slurm-wlm, munge.
#   slurm_start DIR   starts the daemons, waits until the node is idle; returns 1 with the
#                     failing daemon's log lines in $slurm_error when the sandbox cannot run them
#   slurm_stop        stops what slurm_start started (call it from an EXIT trap)
# Afterwards sbatch/squeue/scontrol reach the cluster through the exported SLURM_CONF.
# Each daemon runs under `timeout` ($slurm_lifetime s), so even a test killed with SIGKILL
# (no EXIT trap) leaves nothing running for long.
slurm_lifetime=${slurm_lifetime:-600}
slurm_pids=()
slurm_error=""
slurm_stop() {
  local p
  for p in "${slurm_pids[@]}"; do kill -TERM "$p" 2> /dev/null; done
  for p in "${slurm_pids[@]}"; do
    for _ in $(seq 1 50); do kill -0 "$p" 2> /dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2> /dev/null; wait "$p" 2> /dev/null
  done
  slurm_pids=()
}
slurm_fail() {  # slurm_fail WHAT LOG...: the last lines of the daemon's log and output
  local what=$1; shift
  slurm_error="$what: $(tail -q -n 5 "$@" 2> /dev/null | tr '\n' ' ')"
  return 1
}
slurm_start() {
  local d=$1 node port
  node=$(hostname -s)
  port=$((20000 + ($$ % 20000)))
  mkdir -p "$d/state" "$d/spool" "$d/munge"
  chmod 700 "$d/munge"
  mungekey --create --keyfile="$d/munge/munge.key" > "$d/munge/mungekey.log" 2>&1 ||
    { slurm_fail "mungekey" "$d/munge/mungekey.log"; return 1; }
  timeout "$slurm_lifetime" munged --foreground --force --socket="$d/munge/munge.socket" --key-file="$d/munge/munge.key" \
    --pid-file="$d/munge/munged.pid" --log-file="$d/munge/munged.log" --seed-file="$d/munge/munged.seed" \
    > "$d/munge/stdout.log" 2>&1 &
  slurm_pids+=($!)
  cat > "$d/slurm.conf" <<CONF
ClusterName=otdftest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=/dev/null
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
CONF
  export SLURM_CONF=$d/slurm.conf
  for _ in $(seq 1 50); do [ -S "$d/munge/munge.socket" ] && break; sleep 0.1; done
  [ -S "$d/munge/munge.socket" ] || { slurm_fail "munged did not start" "$d/munge/munged.log" "$d/munge/stdout.log"; return 1; }
  timeout "$slurm_lifetime" slurmctld -D -i -f "$d/slurm.conf" > "$d/slurmctld.stdout" 2>&1 &
  slurm_pids+=($!)
  timeout "$slurm_lifetime" slurmd -D -f "$d/slurm.conf" > "$d/slurmd.stdout" 2>&1 &
  slurm_pids+=($!)
  local state=""
  for _ in $(seq 1 150); do
    state=$(sinfo -h -n "$node" -o %T 2> /dev/null)
    case "$state" in idle*|mix*|alloc*) return 0 ;; esac
    kill -0 "${slurm_pids[1]}" 2> /dev/null || { slurm_fail "slurmctld exited" "$d/slurmctld.log" "$d/slurmctld.stdout"; return 1; }
    kill -0 "${slurm_pids[2]}" 2> /dev/null || { slurm_fail "slurmd exited" "$d/slurmd.log" "$d/slurmd.stdout"; return 1; }
    sleep 0.2
  done
  slurm_fail "node not idle after 30 s (state '$state')" "$d/slurmctld.log" "$d/slurmd.log"
}
