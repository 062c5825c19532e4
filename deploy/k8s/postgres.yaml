# A single PostgreSQL 15 for the replicas (for a site without a managed
# database). kvp-server makes its schema itself at start (kvp_schema).
apiVersion: v1
kind: Service
metadata:
  name: kvp-postgres
  labels: {app.kubernetes.io/name: kvp-postgres}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: kvp-postgres}
  ports:
    - name: postgres
      port: 5432
      targetPort: postgres
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: kvp-postgres
  labels: {app.kubernetes.io/name: kvp-postgres}
spec:
  serviceName: kvp-postgres
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: kvp-postgres}
  template:
    metadata:
      labels: {app.kubernetes.io/name: kvp-postgres}
    spec:
      containers:
        - name: postgres
          image: postgres:15
          ports:
            - name: postgres
              containerPort: 5432
          env:
            - {name: POSTGRES_USER, value: kvp}
            - {name: POSTGRES_DB, value: kvp}
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef: {name: kvp-store, key: POSTGRES_PASSWORD}
            - {name: PGDATA, value: /var/lib/postgresql/data/pgdata}
          readinessProbe:
            exec:
              command: ["pg_isready", "-U", "kvp", "-d", "kvp"]
            periodSeconds: 5
          livenessProbe:
            exec:
              command: ["pg_isready", "-U", "kvp", "-d", "kvp"]
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {memory: 1Gi}
          volumeMounts:
            - name: data
              mountPath: /var/lib/postgresql/data
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 10Gi}
