#!/usr/bin/env bash
# Makes a fresh growth run (150 grains, ~9 mm of growth from the default buried start: ~10 s on one core) and opens its
# ParaView sidecars with ParaView's own readers and renders it with scripts/paraview_view.py
# (pvbatch under xvfb-run): see scripts/check_paraview.py for what is asserted. Needs paraview
# and xvfb (Debian packages).
# Usage: scripts/check_paraview.sh [ROOTDEM]   (default target/release/rootdem)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
rootdem="${1:-${ROOTDEM:-$here/../target/release/rootdem}}"
work="$(mktemp -d "${TMPDIR:-/tmp}/rootdem-paraview.XXXXXX")"
trap 'rm -rf "$work"' EXIT
"$rootdem" deposit --grains 150 --seed 1 --protocol dense --out "$work/packing.h5" >/dev/null 2>"$work/log" || { cat "$work/log" >&2; exit 1; }
printf 'target_depth_m = 0.02\nrecord_every_m = 0.002\n' >"$work/grow.toml"
"$rootdem" grow "$work/packing.h5" --kb 1e-4 --beta 1.54 --config "$work/grow.toml" \
  --out "$work/growth.h5" >/dev/null 2>>"$work/log" || { cat "$work/log" >&2; exit 1; }

# pvbatch under a virtual X server with GLX. Xvfb and GLX sometimes abort pvbatch (SIGABRT, at
# start-up or when the first render window opens: about 1 run in 6 on the development VM): a
# run that neither finished (its last line matches $1) nor failed a check is retried, up to three times.
pv() {
  local done_re="$1" out
  shift
  for attempt in 1 2 3 4; do
    out="$(xvfb-run -a -s "-screen 0 1024x768x24 +extension GLX" pvbatch "$@" 2>&1 || true)"
    grep -q -E "$done_re|: FAIL" <<<"$out" && break
    echo "check_paraview.sh: pvbatch stopped early (attempt $attempt):" >&2
    echo "$out" | grep -v '^\s*$' | tail -5 >&2
  done
  grep -E '^(check_paraview|paraview_view):' <<<"$out" || true
  grep -q -E "$done_re" <<<"$out" && ! grep -q ': FAIL' <<<"$out"
}
pv '^check_paraview: OK' "$here/check_paraview.py" "$work/growth.h5"
pv 'state written' "$here/paraview_view.py" "$work/growth.h5" --png "$work/run.png" --state "$work/run.pvsm"
pv '^check_paraview: OK' "$here/check_paraview.py" --state "$work/run.pvsm" "$work/run.png"
