# An n-shard agnav run as a Kubernetes Indexed Job: pod i runs shard i of
# jobs.shards (agnav reads JOB_COMPLETION_INDEX; the shard count comes from
# --set jobs.shards, which must equal `completions`).
#
#   kubectl create secret generic agnav-api --from-literal=OPENAI_API_KEY=sk-...
#   kubectl apply -f container/kubernetes/agnav-indexed-job.yaml
#   kubectl wait --for=condition=complete job/agnav-run --timeout=24h
#   agnav merge /data/runs/agenticnav-gpt55     # from any pod or host that mounts the volume
#
# Each pod writes its own shard-<i>-of-<n>.sqlite (and its own response
# cache) into the run directory on the shared volume: one SQLite file per
# writer, so a ReadWriteMany volume (NFS) is safe. On deletion or eviction
# the pod gets SIGTERM; agnav commits the step in hand and exits 5, and the
# index is started again (podFailurePolicy) and resumes where it stopped;
# other failures are retried up to backoffLimitPerIndex.
apiVersion: batch/v1
kind: Job
metadata:
  name: agnav-run
spec:
  completionMode: Indexed
  completions: 8        # = jobs.shards below
  parallelism: 8
  backoffLimitPerIndex: 3
  maxFailedIndexes: 8
  # Exit 5 is agnav stopped by SIGTERM (eviction, node drain), exit 7 the
  # provider unavailable for longer than policy.outage_wait_s: neither is a
  # failure of the shard; the index is simply started again and resumes.
  podFailurePolicy:
    rules:
      - action: Ignore
        onExitCodes: {containerName: agnav, operator: In, values: [5, 7]}
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 120   # time to finish a model call and commit
      containers:
        - name: agnav
          image: agnav:latest             # docker build -f container/Dockerfile -t agnav .
          args:
            - run
            - /data/configs/agenticnav.yaml
            - --set
            - jobs.shards=8
            - --parallel
            - "8"
          env:
            - name: OPENAI_API_KEY
              valueFrom:
                secretKeyRef: {name: agnav-api, key: OPENAI_API_KEY}
          resources:
            requests: {cpu: "4", memory: 8Gi}
            limits: {memory: 16Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: agnav-data       # datasets, configs and run directories
