# A drillsim sweep as a Kubernetes Indexed Job: pod K (JOB_COMPLETION_INDEX = K−1) runs
# shard K/N into its own folder on a shared volume. N = completions; set SHARDS to it.
# The sweep file comes from a ConfigMap:
#   kubectl create configmap drillsim-sweep --from-file=sweep.toml=sweeps/stick-slip-map.toml
#   kubectl apply -f deploy/kubernetes/sweep-indexed-job.yaml
# A pod that is evicted or fails is retried (backoffLimitPerIndex) and resumes its shard.
# When the Job completes, run the merge (deploy/kubernetes/merge-job.yaml).
# The image: docker build -f deploy/Dockerfile -t drillsim:latest . (push it where the
# cluster pulls from, and set `image` below).
apiVersion: batch/v1
kind: Job
metadata:
  name: drillsim-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: drillsim:latest
          env:
            - name: SHARDS
              value: "8" # = completions
          command: ["/bin/sh", "-c"]
          args:
            - >-
              k=$((JOB_COMPLETION_INDEX + 1));
              exec drillsim sweep /sweep/sweep.toml --shard "$k/$SHARDS"
              --out "/results/shard-$k-of-$SHARDS" --jobs 2 --quiet
          resources:
            requests: { cpu: "2", memory: "1Gi" }
            limits: { cpu: "2", memory: "2Gi" }
          volumeMounts:
            - { name: sweep, mountPath: /sweep, readOnly: true }
            - { name: results, mountPath: /results }
      volumes:
        - name: sweep
          configMap: { name: drillsim-sweep }
        - name: results
          persistentVolumeClaim: { claimName: drillsim-results } # ReadWriteMany
