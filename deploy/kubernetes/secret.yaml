# API keys and the webhook signing secret. The values are left empty on
# purpose: with no API key the server refuses to listen on 0.0.0.0 and the
# pod does not start, so nothing runs with a placeholder key. Fill them in
# (or create the Secret with kubectl and delete this file), e.g.
#   kubectl -n ridgeline create secret generic ridgeline \
#     --from-literal=api-keys="$(openssl rand -hex 32)" \
#     --from-literal=webhook-secret="$(openssl rand -hex 32)"
apiVersion: v1
kind: Secret
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
type: Opaque
stringData:
  # Comma-separated bearer tokens, each at least 16 characters.
  api-keys: ""
  # Optional admin keys (comma-separated): they see and cancel every key's
  # jobs, studies and terrains. Each other key sees only its own.
  admin-api-keys: ""
  webhook-secret: ""
