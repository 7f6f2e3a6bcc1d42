# Settings that are not secret (every RIDGELINE_* variable is a `serve`
# flag too; see the settings table of docs/api.md).
apiVersion: v1
kind: ConfigMap
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
data:
  RIDGELINE_BIND: "0.0.0.0:8080"
  RIDGELINE_STORE: "sqlite"
  RIDGELINE_DATABASE: "/data/ridgeline.db"
  # Below the pod's terminationGracePeriodSeconds (30).
  RIDGELINE_SHUTDOWN_GRACE_SECONDS: "20"
  RIDGELINE_LOG_FORMAT: "json"
  # Matches the container's CPU limit.
  RIDGELINE_SOLVER_THREADS: "2"
  RIDGELINE_QUEUE_LENGTH: "64"
  RIDGELINE_JOB_DEADLINE_SECONDS: "300"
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
  # Uploaded terrains' heights: half of the 1Gi volume (pvc.yaml).
  RIDGELINE_MAX_TERRAINS: "100"
  RIDGELINE_MAX_TERRAIN_BYTES: "536870912"
  # A job the service dies under twice while it runs fails instead.
  RIDGELINE_MAX_ATTEMPTS: "2"
