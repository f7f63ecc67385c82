# HAProxy in front of the semmap StatefulSet (docker/k8s/semmap.yaml): a
# Deployment with its configuration in a ConfigMap. The replicas are found
# through the headless Service's DNS and re-resolved every few seconds
# (resolvers + server-template), so pods that move get new addresses
# without a restart of the proxy. Routing as scripts/cluster/haproxy-cfg.sh
# and docker/haproxy.cfg (docs/operations.md).
apiVersion: v1
kind: ConfigMap
metadata:
  name: semmap-proxy
data:
  haproxy.cfg: |
    global
        maxconn 4096

    resolvers kube
        parse-resolv-conf
        hold valid 5s

    defaults
        mode http
        timeout connect 2s
        timeout client 1h
        timeout server 1h
        timeout tunnel 1h
        timeout check 1s
        retries 2
        option redispatch 1

    frontend semmap
        bind :50051 ssl crt /secrets/proxy.pem alpn h2
        default_backend replicas

    backend replicas
        balance hdr(x-semmap-session)
        hash-type consistent
        option httpchk GET /readyz
        http-check expect status 200
        default-server inter 500ms fall 2 rise 1 on-marked-down shutdown-sessions ssl verify required ca-file /secrets/ca.crt alpn h2 check-ssl check-alpn http/1.1 port 9464 resolvers kube init-addr none
        server-template r 3 semmap-headless.semmap.svc.cluster.local:50051 check check-proto h1
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: semmap-proxy
spec:
  replicas: 1
  selector:
    matchLabels:
      app: semmap-proxy
  template:
    metadata:
      labels:
        app: semmap-proxy
    spec:
      containers:
        - name: haproxy
          image: haproxy:2.6
          ports:
            - name: grpc
              containerPort: 50051
          volumeMounts:
            - name: config
              mountPath: /usr/local/etc/haproxy
              readOnly: true
            - name: secrets
              mountPath: /secrets
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: semmap-proxy
        - name: secrets
          secret:
            secretName: semmap-secrets
---
apiVersion: v1
kind: Service
metadata:
  name: semmap-proxy
spec:
  selector:
    app: semmap-proxy
  ports:
    - name: grpc
      port: 50051
      targetPort: 50051
