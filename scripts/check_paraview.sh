#!/usr/bin/env bash
# Makes a fresh growth run (150 grains, ~9 mm of growth from the default buried start: ~10 s on one core) and opens its
# ParaView sidecars with ParaView's own readers (pvpython under xvfb-run): see
# scripts/check_paraview.py for what is asserted. Needs paraview and xvfb (Debian packages).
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
out="$(xvfb-run -a pvpython "$here/check_paraview.py" "$work/growth.h5" 2>&1 || true)"
grep '^check_paraview' <<<"$out" || { echo "$out" | tail -20 >&2; }
grep -q '^check_paraview: OK' <<<"$out"
