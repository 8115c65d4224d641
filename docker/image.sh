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
# Never a secret in an image (docs/security.md): the credentials `unrep
# certs` writes (keys, certificates, passwords, the router's dictionary)
# are mounted at run time, not baked in.
find "$root/opt/unrep/config" -depth -type d -name certs -exec rm -rf {} +
find "$root/opt/unrep/config" -type f \( -name '*.key' -o -name '*.pem' -o -name '*.p12' \
  -o -name 'credentials.txt' -o -name '*password*' \) -exec rm -f {} +
# The image runs as uid/gid 65532 (non-root): its results folder is theirs.
chown 65532:65532 "$root/out"
cp docker/Dockerfile.scratch "$ctx/Dockerfile"
"$engine" build -q -t "$tag" "$ctx"
