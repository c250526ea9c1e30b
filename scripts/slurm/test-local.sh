#!/usr/bin/env bash
# End-to-end test on a real one-node Slurm (../shared/tools/slurm-local):
# a study as a job array (3 tasks unless told) and the merge job that
# depends on it; the merged tables must equal the unsharded run's byte for
# byte. Then recovery, as the README tells it: a 2-task array of a larger
# study whose task 1 is cancelled while it runs (scancel), task 1
# resubmitted alone (--array=1 with the same --shards 2), and the merge;
# its tables must equal that study's unsharded run byte for byte too.
# Prints the wall times. Usage: test-local.sh [STUDY.toml [TASKS]].
# Needs root
# (slurm-local installs and starts slurm-wlm and munge) and the release
# binary. Stops the daemons it started, whatever happens.
set -euo pipefail
cd "$(dirname "$0")/../.."
# slurm-local: $SLURM_LOCAL, else beside the checkout (../shared), else on
# the PATH.
slurm_local=${SLURM_LOCAL:-}
if [ -z "$slurm_local" ]; then
  for c in ../shared/tools/slurm-local "$(command -v slurm-local || true)"; do
    if [ -n "$c" ] && [ -x "$c" ]; then slurm_local=$c; break; fi
  done
fi
[ -n "$slurm_local" ] || { echo "slurm-local not found: set SLURM_LOCAL to ../shared/tools/slurm-local" >&2; exit 1; }
study=${1:-configs/studies/misalignment-tolerance.toml}
tasks=${2:-3}
bin=$PWD/target/release/gearbounce
[ -x "$bin" ] || { echo "build first: cargo build --release" >&2; exit 1; }
work=$(mktemp -d /tmp/gearbounce-slurm.XXXXXX)
started=0
cleanup() {
  if [ "$started" = 1 ]; then
    "$slurm_local" stop || true
    # The daemons take a moment to go: wait for them, so that nothing of
    # this test outlives it.
    for _ in $(seq 50); do
      pgrep -x slurmctld >/dev/null || pgrep -x slurmd >/dev/null || break
      sleep 0.2
    done
  fi
  rm -rf "$work"
}
trap cleanup EXIT
"$slurm_local" start >/dev/null
started=1
echo "slurm: $(sinfo -h -o '%P %D %T %C' | head -1)"
t0=$(date +%s.%N)
"$bin" study "$study" --out "$work/whole" >/dev/null
t1=$(date +%s.%N)
export GEARBOUNCE=$bin
jid=$(sbatch --parsable --chdir="$work" --array=1-"$tasks" scripts/slurm/study.sbatch --shards "$tasks" "$PWD/$study" "$work/sharded")
sbatch --wait --chdir="$work" --dependency=afterok:"$jid" scripts/slurm/study.sbatch --merge --shards "$tasks" "$PWD/$study" "$work/sharded" >/dev/null
t2=$(date +%s.%N)
for t in designs.csv points.csv manifest.json; do
  if ! cmp -s "$work/whole/$t" "$work/sharded/$t"; then
    echo "FAIL: $t of the merged Slurm shards differs from the unsharded study" >&2
    cat "$work"/gearbounce-study-*.out >&2 || true
    exit 1
  fi
done
ls -d "$work"/sharded/shard-*-of-"$tasks" | sed "s|$work/||"
echo "ok: $tasks Slurm array tasks merged equal the unsharded study ($(($(wc -l <"$work/whole/designs.csv") - 1)) designs)"
awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN { printf "unsharded run %.2f s; Slurm array + merge, submission to merged files %.2f s\n", b - a, c - b }'

# Recovery of a cancelled task.
big=benches/studies/thousand-designs.toml
"$bin" study "$big" --out "$work/big-whole" >/dev/null
t3=$(date +%s.%N)
jid=$(sbatch --parsable --chdir="$work" --array=1-2 scripts/slurm/study.sbatch --shards 2 "$PWD/$big" "$work/recovered")
# Cancel task 1 once it has run for a moment.
for _ in $(seq 600); do
  [ "$(squeue -h -j "${jid}_1" -o %T 2>/dev/null)" = RUNNING ] && break
  sleep 0.1
done
sleep 1
scancel "${jid}_1"
for _ in $(seq 1200); do
  [ -z "$(squeue -h -j "$jid" 2>/dev/null)" ] && break
  sleep 0.1
done
if [ ! -f "$work/recovered/shard-1-of-2/manifest.interrupted.json" ]; then
  echo "FAIL: the cancelled task 1 left no interrupted shard (it ended before the cancel, or did not finish its files)" >&2
  ls -la "$work/recovered"/* >&2 || true
  cat "$work"/gearbounce-study-"$jid"_*.out >&2 || true
  exit 1
fi
echo "task 1 cancelled: $(ls "$work/recovered/shard-1-of-2" | tr '\n' ' ')"
# The merge names the interrupted shard and refuses.
if "$bin" merge "$work"/recovered/shard-*-of-2 --out "$work/recovered" 2>"$work/refused.txt"; then
  echo "FAIL: merge accepted an interrupted shard" >&2
  exit 1
fi
grep -q "shard-1-of-2" "$work/refused.txt" || { echo "FAIL: merge did not name the interrupted shard: $(cat "$work/refused.txt")" >&2; exit 1; }
# Resubmitted alone, as the README says, then merged.
jid2=$(sbatch --parsable --chdir="$work" --array=1 scripts/slurm/study.sbatch --shards 2 "$PWD/$big" "$work/recovered")
sbatch --wait --chdir="$work" --dependency=afterok:"$jid2" scripts/slurm/study.sbatch --merge --shards 2 "$PWD/$big" "$work/recovered" >/dev/null
t4=$(date +%s.%N)
ls "$work/recovered" | grep -v -E '^shard-[12]-of-2$' | grep '^shard-' && { echo "FAIL: a shard folder of another count appeared" >&2; exit 1; }
if ls "$work/recovered/shard-1-of-2" | grep -q interrupted; then
  echo "FAIL: the rerun shard kept its interrupted files: $(ls "$work/recovered/shard-1-of-2")" >&2
  exit 1
fi
for t in designs.csv points.csv manifest.json; do
  if ! cmp -s "$work/big-whole/$t" "$work/recovered/$t"; then
    echo "FAIL: $t of the recovered study differs from the unsharded study" >&2
    cat "$work"/gearbounce-study-*.out >&2 || true
    exit 1
  fi
done
echo "ok: task 1 of 2 cancelled, resubmitted alone (--array=1 --shards 2), merged equal the unsharded study ($(($(wc -l <"$work/big-whole/designs.csv") - 1)) designs)"
awk -v a="$t3" -v b="$t4" 'BEGIN { printf "recovery: submission to merged files %.2f s\n", b - a }'
