#!/usr/bin/env python3
"""The program's layers: every `#include "..."` of the project in src/, kernels/ and include/ goes
down the order below, never up or sideways. Data flows one way, scene -> plan -> kernels ->
render -> image; base is the leaf everything may use.

    tools/check_layers.py    # exit 1 and name each edge outside the order (ctest runs this)

bench/, tests/ and tools/ may include anything.
"""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Module -> the modules its files may include (besides its own). The one place the order is
# written down; docs/development.md describes it.
ALLOWED = {
    "src/base": set(),
    "src/scene": {"src/base"},
    "src/plan": {"src/base", "src/scene"},
    "kernels": {"src/base", "src/plan"},
    "src/image": {"src/base"},
    "src/profile": {"src/base", "src/plan"},
    "src/render": {"src/base", "src/scene", "src/plan", "kernels", "src/image", "src/profile"},
    "src/verify": {"src/base", "src/scene", "src/plan", "kernels", "src/image", "src/profile",
                   "src/render"},
    "src/cli": {"src/base", "src/scene", "src/plan", "kernels", "src/image", "src/profile",
                "src/render", "src/verify"},
    # The public interface includes nothing of the project's; the library implements it
    # over the layers, and the Python module sees only it.
    "include/ellipsoids": set(),
    "src/api": {"include/ellipsoids", "src/base", "src/scene", "src/plan", "kernels",
                "src/image", "src/profile", "src/render"},
    "src/python": {"include/ellipsoids"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def module_of(path):
    """The module a repository path belongs to, or None (outside the layered tree)."""
    for module in sorted(ALLOWED, key=len, reverse=True):
        if path == module or path.startswith(module + "/"):
            return module
    return None


def main():
    bad, checked = [], 0
    for top in ("src", "kernels", "include"):
        for dirpath, _, names in os.walk(os.path.join(ROOT, top)):
            for name in sorted(names):
                if not name.endswith((".h", ".cpp", ".cc")):
                    continue
                path = os.path.relpath(os.path.join(dirpath, name), ROOT)
                here = module_of(os.path.dirname(path))
                if here is None:
                    bad.append(f"{path}: in no module (add its directory to ALLOWED)")
                    continue
                text = open(os.path.join(ROOT, path), encoding="utf-8").read()
                for target in INCLUDE.findall(text):
                    if target.startswith("hwy/"):  # Highway's, included by path
                        continue
                    if target.startswith("ellipsoids/"):  # the public headers' own root
                        target = "include/" + target
                    there = module_of(os.path.dirname(target))
                    if there is None:
                        # Not a project path: only a Highway re-include of the file itself.
                        if target != path:
                            bad.append(f"{path}: includes {target}, which is in no module")
                        continue
                    checked += 1
                    if there != here and there not in ALLOWED[here]:
                        bad.append(f"{path}: {here} may not include {target} ({there})")
    for line in bad:
        print(line)
    print(f"{checked} includes checked, {len(bad)} outside the layers")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
