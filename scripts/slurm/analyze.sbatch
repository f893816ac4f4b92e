#!/bin/bash
# One task of a semvis job array: shard K of N of a manifest (K and N from Slurm's array variables).
#
#   sbatch --array=0-$((N-1)) scripts/slurm/analyze.sbatch MANIFEST OUT [analyze options...]
#
# Every task writes its images' OUT/<name>.json and OUT/features.K-of-N.csv, errors.K-of-N.csv.
# Images that fail are results too (listed in errors.*.csv), so `semvis analyze`'s exit 2 ("some
# images failed") ends the task successfully; anything else (a usage error, a crash) fails it, and
# the merge job (submitted with --dependency=afterok) then does not start.
#SBATCH --job-name=semvis-analyze
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=1G
#SBATCH --output=semvis-analyze-%A_%a.log
set -uo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 MANIFEST OUT [analyze options...]" >&2
  exit 1
fi
manifest=$1
out=$2
shift 2
"${SEMVIS:-semvis}" analyze --manifest "$manifest" --out "$out" --quiet "$@"
code=$?
if [ "$code" -eq 2 ]; then
  echo "semvis-analyze: some images failed (see $out/errors.*.csv); they are recorded results" >&2
  exit 0
fi
exit "$code"
