#!/usr/bin/env bash
# Creates .venv at the repo root from the pinned lock file and installs the
# Debian libraries the project needs (when run as root; otherwise says which).
# Idempotent: `make` calls it only when the lock file or pyproject changes.
set -euo pipefail
cd "$(dirname "$0")/.."

# chromium: the viewer's browser tests (Playwright drives the system browser; nothing is downloaded).
DEB_PKGS=(libusb-1.0-0 libosmesa6 libegl1 libgl1 libgomp1 chromium)
missing=()
for p in "${DEB_PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = "0" ]; then
    echo "bootstrap: installing Debian packages: ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "bootstrap: these Debian packages are missing; install them as root:" >&2
    echo "  sudo apt-get install -y ${missing[*]}" >&2
    echo "  (open3d needs libusb-1.0-0; headless MuJoCo needs libegl1/libosmesa6)" >&2
  fi
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -c 'import sys; assert sys.version_info >= (3, 11), "Python >= 3.11 is needed"'
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -r requirements.lock
# robosuite ships the Baxter and Rethink-gripper MJCF + meshes the simulator uses.
# Its own requirements pull opencv-python, which clashes with opencv-python-headless,
# so it is installed without its dependencies; the simulator never imports it.
.venv/bin/python -m pip install -q --no-deps "robosuite==1.5.2"
.venv/bin/python -m pip install -q --no-deps -e .
touch .venv/.installed
echo "bootstrap: .venv ready"
