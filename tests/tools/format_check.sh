#!/usr/bin/env bash
# Every C++ source and header follows the checked-in .clang-format; prints the
# files that do not and how to fix them.
set -uo pipefail
cd "$1"
formatter=${CLANG_FORMAT:-clang-format}
bad=()
while IFS= read -r -d '' file; do
  "$formatter" --dry-run -Werror "$file" >/dev/null 2>&1 || bad+=("$file")
done < <(find core widgets app tests bench \( -name '*.h' -o -name '*.cpp' \) -print0 | sort -z)
if [ ${#bad[@]} -gt 0 ]; then
  printf 'not formatted: %s\n' "${bad[@]}"
  echo "fix with: clang-format -i ${bad[*]}"
  exit 1
fi
echo "all sources follow .clang-format"
