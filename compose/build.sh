#!/usr/bin/env bash
# One-line build of the floe image (no registry): `compose/build.sh [TAG]` (default floe:latest).
# Builds the release binary (skipped when FLOE_BIN names an already-built one), stages the image
# context — the binary, exactly the shared libraries `ldd` lists for it, scenarios/, the Zenoh
# configs compose/*.json5 — and runs `docker build` on compose/Dockerfile.
set -euo pipefail
cd "$(dirname "$0")/.."
tag="${1:-floe:latest}"
if [ -z "${FLOE_BIN:-}" ]; then
    cargo build --release -p floe
    FLOE_BIN="${CARGO_TARGET_DIR:-target}/release/floe"
fi
ctx="$(mktemp -d)"
trap 'rm -rf "$ctx"' EXIT
mkdir -p "$ctx/rootfs/usr/bin" "$ctx/rootfs/etc/floe"
cp "$FLOE_BIN" "$ctx/rootfs/usr/bin/floe"
# `ldd` lines: "libc.so.6 => /lib/x86_64-linux-gnu/libc.so.6 (0x…)" and "/lib64/ld-linux-x86-64.so.2 (0x…)";
# linux-vdso has no file. Each library is copied (symlinks resolved) to the same path in the image.
libs="$(ldd "$FLOE_BIN" | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }')"
if [ -z "$libs" ]; then
    echo "compose/build.sh: ldd lists no shared library for $FLOE_BIN (expected libc, libm, libgcc_s, ld-linux)" >&2
    exit 1
fi
for lib in $libs; do
    mkdir -p "$ctx/rootfs$(dirname "$lib")"
    cp -L "$lib" "$ctx/rootfs$lib"
done
cp -r scenarios "$ctx/rootfs/scenarios"
cp compose/*.json5 "$ctx/rootfs/etc/floe/"
cp compose/Dockerfile "$ctx/Dockerfile"
docker build --quiet -t "$tag" "$ctx"
echo "built image $tag: /usr/bin/floe, $(echo $libs | wc -w) shared libraries, scenarios/, /etc/floe/*.json5"
