#!/usr/bin/python3
"""Error against run time: runs build/tools/error_vs_time over the stiff scenes
and the canonical one, then writes the CSV, a markdown report and a plot.

    tools/error_vs_time.py [--build build] [--out docs/accuracy] [--reps 5]

Writes OUT/error_vs_time.csv (one row per scene, target and formula), OUT/error_vs_time.md
(the per-scene table and a summary per path) and OUT/error_vs_time.png (each path's worst
error against its total render time; the Pareto front is what a default may be chosen
from). Prints the summary. Needs Debian's python3-matplotlib (tools/install_deps.sh).
"""
import argparse
import collections
import csv
import glob
import os
import platform
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def machine():
    cpus = os.cpu_count()
    model = ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model or platform.processor()}, {cpus} CPUs"


def summarize(rows):
    """Per path (target + formula): totals and worst cases over the scenes."""
    by = collections.OrderedDict()
    for r in rows:
        key = (r["target"] if r["path"] == "simd" else r["path"], r["formula"])
        s = by.setdefault(key, {"ms": 0.0, "other": 0, "tangent": 0, "tie": 0, "max_lsb": 0,
                                "lsb_sum": 0.0, "n": 0, "max_t": 0.0, "worst": "-"})
        s["ms"] += float(r["median_ms"])
        s["other"] += int(r["flips_other"])
        s["tangent"] += int(r["flips_near_tangent"])
        s["tie"] += int(r["flips_near_tie_or_window"])
        lsb = int(r["max_lsb"])
        if lsb > s["max_lsb"] or (lsb == s["max_lsb"] and int(r["flips_other"]) > 0):
            s["worst"] = r["scene"]
        s["max_lsb"] = max(s["max_lsb"], lsb)
        s["lsb_sum"] += float(r["mean_lsb"])
        s["n"] += 1
        s["max_t"] = max(s["max_t"], float(r["max_rel_t_error"]))
    return by


def error_key(s):
    """Errors, worst first: hit flips outside the stated precision, max LSB, mean LSB."""
    return (s["other"], s["max_lsb"], round(s["lsb_sum"] / s["n"], 4))


def pareto(by):
    """Per target (the scalar paths form one group), the paths no other path of the group
    beats on time and on error at once: the choices a default may be made from."""
    group = lambda key: "scalar" if key[0].startswith("scalar") else key[0]
    front = set()
    for k, s in by.items():
        dominated = any(
            group(j) == group(k) and o["ms"] <= s["ms"] and error_key(o) <= error_key(s) and
            (o["ms"] < s["ms"] or error_key(o) < error_key(s))
            for j, o in by.items() if j != k)
        if not dominated:
            front.add(k)
    return front


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "accuracy"))
    ap.add_argument("--reps", default="5")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    scenes = sorted(glob.glob(os.path.join(ROOT, "scenes", "stiff", "*.json")))
    scenes.append(os.path.join(ROOT, "scenes", "ellipsoids.json"))
    csv_path = os.path.join(args.out, "error_vs_time.csv")
    table = subprocess.run([os.path.join(args.build, "tools", "error_vs_time"), "--csv", csv_path,
                            "--reps", args.reps] + scenes, check=True, capture_output=True,
                           text=True).stdout
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    by = summarize(rows)
    front = pareto(by)

    lines = ["| path | formula | total ms (all scenes) | hit flips: near-tangent / tie or window / "
             "other | max LSB (scene) | mean LSB | max rel. t error | on the target's Pareto front |",
             "|---|---|---:|---|---|---:|---:|:-:|"]
    for (path, formula), s in by.items():
        lines.append(f"| {path} | {formula} | {s['ms']:.2f} | {s['tangent']} / {s['tie']} / "
                     f"{s['other']} | {s['max_lsb']} ({s['worst']}) | {s['lsb_sum'] / s['n']:.4f} | "
                     f"{s['max_t']:.2g} | {'yes' if (path, formula) in front else ''} |")
    summary = "\n".join(lines)
    header = (f"Machine: {machine()}; render only, median of {args.reps}, 2 threads; each scene "
              "at its own size (scenes/stiff: 256x256, canonical 512x512). Written by "
              "`tools/error_vs_time.py`.\n")
    with open(os.path.join(args.out, "error_vs_time.md"), "w") as f:
        f.write(header + "\n## Summary per path\n\n" + summary + "\n\n## Per scene\n\n" + table)
    print(header + "\n" + summary)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    colours = {"pixel": "tab:green", "pixel+newton": "tab:cyan", "pixel+approx-rsqrt": "tab:olive",
               "lagrange": "tab:blue",
               "textbook": "tab:red", "lagrange (double)": "black"}
    labelled = set()
    for (path, formula), s in by.items():
        c = colours.get(formula, "gray")
        marker = "*" if (path, formula) in front else "o"
        for ax, y in ((axes[0], s["other"]), (axes[1], s["max_lsb"])):
            ax.scatter(s["ms"], y, color=c, marker=marker, s=110 if marker == "*" else 45,
                       label=formula if (ax, formula) not in labelled else None, alpha=0.85)
            labelled.add((ax, formula))
            if formula in ("pixel", "lagrange (double)", "lagrange") and path != "scalar-float":
                ax.annotate(path, (s["ms"], y), fontsize=7, xytext=(0, -12),
                            textcoords="offset points", ha="center")
    for ax, label in ((axes[0], "hit flips outside the stated precision (all scenes)"),
                      (axes[1], "max colour error, LSB (worst scene)")):
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1)
        ax.set_xlabel("total render time over the scenes, ms (log)")
        ax.set_ylabel(label)
        ax.set_ylim(bottom=-0.4)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="center right")
    fig.suptitle("Error against run time: stiff scenes + canonical (star: on its target's Pareto front)")
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "error_vs_time.png"), dpi=110)


if __name__ == "__main__":
    main()
