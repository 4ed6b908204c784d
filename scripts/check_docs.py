#!/usr/bin/env python3
"""Fails when the docs drift from the code: an option that a command's `--help` prints but
docs/cli.md does not name, or a relative link in README.md, docs/ or tests/README.md that does
not resolve inside the repository. Run by ctest (Docs.MatchTheCode).

    python3 scripts/check_docs.py VSLCUTS_BINARY [REPO_DIR]
"""
import os
import re
import subprocess
import sys

COMMANDS = ["render", "compare", "study", "info"]
OPTION = re.compile(r"^\s+(?:-\w,)?(--[a-z][a-z0-9-]*)", re.M)
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def main():
    cli = sys.argv[1]
    repo = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    problems = []
    with open(os.path.join(repo, "docs", "cli.md"), encoding="utf-8") as f:
        reference = f.read()
    for cmd in COMMANDS:
        out = subprocess.run([cli, cmd, "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True).stdout
        for opt in sorted(set(OPTION.findall(out))):
            if opt == "--help":
                continue
            if not re.search(r"(`|, )" + re.escape(opt) + r"[ `=\\|]", reference):
                problems.append("docs/cli.md: `%s %s` is in --help but not documented" % (cmd, opt))
    pages = [os.path.join(repo, "README.md"), os.path.join(repo, "tests", "README.md")]
    for root, _, files in os.walk(os.path.join(repo, "docs")):
        pages += [os.path.join(root, n) for n in files if n.endswith(".md")]
    for page in pages:
        with open(page, encoding="utf-8") as f:
            text = f.read()
        for target in LINK.findall(text):
            if re.match(r"[a-z]+:", target):
                continue  # a URL
            path = os.path.normpath(os.path.join(os.path.dirname(page), target))
            if not os.path.exists(path):
                problems.append("%s: link to %s does not resolve" % (os.path.relpath(page, repo), target))
            elif not os.path.realpath(path).startswith(os.path.realpath(repo)):
                problems.append("%s: link to %s leaves the repository" % (os.path.relpath(page, repo), target))
    for p in problems:
        print(p)
    print("check_docs: %d problems" % len(problems))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
