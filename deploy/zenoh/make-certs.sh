#!/usr/bin/env bash
# Generate a development CA and the TLS certificates the Zenoh topology uses.
#
#   deploy/zenoh/make-certs.sh OUT_DIR [ROUTER_DNS_NAME ...]
#
# Writes into OUT_DIR (created, mode 0700):
#   ca.pem / ca.key            the dev certificate authority (keep ca.key off every host but this one)
#   router.pem / router.key    the router's server certificate, CN=grasp-router
#   planner.pem / planner.key  client certificate for service replicas, CN=grasp-planner
#   robot.pem / robot.key      client certificate for robots/simulator/load tool, CN=grasp-robot
#
# Decisions:
# - EC P-256 keys in PKCS#8 (what rustls, the TLS stack inside zenoh, reads best).
# - The router certificate names localhost, 127.0.0.1 and the in-cluster / compose names
#   (zenoh-router, grasp-router); pass more DNS names (a public router address) as extra arguments,
#   because zenoh clients verify the server name on connect.
# - The client certificates' common names are what the router's access_control subjects match
#   (cert_common_names), so a leaked robot key cannot answer plans.
# - 825 days: the longest validity current TLS clients accept for leaf certificates.
# Private keys are never committed: run this into a temporary or secret-managed directory.
# CERT_KEY_MODE=0644 makes the keys readable by the containers' non-root user (uid 10001) when the
# directory is bind-mounted by deploy/compose.yaml; the default 0600 keeps them owner-only.
set -euo pipefail

if [[ $# -lt 1 ]]; then
  echo "usage: $0 OUT_DIR [EXTRA_ROUTER_DNS_NAME ...]" >&2
  exit 2
fi
out="$1"; shift
days="${CERT_DAYS:-825}"
key_mode="${CERT_KEY_MODE:-0600}"
case "$key_mode" in 0600|0640|0644) ;; *) echo "CERT_KEY_MODE must be 0600, 0640 or 0644" >&2; exit 2;; esac
mkdir -p "$out"
if [[ "$key_mode" == 0600 ]]; then chmod 0700 "$out"; else chmod 0755 "$out"; fi
umask 077

san="DNS:localhost,IP:127.0.0.1,IP:0:0:0:0:0:0:0:1,DNS:zenoh-router,DNS:grasp-router"
for name in "$@"; do san="$san,DNS:$name"; done

newkey() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

# --- CA ---------------------------------------------------------------------------------------
newkey "$out/ca.key"
openssl req -x509 -new -key "$out/ca.key" -sha256 -days "$days" -subj "/O=fuzzygrasp dev/CN=fuzzygrasp dev CA" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  -addext "subjectKeyIdentifier=hash" -out "$out/ca.pem"

# --- leaves -----------------------------------------------------------------------------------
# leaf NAME CN EXT_USAGE SAN
leaf() {
  local name="$1" cn="$2" usage="$3" alt="$4" ext
  newkey "$out/$name.key"
  openssl req -new -key "$out/$name.key" -subj "/O=fuzzygrasp dev/CN=$cn" -out "$out/$name.csr"
  ext="$out/$name.ext"
  {
    echo "basicConstraints=critical,CA:FALSE"
    echo "keyUsage=critical,digitalSignature,keyEncipherment"
    echo "extendedKeyUsage=$usage"
    echo "subjectKeyIdentifier=hash"
    echo "authorityKeyIdentifier=keyid"
    echo "subjectAltName=$alt"
  } > "$ext"
  openssl x509 -req -in "$out/$name.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" -CAcreateserial \
    -days "$days" -sha256 -extfile "$ext" -out "$out/$name.pem" 2>/dev/null
  rm -f "$out/$name.csr" "$ext"
}

leaf router  grasp-router  "serverAuth,clientAuth" "$san"
leaf planner grasp-planner "clientAuth,serverAuth" "DNS:grasp-planner"
leaf robot   grasp-robot   "clientAuth,serverAuth" "DNS:grasp-robot"
rm -f "$out/ca.srl"
chmod 0644 "$out"/*.pem
chmod "$key_mode" "$out"/*.key
for n in router planner robot; do
  openssl verify -CAfile "$out/ca.pem" "$out/$n.pem" >/dev/null
done
echo "certificates written to $out (ca, router, planner, robot)"
