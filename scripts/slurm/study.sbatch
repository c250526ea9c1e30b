#!/usr/bin/env bash
# A gearbounce design study as a Slurm job array, and the merge of its
# shards. Submit from the repository root (or set GEARBOUNCE to the binary):
#
#   jid=$(sbatch --parsable --array=1-8 scripts/slurm/study.sbatch STUDY.toml OUT)
#   sbatch --dependency=afterok:$jid scripts/slurm/study.sbatch --merge STUDY.toml OUT
#
# Array task I of N evaluates shard I/N of the study into OUT/shard-I-of-N;
# the merge job, started only when every task succeeded, writes the whole
# study's outputs into OUT. A task stopped by Slurm (time limit, scancel)
# gets SIGTERM, finishes its files as an interrupted shard and exits 143;
# the merge then refuses that shard by name, and that task alone can be
# submitted again (--array=I).
#SBATCH --job-name=gearbounce-study
#SBATCH --output=gearbounce-study-%A_%a.out
#SBATCH --cpus-per-task=2
set -euo pipefail
bin=${GEARBOUNCE:-${SLURM_SUBMIT_DIR:-.}/target/release/gearbounce}
if [ "${1:-}" = "--merge" ]; then
  study=${2:?usage: study.sbatch --merge STUDY.toml OUT}
  out=${3:?usage: study.sbatch --merge STUDY.toml OUT}
  shopt -s nullglob
  shards=("$out"/shard-*-of-*)
  if [ ${#shards[@]} -eq 0 ]; then
    echo "study.sbatch: no shard folders in $out (the array job wrote none)" >&2
    exit 1
  fi
  exec "$bin" merge "${shards[@]}" --out "$out"
fi
study=${1:?usage: study.sbatch STUDY.toml OUT}
out=${2:?usage: study.sbatch STUDY.toml OUT}
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ] || [ -z "${SLURM_ARRAY_TASK_COUNT:-}" ]; then
  echo "study.sbatch: submit it as an array job (sbatch --array=1-N ...)" >&2
  exit 1
fi
# Shard numbers from 1, whatever the array's first index.
index=$(( SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-1} + 1 ))
count=$SLURM_ARRAY_TASK_COUNT
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "$bin" study "$study" --shard "$index/$count" --out "$out/shard-$index-of-$count"
