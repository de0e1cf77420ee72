#!/bin/sh
# Renders every scene of scenes/examples/ into docs/images/examples/NAME.png, and a generated
# large scene (100,000 random ellipsoids, written into the build tree) beside them.
#
#     tools/render_examples.sh [BUILD_DIR]     # default: build
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-build}
case $build in /*) ;; *) build=$root/$build ;; esac
out=$root/docs/images/examples
mkdir -p "$out"
for scene in "$root"/scenes/examples/*.json; do
  name=$(basename "$scene" .json)
  "$build/ellipsoids" render "$scene" -o "$out/$name.png" -q
  echo "$out/$name.png"
done
large=$build/random100000.json
python3 "$root/tools/random_scene.py" 100000 --seed 7 -o "$large" > /dev/null
"$build/ellipsoids" render "$large" --width 1024 --height 1024 -o "$out/random100000.png" -q
echo "$out/random100000.png"
