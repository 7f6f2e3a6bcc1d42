# Scales the Deployment between 3 and 10 replicas on the queue: the
# ridgeline_queue_depth gauge of /metrics (jobs, studies and the runs of
# started studies waiting for a solver thread: a study fans out into one
# run per algorithm and seed, which any replica may take). With the shared store it counts the database's queue, so
# every replica reports the same number: the metric is External (one value
# for the whole Deployment), not a per-pod average of Pods metrics.
# AverageValue 4: one replica for every 4 queued runs, i.e.
#   desired = ceil(ridgeline_queue_depth / 4), kept within 3..10.
#
# Needs Prometheus scraping the pods (the prometheus.io/* annotations of
# deployment.yaml, or a PodMonitor: see docs/operations.md) and prometheus-adapter
# serving external.metrics.k8s.io with this rule (the adapter's config.yaml;
# in the prometheus-community/prometheus-adapter Helm chart, the same list
# goes under `rules.external`):
#
#   externalRules:
#     - seriesQuery: 'ridgeline_queue_depth{namespace!=""}'
#       resources:
#         overrides:
#           namespace: {resource: "namespace"}
#       name:
#         matches: "^ridgeline_queue_depth$"
#         as: "ridgeline_queue_depth"
#       # max, not sum: each replica reports the whole queue.
#       metricsQuery: 'max by (namespace) (<<.Series>>{<<.LabelMatchers>>})'
#
# Check it with
#   kubectl get --raw /apis/external.metrics.k8s.io/v1beta1/namespaces/ridgeline/ridgeline_queue_depth
# Without the adapter the HPA reports FailedGetExternalMetric and leaves
# the replica count as it is.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: ridgeline
  minReplicas: 3
  maxReplicas: 10
  metrics:
    - type: External
      external:
        metric:
          name: ridgeline_queue_depth
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Pods
          value: 2
          periodSeconds: 60
    # Slowly down: a removed replica queues again whatever it could not
    # finish in its grace period, and that run starts over elsewhere.
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
