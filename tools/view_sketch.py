#!/usr/bin/python3
"""The view configuration sketch of docs/rendering.md: the eye, the look and up vectors, the
window, the light, the unit box and the scene's ellipsoids, in a side view (y-z) and a top
view (x-z), drawn to scale from the scene file and the default camera (docs/contract.md).

    tools/view_sketch.py [SCENE] [-o docs/images/view_sketch]

Writes OUT.png and OUT.svg. Needs Debian's python3-matplotlib (tools/install_deps.sh).
"""
import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Ellipse, Rectangle  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
EYE = (0.5, 0.5, -0.5)
LIGHT = (0.5, 0.5, -2.0)
WINDOW_Z = 0.0


def draw(ax, ellipsoids, h, hname, hidx):
    """One view: horizontal axis z (depth), vertical axis `hname` (x or y)."""
    ax.add_patch(Rectangle((0, 0), 1, 1, fill=False, ls="--", lw=1, color="gray"))
    ax.text(1.02, 0.02, "unit box", color="gray", fontsize=8)
    # Window: the segment z = 0, 0 <= h <= 1, and the rays from the eye through its ends.
    ax.plot([WINDOW_Z, WINDOW_Z], [0, 1], color="tab:blue", lw=4, solid_capstyle="butt")
    ax.text(WINDOW_Z - 0.05, 1.05, "window (t = 1)", color="tab:blue", fontsize=8, ha="center")
    for end in (0.0, 1.0):
        ax.plot([EYE[2], 1.6], [EYE[hidx], EYE[hidx] + (end - EYE[hidx]) * (1.6 - EYE[2]) / 0.5],
                color="tab:blue", lw=0.8, alpha=0.5)
    colours = []
    for e in ellipsoids:
        d = e["diffuse"]
        colours.append((d[0], d[1], d[2]))
        centre = (e["z"], e["x"] if hidx == 0 else e["y"])
        width, height = 2 * e["c"], 2 * (e["a"] if hidx == 0 else e["b"])
        ax.add_patch(Ellipse(centre, width, height, facecolor=colours[-1], edgecolor="black",
                             alpha=0.8))
    ax.plot(EYE[2], EYE[hidx], "ko")
    ax.annotate("eye E (0.5, 0.5, -0.5)", (EYE[2], EYE[hidx]), xytext=(-0.95, EYE[hidx] + 0.14),
                fontsize=8, arrowprops=dict(arrowstyle="-", color="gray"))
    ax.plot(LIGHT[2], LIGHT[hidx], marker="*", color="gold", markersize=16, markeredgecolor="k")
    ax.text(LIGHT[2], LIGHT[hidx] + 0.08, "light (0.5, 0.5, -2)", fontsize=8, ha="center")
    ax.annotate("", xy=(EYE[2] + 0.35, EYE[hidx]), xytext=(EYE[2], EYE[hidx]),
                arrowprops=dict(arrowstyle="->", color="tab:red", lw=2))
    ax.text(EYE[2] + 0.1, EYE[hidx] - 0.07, "look (0, 0, 1)", color="tab:red", fontsize=8)
    if hidx == 1:  # up = (0, -1, 0): toward smaller y, drawn upward on the inverted axis
        ax.annotate("", xy=(EYE[2], EYE[hidx] - 0.3), xytext=(EYE[2], EYE[hidx]),
                    arrowprops=dict(arrowstyle="->", color="tab:green", lw=2))
        ax.text(EYE[2] + 0.03, EYE[hidx] - 0.3, "up (0, -1, 0)", color="tab:green", fontsize=8)
    ax.set_xlim(-2.3, 1.7)
    ax.set_ylim(-0.35, 1.35)
    ax.set_aspect("equal")
    ax.set_xlabel("z (depth; the window is z = 0, distance 0.5 from the eye)")
    ax.set_ylabel(f"{hname}" + (" (grows down the image: row j)" if hidx == 1 else
                                " (grows right: column i)"))
    ax.invert_yaxis()  # image rows and columns grow from the top-left corner
    ax.grid(True, alpha=0.2)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default=os.path.join(ROOT, "scenes", "ellipsoids.json"))
    ap.add_argument("-o", "--out", default=os.path.join(ROOT, "docs", "images", "view_sketch"))
    args = ap.parse_args()
    with open(args.scene) as f:
        data = json.load(f)
    ellipsoids = data if isinstance(data, list) else data["ellipsoids"]
    fig, axes = plt.subplots(2, 1, figsize=(9, 8.5))
    draw(axes[0], ellipsoids, "y", "y", 1)
    axes[0].set_title("side view (y-z), looking along -x")
    draw(axes[1], ellipsoids, "x", "x", 0)
    axes[1].set_title("top view (x-z), looking along +y (down the image)")
    fig.suptitle("View configuration (the default camera): pixel (i, j) of W x W samples "
                 "P = ((i + 0.5)/W, (j + 0.5)/W, 0)", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    fig.savefig(args.out + ".png", dpi=110)
    fig.savefig(args.out + ".svg")


if __name__ == "__main__":
    main()
