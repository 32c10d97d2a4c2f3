# A whole building as a Kubernetes Indexed Job: completion index i runs
# shard i of 16 (JOB_COMPLETION_INDEX, --shards 16) into a shared volume;
# then one merge (the Job at the end, run after this one completes).
# The image: deploy/Dockerfile. The volume holds model.obj and
# swarmcast.toml, and receives shards/ and results/.
#   kubectl apply -f deploy/kubernetes/indexed-job.yaml
#   kubectl wait --for=condition=complete job/swarmcast-shards --timeout=24h
#   kubectl apply -f - <<< "$(sed -n '/^# merge$/,$p' deploy/kubernetes/indexed-job.yaml)"
apiVersion: batch/v1
kind: Job
metadata:
  name: swarmcast-shards
spec:
  completions: 16
  parallelism: 16
  completionMode: Indexed
  backoffLimitPerIndex: 2   # a pod that dies is retried and resumes its shard
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: swarmcast
          image: swarmcast:0.1.0
          # Exit 3 (a module outside its limits) and 4 (an element failed)
          # still write the shard; its rows say why and the merge reports them.
          command:
            - sh
            - -c
            - >-
              swarmcast run /data/model.obj --config /data/swarmcast.toml --shards 16
              --threads 2 --out /data/shards/s$JOB_COMPLETION_INDEX --quiet;
              code=$?; [ $code -eq 0 ] || [ $code -eq 3 ] || [ $code -eq 4 ]
          resources:
            requests: { cpu: "2", memory: 4Gi }
            limits: { memory: 4Gi }
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: swarmcast-data }
---
# merge
apiVersion: batch/v1
kind: Job
metadata:
  name: swarmcast-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: swarmcast:0.1.0
          command: ["sh", "-c", "swarmcast merge /data/shards/s* --out /data/results --quiet; code=$?; [ $code -eq 0 ] || [ $code -eq 3 ] || [ $code -eq 4 ]"]
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: swarmcast-data }
