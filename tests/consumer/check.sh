#!/usr/bin/env bash
# ctest Install.Consumer: `cmake --install` of the build into a fresh prefix, then a C++ program
# built against it with find_package(vslcuts) (tests/consumer), run; its image's mean must
# match the CLI's render of the same scene.
#     tests/consumer/check.sh BUILD_DIR VSLCUTS_CLI
set -euo pipefail
build="$1" cli="$2"
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cmake -S "$here" -B "$tmp/build" -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$tmp/build" >/dev/null
got="$("$tmp/build/consumer")"
"$cli" render builtin:cornell_box --method pt --width 8 --height 8 --spp 4 -q --no-png -o "$tmp/cli.exr" --stats "$tmp/s.json"
want="$(/usr/bin/python3 -c "import json,sys; print('mean luminance %.6f' % json.load(open(sys.argv[1]))['mean_luminance'])" "$tmp/s.json")"
echo "consumer: $got; CLI: $want"
[ "$got" = "$want" ]
