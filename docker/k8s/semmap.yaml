# semmap on Kubernetes (docs/operations.md, "Replicas behind a proxy"): the
# replicas as a StatefulSet behind a headless Service, one ReadWriteMany
# volume for the data folder they share, the etcd endpoint as
# configuration. docker/k8s/proxy.yaml puts HAProxy in front. The same
# topology as docker/compose.yaml's "cluster" profile; tests/deploy checks
# that the two agree (images, ports, flags, probes, volumes).
#
#   kubectl create namespace semmap
#   kubectl -n semmap create secret generic semmap-secrets --from-file=secrets/
#   kubectl -n semmap apply -f docker/k8s/
#
# The replicas' certificate (secrets/server.crt) must name
# *.semmap-headless.semmap.svc.cluster.local. etcd is not part of these
# files: point semmap-cluster's etcd-endpoint at yours.
apiVersion: v1
kind: ConfigMap
metadata:
  name: semmap-cluster
data:
  etcd-endpoint: "http://etcd.semmap.svc.cluster.local:2379"
---
apiVersion: v1
kind: Service
metadata:
  name: semmap-headless
spec:
  clusterIP: None
  # The proxy resolves the pods as they are, ready or not: its own checks
  # on /readyz decide where calls go.
  publishNotReadyAddresses: true
  selector:
    app: semmap
  ports:
    - name: grpc
      port: 50051
    - name: metrics
      port: 9464
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: semmap-data
spec:
  # Every replica mounts it: any of them may take any session over.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 50Gi
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: semmap-models
spec:
  accessModes: ["ReadOnlyMany"]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: semmap
spec:
  serviceName: semmap-headless
  replicas: 3
  # Replicas are interchangeable: start and stop them in parallel.
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app: semmap
  template:
    metadata:
      labels:
        app: semmap
    spec:
      # SIGTERM drains (docs/operations.md): drain delay + stream grace +
      # snapshots fit well inside this.
      terminationGracePeriodSeconds: 30
      containers:
        - name: semmap
          image: semmap:latest
          args: ["--tls-cert", "/secrets/server.crt", "--tls-key", "/secrets/server.key",
                 "--auth-tokens", "/secrets/tokens.txt", "--log-level", "info",
                 "--max-sessions", "16",
                 "--etcd", "$(ETCD_ENDPOINT)",
                 "--advertise", "$(POD_NAME).semmap-headless:50051",
                 "--lease-ttl-s", "10", "--drain-delay-s", "1"]
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: ETCD_ENDPOINT
              valueFrom:
                configMapKeyRef:
                  name: semmap-cluster
                  key: etcd-endpoint
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          readinessProbe:
            httpGet:
              path: /readyz
              port: 9464
              scheme: HTTPS
            periodSeconds: 2
            failureThreshold: 1
          livenessProbe:
            httpGet:
              path: /healthz
              port: 9464
              scheme: HTTPS
            periodSeconds: 10
            failureThreshold: 3
          volumeMounts:
            - name: models
              mountPath: /models
              readOnly: true
            - name: data
              mountPath: /data
            - name: secrets
              mountPath: /secrets
              readOnly: true
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: semmap-models
            readOnly: true
        - name: data
          persistentVolumeClaim:
            claimName: semmap-data
        - name: secrets
          secret:
            secretName: semmap-secrets
