# The merge of one stage (`tenon run … --merge STAGE`): checks that every unit of the stages up to
# it is on file; the merge of `eval` writes the run directory, byte for byte what one process
# writes. Filled in and applied by tools/k8s/run.
apiVersion: batch/v1
kind: Job
metadata:
  name: tenon-${RUN}-merge-${STAGE}
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: ${IMAGE}
          command: ["/bin/sh", "-c"]
          args:
            - exec tenon run /scenarios/${SCENARIO}.toml --profile ${PROFILE} --out /runs/${RUN} --log episodes ${SETS} --merge ${STAGE} --threads ${CPUS}
          resources:
            requests: { cpu: "${CPUS}", memory: 4Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
            - { name: scenarios, mountPath: /scenarios, readOnly: true }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: tenon-runs }
        - name: scenarios
          configMap: { name: tenon-scenarios }
