#!/usr/bin/env python3
"""Code excerpts in the docs, pulled from the sources so they never go stale.

A source marks an excerpt with two comment lines, `// [doc:NAME]` and `// [/doc:NAME]`; a
Markdown file quotes it as

    <!-- excerpt: path/to/source.cpp NAME -->
    ```cpp
    ...the lines between the markers, dedented...
    ```

    tools/doc_excerpts.py --check     # exit 1 and name every excerpt that differs (ctest runs this)
    tools/doc_excerpts.py --update    # rewrite the excerpts from the sources
"""
import argparse
import glob
import os
import re
import sys
import textwrap

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
BLOCK = re.compile(r"<!-- excerpt: (\S+) (\S+) -->\n```cpp\n(.*?)```", re.S)


def extract(path, name):
    with open(os.path.join(ROOT, path)) as f:
        lines = f.read().split("\n")
    begin = [i for i, l in enumerate(lines) if l.strip() == f"// [doc:{name}]"]
    end = [i for i, l in enumerate(lines) if l.strip() == f"// [/doc:{name}]"]
    if len(begin) != 1 or len(end) != 1 or end[0] <= begin[0]:
        raise SystemExit(f"{path}: no single [doc:{name}] ... [/doc:{name}] pair")
    return textwrap.dedent("\n".join(lines[begin[0] + 1:end[0]])) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true")
    mode.add_argument("--update", action="store_true")
    args = ap.parse_args()
    docs = sorted(glob.glob(os.path.join(ROOT, "docs", "*.md"))) + [os.path.join(ROOT, "README.md")]
    stale, count = [], 0
    for doc in docs:
        with open(doc) as f:
            text = f.read()

        def replace(m):
            nonlocal count
            count += 1
            want = extract(m.group(1), m.group(2))
            if m.group(3) != want:
                stale.append(f"{os.path.relpath(doc, ROOT)}: excerpt {m.group(1)} {m.group(2)}")
            return f"<!-- excerpt: {m.group(1)} {m.group(2)} -->\n```cpp\n{want}```"

        new = BLOCK.sub(replace, text)
        if args.update and new != text:
            with open(doc, "w") as f:
                f.write(new)
    if args.check and stale:
        print("stale excerpts (run tools/doc_excerpts.py --update):\n  " + "\n  ".join(stale))
        return 1
    print(f"{count} excerpts {'checked' if args.check else 'written'}, {len(stale)} "
          f"{'stale' if args.check else 'updated'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
