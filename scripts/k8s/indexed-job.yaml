# A pathlight render as a Kubernetes Indexed Job: 16 pods, each renders one shard of a
# 1024-pass render into a shared volume; merge afterwards with
#   pathlight merge /shards/shard-*.plstate -o room.exr
# An example only: it is not tested (CI tests the Slurm path, scripts/slurm/).
# The image must hold the pathlight binary and the scene; the volume must be shared
# (ReadWriteMany) between the pods.
# An adaptive render (--adaptive T, docs/adaptive.md) runs in rounds: round 0 is this Job
# with `--adaptive T` added (its shards split the minimum passes), then a merge Job
# (`pathlight merge /shards/shard-*.plstate --state /shards/merged-0.plstate`); round R
# is this Job again with the render line
#   pathlight render --resume /shards/merged-(R-1).plstate --adaptive T --shard auto \
#     --shard-count 16 --state /shards/round-R-$JOB_COMPLETION_INDEX.plstate
# and its merge adds merged-(R-1) to the round's states. A driver (or an Argo workflow)
# starts them in order; a round of a complete render writes nothing and succeeds.
apiVersion: batch/v1
kind: Job
metadata:
  name: pathlight-render
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: registry.example.com/pathlight:latest
          command: ["/bin/sh", "-c"]
          # A retried pod resumes from its shard's state.
          args:
            - |
              state=/shards/shard-$JOB_COMPLETION_INDEX.plstate
              if [ -f "$state" ]; then
                exec pathlight render --resume "$state" --state-every 60 -q
              fi
              exec pathlight render /scenes/room.scn --spp 1024 --shard auto --shard-count 16 \
                --state "$state" --state-every 60 -q
          volumeMounts:
            - { name: shards, mountPath: /shards }
            - { name: scenes, mountPath: /scenes, readOnly: true }
      volumes:
        - name: shards
          persistentVolumeClaim: { claimName: pathlight-shards }
        - name: scenes
          persistentVolumeClaim: { claimName: pathlight-scenes }
