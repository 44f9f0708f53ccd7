#!/usr/bin/env bash
# Writes a random auth token (32 bytes from /dev/urandom, base64: 44 characters; the server
# refuses tokens under 16 bytes) to a file only its owner may read, for remote_server
# --auth-token-file and user_client --auth-token-file (or $FR_AUTH_TOKEN).
#   scripts/make-auth-token.sh /etc/fr/token
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: $0 <token-file>" >&2
  exit 2
fi
file="$1"
mkdir -p "$(dirname "$file")"
umask 077
head -c 32 /dev/urandom | base64 > "$file"
chmod 600 "$file"
echo "wrote a 32-byte token to $file (mode 600)"
