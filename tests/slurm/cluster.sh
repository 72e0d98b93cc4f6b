#!/usr/bin/env bash
# A one-node Slurm cluster for tests, as root: state, logs and pid files in one folder, ports
# chosen per run (two runs cannot collide), auth/none (no munged), no accounting (a finished
# job's state is in the jobcomp file). ../../../shared/notes/slurm.md has what was found to work.
# Usage (sourced): start_cluster DIR [CONF_LINE...]; stop_cluster DIR. start_cluster exports
# SLURM_CONF; extra slurm.conf lines (SchedulerParameters=...) may follow DIR.

free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

start_cluster() {
    local d=$1
    shift
    mkdir -p "$d/state" "$d/spool"
    local ctld_port slurmd_port mem
    ctld_port=$(free_port)
    slurmd_port=$(free_port)
    while [[ $slurmd_port == "$ctld_port" ]]; do slurmd_port=$(free_port); done
    mem=$(( $(awk '/MemTotal/ {print int($2/1024)}' /proc/meminfo) * 3 / 4 ))
    cat >"$d/slurm.conf" <<CONF
ClusterName=tracevoltest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$d/jobcomp.txt
MailProg=/bin/true
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
    local line
    for line in "$@"; do echo "$line" >>"$d/slurm.conf"; done
    export SLURM_CONF=$d/slurm.conf
    slurmctld -f "$SLURM_CONF" || return 1
    slurmd -f "$SLURM_CONF" -N localhost || return 1
    local i
    for i in $(seq 100); do
        sinfo -h -o '%T' 2>/dev/null | grep -qx idle && return 0
        sleep 0.1
    done
    echo "cluster: the node did not come up idle; slurmctld.log:" >&2
    tail -20 "$d/slurmctld.log" >&2
    return 1
}

# Exits 77 (CTest's skip) unless this runs as root with slurmctld at hand; in CI (CI set) it
# installs slurm-wlm from the dependency list instead of skipping. ROOT: the repository.
require_cluster_tools() {
    local root=$1
    if [[ $(id -u) -ne 0 ]]; then
        echo "SKIPPED: the slurm tests start slurmctld and slurmd, which needs root"
        exit 77
    fi
    require_test_tool "$root" slurmctld slurm-wlm
}

# Exits 77 unless COMMAND is on PATH; in CI it installs the test role of deps.txt (PACKAGE's).
require_test_tool() {
    local root=$1 command=$2 package=$3
    command -v "$command" >/dev/null && return 0
    if [[ -n ${CI:-} ]]; then
        bash "$root/docker/install-deps.sh" test || exit 1
    else
        echo "SKIPPED: no $command; install $package (bash docker/install-deps.sh test)"
        exit 77
    fi
}

# By pid files, then the job steps they left (a killed slurmctld leaves slurmstepd running).
stop_cluster() {
    local d=$1 f pid
    for f in slurmd slurmctld; do
        [[ -f $d/$f.pid ]] || continue
        pid=$(cat "$d/$f.pid")
        [[ -n $pid ]] && kill "$pid" 2>/dev/null
    done
    for i in $(seq 50); do
        local alive=0
        for f in slurmd slurmctld; do
            [[ -f $d/$f.pid ]] && kill -0 "$(cat "$d/$f.pid")" 2>/dev/null && alive=1
        done
        ((alive)) || break
        sleep 0.1
    done
    for f in slurmd slurmctld; do
        [[ -f $d/$f.pid ]] && kill -9 "$(cat "$d/$f.pid")" 2>/dev/null
    done
    # Steps of this cluster only (and the tasks they ran): their environment names its
    # slurm.conf, which slurmd passed on.
    for pid in $(pgrep slurmstepd 2>/dev/null) $(pgrep -f "slurm-task" 2>/dev/null); do
        [[ $pid == "$$" ]] && continue
        if tr '\0' ' ' 2>/dev/null <"/proc/$pid/environ" | grep -q "SLURM_CONF=$d/slurm.conf"; then
            kill -9 "$pid" 2>/dev/null
        fi
    done
    return 0
}
