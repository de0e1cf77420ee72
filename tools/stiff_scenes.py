#!/usr/bin/env python3
"""Writes the stiff and extreme scenes of scenes/stiff/, deterministically.

Each scene is in the extended format with its own image size, so tiny ellipsoids can be
placed on the rays of exact pixel centres. Run from the repository root:
    tools/stiff_scenes.py            # rewrites scenes/stiff/*.json and scenes/stiff/README.md
"""
import json
import math
import os
import random

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes", "stiff")
EYE = (0.5, 0.5, -0.5)
SIZE = 256


def material(rng):
    d = [round(rng.uniform(0.2, 0.9), 3) for _ in range(3)]
    return {"ambient": [0.1, 0.1, 0.1], "diffuse": d, "specular": [0.4, 0.4, 0.4],
            "n": rng.choice([1, 5, 12, 40, 7.5])}


def ell(centre, axes, rng):
    e = {"x": centre[0], "y": centre[1], "z": centre[2], "a": axes[0], "b": axes[1], "c": axes[2]}
    e.update(material(rng))
    return e


def pixel_dir(i, j, w=SIZE, h=SIZE):
    """D through the centre of pixel (i, j) of the default camera (docs/contract.md)."""
    return ((i + 0.5) / w - 0.5, (j + 0.5) / h - 0.5, 0.5)


def on_ray(i, j, s, lateral=(0.0, 0.0)):
    d = pixel_dir(i, j)
    return (EYE[0] + s * d[0] + lateral[0], EYE[1] + s * d[1] + lateral[1], EYE[2] + s * d[2])


def scene(ellipsoids, size=SIZE, **extra):
    s = {"ellipsoids": ellipsoids, "image": {"width": size, "height": size}}
    s.update(extra)
    return s


def ratios(rng, ratio):
    """Pancakes and needles along each axis, major radius 0.25, minor 0.25 / ratio."""
    out = []
    minor = 0.25 / ratio
    spots = [(0.25, 0.25), (0.5, 0.25), (0.75, 0.25), (0.25, 0.75), (0.5, 0.75), (0.75, 0.75),
             (0.5, 0.5)]
    shapes = [(0.25, 0.25, minor), (0.25, minor, 0.25), (minor, 0.25, 0.25),
              (0.25 / math.sqrt(ratio), 0.25 / math.sqrt(ratio), 0.25), (0.2, 0.12, minor),
              (minor, 0.2, 0.15), (0.18, 0.18, minor)]
    for (x, y), axes in zip(spots, shapes):
        out.append(ell((x, y, rng.uniform(0.3, 0.7)), axes, rng))
    return out


def tiny_far(rng):
    """Radii 1e-4 .. 1e-6 at distances 2 .. 40 eye-window lengths, each on a pixel's ray,
    offset sideways by a fraction of its radius so the ray passes well inside it."""
    out = []
    for k in range(60):
        i, j = rng.randrange(8, SIZE - 8), rng.randrange(8, SIZE - 8)
        r = 10 ** rng.uniform(-6, -4)
        s = rng.uniform(4, 80)  # t along D: distance ~ 0.5..40 past the window
        off = rng.uniform(0.0, 0.6) * r
        ang = rng.uniform(0, 2 * math.pi)
        c = on_ray(i, j, s, (off * math.cos(ang), off * math.sin(ang)))
        q = rng.choice([(1, 1, 1), (1, 0.5, 2), (2, 1, 0.7)])
        out.append(ell(c, (r * q[0], r * q[1], r * q[2]), rng))
    return out


def huge(rng):
    """Radii 1e3 .. 1e6 whose surfaces cross the unit box: a floor, a wall, a ceiling and
    a slanted face, each a huge sphere or ellipsoid tangent-free through the frame."""
    out = []
    for radius, centre_dir, through in [(1e6, (0, 1, 0), (0.5, 0.85, 0.5)),
                                        (1e3, (0, 0, 1), (0.5, 0.5, 1.2)),
                                        (1e5, (0, -1, 0), (0.5, 0.1, 0.5)),
                                        (3e4, (1, 0, 0.2), (0.9, 0.5, 0.8))]:
        n = math.sqrt(sum(v * v for v in centre_dir))
        u = [v / n for v in centre_dir]
        c = tuple(through[k] + radius * u[k] for k in range(3))
        out.append(ell(c, (radius, radius, radius), rng))
    out.append(ell((0.5, 0.5, 0.5 + 2e5), (4e5, 3e5, 2e5 - 0.4), rng))  # surface at z = 0.9
    out.append(ell((0.5, 0.5, 0.5), (0.15, 0.15, 0.15), rng))
    return out


def eye_inside(rng):
    return [ell((0.5, 0.5, -0.4), (0.4, 0.3, 0.5), rng), ell((0.3, 0.6, 0.6), (0.2, 0.2, 0.2), rng),
            ell((0.5, 0.5, -0.5), (2.0, 1.5, 3.0), rng)]


def window_cut(rng):
    return [ell((0.3, 0.3, 0.0), (0.2, 0.15, 0.1), rng), ell((0.7, 0.4, 0.05), (0.2, 0.25, 0.2), rng),
            ell((0.5, 0.75, -0.02), (0.3, 0.1, 0.05), rng), ell((0.5, 0.5, 0.6), (0.3, 0.3, 0.3), rng)]


def coincident(rng):
    """Pairs (and a triple) of surfaces whose depths differ by 1e-7 .. 1e-9 relative."""
    out = []
    for k, (x, y) in enumerate([(0.3, 0.3), (0.7, 0.3), (0.3, 0.7), (0.7, 0.7)]):
        base = (0.15, 0.12, 0.1)
        eps = [1e-7, 3e-8, 1e-8, 1e-9][k]
        out.append(ell((x, y, 0.5), base, rng))
        out.append(ell((x, y, 0.5 - eps * 0.6), base, rng))  # shifted toward the eye by eps t
    out.append(ell((0.5, 0.5, 0.5), (0.1, 0.1, 0.1), rng))
    out.append(ell((0.5, 0.5, 0.5), (0.1 * (1 + 1e-7), 0.1, 0.1), rng))
    out.append(ell((0.5, 0.5, 0.5), (0.1, 0.1 * (1 + 1e-7), 0.1), rng))
    return out


def overlapping(rng):
    return [ell((rng.uniform(0.35, 0.65), rng.uniform(0.35, 0.65), rng.uniform(0.4, 0.8)),
                (rng.uniform(0.05, 0.3), rng.uniform(0.05, 0.3), rng.uniform(0.05, 0.3)), rng)
            for _ in range(3000)]


def behind(rng):
    return [ell((0.5, 0.5, -1.5), (0.3, 0.3, 0.3), rng),       # wholly behind the eye
            ell((0.2, 0.5, -0.5), (0.1, 0.2, 0.3), rng),       # straddles the eye plane
            ell((0.8, 0.5, -0.45), (0.12, 0.3, 0.2), rng),     # straddles, reaches the window
            ell((0.5, 0.5, 0.5), (0.2, 0.2, 0.2), rng)]


def tangent(rng):
    """Spheres whose silhouettes pass exactly (to double rounding) through pixel centres:
    the ray of pixel (i, j) makes an angle theta with the centre's direction, r = L sin."""
    out = []
    for k in range(12):
        i, j = rng.randrange(40, SIZE - 40), rng.randrange(40, SIZE - 40)
        d = pixel_dir(i, j)
        # Centre direction: the pixel ray rotated by theta about a random perpendicular.
        theta = rng.uniform(0.01, 0.05)
        dn = math.sqrt(sum(v * v for v in d))
        dh = [v / dn for v in d]
        p = [rng.uniform(-1, 1) for _ in range(3)]
        dot = sum(p[m] * dh[m] for m in range(3))
        p = [p[m] - dot * dh[m] for m in range(3)]
        pn = math.sqrt(sum(v * v for v in p))
        p = [v / pn for v in p]
        cdir = [math.cos(theta) * dh[m] + math.sin(theta) * p[m] for m in range(3)]
        dist = rng.uniform(0.8, 1.6)
        c = tuple(EYE[m] + dist * cdir[m] for m in range(3))
        out.append(ell(c, (dist * math.sin(theta),) * 3, rng))
    return out


def far_origin(rng):
    """The canonical scene moved by (1e4, 1e4, 1e4), with the camera and light moved too."""
    shift = 1e4
    canon = [((0.75, 0.75, 0.5), (0.2, 0.2, 0.1)), ((0.75, 0.25, 0.5), (0.2, 0.15, 0.1)),
             ((0.5, 0.5, 0.5), (0.15, 0.25, 0.1))]
    out = [ell(tuple(v + shift for v in c), a, rng) for c, a in canon]
    return scene(out, camera={"eye": [v + shift for v in EYE], "lookat": [0, 0, 1],
                              "up": [0, -1, 0]},
                 lights=[{"x": 0.5 + shift, "y": 0.5 + shift, "z": -2 + shift,
                          "ambient": [1, 1, 1], "diffuse": [1, 1, 1], "specular": [1, 1, 1]}])


SCENES = [
    ("ratio-1e3", "pancakes and needles along each axis, radii ratio 1e3", lambda r: scene(ratios(r, 1e3))),
    ("ratio-1e6", "pancakes and needles along each axis, radii ratio 1e6", lambda r: scene(ratios(r, 1e6))),
    ("tiny-far", "60 ellipsoids of radius 1e-4 .. 1e-6, 2 .. 40 units away, each on a pixel's ray", lambda r: scene(tiny_far(r))),
    ("huge", "radii 1e3 .. 1e6 whose surfaces cross the unit box (floor, wall, ceiling, slant)", lambda r: scene(huge(r))),
    ("eye-inside", "ellipsoids that contain the eye, one 3 units across", lambda r: scene(eye_inside(r))),
    ("window-cut", "ellipsoids cut by the window plane z = 0: their inside surfaces show", lambda r: scene(window_cut(r))),
    ("coincident", "surfaces whose depths differ by 1e-7 .. 1e-9 relative", lambda r: scene(coincident(r))),
    ("overlap-3000", "3000 overlapping ellipsoids in the middle of the box (128x128: the oracle tests each pixel against all 3000)", lambda r: scene(overlapping(r), 128)),
    ("behind-eye", "ellipsoids behind the eye and straddling the eye plane", lambda r: scene(behind(r))),
    ("tangent", "spheres whose silhouettes pass exactly through pixel centres", lambda r: scene(tangent(r))),
    ("far-origin", "the canonical scene, camera and light moved to (1e4, 1e4, 1e4)", far_origin),
]


def main():
    os.makedirs(OUT, exist_ok=True)
    lines = ["# Stiff and extreme scenes", "",
             "Written by `tools/stiff_scenes.py` (deterministic); each renders at its own "
             f"size ({SIZE}x{SIZE} unless it says). `tools/error_vs_time` measures every path on them "
             "(docs/accuracy.md).", ""]
    for k, (name, doc, make) in enumerate(SCENES):
        data = make(random.Random(1000 + k))
        with open(os.path.join(OUT, name + ".json"), "w") as f:
            json.dump(data, f, indent=None, separators=(",", ":"))
            f.write("\n")
        lines.append(f"- `{name}.json`: {doc}.")
    with open(os.path.join(OUT, "README.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
