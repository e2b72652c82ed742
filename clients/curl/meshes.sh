#!/bin/sh
# meshes.sh: create a session from a preset or a scene file, step it, and save its water
# surface as a sequence of .glb meshes.
#
# Usage: meshes.sh [PRESET | SCENE.json]
#
# Variables (environment; the defaults in brackets):
#   TOONWATER_URL  server base URL                                  [http://127.0.0.1:8080]
#   PRESET         preset name, used when no argument is given      [drop]
#   SCENE          path to a scene JSON file (instead of PRESET)    []
#   COUNT          number of meshes to save                         [10]
#   STEP           simulation frames to advance between two meshes  [5]
#   QUERY          extra mesh.glb query, e.g. cell_size=0.006       []
#   OUT            folder for frame_NNNNNN.glb                      [meshes]
#   KEEP           1 keeps the session on the server afterwards      [0]
#
# Needs only curl and a POSIX shell. On any failure it prints the server's JSON error and
# exits non-zero.
set -eu
# shellcheck disable=SC3040
(set -o pipefail) 2>/dev/null && set -o pipefail

URL=${TOONWATER_URL:-http://127.0.0.1:8080}
PRESET=${PRESET:-drop}
SCENE=${SCENE:-}
COUNT=${COUNT:-10}
STEP=${STEP:-5}
QUERY=${QUERY:-}
OUT=${OUT:-meshes}
KEEP=${KEEP:-0}

usage() { sed -n '2,19s/^# \{0,1\}//p' "$0"; }
case ${1:-} in
  -h | --help) usage; exit 0 ;;
  *.json) SCENE=$1 ;;
  '') ;;
  *) PRESET=$1 ;;
esac

tmp=$(mktemp -d)
session=
cleanup() {
  if [ -n "$session" ] && [ "$KEEP" != 1 ]; then
    curl -s -o /dev/null -X DELETE "$URL/v1/sessions/$session" || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# api METHOD PATH OUTFILE [JSON]: one request; on a non-2xx answer, print it and exit 1.
api() {
  if [ $# -ge 4 ]; then
    code=$(curl -sS -o "$3" -D "$tmp/headers" -w '%{http_code}' -X "$1" \
      -H 'content-type: application/json' --data-binary "$4" "$URL$2") || {
      echo "error: cannot reach $URL" >&2; exit 1; }
  else
    code=$(curl -sS -o "$3" -D "$tmp/headers" -w '%{http_code}' -X "$1" "$URL$2") || {
      echo "error: cannot reach $URL" >&2; exit 1; }
  fi
  case $code in
    2??) ;;
    *) echo "error: $1 $2 answered $code:" >&2; cat "$3" >&2; echo >&2; exit 1 ;;
  esac
}

if [ -n "$SCENE" ]; then
  [ -r "$SCENE" ] || { echo "error: cannot read scene file $SCENE" >&2; exit 2; }
  body="{\"scene\": $(cat "$SCENE")}"
  what=$SCENE
else
  body="{\"preset\": \"$PRESET\"}"
  what="preset $PRESET"
fi

api POST /v1/sessions "$tmp/session.json" "$body"
session=$(sed -n 's/^[Ll]ocation: *\/v1\/sessions\/\([^[:space:]]*\).*/\1/p' "$tmp/headers" | tr -d '\r')
[ -n "$session" ] || { echo "error: no Location in the answer" >&2; exit 1; }
echo "session $session ($what)"

mkdir -p "$OUT"
i=0
while [ "$i" -lt "$COUNT" ]; do
  if [ "$i" -gt 0 ]; then
    api POST "/v1/sessions/$session/step" "$tmp/status.json" "{\"frames\": $STEP}"
  fi
  api GET "/v1/sessions/$session/mesh.glb${QUERY:+?$QUERY}" "$tmp/mesh.glb"
  frame=$(sed -n 's/^[Xx]-[Ff]rame: *\([0-9]*\).*/\1/p' "$tmp/headers")
  file=$(printf '%s/frame_%06d.glb' "$OUT" "${frame:-$i}")
  mv "$tmp/mesh.glb" "$file"
  echo "$file"
  i=$((i + 1))
done
