#!/bin/bash
# The study (experiments/specs/study.toml) as a Slurm job array: task K of the array's N
# runs shard K/N of the spec (its share of the work, split by estimated cost) into
# results/study-parts/K. Run from the repository root, with the binary built once on a
# machine like the compute nodes (`cargo build --release -p raylab-experiments`):
#
#   jobid=$(sbatch --parsable experiments/cluster/study.sbatch)
#   sbatch --dependency=afterok:"$jobid" --job-name=raylab-merge --wrap \
#       'target/release/raylab merge results/study-parts/* --out results/study'
#
# afterok on an array waits for every task to succeed. If task K failed, rerun it alone
# with N given, since SLURM_ARRAY_TASK_COUNT is then 1: `SHARDS=16 sbatch --array=K
# experiments/cluster/study.sbatch`, then run the merge. The merge refuses parts of
# another spec or commit and names any shard that is missing.
#
# The array must be 1-N with no gaps. Every node should be alike (one partition, one CPU
# model): ratios are taken within a cell, on one host, but plots put cells of several
# hosts side by side, and each row's `host` column says where it was measured.

#SBATCH --job-name=raylab-study
#SBATCH --array=1-16
# Whole nodes: a neighbour's job on the same cores moves timings by more than the
# differences between structures. --cpus-per-task must cover the spec's largest
# `threads`.
#SBATCH --exclusive
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
#SBATCH --output=slurm-raylab-study-%A_%a.out

set -euo pipefail
raylab=${RAYLAB:-target/release/raylab}
# SHARDS overrides N when resubmitting a single task of the original array.
count=${SHARDS:-$SLURM_ARRAY_TASK_COUNT}
"$raylab" --quiet run experiments/specs/study.toml \
    --shard "$((SLURM_ARRAY_TASK_ID))/$count" \
    --out "results/study-parts/$SLURM_ARRAY_TASK_ID"
