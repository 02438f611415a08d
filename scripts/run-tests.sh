#!/usr/bin/env bash
# Run every test. pytest's exit 5 (no tests collected) is a failure here, not a success.
set -uo pipefail
py=${1:-.venv/bin/python}
shift || true
"$py" -m pytest -q tests "$@"
rc=$?
if [ "$rc" = 5 ]; then
    echo "run-tests: pytest collected no tests: failing" >&2
    exit 1
fi
exit "$rc"
