#!/usr/bin/env bash
# @brief Makes a DEVELOPMENT certificate authority and credentials for lightbox-server and nodes.
#
# Usage: deploy/make-dev-ca.sh DIR [NAME...]
#
# Writes into DIR (created if needed):
#   ca.pem, ca.key          the development CA (10 years; key mode 600)
#   server.pem, server.key  server certificate for localhost, 127.0.0.1, ::1 and every NAME
#                           (DNS names, or IP addresses) as subjectAltNames
#   node.pem, node.key      a node client certificate (extendedKeyUsage clientAuth) for mTLS
#   token                   a random bearer token (32 bytes, hex; mode 600)
#   server.san              the names server.pem was issued for (to reissue when they change)
# Idempotent: existing files are kept, so running it again changes nothing; a server
# certificate whose names differ from the requested ones is reissued from the same CA.
# Needs openssl. Not for production: use your organisation's CA there.
set -euo pipefail

if [[ $# -lt 1 || "$1" == "-h" || "$1" == "--help" ]]; then
    sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
dir=$1
shift
mkdir -p "$dir"
umask 077
cd "$dir"

san="DNS:localhost,IP:127.0.0.1,IP:::1"
for name in "$@"; do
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
chmod 600 ca.key server.key node.key token
chmod 644 ca.pem server.pem node.pem
rm -f ca.srl
echo "development credentials in $dir (server names: $san)"
