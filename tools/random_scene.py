#!/usr/bin/env python3
"""Writes a random class-format scene: N ellipsoids uniform in the unit box, semi-axes
log-uniform around a mean radius of 0.6/sqrt(N) (the benchmarks' random scenes).

    tools/random_scene.py N [--seed S] [-o scenes/randomN.json]
"""
import argparse
import json
import math
import random


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("n", type=int)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("-o", "--output")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    mean = 0.6 / math.sqrt(max(1, args.n))
    lo, hi = mean / 3, mean * 2

    def radius():
        return round(lo * math.exp(math.log(hi / lo) * rng.random()), 6)

    def unit():
        return round(rng.random(), 6)

    items = []
    for _ in range(args.n):
        items.append({"x": unit(), "y": unit(), "z": unit(), "a": radius(), "b": radius(), "c": radius(),
                      "ambient": [0.1, 0.1, 0.1], "diffuse": [unit(), unit(), unit()],
                      "specular": [0.3, 0.3, 0.3], "n": rng.randint(1, 30)})
    text = "[\n" + ",\n".join(" " + json.dumps(e) for e in items) + "\n]\n"
    path = args.output or f"scenes/random{args.n}.json"
    with open(path, "w") as f:
        f.write(text)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
