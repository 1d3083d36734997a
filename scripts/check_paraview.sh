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

# pvbatch under a virtual X server with GLX. A start-up race of Xvfb and GLX sometimes aborts
# pvbatch before it has done anything: such a run (no line of the script's own) is retried.
pv() {
  local out
  for attempt in 1 2 3; do
    out="$(xvfb-run -a -s "-screen 0 1024x768x24 +extension GLX" pvbatch "$@" 2>&1 || true)"
    grep -q -E '^(check_paraview|paraview_view):' <<<"$out" && break
  done
  grep -E '^(check_paraview|paraview_view):' <<<"$out" || { echo "$out" | tail -20 >&2; }
  ! grep -q ': FAIL' <<<"$out"
}
pv "$here/check_paraview.py" "$work/growth.h5" | tee "$work/check.txt"
grep -q '^check_paraview: OK' "$work/check.txt"
pv "$here/paraview_view.py" "$work/growth.h5" --png "$work/run.png" --state "$work/run.pvsm" | tee "$work/view.txt"
grep -q 'state written' "$work/view.txt"
pv "$here/check_paraview.py" --state "$work/run.pvsm" "$work/run.png" | tee "$work/state.txt"
grep -q '^check_paraview: OK' "$work/state.txt"
