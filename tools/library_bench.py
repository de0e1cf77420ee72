#!/usr/bin/env python3
"""The library, batch and Python figures (docs/benchmarks/library.md), in one run:

  * 100 canonical 512x512 frames to PNG: one `ellipsoids render` batch against 100 processes
    (a shell loop), wall time, medians of --runs alternating rounds;
  * the canonical 4096x4096 frame (lit and unlit) through the C++ interface (api_bench's
    BM_ApiRender, into a buffer it keeps) against the Python module's call with out= (the
    same), in --runs alternating rounds, the medians of the rounds' medians.

    tools/library_bench.py --build build [--runs 5]
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def wall(cmd_list):
    t = time.perf_counter()
    for cmd in cmd_list:
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def python_times(build, runs, iterations=60):
    code = f"""
import json, statistics, time, numpy as np, ellipsoids
scene = ellipsoids.Scene({os.path.join(ROOT, 'scenes', 'ellipsoids.json')!r})
out = np.empty((4096, 4096, 3), np.uint8)
result = {{}}
for mode in ("lit", "unlit"):
    times = []
    for i in range({iterations}):
        t = time.perf_counter()
        ellipsoids.render(scene, width=4096, height=4096, mode=mode, out=out)
        times.append(time.perf_counter() - t)
    result[mode] = statistics.median(times[{iterations} // 6:]) * 1e3
print(json.dumps(result))
"""
    env = dict(os.environ, PYTHONPATH=os.path.join(build, "python"))
    out = subprocess.run(["/usr/bin/python3", "-c", code], check=True, capture_output=True,
                         text=True, env=env).stdout
    return json.loads(out)


def api_times(build):
    out = subprocess.run([os.path.join(build, "bench", "api_bench"),
                          # The 512 cases first: the first case a process runs is slower (about
                          # 1.4x at 4096 on the project's VM), as a process's first frame is.
                          "--benchmark_filter=BM_ApiRender/", "--benchmark_repetitions=5",
                          "--benchmark_report_aggregates_only=true", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            _, mode, side = b["name"].split("/")[:3]
            if side == "4096":
                result[mode] = b["real_time"]
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--frames", type=int, default=100)
    args = ap.parse_args()
    binary = os.path.join(args.build, "ellipsoids")
    work = tempfile.mkdtemp(prefix="ell_library_bench_")
    try:
        scenes = []
        for i in range(args.frames):
            path = os.path.join(work, f"s{i:03d}.json")
            shutil.copy(os.path.join(ROOT, "scenes", "ellipsoids.json"), path)
            scenes.append(path)
        out = os.path.join(work, "out")
        os.makedirs(out)
        batch = [[binary, "render", *scenes, "-q", "-o", os.path.join(out, "{stem}.png")]]
        processes = [[binary, "render", s, "-q", "-o",
                      os.path.join(out, os.path.basename(s)[:-5] + ".png")] for s in scenes]
        batch_s, process_s = [], []
        for _ in range(args.runs):
            batch_s.append(wall(batch))
            process_s.append(wall(processes))
        # Alternating rounds, each a median; the table gives the rounds' medians.
        rounds = [(api_times(args.build), python_times(args.build, args.runs))
                  for _ in range(args.runs)]
        api = {m: statistics.median(r[0][m] for r in rounds) for m in ("lit", "unlit")}
        py = {m: statistics.median(r[1][m] for r in rounds) for m in ("lit", "unlit")}
    finally:
        shutil.rmtree(work)
    b, p = statistics.median(batch_s), statistics.median(process_s)
    print(f"| {args.frames} canonical 512x512 frames to PNG | wall s (median of {args.runs}) |")
    print("|---|---:|")
    print(f"| one batch process | {b:.3f} |")
    print(f"| {args.frames} processes | {p:.3f} |")
    print(f"| ratio | {p / b:.1f}x |")
    print()
    print("| canonical 4096x4096 | C++ interface ms | Python ms | Python / C++ |")
    print("|---|---:|---:|---:|")
    for mode in ("lit", "unlit"):
        print(f"| {mode} | {api[mode]:.3f} | {py[mode]:.3f} | {py[mode] / api[mode]:.3f} |")
    for mode in ("lit", "unlit"):
        print(f"{mode} rounds: C++ {', '.join(f'{r[0][mode]:.3f}' for r in rounds)}; Python "
              f"{', '.join(f'{r[1][mode]:.3f}' for r in rounds)}", file=sys.stderr)
    print(f"\nruns: batch {', '.join(f'{x:.3f}' for x in batch_s)}; "
          f"processes {', '.join(f'{x:.3f}' for x in process_s)}", file=sys.stderr)


if __name__ == "__main__":
    main()
