#!/bin/sh
# job.sh: submit a render job, show its progress while polling, and download the archive
# (every written frame and manifest.json) when it is done.
#
# Usage: job.sh [PRESET | SCENE.json]
#
# Variables (environment; the defaults in brackets):
#   TOONWATER_URL  server base URL                                  [http://127.0.0.1:8080]
#   PRESET         preset name, used when no argument is given      [dam_break]
#   SCENE          path to a scene JSON file (instead of PRESET)    []
#   FRAMES         frames to simulate                               [100]
#   EVERY          write outputs every this many frames             [5]
#   OUTPUTS        JSON list of outputs: "glb", "png"               ["glb","png"]
#   CAMERA         camera for png outputs                           [three_quarter]
#   WIDTH, HEIGHT  image size for png outputs, pixels               [640, 360]
#   POLL           seconds between two progress polls               [1]
#   OUT            file the archive is saved to                     [job.tar]
#
# Needs only curl and a POSIX shell. On any failure it prints the server's JSON error and
# exits non-zero; a job that ends failed, cancelled or interrupted exits 1 too.
set -eu
# shellcheck disable=SC3040
(set -o pipefail) 2>/dev/null && set -o pipefail

URL=${TOONWATER_URL:-http://127.0.0.1:8080}
PRESET=${PRESET:-dam_break}
SCENE=${SCENE:-}
FRAMES=${FRAMES:-100}
EVERY=${EVERY:-5}
OUTPUTS=${OUTPUTS:-'["glb","png"]'}
CAMERA=${CAMERA:-three_quarter}
WIDTH=${WIDTH:-640}
HEIGHT=${HEIGHT:-360}
POLL=${POLL:-1}
OUT=${OUT:-job.tar}

usage() { sed -n '2,20s/^# \{0,1\}//p' "$0"; }
# shellcheck source=lib.sh
. "$(dirname "$0")/lib.sh"
pick_source "${1:-}"

# field NAME FILE: a scalar field of a flat JSON object (jq when present, sed otherwise).
field() {
  if command -v jq >/dev/null 2>&1; then
    jq -r ".$1 // empty" "$2"
  else
    tr -d '\n' <"$2" | sed -n "s/.*\"$1\": *\"\{0,1\}\([^\",}]*\)\"\{0,1\}.*/\1/p"
  fi
}

scene_source
body="{$source_json, \"frames\": $FRAMES, \"every\": $EVERY, \"outputs\": $OUTPUTS,
  \"camera\": \"$CAMERA\", \"width\": $WIDTH, \"height\": $HEIGHT}"

api POST /v1/jobs "$tmp/job.json" "$body"
location=$(sed -n 's/^[Ll]ocation: *\([^[:space:]]*\).*/\1/p' "$tmp/headers" | tr -d '\r')
[ -n "$location" ] || { echo "error: no Location in the answer" >&2; exit 1; }
echo "job $location"

while :; do
  api GET "$location" "$tmp/job.json"
  state=$(field state "$tmp/job.json")
  done_=$(field frames_done "$tmp/job.json")
  total=$(field frames_total "$tmp/job.json")
  eta=$(field eta_s "$tmp/job.json"); eta=${eta%%.*}
  pct=$((100 * ${done_:-0} / ${total:-1}))
  printf '\r%-8s %3d%%  %s/%s frames  eta %ss  ' "$state" "$pct" "$done_" "$total" "${eta:-?}" >&2
  case $state in
    queued | running) sleep "$POLL" ;;
    done) echo >&2; break ;;
    *)
      echo >&2
      echo "error: the job ended $state: $(field error "$tmp/job.json")" >&2
      exit 1
      ;;
  esac
done

api GET "$location/archive.tar" "$tmp/archive.tar"
mv "$tmp/archive.tar" "$OUT"
echo "$OUT"
