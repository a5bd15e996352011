#!/usr/bin/env bash
# Print the path of a Python >= 3.12 interpreter, or fail with one clear line.
# Looks at $PYTHON, then python3.12/python3.13/python3 on PATH, then pyenv's versions
# (3.12 first: the version lerobot 0.6 and its wheels are tested with).
set -u
candidates=()
[ -n "${PYTHON:-}" ] && candidates+=("$PYTHON")
for name in python3.12 python3.13 python3; do
  p=$(command -v "$name" 2>/dev/null) && candidates+=("$p")
done
for root in "${PYENV_ROOT:-${HOME:-/root}/.pyenv}/versions" "${HOME:-/root}/.pyenv/versions"; do
  [ -d "$root" ] || continue
  for d in $(ls -1 "$root" 2>/dev/null | grep -E "^3\.12\." | sort -rV) $(ls -1 "$root" 2>/dev/null | grep -E "^3\.1[3-9]\." | sort -V); do
    [ -x "$root/$d/bin/python" ] && candidates+=("$root/$d/bin/python")
  done
done
for p in /usr/bin/python3.13 /usr/bin/python3.12 /usr/local/bin/python3.13 /usr/local/bin/python3.12; do
  [ -x "$p" ] && candidates+=("$p")
done
for p in "${candidates[@]}"; do
  if "$p" -c 'import sys, venv; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then
    echo "$p"
    exit 0
  fi
done
echo "error: no Python >= 3.12 found (looked at \$PYTHON, PATH and pyenv); install one, or set PYTHON=/path/to/python3.12" >&2
exit 1
