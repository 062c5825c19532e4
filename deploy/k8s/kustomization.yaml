# KVP on Kubernetes (docs/deploy.md): kvp-server replicas behind a Service,
# on a PostgreSQL that is either the StatefulSet here (postgres.yaml) or an
# external database named by the Secret kvp-store.
#   kubectl apply -k deploy/k8s
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: kvp
resources:
  - namespace.yaml
  - configmap.yaml
  - secret.yaml
  - postgres.yaml
  - deployment.yaml
  - service.yaml
  - pdb.yaml
