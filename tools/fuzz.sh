#!/usr/bin/env bash
# Fuzzes the scene loader for SECONDS (default 600) with libFuzzer, ASan and UBSan, starting
# from scenes/ and tests/fuzz/scene.dict. Exits non-zero on any finding (the crashing input
# is left in build-fuzz/findings/). Needs clang-14 and libclang-rt-14-dev, which
# tools/install_deps.sh installs.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
./tools/install_deps.sh  # (clang-14 and its sanitizer runtimes among the packages)
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DELLIPSOIDS_FUZZ=ON -DELL_BUILD_TESTS=OFF -DELL_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz --target scene_fuzzer
mkdir -p build-fuzz/corpus build-fuzz/findings
cp -n scenes/*.json scenes/stiff/*.json build-fuzz/corpus/ 2>/dev/null || true
exec build-fuzz/scene_fuzzer build-fuzz/corpus -dict=tests/fuzz/scene.dict \
  -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
  -artifact_prefix=build-fuzz/findings/ -print_final_stats=1
