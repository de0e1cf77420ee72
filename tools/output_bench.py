#!/usr/bin/env python3
"""The output stage's figures (docs/benchmarks/output.md): the canonical lit frame written as
each format and compression the program offers, end to end as a CLI frame, against the
writer's own time (`--stats` "encode": the same pixels, band by band, as the render hands
them over), against rendering alone (`--no-write`) and against writing the uncompressed
bytes to the same directory. Medians of --runs.

    tools/output_bench.py --build build [--sizes 4096 16384] [--threads 1 2] [--runs 3]
"""
import argparse
import os
import re
import statistics
import subprocess
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (extension, extra options, bytes per channel in the file for the raw-bytes figure)
CASES = [
    ("png", [], 1),
    ("png", ["--compression", "zip:1"], 1),
    ("png", ["--compression", "zip:6"], 1),
    ("tif", [], 1),
    ("tif", ["--compression", "zip"], 1),
    ("tif", ["--compression", "lzw"], 1),
    ("tif", ["--compression", "none"], 1),
    ("ppm", [], 1),
    ("exr", ["--half"], 2),
    ("exr", ["--half", "--compression", "zip:1"], 2),
    ("exr", ["--half", "--compression", "piz"], 2),
    ("exr", ["--half", "--compression", "dwaa"], 2),
    ("exr", ["--half", "--compression", "none"], 2),
    ("exr", [], 4),
    ("exr", ["--compression", "zip:1"], 4),
    ("exr", ["--compression", "none"], 4),
]


def run(cmd):
    t = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return time.perf_counter() - t, out.stderr


def raw_write_s(path, nbytes):
    chunk = bytes(32 << 20)
    t = time.perf_counter()
    with open(path, "wb") as f:
        left = nbytes
        while left > 0:
            f.write(chunk[:min(left, len(chunk))])
            left -= len(chunk)
    s = time.perf_counter() - t
    os.remove(path)
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[4096, 16384])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--only", help="regular expression on 'ext options' selecting cases")
    args = ap.parse_args()
    binary = os.path.join(args.build, "ellipsoids")
    scene = os.path.join(ROOT, "scenes", "ellipsoids.json")
    work = tempfile.mkdtemp(prefix="ell_output_bench_", dir=os.getcwd())
    print("| size | threads | format | options | end to end s | writer s | render only s "
          "| raw bytes write s | file MB |")
    print("|---:|---:|---|---|---:|---:|---:|---:|---:|")
    try:
        for size in args.sizes:
            for threads in args.threads:
                common = [binary, "render", scene, "--width", str(size), "--height", str(size),
                          "--threads", str(threads), "-q"]
                render_only = {}
                for ext, opts, bpc in CASES:
                    label = " ".join([ext] + opts)
                    if args.only and not re.search(args.only, label):
                        continue
                    out = os.path.join(work, "frame." + ext)
                    walls, encodes = [], []
                    for _ in range(args.runs):
                        wall, err = run(common + ["--stats", "-o", out] + opts)
                        walls.append(wall)
                        encodes.append(float(re.search(r"encode ([0-9.]+) ms", err).group(1)))
                    megabytes = os.path.getsize(out) / 1e6
                    os.remove(out)
                    kind = "float" if ext == "exr" else "u8"
                    if kind not in render_only:
                        extra = ["--float"] if kind == "float" else []
                        render_only[kind] = statistics.median(
                            run(common + ["--no-write"] + extra)[0] for _ in range(args.runs))
                    raw = statistics.median(
                        raw_write_s(os.path.join(work, "raw"), size * size * 3 * bpc)
                        for _ in range(args.runs))
                    print(f"| {size} | {threads} | {ext} | {' '.join(opts) or '(default)'} "
                          f"| {statistics.median(walls):.2f} | {statistics.median(encodes) / 1e3:.2f} "
                          f"| {render_only[kind]:.2f} | {raw:.2f} | {megabytes:.1f} |", flush=True)
    finally:
        for name in os.listdir(work):
            os.remove(os.path.join(work, name))
        os.rmdir(work)


if __name__ == "__main__":
    main()
