# API keys, the webhook signing secret and the database URL. The values are
# left empty on purpose: with no API key the server refuses to listen on
# 0.0.0.0, and with no database URL it cannot open its store, so no pod runs
# with a placeholder. Fill them in (or create the Secret with kubectl and
# leave this file out: applying it overwrites a Secret made by hand), e.g.
#   kubectl -n ridgeline create secret generic ridgeline \
#     --from-literal=api-keys="$(openssl rand -hex 32)" \
#     --from-literal=webhook-secret="$(openssl rand -hex 32)" \
#     --from-literal=database-url='postgres://ridgeline:PASSWORD@db.internal:5432/ridgeline'
apiVersion: v1
kind: Secret
metadata:
  name: ridgeline
  namespace: ridgeline
  labels:
    app.kubernetes.io/name: ridgeline
type: Opaque
stringData:
  # Comma-separated bearer tokens, each at least 16 characters. Every
  # replica takes the same keys.
  api-keys: ""
  # Optional admin keys (comma-separated): they see and cancel every key's
  # jobs, studies and terrains. Each other key sees only its own.
  admin-api-keys: ""
  webhook-secret: ""
  # postgres://USER:PASSWORD@HOST:5432/DATABASE (percent-encode a password
  # with URL-special characters) or libpq key=value pairs. The client speaks
  # no TLS: the server must accept plain connections from the pods' network
  # (a private network, or a TLS-terminating proxy beside the database).
  database-url: ""
