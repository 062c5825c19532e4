# Where the replicas keep their state: one PostgreSQL database for all.
# This points at the StatefulSet of postgres.yaml; for an external database
# put its URI here (postgres://USER:PASSWORD@HOST:5432/DB?sslmode=require)
# and leave postgres.yaml out of kustomization.yaml. Replace the password
# before applying (kubectl create secret generic ... --dry-run=client -o yaml).
apiVersion: v1
kind: Secret
metadata:
  name: kvp-store
  labels: {app.kubernetes.io/name: kvp-server}
type: Opaque
stringData:
  KVP_STORE: postgres://kvp:change-me@kvp-postgres:5432/kvp
  POSTGRES_PASSWORD: change-me
