#!/usr/bin/env bash
# @brief Makes a DEVELOPMENT certificate authority and credentials for lightbox-server and nodes.
#
# Usage: deploy/make-dev-ca.sh DIR [--node NODE]... [NAME...]
#
# Writes into DIR (created if needed):
#   ca.pem, ca.key          the development CA (10 years; key mode 600)
#   server.pem, server.key  server certificate for localhost, 127.0.0.1, ::1 and every NAME
#                           (DNS names, or IP addresses) as subjectAltNames
#   node.pem, node.key      a node client certificate (extendedKeyUsage clientAuth) for mTLS
#   token                   a random bearer token shared by every node (32 bytes, hex; mode 600)
#   server.san              the names server.pem was issued for (to reissue when they change)
# and for every --node NODE (per-node credentials; NODE is the node's --name):
#   nodes/NODE/             what that node gets, and nothing else: ca.pem, node.pem and
#                           node.key (its own certificate, CN=NODE) and token (its own)
#   node-tokens             the server's token file: "NODE TOKEN" per node, and "health TOKEN"
#   health-token, health.pem, health.key
#                           the health probe's token and certificate (CN=health)
#   server-secret/          what the server gets, and nothing else: ca.pem, server.pem,
#                           server.key, node-tokens and the probe's three files
# Idempotent: existing files are kept, so running it again changes nothing; a server
# certificate whose names differ from the requested ones is reissued from the same CA.
# ca.key stays in DIR: never copy it to a server or node.
# Needs openssl. Not for production: use your organisation's CA there.
set -euo pipefail

if [[ $# -lt 1 || "$1" == "-h" || "$1" == "--help" ]]; then
    sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
dir=$1
shift
nodes=()
names=()
while [[ $# -gt 0 ]]; do
    if [[ "$1" == "--node" ]]; then
        [[ $# -ge 2 && "$2" =~ ^[A-Za-z0-9][A-Za-z0-9._-]{0,62}$ ]] ||
            { echo "make-dev-ca.sh: --node wants a name of letters, digits, . _ -" >&2; exit 2; }
        [[ "$2" != health ]] || { echo "make-dev-ca.sh: health is the probe's token name" >&2; exit 2; }
        nodes+=("$2")
        shift 2
    else
        names+=("$1")
        shift
    fi
done
mkdir -p "$dir"
umask 077
cd "$dir"

san="DNS:localhost,IP:127.0.0.1,IP:::1"
for name in "${names[@]}"; do
    if [[ "$name" =~ ^[0-9.]+$ || "$name" == *:* ]]; then
        san+=",IP:$name"
    else
        san+=",DNS:$name"
    fi
done

if [[ ! -s ca.key || ! -s ca.pem ]]; then
    openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 3650 \
        -subj "/CN=Lightbox development CA" \
        -addext "basicConstraints=critical,CA:TRUE" \
        -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
    rm -f server.pem node.pem  # issued by a CA that is gone
fi

# issue NAME CN EXTENSIONS: NAME.key (kept if present) and NAME.pem signed by the CA.
issue() {
    local name=$1 cn=$2 ext=$3
    [[ -s $name.key ]] || openssl genpkey -algorithm RSA -pkeyopt rsa_keygen_bits:2048 \
        -out "$name.key" 2>/dev/null
    openssl req -new -key "$name.key" -subj "/CN=$cn" -out "$name.csr" 2>/dev/null
    printf '%s\n' "$ext" >"$name.ext"
    openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca.key -CAcreateserial \
        -days 825 -sha256 -extfile "$name.ext" -out "$name.pem" 2>/dev/null
    rm -f "$name.csr" "$name.ext"
}

server_ext="basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=serverAuth
subjectAltName=$san"
# The names the server certificate carries now, to reissue it when they change.
current_san=""
if [[ -s server.pem ]]; then
    current_san=$(cat server.san 2>/dev/null || true)
fi
if [[ ! -s server.pem || "$current_san" != "$san" ]]; then
    issue server lightbox-server "$server_ext"
    printf '%s\n' "$san" >server.san
fi
if [[ ! -s node.pem ]]; then
    issue node lightbox-node "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=clientAuth"
fi
if [[ ! -s token ]]; then
    openssl rand -hex 32 >token
fi
client_ext="basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=clientAuth"
if [[ ${#nodes[@]} -gt 0 ]]; then
    [[ -s health-token ]] || openssl rand -hex 32 >health-token
    if [[ ! -s health.pem ]] || ! openssl verify -CAfile ca.pem health.pem >/dev/null 2>&1; then
        issue health health "$client_ext"
    fi
    for node in "${nodes[@]}"; do
        mkdir -p "nodes/$node"
        if [[ ! -s "nodes/$node/node.pem" ]] ||
           ! openssl verify -CAfile ca.pem "nodes/$node/node.pem" >/dev/null 2>&1; then
            issue "nodes/$node/node" "$node" "$client_ext"
        fi
        [[ -s "nodes/$node/token" ]] || openssl rand -hex 32 >"nodes/$node/token"
        cp ca.pem "nodes/$node/ca.pem"
        chmod 600 "nodes/$node/node.key" "nodes/$node/token"
        chmod 644 "nodes/$node/node.pem" "nodes/$node/ca.pem"
    done
    # Every node folder made so far (a later run may add nodes), and the probe.
    {
        echo "# lightbox-server token file: NAME TOKEN, one per node (deploy/make-dev-ca.sh)"
        echo "health $(cat health-token)"
        for d in nodes/*/; do
            n=$(basename "$d")
            echo "$n $(cat "$d/token")"
        done
    } >node-tokens.tmp
    mv node-tokens.tmp node-tokens
    chmod 600 node-tokens health-token health.key
    chmod 644 health.pem
    mkdir -p server-secret
    cp -p ca.pem server.pem server.key node-tokens health-token health.pem health.key server-secret/
fi
chmod 600 ca.key server.key node.key token
chmod 644 ca.pem server.pem node.pem
rm -f ca.srl
echo "development credentials in $dir (server names: $san)"
