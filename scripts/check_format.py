#!/usr/bin/env python3
"""Checks that every C++ file of the project is formatted by the committed .clang-format.

  scripts/check_format.py CLANG_FORMAT ROOT        # lists the files that differ, exits 1 if any
  scripts/check_format.py CLANG_FORMAT ROOT --fix  # formats them in place

The files are the .cpp and .h files under lib/, cli/, bench/, tests/ and python/ (third-party
code is not kept in the tree)."""
import os
import subprocess
import sys

DIRS = ("lib", "cli", "bench", "tests", "python")


def sources(root):
    for d in DIRS:
        for base, _, files in os.walk(os.path.join(root, d)):
            for f in sorted(files):
                if f.endswith((".cpp", ".h")):
                    yield os.path.join(base, f)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    tool, root, fix = sys.argv[1], sys.argv[2], "--fix" in sys.argv[3:]
    style = "--style=file:" + os.path.join(root, ".clang-format")
    bad = []
    for path in sources(root):
        if fix:
            subprocess.run([tool, style, "-i", path], check=True)
            continue
        r = subprocess.run([tool, style, "--dry-run", "-Werror", path], capture_output=True, text=True)
        if r.returncode != 0:
            bad.append(os.path.relpath(path, root))
    if bad:
        print("%d files are not formatted by .clang-format (scripts/check_format.py %s %s --fix):"
              % (len(bad), tool, root))
        for b in bad:
            print("  " + b)
        return 1
    if not fix:
        print("every C++ file is formatted by .clang-format")
    return 0


if __name__ == "__main__":
    sys.exit(main())
