#!/usr/bin/env bash
# Installs the Debian 12 packages anatex needs to build, test and run.
# Idempotent: packages that are already installed are skipped, and apt is
# only called when something is missing. Run as root (or with sudo).
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config
  libinsighttoolkit5-dev
  libeigen3-dev libtbb-dev
  libfaiss-dev libopenblas0-pthread libnanoflann-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev libspdlog-dev
  libstb-dev libpng-dev zlib1g-dev
  fonts-dejavu-core
  libgtest-dev googletest libtinyxml2-dev
  snakemake
  libopenvdb-dev libboost-dev libboost-iostreams-dev
)
# snakemake: the workflow engine of `anatex cohort` (its Snakefile runs one job per case);
# libtinyxml2-dev: the test of `anatex slicer --xml` parses the module description with it.
# libopenvdb-dev: the lazy engine's sparse export (io/vdb_io.h); OpenVDB 10's headers
# include Boost's, which Debian's package does not depend on: libboost-dev, -iostreams-dev.
# Groups selected by environment variables:
#   ANATEX_WITH_VIEWER=0  skip Chromium and Node/npm (the web viewer `anatex view` and
#                         its headless test, which then skips); on by default
#   ANATEX_WITH_EXEMPLARS=1  python3-skimage (CC0 exemplar photographs)
#   ANATEX_WITH_FUZZ=1    what `make fuzz` needs (it sets this): clang 14, its sanitizer,
#                         fuzzer and OpenMP runtimes (libclang-rt-14-dev is only a
#                         recommendation of clang, and apt runs without those)
if [[ "${ANATEX_WITH_VIEWER:-1}" == 1 ]]; then
  PKGS+=(chromium)
  # Node/npm only when no npm is on PATH: a Node from another source (e.g. NodeSource's
  # nodejs, which bundles npm and conflicts with Debian's npm package) is kept as it is.
  if ! command -v npm >/dev/null 2>&1; then PKGS+=(nodejs npm); fi
fi
if [[ "${ANATEX_WITH_EXEMPLARS:-0}" == 1 ]]; then PKGS+=(python3-skimage); fi
if [[ "${ANATEX_WITH_FUZZ:-0}" == 1 ]]; then PKGS+=(clang libclang-rt-14-dev libfuzzer-14-dev libomp-14-dev); fi

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#PKGS[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
