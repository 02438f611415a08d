#!/usr/bin/env bash
# Create the project venv and install slipest (editable) with its test extras.
# On a fresh Debian machine python3 may lack the venv module: as root, install it with apt-get.
set -euo pipefail
python=${1:-python3}
venv=${2:-.venv}
if ! "$python" -m venv --help >/dev/null 2>&1 || ! "$python" -c "import ensurepip" >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "setup: installing python3-venv with apt-get" >&2
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
    else
        echo "setup: $python has no venv module; install python3-venv (apt-get install python3-venv)" >&2
        exit 1
    fi
fi
if [ ! -x "$venv/bin/python" ]; then
    echo "setup: [1/3] creating the venv $venv" >&2
    "$python" -m venv "$venv"
fi
echo "setup: [2/3] upgrading pip" >&2
"$venv/bin/python" -m pip install -q --upgrade pip
# pip's own lines and progress bars: the first install downloads about 300 MB (casadi, matplotlib, ...)
echo "setup: [3/3] installing slipest (editable) with its test and docs extras: about 2 minutes the first time" >&2
PYTHONUNBUFFERED=1 "$venv/bin/python" -m pip install --progress-bar on -e ".[test,docs]" \
    | { grep --line-buffered -v "^Requirement already satisfied" || true; }
echo "setup: $venv ready" >&2
