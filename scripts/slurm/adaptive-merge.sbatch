#!/usr/bin/env bash
# Merges round ROUND of scripts/slurm/adaptive-round.sbatch with the rounds before it:
#
#   sbatch --dependency=afterany:JOBID scripts/slurm/adaptive-merge.sbatch DIR ROUND OUT.exr
#
# Writes DIR/merged-ROUND.plstate and OUT. A round of a complete render has no shard
# states: the previous merge is then carried over as it is. Missing passes (a failed
# task) are named and the job fails, so the chain stops.
#SBATCH --job-name=pathlight-round-merge
#SBATCH --output=pathlight-round-merge-%j.out
set -euo pipefail
if [ $# -lt 3 ]; then
	echo "usage: sbatch --dependency=afterany:JOBID $0 DIR ROUND OUT" >&2
	exit 2
fi
dir=$1 round=$2 out=$3
pathlight=${PATHLIGHT:-pathlight}
shopt -s nullglob
shards=("$dir"/round-"$round"-*.plstate)
before=()
[ "$round" -gt 0 ] && before=("$dir/merged-$((round - 1)).plstate")
if [ ${#shards[@]} -eq 0 ]; then
	if [ "$round" -eq 0 ]; then
		echo "error: $dir: no round-0-*.plstate files (did every task fail?)" >&2
		exit 1
	fi
	echo "round $round: the render was complete; merged-$((round - 1)) carried over"
	cp "${before[0]}" "$dir/merged-$round.plstate"
	exit 0
fi
exec "$pathlight" merge "${before[@]}" "${shards[@]}" -o "$out" --state "$dir/merged-$round.plstate"
