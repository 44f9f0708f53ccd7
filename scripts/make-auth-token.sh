#!/usr/bin/env bash
# Makes random auth tokens (32 bytes from /dev/urandom, base64: 44 characters; the server
# refuses tokens under 16 bytes) in files only their owner may read (net/auth_tokens.h has the
# format).
#   scripts/make-auth-token.sh /etc/fr/token          one shared token: writes the file
#   scripts/make-auth-token.sh /etc/fr/tokens alice   a user's own: appends "alice <token>" to the
#                                                     server's file and writes the same line to
#                                                     /etc/fr/tokens.alice, the file to hand her
# remote_server --auth-token-file takes the first file; user_client --auth-token-file either
# (or the token in $FR_AUTH_TOKEN).
set -euo pipefail
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 <token-file> [user-name]" >&2
  exit 2
fi
file="$1"
mkdir -p "$(dirname "$file")"
umask 077
token="$(head -c 32 /dev/urandom | base64 -w 0)"
if [ $# -eq 1 ]; then
  printf '%s\n' "$token" > "$file"
  chmod 600 "$file"
  echo "wrote a 32-byte token to $file (mode 600)"
  exit 0
fi
name="$2"
if ! [[ "$name" =~ ^[A-Za-z0-9._@-]{1,64}$ ]]; then
  echo "$0: the user name must be 1-64 characters of [A-Za-z0-9._@-]" >&2
  exit 2
fi
if [ -f "$file" ] && awk -v n="$name" '$1 == n && NF == 2 { found = 1 } END { exit !found }' "$file"; then
  echo "$0: $file already has a token for $name" >&2
  exit 1
fi
printf '%s %s\n' "$name" "$token" >> "$file"
chmod 600 "$file"
printf '%s %s\n' "$name" "$token" > "$file.$name"
chmod 600 "$file.$name"
echo "added a 32-byte token for $name to $file; $file.$name is the user's own file (mode 600)"
