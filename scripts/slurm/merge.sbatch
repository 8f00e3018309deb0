#!/usr/bin/env bash
# Merges the shard states of scripts/slurm/render.sbatch into the image. Submit it after
# the array with --dependency=afterany so it runs, and reports, even when a task failed:
#
#   sbatch --dependency=afterany:JOBID scripts/slurm/merge.sbatch DIR OUT.exr [merge options…]
#
# Missing passes (a failed task) are named and the job fails; nothing is written.
#SBATCH --job-name=pathlight-merge
#SBATCH --output=pathlight-merge-%j.out
set -euo pipefail
if [ $# -lt 2 ]; then
	echo "usage: sbatch --dependency=afterany:JOBID $0 DIR OUT [merge options...]" >&2
	exit 2
fi
dir=$1 out=$2
shift 2
pathlight=${PATHLIGHT:-pathlight}
shopt -s nullglob
states=("$dir"/shard-*.plstate)
if [ ${#states[@]} -eq 0 ]; then
	echo "error: $dir: no shard-*.plstate files (did every task fail?)" >&2
	exit 1
fi
exec "$pathlight" merge "${states[@]}" -o "$out" --state "$dir/merged.plstate" "$@"
