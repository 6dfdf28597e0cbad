#!/usr/bin/env bash
# Install the system libraries that MuJoCo's headless renderer needs on Debian 12 (bookworm).
#
# pinojax renders with `mujoco.Renderer` through EGL (MUJOCO_GL=egl). On a machine without a GPU,
# EGL is served by Mesa's software rasterizer (llvmpipe); on an NVIDIA machine the same EGL path
# uses NVIDIA's driver, which brings its own libraries (nothing to install there).
#
#   libegl1          the EGL loader (glvnd)
#   libegl-mesa0     Mesa's EGL vendor library (registers itself with glvnd)
#   libgl1-mesa-dri  Mesa's drivers, among them the software rasterizer swrast/llvmpipe
#   libgl1           libGL.so.1, which PyOpenGL loads for the GL functions
#
# With --osmesa, also installs libosmesa6 for the fallback MUJOCO_GL=osmesa.
#
# Idempotent and quiet: it calls apt-get only when one of the packages is missing, and prints one
# line. Needs root (no sudo is used). Usage: bash scripts/install_render_deps.sh [--osmesa]
set -euo pipefail

packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libgl1)
for arg in "$@"; do
  case "$arg" in
    --osmesa) packages+=(libosmesa6) ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "install_render_deps.sh: unknown argument '$arg' (expected --osmesa)" >&2; exit 2 ;;
  esac
done

if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "install_render_deps.sh: not a Debian system; install EGL with Mesa (or OSMesa) yourself" >&2
  exit 1
fi

# Which packages are missing
missing=()
for package in "${packages[@]}"; do
  status="$(dpkg-query -W -f='${db:Status-Status}' "$package" 2>/dev/null || true)"
  if [[ "$status" != "installed" ]]; then
    missing+=("$package")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "render deps: already installed (${packages[*]})"
  exit 0
fi

if [[ "$(id -u)" -ne 0 ]]; then
  echo "install_render_deps.sh: missing ${missing[*]}; run this script as root to install them" >&2
  exit 1
fi

# Install, with the output kept in a log that is shown only on failure
log="$(mktemp -t install_render_deps.XXXXXX.log)"
trap 'rm -f "$log"' EXIT
export DEBIAN_FRONTEND=noninteractive
start_s=$SECONDS
if ! { apt-get update -qq \
       && apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
  echo "install_render_deps.sh: apt-get failed installing ${missing[*]}:" >&2
  tail -n 20 "$log" >&2
  exit 1
fi
echo "render deps: installed ${missing[*]} in $((SECONDS - start_s)) s"
