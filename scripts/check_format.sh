#!/usr/bin/env bash
# Fails when any tracked C/C++ file differs from what clang-format (with the project's .clang-format) makes of it.
set -euo pipefail
clang_format=${1:-clang-format}
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files -- '*.h' '*.hpp' '*.cpp' '*.cc' '*.c' 2>/dev/null || true)
if [[ ${#files[@]} -eq 0 ]]; then
  # Not a git checkout (a source tarball): check every source file instead.
  mapfile -t files < <(find core tests bench -name '*.h' -o -name '*.cpp' | sort)
fi
"$clang_format" --dry-run -Werror --style=file "${files[@]}"
echo "format: ${#files[@]} files match .clang-format"
