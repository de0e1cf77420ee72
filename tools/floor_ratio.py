#!/usr/bin/env python3
"""The 16384² frame's targets (frame time over the memory-write floor) against the memory the
machine has: BM_FrameOverFloor, run again and again, each repetition one point (floor, ratio),
plotted with the model the points follow.

    tools/floor_ratio.py [--build build] [--runs 3] [--repetitions 3] [--gap 0] [--cases RE]
                         [--csv docs/benchmarks/frame_over_floor.csv] [--append]
                         [--png docs/images/frame_over_floor.png] [--from-csv] [--label L]
                         [--since "YYYY-MM-DD HH:MM"] [--until "YYYY-MM-DD HH:MM"]

The frame is the band fills plus the kernel, which do not overlap on a core
(`BM_StoreOverlap`), so ratio = frame / floor ~ a + kernel_ms / floor_ms, where a
(the fills and the frame's own overhead, in floors) is fill_share times the streamed fills'
time over the floor's (above 1 where ordinary stores are the faster writer), kernel_ms
is the kernel alone over the tiles it renders, timed in the same iterations. The kernel's time
is set by the CPU, the floor's by the memory: on a machine whose memory writes fast the same
kernel is a larger ratio. The target (lit 2.5, unlit 1.5) holds where floor_ms >=
kernel_ms / (target - a): the summary prints that floor per mode and thread count, and how
many of the points meet the target.

Each run is one process (`render_bench --benchmark_filter=BM_FrameOverFloor`), `--gap`
seconds apart to sample more of the machine's phases; `--append` adds to the CSV's earlier
rows (other days, other machines) instead of replacing them; the summary then prints this
series' points apart before all of them. `--since` summarises and plots only the rows from
that date and time on, `--until` only those before it (the CSV keeps every row). Needs Debian's
python3-matplotlib (tools/install_deps.sh).
"""
import argparse
import csv
import datetime
import json
import os
import statistics
import subprocess
import sys
import textwrap
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from error_vs_time import machine  # "CPU model, N CPUs" (tools/ is on sys.path)  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGETS = {"lit": 2.5, "unlit": 1.5}  # frame / floor, render only
FIELDS = ["date", "commit", "machine", "mode", "threads", "frame_ms", "floor_ms", "stream_ms",
          "kernel_ms", "ratio", "kernel_over_floor", "fill_share", "memset_ms", "plain_ms",
          "fills_ms", "streamed_share"]
# fills_ms (the frame with a kernel that writes nothing) and streamed_share (of the fills'
# whole rows, over the benchmark) came later: empty in the rows recorded before them.
# The floor is the fastest of the ways BM_FrameOverFloor writes the frame's bytes. Rows with
# no plain_ms predate ordinary stores among them (floor = min of memset and streamed, which
# on this VM is up to ~20% above the ordinary stores' in some phases): the summary and the
# model leave them out, the plot shows them apart.


def commit():
    out = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True)
    return out.stdout.strip() or "?"


def run_once(binary, repetitions, label, cases):
    """One process: each repetition of each BM_FrameOverFloor case (matching the regex
    `cases`, all four when empty) as a CSV row."""
    cmd = [binary, f"--benchmark_filter=BM_FrameOverFloor/.*{cases}", "--benchmark_format=json",
           f"--benchmark_repetitions={repetitions}"]
    print("$ " + " ".join(cmd), file=sys.stderr)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    if not out.strip():  # Google Benchmark prints nothing on stdout when no case matches
        sys.exit(f"no BM_FrameOverFloor case matches {cases!r}")
    report = json.loads(out)
    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    head = commit()
    rows = []
    for b in report["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        name = b["run_name"]  # BM_FrameOverFloor/canonical[-unlit]/16384/threads:N/...
        rows.append({
            "date": stamp, "commit": head, "machine": label,
            "mode": "unlit" if "canonical-unlit" in name else "lit",
            "threads": int(name.split("threads:")[1].split("/")[0]),
            "frame_ms": round(b["real_time"], 3),  # manual time: the frame's, in ms
            "floor_ms": round(b["floor_ms"], 3), "stream_ms": round(b["stream_ms"], 3),
            "kernel_ms": round(b["kernel_ms"], 3), "ratio": round(b["ratio"], 4),
            "kernel_over_floor": round(b["kernel_over_floor"], 4),
            "fill_share": round(b["fill_share"], 4),
            "memset_ms": round(b["memset_ms"], 3), "plain_ms": round(b["plain_ms"], 3),
            "fills_ms": round(b["fills_ms"], 3) if "fills_ms" in b else None,
            "streamed_share": round(b["streamed_share"], 4) if "streamed_share" in b else None,
        })
    return rows


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["threads"] = int(r["threads"])
        for k in FIELDS[5:]:
            r[k] = float(r[k]) if r.get(k) not in (None, "") else None
    return rows


def split(rows):
    """(rows floored with every writer, earlier rows floored without ordinary stores)."""
    return [r for r in rows if r["plain_ms"] is not None], [r for r in rows if r["plain_ms"] is None]


def write_csv(path, rows):
    """Whole or not at all: a temporary file beside it, then renamed over it."""
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)
    print(f"wrote {path} ({len(rows)} rows)", file=sys.stderr)


def cases(rows):
    """(mode, threads, the points of that case) for each case present in rows."""
    for mode in ("lit", "unlit"):
        for threads in sorted({r["threads"] for r in rows}):
            pts = [r for r in rows if r["mode"] == mode and r["threads"] == threads]
            if pts:
                yield mode, threads, pts


def model(points):
    """a (fills + overhead, in floors) and the kernel's ms: medians over the points."""
    a = statistics.median(p["ratio"] - p["kernel_over_floor"] for p in points)
    return a, statistics.median(p["kernel_ms"] for p in points)


def summary(rows, title=None):
    if title:
        print(title)
    current, earlier = split(rows)
    if current and earlier:
        print(f"({len(earlier)} earlier points, floored without ordinary stores, left out)")
    rows = current or earlier
    print("| mode | threads | points | floor ms | ratio | kernel ms (median) | a | "
          "target | floor needed, ms | points meeting it |")
    print("|---|---:|---:|---|---|---:|---:|---:|---:|---:|")
    for mode, threads, pts in cases(rows):
        a, kernel = model(pts)
        target = TARGETS[mode]
        needed = kernel / (target - a) if target > a else float("inf")
        met = sum(1 for p in pts if p["ratio"] <= target)
        floors = [p["floor_ms"] for p in pts]
        ratios = [p["ratio"] for p in pts]
        print(f"| {mode} | {threads} | {len(pts)} | {min(floors):.1f}-{max(floors):.1f} | "
              f"{min(ratios):.2f}-{max(ratios):.2f} | {kernel:.1f} | {a:.2f} | {target} | "
              f"{needed:.1f} | {met} / {len(pts)} |")


def plot(rows, path):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3))
    panel = dict(zip(("lit", "unlit"), axes))
    colours = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"] * 2)
    colour_of = {}
    current, earlier = split(rows)
    if current and earlier:
        for mode, threads, pts in cases(earlier):
            panel[mode].scatter([p["floor_ms"] for p in pts], [p["ratio"] for p in pts], s=12,
                                facecolors="none", edgecolors="0.6", linewidths=0.7,
                                label=f"{threads}T, floor without ordinary stores")
    for mode, threads, pts in cases(current or earlier):
        ax, colour = panel[mode], colour_of.setdefault(threads, next(colours))
        xs = [p["floor_ms"] for p in pts]
        ax.scatter(xs, [p["ratio"] for p in pts], s=14, color=colour,
                   label=f"{threads} thread{'s' if threads > 1 else ''}")
        a, kernel = model(pts)
        lo, hi = 0.8 * min(xs), 1.2 * max(xs)
        grid = [lo + (hi - lo) * i / 100 for i in range(101)]
        ax.plot(grid, [a + kernel / x for x in grid], color=colour, linewidth=1,
                label=f"{a:.2f} + {kernel:.1f} ms / floor")
    for mode, ax in panel.items():
        ax.axhline(TARGETS[mode], color="black", linestyle="--", linewidth=1,
                   label=f"target {TARGETS[mode]}")
        ax.set_title(f"canonical 16384², {mode}")
        ax.set_xlabel("write floor of the frame, ms (fastest writer)")
        ax.set_ylabel("frame / floor")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, framealpha=0.5)
    dates = sorted(r["date"] for r in rows)
    machines = sorted({r["machine"] for r in rows})
    title = (f"BM_FrameOverFloor, one point a repetition: {dates[0]} to {dates[-1]}, "
             f"{'; '.join(machines)}")
    fig.suptitle(textwrap.fill(title, 140) + "\nfloor: the fastest of memset, streamed and "
                 "ordinary stores writing the frame's bytes", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--repetitions", type=int, default=3)
    ap.add_argument("--gap", type=float, default=0.0, help="seconds between runs")
    ap.add_argument("--cases", default="", help="regex for the cases (default: all four), "
                    "e.g. canonical-unlit/16384/threads:2")
    ap.add_argument("--csv", default=os.path.join(ROOT, "docs/benchmarks/frame_over_floor.csv"))
    ap.add_argument("--png", default=os.path.join(ROOT, "docs/images/frame_over_floor.png"))
    ap.add_argument("--append", action="store_true", help="keep the CSV's earlier rows")
    ap.add_argument("--label", default=machine(), help="the machine column (default: CPU, count)")
    ap.add_argument("--from-csv", action="store_true", help="no runs: plot and summarise the CSV")
    ap.add_argument("--since", default="", help='summarise and plot only rows dated from this '
                    'on ("YYYY-MM-DD HH:MM", or a prefix: "2026-12-17")')
    ap.add_argument("--until", default="", help="summarise and plot only rows dated before this")
    args = ap.parse_args()

    rows = read_csv(args.csv) if (args.append or args.from_csv) and os.path.exists(args.csv) else []
    kept = len(rows)
    if not args.from_csv:
        binary = os.path.join(args.build, "bench", "render_bench")
        if not os.path.exists(binary):
            sys.exit(f"{binary}: not built (cmake --build {args.build})")
        for i in range(args.runs):
            if i and args.gap:
                time.sleep(args.gap)
            rows += run_once(binary, args.repetitions, args.label, args.cases)
            write_csv(args.csv, rows)  # after every run: a long series stopped keeps its points
    if not args.from_csv and 0 < kept < len(rows):
        summary(rows[kept:], f"this series ({len(rows) - kept} points):")
        print()
    shown = [r for r in rows  # ISO dates sort as strings
             if r["date"] >= args.since and (not args.until or r["date"] < args.until)]
    window = (f" from {args.since}" if args.since else "") + (
        f" before {args.until}" if args.until else "")
    if not shown:
        sys.exit(f"{args.csv}: no rows{window}")
    summary(shown, f"rows{window}:" if window else None)
    plot(shown, args.png)


if __name__ == "__main__":
    main()
