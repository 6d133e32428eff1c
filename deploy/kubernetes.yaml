# Detour on Kubernetes: a Zenoh router, Detour replicas behind a Service, and an autoscaler.
# See docs/deploy.md.
#
#   kubectl apply -n robots -f deploy/kubernetes.yaml
#
# The image is the repository's Dockerfile, tagged with the project's version (docker build -t
# localhost/detour:0.1.0 .; push it to a registry your cluster pulls from and put its name
# below). HTTP: the Service "detour" balances port 8000 over the ready replicas. Zenoh:
# every replica is a peer connected to the router Service "zenoh-router"; robots connect to that
# router as well (tcp/zenoh-router.<namespace>.svc:7447), and the replicas share the queries as
# issue 5 describes. Port 7447 of the Service "detour" lets a session attach to one replica
# directly (one replica per connection), for setups without the router.
#
# Only explicit Zenoh endpoints: multicast scouting and gossip are off in the router and in Detour.
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: zenoh-router
  labels: { app.kubernetes.io/name: zenoh-router, app.kubernetes.io/part-of: detour }
data:
  zenohd.json5: |
    {
      mode: "router",
      listen: { endpoints: ["tcp/0.0.0.0:7447"] },
      scouting: { multicast: { enabled: false }, gossip: { enabled: false } },
    }
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: zenoh-router
  labels: { app.kubernetes.io/name: zenoh-router, app.kubernetes.io/part-of: detour }
spec:
  replicas: 1
  selector:
    matchLabels: { app.kubernetes.io/name: zenoh-router }
  template:
    metadata:
      labels: { app.kubernetes.io/name: zenoh-router, app.kubernetes.io/part-of: detour }
    spec:
      # zenohd needs no privilege: an unprivileged port, no writes outside /tmp.
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        seccompProfile: { type: RuntimeDefault }
      containers:
        - name: zenohd
          image: eclipse/zenoh:1.10.2 # match the eclipse-zenoh version in the Detour image
          args: ["--config", "/etc/zenoh/zenohd.json5"]
          ports:
            - { name: zenoh, containerPort: 7447, protocol: TCP }
          readinessProbe:
            tcpSocket: { port: zenoh }
            periodSeconds: 5
          livenessProbe:
            tcpSocket: { port: zenoh }
            periodSeconds: 10
          resources:
            requests: { cpu: 100m, memory: 64Mi }
            limits: { cpu: "1", memory: 256Mi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          volumeMounts:
            - { name: config, mountPath: /etc/zenoh, readOnly: true }
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: config
          configMap: { name: zenoh-router }
        - name: tmp
          emptyDir: { sizeLimit: 16Mi }
---
apiVersion: v1
kind: Service
metadata:
  name: zenoh-router
  labels: { app.kubernetes.io/name: zenoh-router, app.kubernetes.io/part-of: detour }
spec:
  selector: { app.kubernetes.io/name: zenoh-router }
  ports:
    - { name: zenoh, port: 7447, targetPort: zenoh, protocol: TCP }
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: detour
  labels: { app.kubernetes.io/name: detour, app.kubernetes.io/part-of: detour }
spec:
  replicas: 3
  selector:
    matchLabels: { app.kubernetes.io/name: detour }
  strategy:
    type: RollingUpdate
    rollingUpdate: { maxUnavailable: 0, maxSurge: 1 }
  template:
    metadata:
      labels: { app.kubernetes.io/name: detour, app.kubernetes.io/part-of: detour }
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8000"
        prometheus.io/path: /metrics
    spec:
      # uvicorn drains in-flight requests and the app closes its Zenoh session on SIGTERM; the
      # preStop pause lets the Service drop the pod from its endpoints before that starts.
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      containers:
        - name: detour
          # A pinned tag (the project's version, pyproject.toml), never :latest: every pod of a
          # rollout runs the same build. Replace the registry with yours; keep the tag in step.
          image: localhost/detour:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - { name: http, containerPort: 8000, protocol: TCP }
            - { name: zenoh, containerPort: 7447, protocol: TCP }
          env:
            - { name: DETOUR_HOST, value: 0.0.0.0 }
            - { name: DETOUR_PORT, value: "8000" }
            # One process per pod (its CPU limit is one core): scale out with replicas.
            - { name: DETOUR_WORKERS, value: "1" }
            - { name: DETOUR_LOG_LEVEL, value: info }
            - { name: DETOUR_ZENOH__ENABLED, value: "true" }
            - { name: DETOUR_ZENOH__MODE, value: peer }
            - { name: DETOUR_ZENOH__LISTEN, value: tcp/0.0.0.0:7447 }
            - { name: DETOUR_ZENOH__CONNECT, value: tcp/zenoh-router:7447 }
            - { name: DETOUR_ZENOH__PREFIX, value: detour }
            - name: DETOUR_API_TOKEN # bearer token for /v1 routes, when the Secret exists
              valueFrom:
                secretKeyRef: { name: detour-api-token, key: token, optional: true }
          startupProbe:
            httpGet: { path: /healthz, port: http }
            periodSeconds: 1
            failureThreshold: 30
          readinessProbe:
            httpGet: { path: /readyz, port: http }
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet: { path: /healthz, port: http }
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            preStop:
              exec: { command: ["sleep", "3"] }
          resources:
            # Planning is CPU work in one process per pod: one core's worth is its ceiling.
            requests: { cpu: 500m, memory: 192Mi }
            limits: { cpu: "1", memory: 512Mi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          volumeMounts:
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: tmp
          emptyDir: { sizeLimit: 64Mi }
---
apiVersion: v1
kind: Service
metadata:
  name: detour
  labels: { app.kubernetes.io/name: detour, app.kubernetes.io/part-of: detour }
spec:
  selector: { app.kubernetes.io/name: detour }
  ports:
    - { name: http, port: 8000, targetPort: http, protocol: TCP }
    - { name: zenoh, port: 7447, targetPort: zenoh, protocol: TCP }
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: detour
  labels: { app.kubernetes.io/name: detour, app.kubernetes.io/part-of: detour }
spec:
  minAvailable: 1
  selector:
    matchLabels: { app.kubernetes.io/name: detour }
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: detour
  labels: { app.kubernetes.io/name: detour, app.kubernetes.io/part-of: detour }
spec:
  scaleTargetRef: { apiVersion: apps/v1, kind: Deployment, name: detour }
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: { type: Utilization, averageUtilization: 70 }
