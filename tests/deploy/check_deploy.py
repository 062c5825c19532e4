#!/usr/bin/env python3
"""Checks the deployment files in deploy/ as far as the tools here allow
(docs/deploy.md says what is and is not run):

  - every KVP_<KEY> the files set (ConfigMap, Secret, Deployment env,
    Containerfile ENV, systemd Environment=) is a key kvp-server knows, from
    `kvp-server --help`, and deploy/kvp-server.yaml is read by kvp-server
    itself (unknown keys are errors there);
  - the Kubernetes manifests parse, name what they use (the Deployment's
    probes are /v1/ready and /v1/health on a declared port; the Service and
    the PodDisruptionBudget select the Deployment's pods; every referenced
    ConfigMap, Secret and Secret key exists; the container port is the one
    KVP_LISTEN names), and kustomization.yaml lists every manifest;
  - nginx -t and haproxy -c accept the proxy configurations, when installed;
  - systemd-analyze verify accepts the unit, when installed.

Usage: check_deploy.py SOURCE_DIR KVP_SERVER_BINARY
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile

try:
    import yaml
except ImportError:
    print("check_deploy: PyYAML is missing (python3-yaml, deploy/setup.sh)")
    sys.exit(1)

failures = []


def fail(where, message):
    failures.append(f"{where}: {message}")


def known_keys(server):
    help_text = subprocess.run([server, "--help"], capture_output=True, text=True, check=True).stdout
    return set(re.findall(r"\[(KVP_[A-Z_]+)\]", help_text))


def check_keys(where, names, keys):
    for name in names:
        if name.startswith("KVP_") and name not in keys:
            fail(where, f"{name} is not a kvp-server setting")


def load_manifests(k8s):
    docs = {}
    for name in sorted(os.listdir(k8s)):
        if not name.endswith(".yaml") or name == "kustomization.yaml":
            continue
        with open(os.path.join(k8s, name)) as f:
            for doc in yaml.safe_load_all(f):
                if doc is None:
                    continue
                for field in ("apiVersion", "kind", "metadata"):
                    if field not in doc:
                        fail(name, f"a document without {field}")
                docs.setdefault(doc.get("kind"), []).append((name, doc))
    return docs


def one(docs, kind, name=None):
    for file, doc in docs.get(kind, []):
        if name is None or doc["metadata"].get("name") == name:
            return file, doc
    return None, None


def check_k8s(source, keys):
    k8s = os.path.join(source, "deploy", "k8s")
    docs = load_manifests(k8s)
    with open(os.path.join(k8s, "kustomization.yaml")) as f:
        kustomization = yaml.safe_load(f)
    listed = set(kustomization.get("resources", []))
    for name in os.listdir(k8s):
        if name.endswith(".yaml") and name != "kustomization.yaml" and name not in listed:
            fail("kustomization.yaml", f"{name} is not listed")
    for name in listed:
        if not os.path.exists(os.path.join(k8s, name)):
            fail("kustomization.yaml", f"lists {name}, which is not there")

    file, deployment = one(docs, "Deployment", "kvp-server")
    if not deployment:
        fail("deploy/k8s", "no Deployment kvp-server")
        return
    pod = deployment["spec"]["template"]
    labels = pod["metadata"]["labels"]
    if deployment["spec"]["selector"]["matchLabels"] != labels:
        fail(file, "the selector does not match the pod labels")
    container = pod["spec"]["containers"][0]
    ports = {p["name"]: p["containerPort"] for p in container.get("ports", [])}
    probes = {"readinessProbe": "/v1/ready", "livenessProbe": "/v1/health", "startupProbe": "/v1/health"}
    for probe, path in probes.items():
        get = container.get(probe, {}).get("httpGet")
        if not get:
            fail(file, f"no {probe} over HTTP")
            continue
        if get.get("path") != path:
            fail(file, f"{probe} asks {get.get('path')}, expected {path}")
        if get.get("port") not in ports and get.get("port") not in ports.values():
            fail(file, f"{probe} port {get.get('port')} is not a container port")
    if "requests" not in container.get("resources", {}):
        fail(file, "no resource requests")
    check_keys(file, [e["name"] for e in container.get("env", [])], keys)

    configmaps = {d["metadata"]["name"]: d for _, d in docs.get("ConfigMap", [])}
    secrets = {d["metadata"]["name"]: d for _, d in docs.get("Secret", [])}
    for source_ref in container.get("envFrom", []):
        if "configMapRef" in source_ref:
            name = source_ref["configMapRef"]["name"]
            if name not in configmaps:
                fail(file, f"envFrom names ConfigMap {name}, which is not there")
            else:
                check_keys("configmap " + name, configmaps[name]["data"].keys(), keys)
        if "secretRef" in source_ref:
            name = source_ref["secretRef"]["name"]
            if name not in secrets:
                fail(file, f"envFrom names Secret {name}, which is not there")
            else:
                check_keys("secret " + name, secrets[name].get("stringData", {}).keys(), keys)
    listen = next((c["data"].get("KVP_LISTEN") for c in configmaps.values() if "KVP_LISTEN" in c["data"]), None)
    if listen and int(listen.rsplit(":", 1)[1]) not in ports.values():
        fail(file, f"KVP_LISTEN is {listen}, but the container ports are {sorted(ports.values())}")

    # Every secretKeyRef, in every workload.
    for kind in ("Deployment", "StatefulSet"):
        for f, doc in docs.get(kind, []):
            for c in doc["spec"]["template"]["spec"]["containers"]:
                for e in c.get("env", []):
                    ref = e.get("valueFrom", {}).get("secretKeyRef")
                    if not ref:
                        continue
                    secret = secrets.get(ref["name"])
                    if secret is None or ref["key"] not in secret.get("stringData", {}):
                        fail(f, f"{e['name']} reads {ref['name']}/{ref['key']}, which is not there")

    for kind in ("Service", "PodDisruptionBudget"):
        f, doc = one(docs, kind, "kvp-server")
        if not doc:
            fail("deploy/k8s", f"no {kind} kvp-server")
            continue
        selector = doc["spec"]["selector"]
        selector = selector.get("matchLabels", selector)
        if any(labels.get(k) != v for k, v in selector.items()):
            fail(f, f"its selector {selector} does not select the kvp-server pods {labels}")
    f, service = one(docs, "Service", "kvp-server")
    if service:
        for p in service["spec"]["ports"]:
            if p["targetPort"] not in ports and p["targetPort"] not in ports.values():
                fail(f, f"targetPort {p['targetPort']} is not a container port")
    store = secrets.get("kvp-store", {}).get("stringData", {}).get("KVP_STORE", "")
    if not store.startswith(("postgres://", "postgresql://")):
        fail("secret kvp-store", "KVP_STORE is not a PostgreSQL URI: replicas need one database")


def check_container(source, keys):
    path = os.path.join(source, "deploy", "container", "Containerfile")
    with open(path) as f:
        text = f.read()
    check_keys("Containerfile", re.findall(r"\b(KVP_[A-Z_]+)=", text), keys)
    for copied in re.findall(r"^COPY (?!--from)(\S+) ", text, re.M):
        if not os.path.exists(os.path.join(source, copied)):
            fail("Containerfile", f"copies {copied}, which is not in the repository")


def check_systemd(source, server, keys):
    path = os.path.join(source, "deploy", "systemd", "kvp-server.service")
    with open(path) as f:
        text = f.read()
    check_keys("kvp-server.service", re.findall(r"Environment=(KVP_[A-Z_]+)=", text), keys)
    tool = shutil.which("systemd-analyze")
    if not tool:
        print("systemd-analyze: not installed, the unit is not verified")
        return
    with tempfile.TemporaryDirectory() as tmp:
        # The unit as installed, with ExecStart pointed at this build's binary.
        unit = os.path.join(tmp, "kvp-server.service")
        with open(unit, "w") as f:
            f.write(text.replace("/opt/kvp/bin/kvp-server", server))
        r = subprocess.run([tool, "verify", unit], capture_output=True, text=True)
        # Its own complaints only (not those about the machine's other units).
        own = [l for l in (r.stdout + r.stderr).splitlines() if "kvp-server.service" in l]
        if own:
            fail("kvp-server.service", "; ".join(own))


def check_proxies(source):
    nginx = shutil.which("nginx") or ("/usr/sbin/nginx" if os.path.exists("/usr/sbin/nginx") else None)
    if nginx:
        with tempfile.TemporaryDirectory() as tmp:
            conf = os.path.join(tmp, "nginx.conf")
            with open(conf, "w") as f:
                f.write(f"pid {tmp}/nginx.pid;\nerror_log {tmp}/error.log;\nevents {{}}\n"
                        f"http {{ access_log off; include {source}/deploy/nginx/kvp.conf; }}\n")
            r = subprocess.run([nginx, "-t", "-p", tmp, "-c", conf], capture_output=True, text=True)
            if r.returncode != 0:
                fail("deploy/nginx/kvp.conf", r.stderr.strip())
    else:
        print("nginx: not installed, deploy/nginx/kvp.conf is not checked")
    haproxy = shutil.which("haproxy") or ("/usr/sbin/haproxy" if os.path.exists("/usr/sbin/haproxy") else None)
    if haproxy:
        r = subprocess.run([haproxy, "-c", "-f", f"{source}/deploy/haproxy/kvp.cfg"], capture_output=True, text=True)
        if r.returncode != 0:
            fail("deploy/haproxy/kvp.cfg", (r.stdout + r.stderr).strip())
    else:
        print("haproxy: not installed, deploy/haproxy/kvp.cfg is not checked")


def main():
    source, server = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    keys = known_keys(server)
    if "KVP_STORE" not in keys:
        fail(server, "--help does not list KVP_STORE: cannot read the settings")
    r = subprocess.run([server, "--config", f"{source}/deploy/kvp-server.yaml", "--print-routes"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail("deploy/kvp-server.yaml", r.stderr.strip())
    check_k8s(source, keys)
    check_container(source, keys)
    check_systemd(source, server, keys)
    check_proxies(source)
    for f in failures:
        print("FAIL", f)
    print(f"check_deploy: {len(failures)} problem(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
