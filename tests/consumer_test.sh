#!/usr/bin/env bash
# The installed package: `cmake --install` of BUILD into a fresh prefix, then
# examples/consumer configured with find_package(ellipsoids CONFIG), built and run, and the
# same program built again with pkg-config's flags alone. The picture it writes is the one
# the installed `ellipsoids` program renders of the same scene.
#   tests/consumer_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >/dev/null
test -x "$prefix/bin/ellipsoids"

cmake -S "$src/examples/consumer" -B "$work/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_CXX_COMPILER="${CXX:-c++}" >/dev/null
cmake --build "$work/build"
"$work/build/consumer" "$work/cmake.png"
cmake --build "$work/build" --target program_version | grep -q "^ellipsoids "

pc_dir=$(dirname "$(find "$prefix" -name ellipsoids.pc)")
flags=$(PKG_CONFIG_PATH=$pc_dir pkg-config --cflags --libs ellipsoids)
lib_dir=$(PKG_CONFIG_PATH=$pc_dir pkg-config --variable=libdir ellipsoids)
# shellcheck disable=SC2086
"${CXX:-c++}" -std=c++17 "$src/examples/consumer/main.cpp" $flags -o "$work/consumer_pc"
LD_LIBRARY_PATH=$lib_dir "$work/consumer_pc" "$work/pc.png"
cmp "$work/cmake.png" "$work/pc.png"

# The same scene through the installed program.
cat > "$work/scene.json" <<'JSON'
[{"x": 0.5, "y": 0.5, "z": 0.5, "a": 0.3, "b": 0.2, "c": 0.25,
  "ambient": [0.1, 0, 0], "diffuse": [0.8, 0.1, 0.1], "specular": [0.6, 0.6, 0.6], "n": 40}]
JSON
"$prefix/bin/ellipsoids" render "$work/scene.json" --width 320 --height 240 -q -o "$work/cli.png"
cmp "$work/cmake.png" "$work/cli.png"
# Taken in as source: configures, with none of the project's tests or benchmarks.
cmake -S "$src/examples/consumer" -B "$work/sub" -G Ninja -DELLIPSOIDS_SOURCE_DIR="$src" \
  -DCMAKE_CXX_COMPILER="${CXX:-c++}" >/dev/null
targets=$(ninja -C "$work/sub" -t targets all)
grep -q "consumer" <<<"$targets"
if grep -Eq "ell_tests|kernels_bench|_asan" <<<"$targets"; then
  echo "consumer: add_subdirectory builds the project's tests or benchmarks" >&2
  exit 1
fi
echo "consumer: built with find_package and with pkg-config, both images the program's;" \
  "configured with add_subdirectory, without tests or benchmarks"
