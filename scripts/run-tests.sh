#!/usr/bin/env bash
# Run every test, with one line per test file (scripts/pytest_per_file.py: counts, time, the overall
# count and an estimate of the time left) instead of a dot per test; pytest's summary at the end.
# pytest's exit 5 (no tests collected) is a failure here, not a success.
set -uo pipefail
py=${1:-.venv/bin/python}
shift || true
PYTHONPATH="$(dirname "$0")${PYTHONPATH:+:$PYTHONPATH}" "$py" -m pytest -q -p pytest_per_file tests "$@"
rc=$?
if [ "$rc" = 5 ]; then
    echo "run-tests: pytest collected no tests: failing" >&2
    exit 1
fi
exit "$rc"
