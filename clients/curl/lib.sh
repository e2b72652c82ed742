# lib.sh: what the curl clients share. Sourced by them, not run: it expects URL, PRESET,
# SCENE and a `usage` function, and keeps its scratch files in $tmp (made here, removed on
# exit together with the script's session, if it opened one).

tmp=$(mktemp -d)
session=

# tw_curl ARGS...: curl, with `Authorization: Bearer $TOONWATER_TOKEN` when it is set (a
# server with tokens needs one).
tw_curl() {
  if [ -n "${TOONWATER_TOKEN:-}" ]; then
    curl -H "authorization: Bearer $TOONWATER_TOKEN" "$@"
  else
    curl "$@"
  fi
}
cleanup() {
  if [ -n "$session" ] && [ "${KEEP:-0}" != 1 ]; then
    tw_curl -s -o /dev/null -X DELETE "$URL/v1/sessions/$session" || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# pick_source [ARG]: -h/--help prints the usage; a *.json argument is the scene file, any
# other the preset name.
pick_source() {
  case ${1:-} in
    -h | --help) usage; exit 0 ;;
    *.json) SCENE=$1 ;;
    '') ;;
    *) PRESET=$1 ;;
  esac
}

# scene_source: sets source_json (the `"scene": …` or `"preset": …` member of a request
# body) and what (how to name it to the user).
scene_source() {
  if [ -n "$SCENE" ]; then
    [ -r "$SCENE" ] || { echo "error: cannot read scene file $SCENE" >&2; exit 2; }
    source_json="\"scene\": $(cat "$SCENE")"
    what=$SCENE
  else
    source_json="\"preset\": \"$PRESET\""
    what="preset $PRESET"
  fi
}

# api METHOD PATH OUTFILE [JSON]: one request; on a non-2xx answer, print it and exit 1.
api() {
  if [ $# -ge 4 ]; then
    code=$(tw_curl -sS -o "$3" -D "$tmp/headers" -w '%{http_code}' -X "$1" \
      -H 'content-type: application/json' --data-binary "$4" "$URL$2") || {
      echo "error: cannot reach $URL" >&2; exit 1; }
  else
    code=$(tw_curl -sS -o "$3" -D "$tmp/headers" -w '%{http_code}' -X "$1" "$URL$2") || {
      echo "error: cannot reach $URL" >&2; exit 1; }
  fi
  case $code in
    2??) ;;
    *) echo "error: $1 $2 answered $code:" >&2; cat "$3" >&2; echo >&2; exit 1 ;;
  esac
}

# open_session: creates a session from the scene source and sets `session` to its id (the
# last segment of the Location header); deleted on exit unless KEEP=1.
open_session() {
  scene_source
  api POST /v1/sessions "$tmp/session.json" "{$source_json}"
  session=$(sed -n 's/^[Ll]ocation: *\/v1\/sessions\/\([^[:space:]]*\).*/\1/p' "$tmp/headers" | tr -d '\r')
  [ -n "$session" ] || { echo "error: no Location in the answer" >&2; exit 1; }
  echo "session $session ($what)"
}
