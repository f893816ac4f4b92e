#!/bin/bash
# The merge of a semvis job array: OUT/features.csv and OUT/errors.csv from every shard's results.
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID scripts/slurm/merge.sbatch MANIFEST OUT N
#
# Exit 2 (some manifest entries have no result) lists the entries and their shards in the log:
# resubmit those array tasks (sbatch --array=K1,K2 scripts/slurm/analyze.sbatch ...), then merge.
#SBATCH --job-name=semvis-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --output=semvis-merge-%j.log
set -uo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch $0 MANIFEST OUT N" >&2
  exit 1
fi
exec "${SEMVIS:-semvis}" merge "$2" --manifest "$1" --shards "$3"
