#!/usr/bin/env bash
# Builds the unrep image with no image registry: a FROM scratch image of a
# prebuilt binary, the shared libraries it links (ldd) and config/
# (shared/notes/containers-slurm.md, 1a). Needs podman or docker, nothing else.
#   docker/image.sh [BINARY] [TAG]     default: target/release/unrep, unrep:dev
# ENGINE=docker to use docker instead of podman.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/unrep}
tag=${2:-unrep:dev}
engine=${ENGINE:-podman}
[ -x "$bin" ] || { echo "no $bin: cargo build --release first (or give the binary)" >&2; exit 2; }
ctx=$(mktemp -d "${TMPDIR:-/tmp}/unrep-image.XXXXXX")
trap 'rm -rf "$ctx"' EXIT
root=$ctx/rootfs
mkdir -p "$root/usr/local/bin" "$root/opt/unrep" "$root/tmp" "$root/out"
chmod 1777 "$root/tmp"
cp "$bin" "$root/usr/local/bin/unrep"
# The dynamic loader and every library the binary needs, at their own paths.
for lib in $(ldd "$bin" | grep -o '/[^ ]*'); do
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
done
cp -r config "$root/opt/unrep/config"
cp docker/Dockerfile.scratch "$ctx/Dockerfile"
"$engine" build -q -t "$tag" "$ctx"
