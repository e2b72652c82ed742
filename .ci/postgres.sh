#!/usr/bin/env bash
# Starts a throwaway PostgreSQL cluster in a temporary directory, as a non-root user, on
# 127.0.0.1:${PGPORT:-55432}, and prints its URL. Stop it with `.ci/postgres.sh stop DIR`.
set -euo pipefail
if [ "${1:-}" = stop ]; then
  dir=$2
  runuser -u "$(stat -c %U "$dir")" -- pg_ctl -D "$dir/data" -m fast stop >/dev/null 2>&1 || true
  rm -rf "$dir"
  exit 0
fi
port=${PGPORT:-55432}
user=${PGUSER_OS:-toonwater-ci}
bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)
[ -n "$bin" ] && export PATH="$bin:$PATH"
if [ "$(id -u)" = 0 ]; then
  id -u "$user" >/dev/null 2>&1 || useradd --system --no-create-home "$user"
  as() { runuser -u "$user" -- "$@"; }
else
  as() { "$@"; }
fi
dir=$(mktemp -d /tmp/toonwater-pg.XXXXXX)
chmod 755 "$dir"
[ "$(id -u)" = 0 ] && chown "$user" "$dir"
as initdb -D "$dir/data" -U toonwater --auth=trust -E UTF8 >"$dir/initdb.log" 2>&1
as pg_ctl -D "$dir/data" -l "$dir/server.log" -w \
  -o "-c listen_addresses=127.0.0.1 -p $port -k $dir -c fsync=off -c max_connections=200" start >/dev/null
as createdb -h 127.0.0.1 -p "$port" -U toonwater toonwater
echo "$dir postgres://toonwater@127.0.0.1:$port/toonwater"
