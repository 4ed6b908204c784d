#!/usr/bin/env python3
"""Fails when a file of lib/ includes a header of a layer above its own.

The layers, lowest first, are the directories of lib/ and the static libraries lib/CMakeLists.txt
builds from them: core, image, material, scene, manylight, integrator, study. A file may include
its own layer's headers and those of the layers below. Run by ctest (Layers.IncludesGoDown).

    python3 scripts/check_layers.py [LIB_DIR]
"""
import os
import re
import sys

LAYERS = ["core", "image", "material", "scene", "manylight", "integrator", "study"]
INCLUDE = re.compile(r'^\s*#\s*include\s+"([a-z_]+)/[^"]+"', re.M)


def main():
    lib = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lib")
    rank = {name: i for i, name in enumerate(LAYERS)}
    bad, files = [], 0
    for layer in sorted(os.listdir(lib)):
        d = os.path.join(lib, layer)
        if not os.path.isdir(d):
            continue
        if layer not in rank:
            bad.append("%s: a directory that is no layer (add it to LAYERS and lib/CMakeLists.txt)" % d)
            continue
        for name in sorted(os.listdir(d)):
            if not name.endswith((".h", ".cpp")):
                continue
            files += 1
            path = os.path.join(d, name)
            with open(path) as f:
                text = f.read()
            for m in INCLUDE.finditer(text):
                target = m.group(1)
                if target not in rank:
                    bad.append("%s: includes %s, which is no layer" % (path, m.group(0).strip()))
                elif rank[target] > rank[layer]:
                    line = text.count("\n", 0, m.start()) + 1
                    bad.append("%s:%d: %s includes %s, a layer above it" % (path, line, layer, target))
    for b in bad:
        print(b)
    print("check_layers: %d files, %d includes upwards" % (files, len(bad)))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
