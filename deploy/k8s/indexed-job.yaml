# A template, not a ready deployment: the render of deploy/slurm/submit.sh as a Kubernetes
# Indexed Job (docs/scale-out.md#kubernetes). Each of the 4 pods renders the band of its
# JOB_COMPLETION_INDEX (`beamseg render --shard auto --shards 4`) into the shared volume; once the
# Job is Complete, one more pod (the merge Job below) puts the bands together.
#
# Fill in before applying:
#   IMAGE          an image with beamseg on PATH, a Vulkan driver (mesa-vulkan-drivers for
#                  lavapipe, or the node's GPU driver) and the scene files under /scenes
#   beamseg-data   a ReadWriteMany PersistentVolumeClaim that every pod mounts at /data
# Keep `completions`, `parallelism` and `--shards` equal. Then:
#   kubectl apply -f indexed-job.yaml
#   kubectl wait --for=condition=complete job/beamseg-shards --timeout=1h
#   kubectl patch job beamseg-merge -p '{"spec":{"suspend":false}}'   # the merge, suspended till now
apiVersion: batch/v1
kind: Job
metadata:
  name: beamseg-shards
  labels: { app: beamseg, stage: shards }
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  # A pod that fails is run again for its index only; the others keep their shards
  # (backoffLimitPerIndex: Kubernetes 1.29 or later; drop it for a plain backoffLimit before).
  backoffLimitPerIndex: 2
  template:
    metadata:
      labels: { app: beamseg, stage: shards }
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: IMAGE
          command: ["sh", "-c"]
          # JOB_COMPLETION_INDEX is set by Kubernetes in every pod of an Indexed Job.
          args:
            - >-
              beamseg render /scenes/boxes-40.toml --size 8192x8192 --mode exact
              --shard auto --shards 4 --out /data/boxes-40.png.shards/shard-$JOB_COMPLETION_INDEX.png
          resources:
            requests: { cpu: "2", memory: 1Gi }
            limits: { memory: 2Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      initContainers:
        - name: mkdir
          image: IMAGE
          command: ["mkdir", "-p", "/data/boxes-40.png.shards"]
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: beamseg-data }
---
# The merge, created suspended: Kubernetes has no dependency between Jobs, so it is unsuspended
# once beamseg-shards is Complete (the patch above). It refuses a missing or mismatched shard and writes nothing then.
apiVersion: batch/v1
kind: Job
metadata:
  name: beamseg-merge
  labels: { app: beamseg, stage: merge }
spec:
  suspend: true
  backoffLimit: 0
  template:
    metadata:
      labels: { app: beamseg, stage: merge }
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: IMAGE
          command: ["sh", "-c"]
          args:
            - >-
              beamseg merge /data/boxes-40.png.shards/shard-0.png /data/boxes-40.png.shards/shard-1.png
              /data/boxes-40.png.shards/shard-2.png /data/boxes-40.png.shards/shard-3.png
              --out /data/boxes-40.png
          resources:
            requests: { cpu: "1", memory: 512Mi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: beamseg-data }
