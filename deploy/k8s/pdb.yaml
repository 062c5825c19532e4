# At most one replica down at a time for voluntary disruptions (node drains).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: kvp-server
  labels: {app.kubernetes.io/name: kvp-server}
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: kvp-server}
