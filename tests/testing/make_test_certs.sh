#!/usr/bin/env bash
# Makes a throwaway CA and certificates for the TLS tests, at test time
# (nothing is committed): make_test_certs.sh DIR [PREFIX]
#   DIR/PREFIXca.{key,crt}      the CA
#   DIR/PREFIXserver.{key,crt}  signed by it, subjectAltName 127.0.0.1 and localhost
#   DIR/PREFIXclient.{key,crt}  signed by it, for mutual TLS
# EC P-256 keys keep it fast; certificates are valid for one day.
set -euo pipefail
dir=${1:?usage: make_test_certs.sh DIR [PREFIX]}
p=${2:-}
mkdir -p "$dir"
cd "$dir"
key() { openssl ecparam -name prime256v1 -genkey -noout -out "$1" 2>/dev/null; }
key "${p}ca.key"
openssl req -x509 -new -key "${p}ca.key" -days 1 -subj "/CN=semmap test CA ${p}" \
  -out "${p}ca.crt" 2>/dev/null
sign() {  # name, CN, extensions
  key "${p}$1.key"
  openssl req -new -key "${p}$1.key" -subj "/CN=$2" -out "${p}$1.csr" 2>/dev/null
  printf '%s\n' "$3" >"${p}$1.ext"
  openssl x509 -req -in "${p}$1.csr" -CA "${p}ca.crt" -CAkey "${p}ca.key" -CAcreateserial \
    -days 1 -extfile "${p}$1.ext" -out "${p}$1.crt" 2>/dev/null
  rm -f "${p}$1.csr" "${p}$1.ext"
}
sign server localhost "subjectAltName=IP:127.0.0.1,DNS:localhost
extendedKeyUsage=serverAuth"
sign client semmap-test-client "extendedKeyUsage=clientAuth"
