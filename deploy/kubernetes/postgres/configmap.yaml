# Settings that are not secret, for the PostgreSQL variant (every
# RIDGELINE_* variable is a `serve` flag too; see docs/api.md's settings
# table). As ../configmap.yaml, less the SQLite file: RIDGELINE_STORE is set
# in deployment.yaml, the database URL comes from the Secret (secret.yaml).
# Every replica reads this one ConfigMap: replicas sharing a database must
# agree on these values.
apiVersion: v1
kind: ConfigMap
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
data:
  RIDGELINE_BIND: "0.0.0.0:8080"
  # Connections each replica opens at most: the pool's 7 and its queue
  # listener's 1. Up to 10 replicas (hpa.yaml's maxReplicas) plus the one a
  # rolling update adds: 11 x 8 = 88, within PostgreSQL's default
  # max_connections (100) less its reserved ones. Change them together.
  RIDGELINE_DATABASE_POOL_SIZE: "7"
  # A replica that has not renewed its leases for this long (it died, or
  # lost the database) loses its running runs to the other replicas.
  RIDGELINE_LEASE_SECONDS: "10"
  # Below the pod's terminationGracePeriodSeconds (30): after SIGTERM
  # running jobs get this long to finish, then the rest are queued again for
  # the other replicas before the process exits.
  RIDGELINE_SHUTDOWN_GRACE_SECONDS: "20"
  RIDGELINE_LOG_FORMAT: "json"
  # Matches the container's CPU limit.
  RIDGELINE_SOLVER_THREADS: "2"
  # The queue is the database's, shared by every replica: this bounds the
  # runs waiting across all of them (submissions past it get 503).
  RIDGELINE_QUEUE_LENGTH: "64"
  RIDGELINE_JOB_DEADLINE_SECONDS: "300"
  # The HPA's metric is scraped from /metrics without a key (hpa.yaml).
  RIDGELINE_METRICS_REQUIRE_KEY: "false"
  # Hosts callback_url may name, e.g. "hooks.example.com,10.0.0.5:9000".
  RIDGELINE_WEBHOOK_ALLOWED_HOSTS: ""
  RIDGELINE_WEBHOOK_MAX_ATTEMPTS: "5"
  RIDGELINE_WEBHOOK_INITIAL_BACKOFF_MS: "1000"
  # Memory: two solver threads x 256 MiB, the 128 MiB terrain cache and the
  # process fit the container's 1Gi limit (docs/operations.md, "Memory, quotas and
  # crash loops"); change them together with deployment.yaml's limit.
  RIDGELINE_MAX_JOB_MEMORY_MB: "256"
  RIDGELINE_TERRAIN_CACHE_MB: "128"
  # Uploaded terrains' heights, kept in the database (for all replicas).
  RIDGELINE_MAX_TERRAINS: "100"
  RIDGELINE_MAX_TERRAIN_BYTES: "536870912"
  # A job whose replica dies under it twice while it runs fails instead
  # (a graceful stop does not count).
  RIDGELINE_MAX_ATTEMPTS: "2"
