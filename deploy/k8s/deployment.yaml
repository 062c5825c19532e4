# The kvp-server replicas: stateless apart from the database (plans are jobs
# in it, executions are adopted by a live replica when theirs dies). Each
# pod's name is its replica id; its IP is what it advertises.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: kvp-server
  labels: {app.kubernetes.io/name: kvp-server}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: kvp-server}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 1, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: kvp-server}
    spec:
      # SIGTERM drains (KVP_DRAIN_TIMEOUT_MS); a plan still running then is
      # cancelled here, and its job taken over by another replica.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        fsGroup: 999
      containers:
        - name: kvp-server
          image: kvp-server:latest  # deploy/container/Containerfile
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8080
          envFrom:
            - configMapRef: {name: kvp-server}
            - secretRef: {name: kvp-store}
          env:
            - name: KVP_REPLICA_ID
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: POD_IP
              valueFrom:
                fieldRef: {fieldPath: status.podIP}
            - name: KVP_ADVERTISE
              value: "$(POD_IP):8080"
          # Ready: the scene is loaded and the store answers (503 otherwise:
          # taken out of the Service until then).
          readinessProbe:
            httpGet: {path: /v1/ready, port: http}
            periodSeconds: 5
            failureThreshold: 2
          # Alive: the HTTP server answers at all (never depends on the
          # database, so that a database outage does not restart every pod).
          livenessProbe:
            httpGet: {path: /v1/health, port: http}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          startupProbe:
            httpGet: {path: /v1/health, port: http}
            periodSeconds: 2
            failureThreshold: 30
          resources:
            # Planning is CPU-bound: two workers, about a core each.
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - name: volume-cache
              mountPath: /var/cache/kvp
            - name: state
              mountPath: /var/lib/kvp
      volumes:
        - name: volume-cache
          emptyDir: {}
        - name: state
          emptyDir: {}
