#!/usr/bin/env bash
# Installs what a fresh Debian 12 machine lacks to build, test and use rootdem:
# libhdf5-dev + pkg-config (the hdf5 crate links the system HDF5), hdf5-tools (h5dump, used by
# the tests to prove files are readable without the program), python3-h5py + matplotlib (the
# collaborator example scripts). Uses sudo when not root. Safe to run twice.
set -euo pipefail
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
need=()
for p in libhdf5-dev pkg-config hdf5-tools python3-h5py python3-matplotlib; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi
# The machine's python3 may not be Debian's: make sure the one on PATH has h5py.
if ! python3 -c "import h5py, matplotlib" >/dev/null 2>&1; then
  python3 -m pip install -q h5py matplotlib || true
fi
