#!/usr/bin/env bash
# The pre-submission check: clone HEAD into a temporary directory, run the README's demo command
# and then .ci/run there, exactly as written, print each exit code and wall time, and delete the
# clone whatever happens (its two virtual envs take about 2 GB; clones left behind once filled the
# shared disk and failed CI with "No space left on device").
#
# Usage: scripts/fresh_clone_check.sh [--no-demo] [--keep]
#   --no-demo  skip the README demo command (runs only .ci/run)
#   --keep     keep the clone (prints where it is; delete it yourself)
set -uo pipefail
top=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
demo=1
keep=0
for arg in "$@"; do
  case "$arg" in
    --no-demo) demo=0 ;;
    --keep) keep=1 ;;
    *) echo "unknown option '$arg': valid are --no-demo and --keep" >&2; exit 2 ;;
  esac
done

work=$(mktemp -d "${TMPDIR:-/tmp}/pivotgait-fresh.XXXXXX")
if [ "$keep" = 0 ]; then
  trap 'rm -rf "$work"' EXIT
fi
git clone --quiet "$top" "$work/fresh"
cd "$work/fresh" || exit 1
echo "clone of $(git rev-parse --short HEAD) in $work/fresh; free disk: $(df -h . | awk 'NR == 2 {print $4}')"

status=0
run() {  # run NAME COMMAND...: time one step, log its output, report its exit code
  local name=$1; shift
  local start=$SECONDS
  "$@" >"$work/$name.log" 2>&1
  local rc=$?
  echo "$name: rc $rc in $((SECONDS - start)) s (its summary lines:)"
  grep -E '^=+ .*(passed|failed|error).* =+$|^[0-9]+ passed|^free disk|^compiled kernels|^Success: |^All checks|^Found [0-9]+ error|^demo written|rror' \
    "$work/$name.log" | tail -n 12 | sed 's/^/    /'
  [ "$rc" = 0 ] || status=1
}

if [ "$demo" = 1 ]; then
  # The README's first command, read from the README itself so that the two cannot drift.
  demo_cmd=$(grep -m1 -E '^python3 -m venv \.venv && .*pivotgait demo' README.md)
  run demo bash -c "$demo_cmd"
  rm -rf .venv pivotgait-demo  # .ci/run builds its own environment from scratch
fi
run ci bash .ci/run
[ "$keep" = 1 ] && echo "kept: $work"
exit "$status"
