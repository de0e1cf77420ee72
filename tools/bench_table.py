#!/usr/bin/env python3
"""Runs the standard benchmark set and prints markdown tables with medians and ratios.

    tools/bench_table.py [--build build] [--repetitions 5] [--filter REGEX] [--json out.json]

Kernel throughput (ray-ellipsoid tests/s, one thread, fixed candidates) per path with its
ratio to the scalar float path; the FMA-rate bound of the intersection per target; frame
times (render only) per path and thread count with SIMD/scalar ratios and 2-thread scaling.
All figures of one table come from one run on one machine.
"""
import argparse
import json
import os
import re
import subprocess
import sys

# FMA-pipe operations (mul, add, sub, fma) per lane in one ray-ellipsoid test, counted in
# kernels/quadric-inl.h CandidateRoot: a and -b (2 mul + 4 FMA), d' x o' (3 mul + 3 FMA),
# disc (1 mul + 2 FMA + 1 sub), q (1 add). sqrt, the 2 divisions, min/max, compares and
# selects are not counted: the bound is the FMA rate over arithmetic alone.
FMA_OPS_PER_TEST = 17


def run(binary, filt, reps):
    cmd = [binary, f"--benchmark_repetitions={reps}", "--benchmark_report_aggregates_only=true",
           "--benchmark_format=json"]
    if filt:
        cmd.append(f"--benchmark_filter={filt}")
    print("$ " + " ".join(cmd), file=sys.stderr)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def medians(report):
    """{run name: record}: each benchmark's median aggregate, or its one run when it ran once
    (Google Benchmark reports no aggregates for a single repetition)."""
    res = {}
    for b in report["benchmarks"]:
        name = b.get("run_name", b["name"])
        if b.get("aggregate_name") == "median":
            res[name] = b
        elif b.get("run_type") == "iteration":
            res.setdefault(name, b)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--repetitions", type=int, default=5)
    ap.add_argument("--filter", default="", help="regex passed to both programs")
    ap.add_argument("--json", help="also save the raw reports here")
    ap.add_argument("--from-json", help="print the tables of a saved --json run, without running")
    args = ap.parse_args()

    if args.from_json:
        with open(args.from_json) as f:
            saved = json.load(f)
        kern, frames = saved["kernels"], saved["frames"]
    else:
        kern = run(os.path.join(args.build, "bench", "kernels_bench"), args.filter, args.repetitions)
        frames = run(os.path.join(args.build, "bench", "render_bench"), args.filter, args.repetitions)
    if args.json and not args.from_json:
        with open(args.json, "w") as f:
            json.dump({"kernels": kern, "frames": frames}, f, indent=1)
    ctx = kern["context"]
    reps = f"median of {args.repetitions} repetitions" if args.repetitions > 1 else "one repetition"
    print(f"Machine: {ctx.get('host_name', '?')}, {ctx['num_cpus']} CPUs; {reps}; one run.\n")

    km = medians(kern)
    base = km.get("BM_Intersect/scalar-float", {}).get("items_per_second")
    print("| path | ray-ellipsoid tests/s (1 thread) | vs scalar-float |")
    print("|---|---:|---:|")
    for name, b in km.items():
        if not name.startswith("BM_Intersect/"):
            continue
        rate = b["items_per_second"]
        ratio = f"{rate / base:.1f}x" if base else "-"
        print(f"| {name.split('/', 1)[1]} | {rate / 1e9:.3f} G | {ratio} |")

    print(f"\nFMA-rate bound: {FMA_OPS_PER_TEST} FMA-pipe ops per test (kernels/quadric-inl.h).\n")
    print("| target | FMA rate (Gflop/s, 1 thread) | bound (G tests/s) | measured | fraction |")
    print("|---|---:|---:|---:|---:|")
    for name, b in km.items():
        if not name.startswith("BM_FmaPeak/"):
            continue
        target = name.split("/", 1)[1]
        flops = b["flop/s"]
        bound = flops / 2 / FMA_OPS_PER_TEST
        meas = km.get(f"BM_Intersect/{target}", {}).get("items_per_second")
        frac = f"{meas / bound:.0%}" if meas else "-"
        print(f"| {target} | {flops / 1e9:.1f} | {bound / 1e9:.2f} | "
              f"{meas / 1e9 if meas else 0:.3f} | {frac} |")

    fm = medians(frames)
    rows = {}
    for name, b in fm.items():
        m = re.match(r"BM_Frame/([^/]+)/([^/]+)/(\d+)/threads:(\d+)", name)
        if not m:
            continue
        path, scene, size, threads = m.group(1), m.group(2), int(m.group(3)), int(m.group(4))
        rows.setdefault((scene, size), {})[(path, threads)] = b["real_time"]
    print("\n| frame | path | 1 thread ms | 2 threads ms | 2T/1T | vs scalar-float (2T) |")
    print("|---|---|---:|---:|---:|---:|")
    for (scene, size), by in rows.items():
        base2 = by.get(("scalar-float", 2))
        for path in dict.fromkeys(p for p, _ in by):
            t1, t2 = by.get((path, 1)), by.get((path, 2))
            scale = f"{t1 / t2:.2f}x" if t1 and t2 else "-"
            ratio = f"{base2 / t2:.1f}x" if base2 and t2 else "-"
            print(f"| {scene} {size}² | {path} | {t1 or 0:.2f} | {t2 or 0:.2f} | {scale} | {ratio} |")

    # The floor: the fastest of the writers of zero bytes (memset, streamed, ordinary stores),
    # as BM_FrameOverFloor takes it.
    floor, writer = {}, {}
    for name, b in fm.items():
        m = re.match(r"BM_WriteFloor(|Stream|Plain)/16384/threads:(\d+)", name)
        if not m:
            continue
        threads = int(m.group(2))
        if threads not in floor or b["real_time"] < floor[threads]:
            floor[threads] = b["real_time"]
            writer[threads] = {"": "memset", "Stream": "streamed", "Plain": "ordinary"}[m.group(1)]
    if floor:
        print("\nThe 16384² frame against the time to write the same bytes (RGB8, already-touched "
              "buffer, same threads; the floor is the fastest writer's median):\n")
        print("| frame | threads | render ms | write floor ms | fastest writer | ratio |")
        print("|---|---:|---:|---:|---|---:|")
        best = next((p for p in ("avx3", "avx2", "sse4") if ("canonical", 16384) in rows
                     and (p, 2) in rows[("canonical", 16384)]), None)
        for scene in ("canonical", "canonical-unlit"):
            by = rows.get((scene, 16384), {})
            for threads in (1, 2):
                t = by.get((best, threads))
                if t and threads in floor:
                    print(f"| {scene} ({best}) | {threads} | {t:.2f} | {floor[threads]:.2f} | "
                          f"{writer[threads]} | {t / floor[threads]:.2f}x |")

    prof = {}
    for name, b in fm.items():
        m = re.match(r"BM_Profile/([^/]+)/([^/]+)/(on|off)", name)
        if m:
            prof.setdefault((m.group(1), m.group(2)), {})[m.group(3)] = b
    if prof:
        print("\nProfiling overhead (`--profile` recording, 2 threads):\n")
        print("| frame | off ms | on ms | overhead | load imbalance |")
        print("|---|---:|---:|---:|---:|")
        for (scene, size), by in prof.items():
            off, on = by.get("off"), by.get("on")
            if off and on:
                print(f"| {scene} {size} | {off['real_time']:.2f} | {on['real_time']:.2f} | "
                      f"{on['real_time'] / off['real_time'] - 1:+.1%} | {on.get('imbalance', 0):.3f} |")


if __name__ == "__main__":
    main()
