#!/usr/bin/env python3
"""Core's variables and parameters have names of two characters or more, but for
loop variables: clang-tidy's readability-identifier-length, configured in the
checked-in .clang-tidy, over every core source in the compile database.

usage: name_length_check.py CLANG_TIDY SOURCE_DIR BUILD_DIR
Before it checks core, it checks that the rule flags a one-letter local and
lets loop variables through, so a broken configuration cannot pass silently.
"""
import concurrent.futures
import json
import os
import re
import subprocess
import sys
import tempfile

WARNING = re.compile(r"^(\S+?):(\d+):(\d+): warning: (?:variable|parameter|loop variable) name '(\w+)' is too short")


def tidy(clang_tidy, config, args):
    result = subprocess.run([clang_tidy, "--quiet", "--config-file=" + config] + args,
                            capture_output=True, text=True)
    return [m.groups() for m in map(WARNING.match, result.stdout.splitlines()) if m]


def is_range_for_variable(path, line, name):
    with open(path, encoding="utf-8") as source:
        text = source.read().split("\n")[int(line) - 1]
    return re.search(r"\bfor\s*\(.*\b%s\s*:(?!:)" % re.escape(name), text) is not None


def findings(clang_tidy, config, args, views, source_dir):
    out = set()
    for path, line, column, name in tidy(clang_tidy, config, args):
        path = os.path.normpath(path)
        if path.startswith(views):  # a header seen through its layer view (core/CMakeLists.txt)
            path = os.path.join(source_dir, "core", path[len(views):].split(os.sep, 1)[1])
        if not is_range_for_variable(path, line, name):
            out.add((os.path.relpath(path, source_dir), int(line), int(column), name))
    return out


def self_test(clang_tidy, config):
    sample = ("int sum(const int* values, int n) {\n"
              "  int total = 0;\n"
              "  for (int i = 0; i < n; ++i) total += values[i];\n"
              "  return total;\n"
              "}\n"
              "int first(const int (&values)[3]) {\n"
              "  for (int v : values) return v;\n"
              "  const int z = 0;\n"
              "  return z;\n"
              "}\n")
    with tempfile.TemporaryDirectory() as scratch:
        path = os.path.join(scratch, "sample.cpp")
        with open(path, "w", encoding="utf-8") as out:
            out.write(sample)
        found = findings(clang_tidy, config, [path, "--", "-std=c++17"], "/nonexistent", scratch)
    names = sorted(name for _, _, _, name in found)
    if names != ["n", "z"]:
        print("the name rule does not work as configured: expected n and z flagged, got %s" % names)
        return False
    return True


def main():
    clang_tidy, source_dir, build_dir = sys.argv[1:4]
    source_dir, build_dir = os.path.abspath(source_dir), os.path.abspath(build_dir)
    config = os.path.join(source_dir, ".clang-tidy")
    if not self_test(clang_tidy, config):
        return 1
    database = os.path.join(build_dir, "compile_commands.json")
    if not os.path.exists(database):
        print(database + ": missing (configure with CMAKE_EXPORT_COMPILE_COMMANDS, as CMakeLists.txt does)")
        return 1
    core = os.path.join(source_dir, "core") + os.sep
    with open(database, encoding="utf-8") as entries:
        files = sorted({e["file"] for e in json.load(entries) if os.path.abspath(e["file"]).startswith(core)})
    views = os.path.join(build_dir, "core", "layer_views") + os.sep
    header_filter = "^(%s|%s)" % (re.escape(core), re.escape(views))
    found = set()
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        jobs = [pool.submit(findings, clang_tidy, config, ["-p", build_dir, "--header-filter=" + header_filter, f],
                            views, source_dir) for f in files]
        for job in jobs:
            found |= job.result()
    for path, line, column, name in sorted(found):
        print("%s:%d:%d: '%s' is one letter; name what it holds" % (path, line, column, name))
    print("%d core sources checked, %d short names" % (len(files), len(found)))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
