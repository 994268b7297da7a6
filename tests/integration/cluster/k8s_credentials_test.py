#!/usr/bin/env python3
"""The Kubernetes manifests and deploy/make-dev-ca.sh, used as deploy/k8s/README.md says:
every node pod mounts a secret made from its own folder only (its certificate with CN = its
--name, its key, its token, the CA certificate), no secret holds the CA key, and the server's
token file lists each node's token under that node's name.

Usage: k8s_credentials_test.py SOURCE_DIR"""
import os
import re
import subprocess
import sys
import tempfile


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def documents(path):
    with open(path) as f:
        return [d for d in f.read().split("\n---") if "kind:" in d]


def main():
    with tempfile.TemporaryDirectory(prefix="lightbox-k8s-") as scratch:
        check(sys.argv[1], scratch)


def check(src, scratch):
    k8s = os.path.join(src, "deploy", "k8s")
    readme = open(os.path.join(k8s, "README.md")).read()

    # The node names the manifests run, with the secret each mounts.
    nodes = {}
    for doc in documents(os.path.join(k8s, "nodes.yaml")):
        name = re.search(r'"--name", "([^"]+)"', doc)
        secrets = re.findall(r"secretName: ([A-Za-z0-9.-]+)", doc)
        if not name:
            fail("a node document without --name")
        if len(secrets) != 1:
            fail("node %s mounts %d secrets, not its own one" % (name.group(1), len(secrets)))
        nodes[name.group(1)] = secrets[0]
    if len(nodes) < 2:
        fail("fewer than two nodes in nodes.yaml")
    for name, secret in nodes.items():
        if secret != name:
            fail("node %s mounts secret %s" % (name, secret))

    # make-dev-ca.sh as the README runs it (the names from its command line).
    cmd = re.search(r"deploy/make-dev-ca\.sh (\S+) ((?:--node \S+ )+)(.*)", readme)
    if not cmd:
        fail("the README does not say how to run make-dev-ca.sh with --node")
    readme_nodes = re.findall(r"--node (\S+)", cmd.group(2))
    if sorted(readme_nodes) != sorted(nodes):
        fail("the README makes credentials for %s, the manifests run %s" % (readme_nodes, sorted(nodes)))
    ca = os.path.join(scratch, "lightbox-ca")
    subprocess.run(["bash", os.path.join(src, "deploy", "make-dev-ca.sh"), ca] + cmd.group(2).split()
                   + cmd.group(3).split(), check=True, stdout=subprocess.DEVNULL)

    # Each secret's source folder, as the README's kubectl lines name it.
    sources = re.findall(r"create secret generic (\S+) --from-file=(\S+)", readme)
    if not sources:
        fail("the README creates no secrets")
    made = {}
    for secret, folder in sources:
        folder = folder.replace("/tmp/lightbox-ca", ca)
        made[secret] = folder
    tokens = {}
    with open(os.path.join(ca, "server-secret", "node-tokens")) as f:
        for line in f:
            parts = line.split()
            if len(parts) == 2 and not line.startswith("#"):
                tokens[parts[0]] = parts[1]
    for name in nodes:
        folder = os.path.join(ca, "nodes", name)
        if os.path.normpath(made.get(name, "")) != os.path.normpath(folder):
            fail("the README makes secret %s from %s, not from %s" % (name, made.get(name), folder))
        files = sorted(os.listdir(folder))
        if files != ["ca.pem", "node.key", "node.pem", "token"]:
            fail("node %s's secret would hold %s" % (name, files))
        cn = subprocess.run(["openssl", "x509", "-in", os.path.join(folder, "node.pem"), "-noout",
                             "-subject", "-nameopt", "multiline"], check=True, capture_output=True,
                            text=True).stdout
        if "commonName                = %s\n" % name not in cn:
            fail("node %s's certificate is %s" % (name, cn.strip()))
        token = open(os.path.join(folder, "token")).read().strip()
        if tokens.get(name) != token:
            fail("node %s's token is not the server's line for it" % name)
    for secret, folder in made.items():
        for root, _, files in os.walk(folder if os.path.isdir(folder) else os.path.dirname(folder)):
            if "ca.key" in files:
                fail("secret %s would hold the CA key (%s)" % (secret, root))
    server_yaml = open(os.path.join(k8s, "server.yaml")).read()
    server_secrets = re.findall(r"secretName: ([A-Za-z0-9.-]+)", server_yaml)
    if server_secrets != ["lightbox-server-tls"]:
        fail("the server mounts %s" % server_secrets)
    if not made.get("lightbox-server-tls", "").endswith("server-secret"):
        fail("the server's secret is not made from server-secret/")
    print("ok: %d nodes, each with its own secret; no CA key in any" % len(nodes))


if __name__ == "__main__":
    main()
