#!/usr/bin/env bash
# One round of an adaptive pathlight render (docs/adaptive.md), one shard per task of a
# Slurm job array:
#
#   sbatch --array=0-2 scripts/slurm/adaptive-round.sbatch SCENE T SPP DIR ROUND [render options…]
#
# Round 0 renders shard I of the minimum passes of SCENE at `--adaptive T --spp SPP`;
# round R > 0 renders shard I of the next round of DIR/merged-(R−1).plstate (the merge of
# the rounds before). Each task keeps its state in DIR/round-R-I.plstate; a requeued task
# resumes it. A round of a complete render writes nothing and succeeds. SCENE `bundled`
# is the built-in test scene. PATHLIGHT names the binary (default: pathlight on PATH).
#SBATCH --job-name=pathlight-round
#SBATCH --output=pathlight-round-%A_%a.out
set -euo pipefail
if [ $# -lt 5 ]; then
	echo "usage: sbatch --array=0-(K-1) $0 SCENE T SPP DIR ROUND [render options...]" >&2
	exit 2
fi
scene=$1 threshold=$2 spp=$3 dir=$4 round=$5
shift 5
: "${SLURM_ARRAY_TASK_ID:?run this script as a Slurm job array (sbatch --array=...)}"
pathlight=${PATHLIGHT:-pathlight}
mkdir -p "$dir"
state="$dir/round-$round-$SLURM_ARRAY_TASK_ID.plstate"
if [ -f "$state" ]; then
	exec "$pathlight" render --resume "$state" --state-every 60 -q "$@"
fi
if [ "$round" -eq 0 ]; then
	scene_arg=("$scene")
	[ "$scene" = bundled ] && scene_arg=()
	exec "$pathlight" render "${scene_arg[@]}" --adaptive "$threshold" --spp "$spp" \
		--shard auto --state "$state" --state-every 60 -q "$@"
fi
exec "$pathlight" render --resume "$dir/merged-$((round - 1)).plstate" --adaptive "$threshold" \
	--shard auto --state "$state" --state-every 60 -q "$@"
