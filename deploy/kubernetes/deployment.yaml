# ONE replica, replaced with `Recreate`: the store is a SQLite file on a
# ReadWriteOnce volume, which only one process may own at a time (a rolling
# update would start a second pod on the same file). Scale out only with a
# shared store.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
spec:
  replicas: 1
  strategy:
    type: Recreate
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
      # Longer than RIDGELINE_SHUTDOWN_GRACE_SECONDS (20).
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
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
            - name: data
              mountPath: /data
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: ridgeline-data
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
