#!/usr/bin/env bash
# One-time set-up: system libraries open3d needs, a .venv at the repository root,
# and lightsq installed into it in editable mode. Safe to rerun.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
# open3d's Python module links against libusb at import time.
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || need_apt+=(libusb-1.0-0)
ldconfig -p 2>/dev/null | grep -q 'libgomp.so.1' || need_apt+=(libgomp1)
# open3d's offscreen renderer (preview.png, the bench's contact sheet): software Vulkan.
ldconfig -p 2>/dev/null | grep -q 'libvulkan.so.1' || need_apt+=(libvulkan1)
ls /usr/share/vulkan/icd.d/lvp_icd.*.json >/dev/null 2>&1 || need_apt+=(mesa-vulkan-drivers)
# The viewer's browser tests (tests/viewer/test_browser.py): Debian's chromium, driven by
# Playwright through executable_path, so Playwright never downloads a browser of its own.
[ -x /usr/bin/chromium ] || need_apt+=(chromium)
if [ ${#need_apt[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ]; then
        echo "setup: installing system packages: ${need_apt[*]}"
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
    else
        echo "setup: please install these system packages first: ${need_apt[*]}" >&2
        exit 1
    fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
if ! .venv/bin/python -m pip install -q -e '.[test,bench,ray,slurm,coacd,physics]' >.venv/pip.log 2>&1; then
    grep -v '^WARNING: Location' .venv/pip.log >&2
    echo "setup: pip install failed (full log: .venv/pip.log)" >&2
    exit 1
fi
# Compile the numba kernels now, once per machine (cached beside the modules), so neither the
# first run nor each test worker waits for them: the sample through the two pipelines that
# use them all, side by side, on a small grid.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
pids=()
for pipeline in lightsq mps; do
    .venv/bin/lightsq pipeline=$pipeline stage.voxelize.resolution=24 preview=false quiet=true \
        hydra.run.dir="$scratch/$pipeline" >"$scratch/$pipeline.log" 2>&1 &
    pids+=($!)
done
for i in "${!pids[@]}"; do
    if ! wait "${pids[$i]}"; then
        kill "${pids[@]}" 2>/dev/null; wait 2>/dev/null
        cat "$scratch"/*.log >&2
        echo "setup: the first run of the installed package failed" >&2
        exit 1
    fi
done
touch .venv/.installed
