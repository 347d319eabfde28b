#!/usr/bin/env bash
# Install the Debian packages named on the '# debian:' lines of environment.txt that are missing.
# As root it runs apt-get; otherwise it prints the command to run and carries on, so that a user
# with the packages already present never needs root.
set -euo pipefail
cd "$(dirname "$0")/.."
packages=$(sed -n 's/^# debian://p' environment.txt)
missing=()
for pkg in $packages; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]} == 0)); then
    exit 0
fi
if ! command -v apt-get >/dev/null; then
    echo "setup: not a Debian/Ubuntu system; make sure these are installed: ${missing[*]}" >&2
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "setup: missing system packages: ${missing[*]}" >&2
    echo "setup: run: sudo apt-get install -y ${missing[*]}" >&2
    exit 0
fi
echo "setup: installing system packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
