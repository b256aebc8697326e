#!/usr/bin/env python3
"""No function in core is longer than a screen (DESIGN section 1): prints the
ones over the limit, longest first, and fails if there is any.

usage: function_length_check.py CORE_DIR [LIMIT]
"""
import pathlib
import re
import sys

HEADER = re.compile(r'\)\s*(const)?\s*(noexcept)?\s*(override)?\s*(->\s*[\w:<>, ]+)?\s*(:.*)?\{\s*$')
NOT_A_FUNCTION = re.compile(r'^\s*(namespace|class|struct|enum|union|if|for|while|switch|else|do|try|catch)\b')


def strip(line):
    """The line without string literals and comments, so their braces do not count."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])*'", "''", line)
    return line.split('//')[0]


def functions(path):
    """(length, first line, name) of each function defined at namespace or class level."""
    depth, opened, found = 0, [], []
    lines = path.read_text(encoding='utf-8').split('\n')
    for number, raw in enumerate(lines, 1):
        line = strip(raw)
        for i, ch in enumerate(line):
            if ch == '{':
                head = line[: i + 1]
                is_function = bool(HEADER.search(head)) and not NOT_A_FUNCTION.match(head)
                inside_function = any(kind for kind, _, _ in opened)
                opened.append((is_function and not inside_function, number, raw.strip()))
                depth += 1
            elif ch == '}' and opened:
                kind, start, text = opened.pop()
                depth -= 1
                if kind:
                    found.append((number - start + 1, start, text))
    return found


def main():
    core = pathlib.Path(sys.argv[1])
    limit = int(sys.argv[2]) if len(sys.argv) > 2 else 120
    over = []
    for path in sorted(core.rglob('*.cpp')) + sorted(core.rglob('*.h')):
        for length, start, text in functions(path):
            if length > limit:
                over.append((length, f'{path.relative_to(core.parent)}:{start}', text))
    for length, where, text in sorted(over, reverse=True):
        print(f'{length:5d} lines  {where}  {text}')
    if over:
        print(f'{len(over)} functions over {limit} lines: split them into named steps')
        return 1
    print(f'every function in {core} fits in {limit} lines')
    return 0


if __name__ == '__main__':
    sys.exit(main())
