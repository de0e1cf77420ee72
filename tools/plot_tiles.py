#!/usr/bin/python3
"""Plots a `--profile` run: tile time against candidates, and the per-thread timeline.

    tools/plot_tiles.py PREFIX [-o OUT_PREFIX]

Reads PREFIX.tiles.csv and writes OUT_PREFIX.cost.png (tile time against the tile's candidate
ellipsoids and ray-ellipsoid tests: does the cost follow the ellipsoid count?) and
OUT_PREFIX.timeline.png (one row a thread, one bar a tile, the view Perfetto gives of
PREFIX.trace.json). Needs Debian's python3-matplotlib (tools/install_deps.sh installs it).
"""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("prefix")
    ap.add_argument("-o", "--out", help="output prefix (default: PREFIX)")
    args = ap.parse_args()
    out = args.out or args.prefix
    with open(args.prefix + ".tiles.csv") as f:
        rows = list(csv.DictReader(f))
    ms = [float(r["ms"]) for r in rows]
    cand = [int(r["candidates"]) for r in rows]
    tests = [int(r["tests"]) for r in rows]
    target = rows[0]["target"] if rows else "?"

    # Tiles that ran a kernel (the others are background, cleared with their band).
    ran = [i for i, m in enumerate(ms) if m > 0]
    ms = [ms[i] for i in ran]
    cand = [cand[i] for i in ran]
    tests = [tests[i] for i in ran]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    a.set_yscale("log")
    b.set_yscale("log")
    a.scatter(cand, ms, s=6, alpha=0.5)
    a.set_xlabel("candidate ellipsoids in the tile")
    a.set_ylabel("tile time (ms)")
    a.set_title("time against candidates")
    b.scatter(tests, ms, s=6, alpha=0.5, color="tab:orange")
    b.set_xlabel("ray-ellipsoid tests made in the tile")
    b.set_title("time against tests")
    fig.suptitle(f"{len(ran)} of {len(rows)} tiles ran a kernel, target {target}")
    fig.tight_layout()
    fig.savefig(out + ".cost.png", dpi=110)

    fig, ax = plt.subplots(figsize=(11, 2.6))
    threads = sorted({int(r["thread"]) for r in rows})
    for r in rows:
        start = int(r["start_ns"]) * 1e-6
        dur = (int(r["end_ns"]) - int(r["start_ns"])) * 1e-6
        if dur > 0:
            ax.barh(int(r["thread"]), dur, left=start, height=0.8,
                    color=plt.cm.viridis(min(1.0, int(r["tests"]) / max(1, max(tests or [1])))))
    ax.set_yticks(threads, [f"worker {t}" for t in threads])
    ax.set_xlabel("time from frame start (ms); colour: tests in the tile; gaps: band clears "
                  "(in PREFIX.trace.json)")
    ax.set_title("per-thread timeline (the same events as PREFIX.trace.json)")
    fig.tight_layout()
    fig.savefig(out + ".timeline.png", dpi=110)
    print(f"wrote {out}.cost.png, {out}.timeline.png")


if __name__ == "__main__":
    main()
