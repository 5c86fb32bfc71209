#!/usr/bin/env bash
# Rebuilds crates/cli/assets/replay/three.bundle.min.js, the three.js subset that
# `slung eval --report` inlines into replay.html: installs three and esbuild from npm into a
# scratch folder outside the repository, bundles three-entry.js (what the replay uses, plus
# OrbitControls) as one minified IIFE exposing the global `THREE`, and copies three's LICENSE.
#   scripts/vendor-three.sh [THREE_VERSION]   (default: the version the bundle was made from)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
assets="$here/crates/cli/assets/replay"
version="${1:-0.187.0}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
npm init -y >/dev/null
npm install --no-audit --no-fund "three@$version" esbuild@0.28.2 >/dev/null
cp "$assets/three-entry.js" entry.js
npx esbuild entry.js --bundle --minify --format=iife --global-name=THREE \
  --legal-comments=inline --outfile=three.bundle.min.js
if grep -q -e '</script' -e '<!--' three.bundle.min.js; then
  echo "the bundle holds '</script' or '<!--': it cannot be inlined" >&2
  exit 1
fi
cp three.bundle.min.js "$assets/three.bundle.min.js"
cp node_modules/three/LICENSE "$assets/LICENSE-three.txt"
echo "three $version -> $assets/three.bundle.min.js ($(wc -c < three.bundle.min.js) bytes)"
