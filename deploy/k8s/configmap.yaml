# kvp-server's settings (KVP_<KEY>, every key: kvp-server --help), the same
# for every replica. The store URI (with its password) is in the Secret.
apiVersion: v1
kind: ConfigMap
metadata:
  name: kvp-server
  labels: {app.kubernetes.io/name: kvp-server}
data:
  KVP_LISTEN: "0.0.0.0:8080"
  KVP_MODEL_ROOTS: /opt/kvp/models
  KVP_SCENE: /opt/kvp/models/bartender/scene.json
  KVP_CACHE_FOLDER: /var/cache/kvp
  KVP_PLAN_THREADS: "2"
  KVP_MAX_CONCURRENT_PLANS: "64"
  KVP_LEASE_MS: "10000"
  KVP_DRAIN_TIMEOUT_MS: "20000"
  KVP_LOG_FORMAT: json
