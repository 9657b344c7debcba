# One stage of a tenon run as a Kubernetes Indexed Job: pod k runs `--shard k/N` of the stage
# (JOB_COMPLETION_INDEX is k). Filled in and applied by tools/k8s/run; see README.md
# ("Kubernetes"). A retried index keeps the units it finished, so retries redo only the rest.
apiVersion: batch/v1
kind: Job
metadata:
  name: tenon-${RUN}-${STAGE}
spec:
  completionMode: Indexed
  completions: ${SHARDS}
  parallelism: ${SHARDS}
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: ${IMAGE}
          command: ["/bin/sh", "-c"]
          args:
            - exec tenon run /scenarios/${SCENARIO}.toml --profile ${PROFILE} --out /runs/${RUN} --log episodes ${SETS} --stage ${STAGE} --shard "$JOB_COMPLETION_INDEX/${SHARDS}" --threads ${CPUS}
          resources:
            requests: { cpu: "${CPUS}", memory: 1Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
            - { name: scenarios, mountPath: /scenarios, readOnly: true }
      volumes:
        # ReadWriteMany: every shard writes its unit files into the same run directory.
        - name: runs
          persistentVolumeClaim: { claimName: tenon-runs }
        - name: scenarios
          configMap: { name: tenon-scenarios }
