#!/usr/bin/env bash
# Makes a self-signed TLS certificate and key for remote_server (and the CA file user_client
# verifies it with): scripts/make-tls-cert.sh <dir> [host-name-or-ip ...]
# The certificate names every host given (default: localhost and 127.0.0.1) in subjectAltName.
set -euo pipefail
dir="${1:?usage: $0 <dir> [host...]}"
shift || true
hosts=("$@")
[ ${#hosts[@]} -gt 0 ] || hosts=(localhost 127.0.0.1)
san=""
for h in "${hosts[@]}"; do
  if [[ "$h" =~ ^[0-9.]+$ || "$h" == *:* ]]; then san+="${san:+,}IP:$h"; else san+="${san:+,}DNS:$h"; fi
done
mkdir -p "$dir"
umask 077
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 365 \
  -subj "/CN=${hosts[0]}" -addext "subjectAltName=$san" -addext "basicConstraints=critical,CA:TRUE" \
  -keyout "$dir/key.pem" -out "$dir/cert.pem" 2> /dev/null
echo "wrote $dir/cert.pem and $dir/key.pem for $san"
echo "server: remote_server --tls-cert $dir/cert.pem --tls-key $dir/key.pem ..."
echo "client: user_client --tls --tls-ca $dir/cert.pem ..."
