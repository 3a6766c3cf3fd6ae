# Source me: puts the bench's virtual environment, the colcon install and
# the bench executables (plant_node, controller_node, recorder,
# hyst_experiment, ...) on PATH.  Run ros2_ws/setup.sh (or `make setup`) first.
_hyst_ws="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -f "$_hyst_ws/install/setup.bash" ]; then
  echo "hyst bench: $_hyst_ws/install is missing; run ros2_ws/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_hyst_ws/.venv/bin/activate"
# shellcheck disable=SC1091
source "$_hyst_ws/install/setup.bash"
for _hyst_pkg in "$_hyst_ws"/install/*/; do
  _hyst_name="$(basename "$_hyst_pkg")"
  [ -d "$_hyst_pkg/lib/$_hyst_name" ] && PATH="$_hyst_pkg/lib/$_hyst_name:$PATH"
done
export PATH
export HYST_BENCH_ROOT="$(dirname "$_hyst_ws")"
# The bench's Fast DDS defaults (hyst_common/domains.py says why): UDP only,
# and its XML profile (4 MiB sockets, 20 ms heartbeat); set either before
# sourcing to override. The bench's nodes set the same defaults themselves.
export FASTDDS_BUILTIN_TRANSPORTS="${FASTDDS_BUILTIN_TRANSPORTS:-UDPv4}"
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$HYST_BENCH_ROOT/src/hyst_common/hyst_common/fastdds_bench.xml}"
# The compiled kernels' cache base (hyst_common/jit.py), inside the workspace
# unless set before sourcing: the kernels use its subfolder named by the
# digest of their source; ros2_ws/setup.sh fills it.
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$_hyst_ws/.numba_cache}"
unset _hyst_ws _hyst_pkg _hyst_name
