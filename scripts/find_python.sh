#!/usr/bin/env bash
# Print the path of a Python >= 3.12 that actually runs, or exit 1 with advice.
# Order: $PYTHON, python3.13, python3.12, python3 (if new enough), then pyenv-installed versions.
set -u
ok() { "$1" -c 'import sys, venv; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1; }
for cand in "${PYTHON:-}" python3.13 python3.12 python3; do
    [ -n "$cand" ] || continue
    path=$(command -v "$cand" 2>/dev/null) || continue
    if ok "$path"; then echo "$path"; exit 0; fi
done
root=$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")
for dir in $(ls -d "$root"/versions/3.1[2-9]* "$root"/versions/3.[2-9]* 2>/dev/null | sort -Vr); do
    if ok "$dir/bin/python3"; then echo "$dir/bin/python3"; exit 0; fi
done
cat >&2 <<MSG
error: no Python >= 3.12 found (tried \$PYTHON, python3.13, python3.12, python3, pyenv versions).
Install one, e.g. 'pyenv install 3.12' or 'apt-get install python3.13 python3.13-venv',
or point to it with: make setup PYTHON=/path/to/python3.12
MSG
exit 1
