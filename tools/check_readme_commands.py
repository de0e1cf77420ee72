#!/usr/bin/env python3
"""The README's two set-up commands are what they say: both begin with the project's own
installer, the first renders the canonical scene, and the second is exactly the command
`.ci/run` runs.

    tools/check_readme_commands.py     # exit 1 and say what differs (ctest runs this)
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read().splitlines()
    commands = [l.strip() for l in readme if l.startswith("    ./tools/install_deps.sh")]
    ci = [l.strip() for l in open(os.path.join(ROOT, ".ci", "run"), encoding="utf-8")
          if l.startswith("./tools/install_deps.sh")]
    problems = []
    if len(commands) != 2:
        problems.append(f"README.md: {len(commands)} set-up commands, expected 2")
    elif "render scenes/ellipsoids.json" not in commands[0]:
        problems.append("README.md: the first command does not render the canonical scene")
    if len(ci) != 1:
        problems.append(f".ci/run: {len(ci)} commands beginning with the installer, expected 1")
    elif len(commands) == 2 and commands[1] != ci[0]:
        problems.append(f"README.md's test command\n  {commands[1]}\nis not .ci/run's\n  {ci[0]}")
    for p in problems:
        print(p)
    print("the README's commands match .ci/run" if not problems else "mismatch")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
