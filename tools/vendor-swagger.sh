#!/bin/sh
# Re-vendor Swagger UI (the editor's offline API docs at /docs) from the npm registry.
# Usage: sh tools/vendor-swagger.sh [VERSION]   (default: the version in static/swagger/README)
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
dest="$here/src/quadwalk/edit/static/swagger"
version=${1:-$(sed -n 's/^Swagger UI \([0-9.]*\).*/\1/p' "$dest/README")}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$tmp" && npm pack --silent "swagger-ui-dist@$version" >/dev/null && tar xzf swagger-ui-dist-*.tgz)
for f in LICENSE NOTICE swagger-ui-bundle.js swagger-ui.css; do
    cp "$tmp/package/$f" "$dest/$f"
done
echo "vendored swagger-ui-dist $version into $dest"
