#!/bin/sh
# Copy three.js's standalone ES-module build from the npm package into the viewer's package
# data (src/xformtree/view/three.module.min.js, with its MIT license). `make` runs this only
# when the file is missing; the file is committed, so a checkout needs no npm.
set -eu
VERSION="${THREE_VERSION:-0.160.1}"
DEST="$(cd "$(dirname "$0")/.." && pwd)/src/xformtree/view"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
(cd "$TMP" && npm pack "three@$VERSION" --silent >/dev/null)
tar -xzf "$TMP"/three-*.tgz -C "$TMP" package/build/three.module.min.js package/LICENSE
cp "$TMP/package/build/three.module.min.js" "$DEST/three.module.min.js"
cp "$TMP/package/LICENSE" "$DEST/THREE_LICENSE"
echo "three@$VERSION -> $DEST/three.module.min.js"
