#!/usr/bin/env bash
# Fuzzes the scene loader for SECONDS (default 600) with libFuzzer, ASan and UBSan, starting
# from scenes/ and tests/fuzz/scene.dict. Exits non-zero on any finding (the crashing input
# is left in build-fuzz/findings/). Needs clang-14 and libclang-rt-14-dev (installed here).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
./tools/install_deps.sh
missing=()
for p in clang-14 libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
fi
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DELLIPSOIDS_FUZZ=ON -DELL_BUILD_TESTS=OFF -DELL_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz --target scene_fuzzer
mkdir -p build-fuzz/corpus build-fuzz/findings
cp -n scenes/*.json scenes/stiff/*.json build-fuzz/corpus/ 2>/dev/null || true
exec build-fuzz/scene_fuzzer build-fuzz/corpus -dict=tests/fuzz/scene.dict \
  -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
  -artifact_prefix=build-fuzz/findings/ -print_final_stats=1
