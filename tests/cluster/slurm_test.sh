#!/usr/bin/env bash
# A sharded batch on a real single-node Slurm cluster, started here for the
# test: scripts/slurm/submit.sh runs 4 array tasks of `batch sketch` on 20
# generated drawings; `parsimony merge` must find them all; every drawing is
# done by exactly one task, and the SVGs equal a local batch's byte for byte.
#   tests/cluster/slurm_test.sh PARSIMONY_BIN MAKE_DRAWING_BIN
# Needs root (slurmd runs jobs as any user), slurm-wlm and munge
# (scripts/setup.sh installs them). Where the cluster cannot start the test
# fails with the daemon's log: a skipped cluster test would hide a broken
# submit script.
set -euo pipefail

bin=$(realpath "${1:?usage: slurm_test.sh PARSIMONY_BIN MAKE_DRAWING_BIN}")
make_drawing=$(realpath "${2:?usage: slurm_test.sh PARSIMONY_BIN MAKE_DRAWING_BIN}")
submit=$(realpath "$(dirname "$0")/../../scripts/slurm/submit.sh")
images=20
tasks=4
# Explicit chains: the default follows the cores the process sees, which a
# cluster need not share with the local reference run.
options=(--chains 2 --seed 7)

tmp=""
job=""

fail() {
  echo "slurm_test: FAIL: $*" >&2
  exit 1
}

# Prints the last lines of each file given that exists, for a failure's cause.
tails() {
  local f
  for f in "$@"; do
    [ -s "$f" ] || continue
    echo "---- $f (last 25 lines)" >&2
    tail -n 25 "$f" >&2
  done
}

stop_daemons() {
  local p pid
  # Jobs first: with proctrack/pgid, tasks outlive a stopped slurmd.
  if [ -n "$job" ] && [ -S "$tmp/munge/socket" ]; then
    timeout 10 scancel "$job" 2> /dev/null || true
  fi
  for p in slurmd slurmctld munged; do
    [ -s "$tmp/run/$p.pid" ] || continue
    pid=$(cat "$tmp/run/$p.pid")
    kill "$pid" 2> /dev/null || continue
    # A stopped daemon may stay a zombie a while (pid 1 reaps it): not alive.
    for _ in $(seq 50); do
      case "$(ps -o stat= -p "$pid" 2> /dev/null)" in "" | Z*) break ;; esac
      sleep 0.1
    done
    kill -9 "$pid" 2> /dev/null || true
  done
}

cleanup() {
  local rc=$?
  if [ -n "$tmp" ]; then
    [ -s "$tmp/run/watchdog.pid" ] && kill "$(cat "$tmp/run/watchdog.pid")" 2> /dev/null || true
    stop_daemons
    if [ "$rc" -eq 0 ]; then
      rm -rf "$tmp"
    else
      echo "slurm_test: kept $tmp for inspection" >&2
    fi
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

[ "$(id -u)" -eq 0 ] || fail "needs root: slurmd must run as root to start jobs (run ctest as root)"
for tool in slurmctld slurmd sbatch sinfo squeue scancel munged python3; do
  command -v "$tool" > /dev/null ||
    fail "$tool not found: install slurm-wlm and munge (scripts/setup.sh --deps)"
done
id munge > /dev/null 2>&1 || fail "no munge user: install munge (scripts/setup.sh --deps)"

tmp=$(mktemp -d /tmp/parsimony-slurm.XXXXXX)
# munged runs as the munge user and must reach its directory below.
chmod 755 "$tmp"
mkdir -p "$tmp/run" "$tmp/log" "$tmp/state" "$tmp/spool" "$tmp/munge"

# ctest kills a test past its TIMEOUT, and its children, without running
# traps: this watchdog, detached so that it is no child to be killed, stops
# the daemons when the test's shell is gone.
(
  (
    trap '' INT
    while kill -0 $$ 2> /dev/null; do sleep 2; done
    stop_daemons
  ) > /dev/null 2>&1 &
  echo $! > "$tmp/run/watchdog.pid"
)

# A private key and socket: the test needs no munge service of the host.
chown munge:munge "$tmp/munge"
# Clients need to reach the socket: munged wants the directory open to all.
chmod 755 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chown munge:munge "$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
touch "$tmp/run/munged.pid"
chown munge:munge "$tmp/run/munged.pid"
runuser -u munge -- munged --socket="$tmp/munge/socket" --key-file="$tmp/munge/munge.key" \
  --pid-file="$tmp/run/munged.pid" --log-file="$tmp/munge/munged.log" \
  --seed-file="$tmp/munge/munged.seed" ||
  { tails "$tmp/munge/munged.log"; fail "munged did not start"; }

# Free ports, so that the test runs beside a host's own Slurm or another
# run of itself.
read -r ctld_port slurmd_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
node=$(slurmd -C 2>&1 | head -n 1) || true
[[ "$node" == NodeName=* ]] || fail "slurmd -C gave no node line: '$node'"
node_name=${node%% *}
node_name=${node_name#NodeName=}
export SLURM_CONF=$tmp/slurm.conf
cat > "$SLURM_CONF" <<EOF
ClusterName=parsimonytest
SlurmctldHost=$node_name(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
# No cgroups on such machines (no systemd).
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
$node NodeAddr=127.0.0.1
PartitionName=test Nodes=$node_name Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -c || { tails "$tmp/log/slurmctld.log"; fail "slurmctld did not start"; }
slurmd || { tails "$tmp/log/slurmd.log"; fail "slurmd did not start"; }
# Every wait has a limit: a misconfigured node never becomes idle.
if ! timeout 60 bash -c 'until [ "$(sinfo -h -N -o %T 2> /dev/null)" = idle ]; do sleep 0.5; done'; then
  sinfo -N >&2 || true
  tails "$tmp/log/slurmctld.log" "$tmp/log/slurmd.log"
  fail "the node did not become idle within 60 s"
fi

mkdir "$tmp/in"
for i in $(seq "$images"); do
  "$make_drawing" "$tmp/in/drawing-$i.png" --size 192 --curves 3 --seed "$((100 + i))" > /dev/null
done

# In the background, to read the job id that submit.sh prints at once: the
# cleanup cancels the job if the test stops before it ends.
submit_rc=0
PARSIMONY_BIN=$bin timeout 300 "$submit" "$tmp/in" "$tmp/out" --tasks "$tasks" --cpus 1 --wait \
  -- sketch "${options[@]}" > "$tmp/submit.out" 2>&1 &
submit_pid=$!
until [ -n "$job" ] || ! kill -0 "$submit_pid" 2> /dev/null; do
  job=$(sed -n 's/^submitted job \([0-9]*\).*/\1/p' "$tmp/submit.out")
  sleep 0.2
done
wait "$submit_pid" || submit_rc=$?
cat "$tmp/submit.out"
if [ "$submit_rc" -ne 0 ]; then
  timeout 10 scontrol -o show job "$job" >&2 || true
  tails "$tmp/out/slurm/"*.log "$tmp/log/slurmctld.log" "$tmp/log/slurmd.log"
  fail "submit.sh --wait exited with $submit_rc"
fi

echo "slurm_test: parsimony merge $tmp/out"
merge_rc=0
"$bin" merge "$tmp/out" || merge_rc=$?
if [ "$merge_rc" -ne 0 ]; then
  tails "$tmp/out/slurm/"*.log
  fail "parsimony merge exited with $merge_rc"
fi

# Every drawing in exactly one shard's journal, recorded ok.
python3 - "$tmp/in" "$tmp/out" "$tasks" <<'EOF' || fail "the shard journals do not cover the inputs once each"
import collections, glob, json, os, sys
indir, outdir, tasks = sys.argv[1], sys.argv[2], int(sys.argv[3])
journals = sorted(glob.glob(os.path.join(outdir, "journal.shard-*-of-%d.jsonl" % tasks)))
if len(journals) != tasks:
    sys.exit("expected %d shard journals, found %s" % (tasks, journals))
inputs = sorted(os.path.join(indir, f) for f in os.listdir(indir))
seen = collections.defaultdict(list)
keys = collections.Counter()
for j in journals:
    for line in open(j):
        r = json.loads(line)
        seen[r["input"]].append((os.path.basename(j), r["status"]))
        if "key" in r:
            keys[r["key"]] += 1
bad = [(i, seen.get(i, [])) for i in inputs
       if len(seen.get(i, [])) != 1 or seen[i][0][1] != "ok"]
extra = sorted(set(seen) - set(inputs))
dup_keys = [k for k, n in keys.items() if n != 1]
if bad or extra or dup_keys or (keys and len(keys) != len(inputs)):
    sys.exit("not once each: %s; unknown inputs %s; keys recorded more than once %s"
             % (bad, extra, dup_keys))
print("slurm_test: %d inputs, each ok in exactly one of %d journals" % (len(inputs), tasks))
EOF

echo "slurm_test: local reference batch"
"$bin" batch sketch "$tmp/in" -o "$tmp/local" --threads 1 --quiet "${options[@]}"
n=0
for f in "$tmp/local/"*.svg; do
  cmp "$f" "$tmp/out/$(basename "$f")" || fail "$(basename "$f") differs from the local run's"
  n=$((n + 1))
done
[ "$n" -eq "$images" ] || fail "the local run wrote $n SVGs, expected $images"
svgs=("$tmp/out/"*.svg)
[ ${#svgs[@]} -eq "$images" ] || fail "the cluster run wrote ${#svgs[@]} SVGs, expected $images"
echo "slurm_test: $n SVGs identical to the local run's; passed"
