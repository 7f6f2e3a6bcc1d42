# THREE replicas sharing one PostgreSQL database (RIDGELINE_STORE=postgres),
# updated one pod at a time. Each replica claims queued runs from the
# database (SELECT ... FOR UPDATE SKIP LOCKED) under a lease it renews every
# second; a replica dead for RIDGELINE_LEASE_SECONDS (10) loses its runs to
# the others. No volume: everything durable is in the database. The
# single-replica SQLite variant is ../deployment.yaml.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
spec:
  # The starting count: hpa.yaml scales it between 3 and 10 from then on.
  # (Applying this file again sets 3 until the HPA's next sync; drop the
  # field once the HPA runs to leave the count to it.)
  replicas: 3
  strategy:
    type: RollingUpdate
    rollingUpdate:
      # A new pod is ready before an old one stops: capacity never drops.
      # Between releases whose schemas differ only by added columns. A
      # release whose migration replaces tables (schema 5: one `runs`
      # table) needs the old pods stopped first: scale to 0, then apply
      # (docs/operations.md, "Replicas on one PostgreSQL database").
      maxUnavailable: 0
      maxSurge: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ridgeline
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ridgeline
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: "/metrics"
    spec:
      # Longer than RIDGELINE_SHUTDOWN_GRACE_SECONDS (20): after SIGTERM the
      # pod stops taking work (/readyz answers 503), lets running jobs
      # finish for 20 s, then queues the rest again for the other replicas
      # (a deliberate stop costs no attempt). A pod killed before that
      # leaves its runs held until the lease runs out, then another replica
      # runs them again, counting an attempt (RIDGELINE_MAX_ATTEMPTS).
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # Replicas spread over nodes (and zones) where the scheduler can, so
      # one node's loss takes one replica; preferred, not required, so a
      # small cluster still schedules all of them.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: ridgeline
          matchLabelKeys: ["pod-template-hash"]
        - maxSkew: 1
          topologyKey: topology.kubernetes.io/zone
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: ridgeline
          matchLabelKeys: ["pod-template-hash"]
      containers:
        - name: ridgeline
          image: ridgeline:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          envFrom:
            - configMapRef:
                name: ridgeline
          env:
            # Here rather than in the ConfigMap, so no leftover
            # RIDGELINE_STORE=sqlite there can switch the store back.
            - name: RIDGELINE_STORE
              value: "postgres"
            # The pod's name: unique among the replicas, and what the leases
            # in the database name, so `kubectl get pods` tells who runs what.
            - name: RIDGELINE_REPLICA_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: RIDGELINE_DATABASE_URL
              valueFrom:
                secretKeyRef:
                  name: ridgeline
                  key: database-url
            - name: RIDGELINE_API_KEYS
              valueFrom:
                secretKeyRef:
                  name: ridgeline
                  key: api-keys
            # Optional: keys that see every key's jobs, studies and terrains.
            - name: RIDGELINE_ADMIN_API_KEYS
              valueFrom:
                secretKeyRef:
                  name: ridgeline
                  key: admin-api-keys
                  optional: true
            - name: RIDGELINE_WEBHOOK_SECRET
              valueFrom:
                secretKeyRef:
                  name: ridgeline
                  key: webhook-secret
                  optional: true
          livenessProbe:
            httpGet:
              path: /livez
              port: http
            initialDelaySeconds: 5
            periodSeconds: 15
            timeoutSeconds: 3
            failureThreshold: 3
          # Not ready while the database does not answer or after SIGTERM:
          # the Service then sends requests to the other replicas.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            runAsNonRoot: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
