#!/bin/sh
# Installs what the firmware example and tests/test_firmware.py need, if missing (Debian/Ubuntu, root or sudo):
#   arm-none-eabi-gcc + newlib (rdimon semihosting)  gcc-arm-none-eabi libnewlib-arm-none-eabi
#   qemu-system-arm (mps2-an386 Cortex-M4F, mps2-an500 Cortex-M7)  qemu-system-arm
# Usage: scripts/install-arm-toolchain.sh    (exit 0 when everything is there afterwards)
set -eu

missing=""
command -v arm-none-eabi-gcc >/dev/null 2>&1 || missing="$missing gcc-arm-none-eabi"
# newlib: the rdimon specs file ships with libnewlib-arm-none-eabi
if command -v arm-none-eabi-gcc >/dev/null 2>&1; then
    spec=$(arm-none-eabi-gcc -print-file-name=rdimon.specs)
    [ -f "$spec" ] || missing="$missing libnewlib-arm-none-eabi"
else
    missing="$missing libnewlib-arm-none-eabi"
fi
command -v qemu-system-arm >/dev/null 2>&1 || missing="$missing qemu-system-arm"

if [ -z "$missing" ]; then
    echo "install-arm-toolchain: arm-none-eabi-gcc, newlib and qemu-system-arm are installed"
    exit 0
fi

echo "install-arm-toolchain: installing$missing"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
        echo "install-arm-toolchain: need root (or sudo) to apt-get install$missing" >&2
        exit 1
    fi
fi
export DEBIAN_FRONTEND=noninteractive
# shellcheck disable=SC2086
if ! $SUDO apt-get install -y --no-install-recommends $missing; then
    $SUDO apt-get update
    # shellcheck disable=SC2086
    $SUDO apt-get install -y --no-install-recommends $missing
fi
command -v arm-none-eabi-gcc >/dev/null 2>&1 && command -v qemu-system-arm >/dev/null 2>&1
echo "install-arm-toolchain: done"
