#!/usr/bin/env bash
# Set up the bench workspace: virtual environment, pinned requirements, colcon build.
#
# Idempotent and fast when nothing changed: the requirements are reinstalled
# only when requirements.txt changes, and colcon rebuilds only when a
# package's manifest, setup files, configs or launch files change (Python
# sources are symlinked, so edits to them need no rebuild).
#
# Environment: PYTHON (interpreter for the venv, default python3).
set -euo pipefail

ws="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$ws")"
venv="$ws/.venv"
python="${PYTHON:-python3}"

# One set-up at a time (parallel `make` runs share the venv and the install space).
exec 9>"$ws/.setup.lock"
flock 9

if [ ! -x "$venv/bin/python" ]; then
  echo "[setup] creating virtual environment $venv"
  "$python" -m venv "$venv"
fi

req_hash="$(sha256sum "$ws/requirements.txt" | cut -c1-32)"
if [ "$(cat "$ws/.stamp-requirements" 2>/dev/null || true)" != "$req_hash" ]; then
  echo "[setup] installing pinned requirements"
  # (this machine's pip config lists local mirrors that may be absent: drop that noise)
  "$venv/bin/python" -m pip install --quiet --upgrade pip 2> >(grep -v 'is ignored: it is neither' >&2)
  "$venv/bin/python" -m pip install --quiet -r "$ws/requirements.txt" \
    2> >(grep -v 'is ignored: it is neither' >&2)
  echo "$req_hash" > "$ws/.stamp-requirements"
fi

# What a symlinked colcon build depends on: manifests, setup files, data files.
build_inputs() {
  cd "$root/src"
  find . \( -name package.xml -o -name setup.py -o -name setup.cfg \
            -o -path '*/resource/*' -o -path '*/config/*' -o -path '*/launch/*' \
            -o -path '*/models/*' \) \
       -type f | LC_ALL=C sort | xargs sha256sum
}
src_hash="$(build_inputs | sha256sum | cut -c1-32)"
mkdir -p "$ws/log"
if [ "$(cat "$ws/.stamp-build" 2>/dev/null || true)" != "$src_hash" ] || [ ! -f "$ws/install/setup.bash" ]; then
  echo "[setup] colcon build"
  (
    cd "$ws"
    # shellcheck disable=SC1091
    source "$venv/bin/activate"
    colcon --log-base "$ws/log" build --symlink-install --base-paths "$root/src" \
      --build-base "$ws/build" --install-base "$ws/install" \
      --event-handlers console_cohesion- summary- > "$ws/log/last_setup_build.txt" 2>&1 \
      || { cat "$ws/log/last_setup_build.txt"; exit 1; }
  )
  echo "$src_hash" > "$ws/.stamp-build"
fi
# The compiled kernels: cached once here, so a first run pays no compilation;
# the cache folders of older kernel sources are removed (hyst_common/jit.py).
kernel_hash="$( (echo "$req_hash"; cd "$root/src" && find . -name '*.py' -type f | LC_ALL=C sort \
  | xargs sha256sum) | sha256sum | cut -c1-32)"
if [ "$(cat "$ws/.stamp-kernels" 2>/dev/null || true)" != "$kernel_hash" ]; then
  echo "[setup] compiling the kernels into the cache"
  (
    set +u
    # shellcheck disable=SC1091
    source "$ws/env.sh"
    python -m hyst_experiments.warm_kernels --prune
  )
  echo "$kernel_hash" > "$ws/.stamp-kernels"
fi
mkdir -p "$root/bags"
