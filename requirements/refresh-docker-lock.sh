#!/usr/bin/env bash
# Refresh requirements/docker.lock: exact versions with hashes for the Docker image, made by
# pip-compile (pip-tools) from pyproject.toml's dependencies and the build backend
# (requirements/docker-build.in) and the explorer extra, resolved for Python 3.11 (the image's python:3.11-slim).
#   bash requirements/refresh-docker-lock.sh            # keep pins, add what is missing
#   bash requirements/refresh-docker-lock.sh --upgrade  # newest versions the ranges allow
# Run it with a Python 3.11; it makes its own venv for pip-tools and reads PyPI only (no pip
# configuration, local wheel folders or mirrors of this machine go into the lock).
set -euo pipefail
cd "$(dirname "$0")/.."
tools="${TMPDIR:-/tmp}/scalejam-pip-tools"
python3 -c 'import sys; assert sys.version_info[:2] == (3, 11), "run with Python 3.11"'
[ -x "$tools/bin/pip-compile" ] || {
  python3 -m venv "$tools"
  env -u PIP_FIND_LINKS PIP_CONFIG_FILE=/dev/null "$tools/bin/pip" install -q --isolated \
    --index-url https://pypi.org/simple pip-tools
}
env -u PIP_FIND_LINKS -u PIP_INDEX_URL -u PIP_EXTRA_INDEX_URL PIP_CONFIG_FILE=/dev/null \
  CUSTOM_COMPILE_COMMAND="bash requirements/refresh-docker-lock.sh" "$tools/bin/pip-compile" --quiet --generate-hashes --allow-unsafe --strip-extras --extra explorer \
  --index-url https://pypi.org/simple --no-emit-index-url --no-emit-find-links \
  --pip-args "--isolated" \
  -o requirements/docker.lock "$@" pyproject.toml requirements/docker-build.in
