#!/usr/bin/env bash
# End-to-end test on a real one-node Slurm (../shared/tools/slurm-local):
# a study as a job array (3 tasks unless told) and the merge job that
# depends on it; the merged tables must equal the unsharded run's byte for
# byte. Prints both wall times. Usage: test-local.sh [STUDY.toml [TASKS]].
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
jid=$(sbatch --parsable --chdir="$work" --array=1-"$tasks" scripts/slurm/study.sbatch "$PWD/$study" "$work/sharded")
sbatch --wait --chdir="$work" --dependency=afterok:"$jid" scripts/slurm/study.sbatch --merge "$PWD/$study" "$work/sharded" >/dev/null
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
