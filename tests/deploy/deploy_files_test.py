#!/usr/bin/python3
"""The cluster's deployment files agree: docker/compose.yaml's "cluster"
profile and the Kubernetes manifests in docker/k8s/ (docs/operations.md,
"Replicas behind a proxy"). No kubectl or Docker here, so this parses both
(python3-yaml) and compares, by name, the fields a deployment depends on:

  images   the replicas' image (compose x-replica.image, StatefulSet
           container image) and the proxy's (compose proxy.image,
           Deployment container image)
  ports    the replicas' gRPC and metrics ports (Dockerfile EXPOSE,
           StatefulSet containerPort, headless Service port, the proxy's
           server port and check port); the proxy's listening port
  flags    the replicas' command line: the same flags and values in compose
           and in the StatefulSet's args, except --advertise (each replica's
           own name) and the --etcd value (a ConfigMap in Kubernetes), which
           must be present in both
  probes   StatefulSet readinessProbe GET /readyz and livenessProbe GET
           /healthz on the metrics port; the proxy's active check GET /readyz
           on the same port in docker/haproxy.cfg and the ConfigMap
  volumes  /models read-only, /data shared (one named volume in compose,
           one ReadWriteMany PersistentVolumeClaim in Kubernetes), /secrets
           read-only
  routing  balance hdr(x-semmap-session), hash-type consistent in both proxy
           configurations and in scripts/cluster/haproxy-cfg.sh; DNS
           re-resolution (resolvers, server-template) in the ConfigMap

Exit 0 when they agree, 1 with the differences listed, 77 (skipped) without
python3-yaml.
"""
import os
import re
import subprocess
import sys

try:
    import yaml
except ImportError:
    print("deploy_files_test: python3-yaml is missing (scripts/install-deps.sh installs it); skipped")
    sys.exit(77)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
problems = []


def check(ok, what):
    if not ok:
        problems.append(what)


def load(path):
    with open(os.path.join(ROOT, path)) as f:
        return list(yaml.safe_load_all(f))


compose = load("docker/compose.yaml")[0]
k8s = load("docker/k8s/semmap.yaml") + load("docker/k8s/proxy.yaml")
by_kind = {}
for doc in k8s:
    by_kind.setdefault(doc["kind"], {})[doc["metadata"]["name"]] = doc
with open(os.path.join(ROOT, "docker/Dockerfile")) as f:
    dockerfile = f.read()
with open(os.path.join(ROOT, "docker/haproxy.cfg")) as f:
    compose_proxy_cfg = f.read()
k8s_proxy_cfg = by_kind["ConfigMap"]["semmap-proxy"]["data"]["haproxy.cfg"]
generated_cfg = subprocess.run(
    [os.path.join(ROOT, "scripts/cluster/haproxy-cfg.sh"), "127.0.0.1:1", "r1=127.0.0.1:2,3"],
    check=True, capture_output=True, text=True).stdout

services = compose["services"]
replicas = {n: s for n, s in services.items() if n.startswith("semmap-r")}
check(len(replicas) == 3, "compose: 3 replicas semmap-r1..3, found %s" % sorted(replicas))
statefulset = by_kind["StatefulSet"]["semmap"]
check(statefulset["spec"]["replicas"] == len(replicas),
      "replicas: StatefulSet %s, compose %d" % (statefulset["spec"]["replicas"], len(replicas)))
pod = statefulset["spec"]["template"]["spec"]
container = pod["containers"][0]

# images
for name, r in replicas.items():
    check(r["image"] == container["image"],
          "image: compose %s %s, StatefulSet %s" % (name, r["image"], container["image"]))
proxy_container = by_kind["Deployment"]["semmap-proxy"]["spec"]["template"]["spec"]["containers"][0]
check(services["proxy"]["image"] == proxy_container["image"],
      "proxy image: compose %s, Deployment %s" % (services["proxy"]["image"], proxy_container["image"]))

# ports
exposed = set(int(p) for p in re.search(r"^EXPOSE (.+)$", dockerfile, re.M).group(1).split())
container_ports = {p["name"]: p["containerPort"] for p in container["ports"]}
check(set(container_ports.values()) == exposed,
      "ports: StatefulSet %s, Dockerfile EXPOSE %s" % (container_ports, sorted(exposed)))
headless = by_kind["Service"]["semmap-headless"]
check(headless["spec"].get("clusterIP") == "None", "semmap-headless is not headless")
check({p["port"] for p in headless["spec"]["ports"]} == exposed,
      "headless Service ports %s, Dockerfile %s" % (headless["spec"]["ports"], sorted(exposed)))
grpc_port, metrics_port = container_ports["grpc"], container_ports["metrics"]
for label, cfg in (("docker/haproxy.cfg", compose_proxy_cfg), ("ConfigMap", k8s_proxy_cfg)):
    servers = re.findall(r"^\s*server(?:-template)?\s.*?:(\d+)\s", cfg, re.M)
    check(servers and all(int(p) == grpc_port for p in servers),
          "%s: servers on ports %s, replicas listen on %d" % (label, servers, grpc_port))
    check(re.search(r"\bport %d\b" % metrics_port, cfg) is not None,
          "%s: the check does not go to the metrics port %d" % (label, metrics_port))
    check(re.search(r"^\s*bind :%d " % grpc_port, cfg, re.M) is not None,
          "%s: the proxy does not listen on %d" % (label, grpc_port))
check(services["proxy"]["ports"] and services["proxy"]["ports"][0].endswith(":%d" % grpc_port),
      "compose proxy publishes %s" % services["proxy"]["ports"])
check(proxy_container["ports"][0]["containerPort"] == grpc_port, "proxy Deployment port")

# flags
def flags(args):
    out, i = {}, 0
    while i < len(args):
        if args[i].startswith("--"):
            value = args[i + 1] if i + 1 < len(args) and not args[i + 1].startswith("--") else ""
            out[args[i]] = value
            i += 2 if value else 1
        else:
            i += 1
    return out


k8s_flags = flags(container["args"])
for name, r in replicas.items():
    f = flags(r["command"])
    for flag in ("--advertise", "--etcd"):
        check(flag in f and flag in k8s_flags, "%s: %s missing (compose %s, k8s %s)" % (
            name, flag, flag in f, flag in k8s_flags))
    check(f["--advertise"] == "%s:%d" % (name, grpc_port),
          "%s: --advertise %s, expected %s:%d" % (name, f.get("--advertise"), name, grpc_port))
    same = {k: v for k, v in f.items() if k not in ("--advertise", "--etcd")}
    k8s_same = {k: v for k, v in k8s_flags.items() if k not in ("--advertise", "--etcd")}
    check(same == k8s_same, "%s flags differ: compose %s, StatefulSet %s" % (name, same, k8s_same))
check(k8s_flags["--etcd"] == "$(ETCD_ENDPOINT)", "StatefulSet --etcd %s" % k8s_flags["--etcd"])
env = {e["name"]: e for e in container["env"]}
check(env["ETCD_ENDPOINT"]["valueFrom"]["configMapKeyRef"]["name"] == "semmap-cluster",
      "ETCD_ENDPOINT does not come from the semmap-cluster ConfigMap")
check(by_kind["ConfigMap"]["semmap-cluster"]["data"]["etcd-endpoint"].startswith("http://"),
      "etcd-endpoint is not an http:// URL")
check("etcd" in services and replicas["semmap-r1"]["command"][
    replicas["semmap-r1"]["command"].index("--etcd") + 1].startswith("http://etcd:"),
      "compose: --etcd does not name the etcd service")

# probes
ready, live = container["readinessProbe"]["httpGet"], container["livenessProbe"]["httpGet"]
check(ready["path"] == "/readyz" and ready["port"] == metrics_port,
      "readinessProbe %s, expected /readyz on %d" % (ready, metrics_port))
check(live["path"] == "/healthz" and live["port"] == metrics_port,
      "livenessProbe %s, expected /healthz on %d" % (live, metrics_port))
tls = "--tls-cert" in k8s_flags
check((ready.get("scheme") == "HTTPS") == tls, "readinessProbe scheme must be HTTPS with --tls-cert")
for label, cfg in (("docker/haproxy.cfg", compose_proxy_cfg), ("ConfigMap", k8s_proxy_cfg),
                   ("haproxy-cfg.sh", generated_cfg)):
    check(re.search(r"option httpchk GET %s\b" % re.escape(ready["path"]), cfg) is not None,
          "%s: the proxy does not check %s" % (label, ready["path"]))
    check("http-check expect status 200" in cfg, "%s: no 'expect status 200'" % label)

# volumes
def mounts_compose(r):
    out = {}
    for v in r["volumes"]:
        parts = v.split(":")
        # ${VAR:-default}:/path[:ro] holds a colon inside the variable.
        m = re.match(r"^(\$\{[^}]*\}|[^:]+):([^:]+)(?::(ro))?$", v)
        check(m is not None, "compose volume %s" % v)
        if m:
            out[m.group(2)] = (m.group(1), m.group(3) == "ro")
    return out


k8s_volumes = {v["name"]: v for v in pod["volumes"]}
k8s_mounts = {m["mountPath"]: (m["name"], bool(m.get("readOnly"))) for m in container["volumeMounts"]}
for name, r in replicas.items():
    cm = mounts_compose(r)
    check(set(cm) == set(k8s_mounts), "%s mounts %s, StatefulSet %s" % (name, sorted(cm), sorted(k8s_mounts)))
    for path in cm:
        if path in k8s_mounts:
            check(cm[path][1] == k8s_mounts[path][1],
                  "%s: %s read-only %s in compose, %s in k8s" % (name, path, cm[path][1], k8s_mounts[path][1]))
    check(cm.get("/data", ("", False))[0] == "semmap-cluster-data",
          "%s: /data is not the shared volume semmap-cluster-data" % name)
check("--data-dir" not in k8s_flags or k8s_flags["--data-dir"] == "/data", "--data-dir is not /data")
check('"--data-dir", "/data"' in dockerfile, "the image's entry point does not use --data-dir /data")
data_claim = k8s_volumes[k8s_mounts["/data"][0]]["persistentVolumeClaim"]["claimName"]
pvc = by_kind["PersistentVolumeClaim"][data_claim]
check(pvc["spec"]["accessModes"] == ["ReadWriteMany"],
      "PVC %s access modes %s, replicas share it: ReadWriteMany" % (data_claim, pvc["spec"]["accessModes"]))
check("volumeClaimTemplates" not in statefulset["spec"], "one shared PVC, not one per replica")

# routing
for label, cfg in (("docker/haproxy.cfg", compose_proxy_cfg), ("ConfigMap", k8s_proxy_cfg),
                   ("haproxy-cfg.sh", generated_cfg)):
    check("balance hdr(x-semmap-session)" in cfg, "%s: not balanced by x-semmap-session" % label)
    check("hash-type consistent" in cfg, "%s: no consistent hashing" % label)
    check("on-marked-down shutdown-sessions" in cfg, "%s: streams of a dead replica stay open" % label)
check(re.search(r"^\s*resolvers ", k8s_proxy_cfg, re.M) and "server-template" in k8s_proxy_cfg
      and "resolvers kube" in k8s_proxy_cfg, "ConfigMap: no DNS re-resolution of the pods")
check("semmap-headless" in k8s_proxy_cfg, "ConfigMap: the servers are not the headless Service")

if problems:
    print("deploy_files_test: %d difference(s):" % len(problems))
    for p in problems:
        print("  - " + p)
    sys.exit(1)
print("deploy_files_test: compose and Kubernetes agree (images, ports, flags, probes, volumes, routing)")
