#!/usr/bin/env python3
"""Runs bench/embree_bench and prints docs/benchmarks/embree.md's table: medians per scene,
mode and thread count, with our render and plan+render against Embree's render and
build+render, measured in the same run.

    tools/embree_table.py [--build build] [--repetitions 5] [--filter REGEX] [--json out.json]
    tools/embree_table.py --from out.json      # table from a saved run

Columns: ours ms and Embree ms (render only, medians), their ratio, our plan ms and Embree's
BVH build ms (medians of the per-run counters), (build + render) / (plan + render), tests per
pixel (ours) and pixels more than 1 LSB apart between the two renderers.
"""
import argparse
import json
import re

# The same Google Benchmark invocation and medians (tools/ is on sys.path).
from bench_table import medians as run_medians, run

SCENES = ["canonical", "random10", "random1000", "random100000", "random1000000", "deep100", "deep1000",
          "deep10000", "needles10000", "clustered100000"]


def medians(data):
    """{(impl, scene, mode, threads): benchmark record}: medians (bench_table.medians)."""
    out = {}
    for name, b in run_medians(data).items():
        m = re.match(r"BM_(Ours|Embree)/([^/]+)/(lit|unlit)/threads:(\d+)", name)
        if m:
            out[(m[1], m[2], m[3], int(m[4]))] = b
    return out


def table(data):
    rows = medians(data)
    lines = ["| scene | mode | threads | ours ms | Embree ms | render ratio | our plan ms | "
             "Embree build ms | plan+render ratio | tests/px | px > 1 LSB apart |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    keys = sorted({k[1:] for k in rows},
                  key=lambda k: (SCENES.index(k[0]) if k[0] in SCENES else 99, k[1] != "lit", k[2]))
    for scene, mode, threads in keys:
        ours, embree = rows.get(("Ours", scene, mode, threads)), rows.get(("Embree", scene, mode, threads))
        if not ours or not embree:
            continue
        o, e = ours["real_time"], embree["real_time"]
        plan, build = ours["plan_ms"], embree["build_ms"]
        lines.append(f"| {scene} | {mode} | {threads} | {o:.2f} | {e:.2f} | {e / o:.1f}x | "
                     f"{plan:.1f} | {build:.1f} | {(build + e) / (plan + o):.1f}x | "
                     f"{ours['tests_per_px']:.3g} | {embree['pixels_off']:.0f} |")
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default="build")
    p.add_argument("--repetitions", type=int, default=5)
    p.add_argument("--filter", default="")
    p.add_argument("--json", help="also save the raw Google Benchmark JSON here")
    p.add_argument("--from", dest="source", help="print the table of a saved JSON run instead")
    a = p.parse_args()
    if a.source:
        with open(a.source) as f:
            data = json.load(f)
    else:
        data = run(f"{a.build}/bench/embree_bench", a.filter, a.repetitions)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(data, f, indent=1)
    print(table(data))


if __name__ == "__main__":
    main()
