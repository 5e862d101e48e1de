#!/bin/sh
# Re-vendor three.js (the editor's 3D view, served offline from static/three) from npm.
# Usage: sh tools/vendor-three.sh [DIR]
#   with no DIR: `npm pack three@VERSION` from the registry, VERSION the one static/three/README
#   names (for a new version, change the README first); DIR: an unpacked "three" package of that
#   version instead, e.g. tests/js/node_modules/three after `npm ci --prefix tests/js`.
# Copies exactly the files static/three/README lists, unchanged; examples/jsm/* go to addons/*.
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
dest="$here/src/quadwalk/edit/static/three"
readme="$dest/README"
want=$(sed -n 's/^three\.js r[0-9]* (npm package "three" \([0-9.]*\)).*/\1/p' "$readme")
[ -n "$want" ] || { echo "cannot read the three version from $readme" >&2; exit 1; }
# package path : path under static/three (kept in step with the README, checked below)
files="LICENSE:LICENSE
build/three.module.js:three.module.js
build/three.core.js:three.core.js
examples/jsm/loaders/GLTFLoader.js:addons/loaders/GLTFLoader.js
examples/jsm/controls/OrbitControls.js:addons/controls/OrbitControls.js
examples/jsm/utils/BufferGeometryUtils.js:addons/utils/BufferGeometryUtils.js
examples/jsm/utils/SkeletonUtils.js:addons/utils/SkeletonUtils.js"
for pair in $files; do  # a file the README does not name would be vendored unannounced
    name=$(basename "${pair%%:*}")
    grep -q "$name" "$readme" || { echo "$readme does not list $name" >&2; exit 1; }
done

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ $# -gt 0 ]; then
    [ -d "$1" ] || { echo "$1: not a directory (an unpacked three package)" >&2; exit 1; }
    pkg=$(cd "$1" && pwd)
    from=$pkg
else
    # the registry's tarball, not an install: no dependency resolution, no scripts run
    (cd "$tmp" && npm pack --silent "three@$want" >/dev/null && tar xzf three-*.tgz)
    pkg="$tmp/package"
    from="the npm registry"
fi
got=$(sed -n 's/^ *"version": *"\([^"]*\)".*/\1/p' "$pkg/package.json" | head -n 1)
[ "$got" = "$want" ] || {
    echo "$pkg is three $got, $readme says $want: update the README first for a new version" >&2
    exit 1
}
for pair in $files; do
    src="$pkg/${pair%%:*}" out="$dest/${pair#*:}"
    mkdir -p "$(dirname "$out")"
    cp "$src" "$out"
done
echo "vendored three $got from $from into $dest"
