#!/bin/bash
# Submits a sharded semvis batch: the N-task array over MANIFEST, then its merge (afterok).
#
#   scripts/slurm/submit.sh MANIFEST OUT N [analyze options...]
#
# Prints the two job ids. Extra sbatch options (partition, account, time) go in SBATCH_ARGS, e.g.
#   SBATCH_ARGS="--partition=short --time=02:00:00" scripts/slurm/submit.sh m.tsv out 64
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 MANIFEST OUT N [analyze options...]" >&2
  exit 1
fi
manifest=$1
out=$2
n=$3
shift 3
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck disable=SC2086 # SBATCH_ARGS is a list of options
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array=0-$((n - 1)) "$here/analyze.sbatch" "$manifest" "$out" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --dependency=afterok:"$array" "$here/merge.sbatch" "$manifest" "$out" "$n")
merge=${merge%%;*}
echo "array $array merge $merge"
