#!/usr/bin/env bash
# Compiles one-line files against core's layer views: data may include render
# (below it) but not eval (above it), and util nothing but itself.
set -uo pipefail
compiler=$1 views=$2
status=0
compiles() {  # LAYER HEADER
  echo "#include \"$2\"" | "$compiler" -std=c++17 -fsyntax-only -x c++ "-I$views/$1" $(pkg-config --cflags eigen3) - 2>/dev/null
}
expect() {  # yes|no LAYER HEADER
  if compiles "$2" "$3"; then got=yes; else got=no; fi
  if [ "$got" = "$1" ]; then echo "ok: $2 including $3 compiles: $got"; else echo "FAIL: $2 including $3 compiles: $got, expected $1"; status=1; fi
}
expect yes data render/image.h
expect no data eval/evaluation.h
expect no data observe/observer.h
expect yes util util/seeded_random.h
expect no util geometry/se3.h
expect no robot eval/episode_runner.h
expect yes eval robot/camera_carrier.h
exit $status
