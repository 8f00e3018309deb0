#!/usr/bin/env bash
# One shard of a pathlight render per task of a Slurm job array.
#
#   sbatch --array=0-15 scripts/slurm/render.sbatch SCENE SPP DIR [render options…]
#
# Task I of K renders passes I·SPP/K … (I+1)·SPP/K of an SPP-pass render of SCENE
# (`--shard auto` reads SLURM_ARRAY_TASK_ID, _MIN, _STEP and _COUNT) and keeps its exact
# state in DIR/shard-I.plstate, written every minute and at exit. A task that is run
# again (`scontrol requeue JOBID_I`) resumes from its state. SCENE `bundled` is the
# built-in test scene. PATHLIGHT names the binary (default: pathlight on PATH).
#SBATCH --job-name=pathlight-render
#SBATCH --output=pathlight-render-%A_%a.out
set -euo pipefail
if [ $# -lt 3 ]; then
	echo "usage: sbatch --array=0-(K-1) $0 SCENE SPP DIR [render options...]" >&2
	exit 2
fi
scene=$1 spp=$2 dir=$3
shift 3
: "${SLURM_ARRAY_TASK_ID:?run this script as a Slurm job array (sbatch --array=...)}"
pathlight=${PATHLIGHT:-pathlight}
mkdir -p "$dir"
state="$dir/shard-$SLURM_ARRAY_TASK_ID.plstate"
if [ -f "$state" ]; then
	exec "$pathlight" render --resume "$state" --state-every 60 -q "$@"
fi
scene_arg=("$scene")
[ "$scene" = bundled ] && scene_arg=()
exec "$pathlight" render "${scene_arg[@]}" --spp "$spp" --shard auto --state "$state" --state-every 60 -q "$@"
