#!/usr/bin/env python3
"""Every relative link and image in README.md and docs/*.md resolves to a file inside the
repository, and none leaves it; links to the web are left alone.

    tools/check_links.py     # exit 1 and name each broken link (ctest runs this)
"""
import glob
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def main():
    pages = [os.path.join(ROOT, "README.md")] + sorted(
        glob.glob(os.path.join(ROOT, "docs", "**", "*.md"), recursive=True))
    bad, checked = [], 0
    for page in pages:
        text = open(page, encoding="utf-8").read()
        # Code blocks and inline code are not links.
        text = re.sub(r"```.*?```", "", text, flags=re.S)
        text = re.sub(r"`[^`\n]*`", "", text)
        for target in LINK.findall(text):
            if re.match(r"^[a-z]+://|^mailto:|^#", target):
                continue
            checked += 1
            path = os.path.normpath(os.path.join(os.path.dirname(page), target.split("#")[0]))
            where = os.path.relpath(page, ROOT)
            if os.path.relpath(path, ROOT).startswith(".."):
                bad.append(f"{where}: {target} leaves the repository")
            elif not os.path.exists(path):
                bad.append(f"{where}: {target} does not exist")
    for b in bad:
        print(b)
    print(f"{checked} relative links in {len(pages)} pages, {len(bad)} broken")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
