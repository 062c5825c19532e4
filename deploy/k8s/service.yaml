apiVersion: v1
kind: Service
metadata:
  name: kvp-server
  labels: {app.kubernetes.io/name: kvp-server}
spec:
  selector: {app.kubernetes.io/name: kvp-server}
  ports:
    - name: http
      port: 8080
      targetPort: http
