#!/bin/bash
# A throwaway single-node Slurm on this machine, for trying the slurm profile
# and for tests/app/batch_test.cpp. Needs root and Debian's slurm-wlm + munge;
# no systemd: each daemon runs in the foreground in the background of this
# script, with its own munge key and socket and every state, spool, log and pid
# file under DIR.
#   single-node.sh start DIR [PORT]   # then: export SLURM_CONF=DIR/slurm.conf
#   single-node.sh stop DIR           # stops the three daemons by their pids
# PORT (default 16817) is slurmctld's; slurmd takes PORT+1.
set -euo pipefail
cmd=${1:-}; dir=${2:-}
if [[ -z "$cmd" || -z "$dir" ]]; then echo "usage: $0 start|stop DIR [PORT]" >&2; exit 2; fi
dir=$(realpath -m "$dir")
if [[ "$cmd" == stop ]]; then
  # Waits for each daemon to be gone (slurmctld saves its state as it stops:
  # removing DIR before that races with it); SIGKILL after 10 s.
  for d in slurmd slurmctld munged; do
    [[ -f "$dir/$d.pid" ]] || continue
    pid=$(cat "$dir/$d.pid")
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
    rm -f "$dir/$d.pid"
  done
  exit 0
fi
[[ "$cmd" == start ]] || { echo "$0: unknown command '$cmd'" >&2; exit 2; }
port=${3:-16817}
# slurmd's step sockets (DIR/spool/localhost_JOBID.STEP) must fit a 108-byte Unix socket path.
if (( ${#dir} > 60 )); then echo "$0: DIR '$dir' is too long (over 60 bytes; Unix socket paths under it would not fit)" >&2; exit 2; fi
for tool in munged slurmctld slurmd sinfo; do
  command -v "$tool" >/dev/null || { echo "$0: $tool not found (apt-get install slurm-wlm munge)" >&2; exit 2; }
done
mkdir -p "$dir"/{munge,state,spool,log}
chmod 711 "$dir/munge"
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
munged --foreground --force --socket="$dir/munge/socket" --key-file="$dir/munge/munge.key" \
  --log-file="$dir/log/munged.log" --pid-file="$dir/munge/munged.pid" --seed-file="$dir/munge/seed" \
  > "$dir/log/munged.out" 2>&1 &
echo $! > "$dir/munged.pid"
cat > "$dir/slurm.conf" <<CONF
ClusterName=mocap
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$dir/munge/socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pidfile
SlurmdPidFile=$dir/slurmd.pidfile
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
# RealMemory matters: Snakemake asks 1000 MB a job.
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=4000 State=UNKNOWN
PartitionName=batch Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
for _ in $(seq 50); do [[ -S "$dir/munge/socket" ]] && break; sleep 0.1; done
export SLURM_CONF="$dir/slurm.conf"
slurmctld -D -f "$dir/slurm.conf" > "$dir/log/slurmctld.out" 2>&1 &
echo $! > "$dir/slurmctld.pid"
slurmd -D -f "$dir/slurm.conf" > "$dir/log/slurmd.out" 2>&1 &
echo $! > "$dir/slurmd.pid"
for _ in $(seq 150); do
  if sinfo -h -o %T 2>/dev/null | grep -q idle; then
    # A job must actually run (a failed launch is requeued and held forever).
    if timeout 30 sbatch --wait --quiet --output=/dev/null --wrap true; then
      echo "slurm up: export SLURM_CONF=$dir/slurm.conf"
      exit 0
    fi
    echo "$0: slurm is up but a test job did not run; see $dir/log/slurmd.log" >&2
    "$0" stop "$dir"
    exit 1
  fi
  sleep 0.1
done
echo "$0: slurm did not come up in 15 s; see $dir/log/" >&2
"$0" stop "$dir"
exit 1
