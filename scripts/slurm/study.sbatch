#!/usr/bin/env bash
# A gearbounce design study as a Slurm job array, and the merge of its
# shards. Submit from the repository root (or set GEARBOUNCE to the binary);
# the shard count goes with the job, whatever the array's size:
#
#   jid=$(sbatch --parsable --array=1-8 scripts/slurm/study.sbatch --shards 8 STUDY.toml OUT)
#   sbatch --dependency=afterok:$jid scripts/slurm/study.sbatch --merge --shards 8 STUDY.toml OUT
#
# Array task I evaluates shard I of N (the task's own index, not its
# position in the array) into OUT/shard-I-of-N; the merge job, started only
# when every task succeeded, writes the whole study's outputs into OUT from
# the folders OUT/shard-*-of-N. A task stopped by Slurm (time limit,
# scancel, a lost node) gets SIGTERM, finishes its files as an interrupted
# shard and exits 143. Resubmitting any subset of the shards redoes exactly
# those, into the same folders, replacing their interrupted files:
#
#   sbatch --array=3,7 scripts/slurm/study.sbatch --shards 8 STUDY.toml OUT
#
# Without --shards (or GEARBOUNCE_SHARDS) the count is taken from the shard
# folders already in OUT, when they agree on one; it is never taken from
# the array's size, which a resubmission of one task would make 1.
#SBATCH --job-name=gearbounce-study
#SBATCH --output=gearbounce-study-%A_%a.out
#SBATCH --cpus-per-task=2
set -euo pipefail
bin=${GEARBOUNCE:-${SLURM_SUBMIT_DIR:-.}/target/release/gearbounce}
usage="usage: study.sbatch [--merge] [--shards N] STUDY.toml OUT"
merge=0
shards=${GEARBOUNCE_SHARDS:-}
while [ $# -gt 0 ]; do
  case "$1" in
    --merge) merge=1; shift ;;
    --shards) shards=${2:?$usage}; shift 2 ;;
    --shards=*) shards=${1#--shards=}; shift ;;
    --*) echo "study.sbatch: unknown option $1; $usage" >&2; exit 2 ;;
    *) break ;;
  esac
done
study=${1:?$usage}
out=${2:?$usage}
shopt -s nullglob
if [ -z "$shards" ]; then
  # The count of the shard folders already written, if they agree.
  counts=$(for d in "$out"/shard-*-of-*; do echo "${d##*-of-}"; done | sort -u)
  if [ -n "$counts" ] && [ "$(echo "$counts" | wc -l)" -eq 1 ]; then
    shards=$counts
    echo "study.sbatch: $shards shards, from the shard folders in $out"
  else
    echo "study.sbatch: give the shard count with --shards N (the folders in $out name ${counts:-none}, one count is needed)" >&2
    exit 2
  fi
fi
case "$shards" in
  ''|*[!0-9]*|0*) echo "study.sbatch: --shards $shards: a whole number of at least 1" >&2; exit 2 ;;
esac
if [ "$merge" = 1 ]; then
  folders=("$out"/shard-*-of-"$shards")
  for d in "$out"/shard-*-of-*; do
    case "$d" in
      *-of-"$shards") ;;
      *) echo "study.sbatch: leaving out $d, a shard of another count than $shards" >&2 ;;
    esac
  done
  if [ ${#folders[@]} -eq 0 ]; then
    echo "study.sbatch: no shard folders of $shards in $out (the array job wrote none)" >&2
    exit 1
  fi
  # merge names any shard still missing or interrupted.
  exec "$bin" merge "${folders[@]}" --out "$out"
fi
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "study.sbatch: submit it as an array job (sbatch --array=1-$shards ...)" >&2
  exit 2
fi
index=$SLURM_ARRAY_TASK_ID
if [ "$index" -lt 1 ] || [ "$index" -gt "$shards" ]; then
  echo "study.sbatch: array task $index is not a shard of $shards (use --array within 1-$shards)" >&2
  exit 2
fi
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "$bin" study "$study" --shard "$index/$shards" --out "$out/shard-$index-of-$shards"
