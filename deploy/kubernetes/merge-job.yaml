# Merges the shard folders of deploy/kubernetes/sweep-indexed-job.yaml into
# /results/merged, with the maps: kubectl apply -f deploy/kubernetes/merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: drillsim-merge
spec:
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: drillsim:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec drillsim merge /results/shard-*-of-* --out /results/merged --plot --sweep /sweep/sweep.toml
          volumeMounts:
            - { name: sweep, mountPath: /sweep, readOnly: true }
            - { name: results, mountPath: /results }
      volumes:
        - name: sweep
          configMap: { name: drillsim-sweep }
        - name: results
          persistentVolumeClaim: { claimName: drillsim-results }
