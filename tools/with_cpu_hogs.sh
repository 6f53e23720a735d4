#!/usr/bin/env bash
# Run a command while CPU-bound processes compete for the cores (a loaded machine).
#
#   tools/with_cpu_hogs.sh [-n N] CMD [ARGS...]     # default N = 2 (this machine's cores)
#
# Each hog is a busy loop that also ends by itself when this script is gone (it polls its
# parent pid), so no hog outlives the script, even one killed by SIGKILL. The command's exit
# code is the script's; the load average before and after is printed to stderr.
set -u
n=2
if [ "${1:-}" = "-n" ]; then n="$2"; shift 2; fi
[ $# -gt 0 ] || { echo "usage: $0 [-n N] CMD [ARGS...]" >&2; exit 2; }
case "$n" in ''|*[!0-9]*) echo "$0: -n takes a whole number of hogs, got '$n'" >&2; exit 2 ;; esac

hogs=()
stop_hogs() { [ ${#hogs[@]} -gt 0 ] && kill "${hogs[@]}" 2>/dev/null; wait "${hogs[@]}" 2>/dev/null; hogs=(); }
trap stop_hogs EXIT
trap 'stop_hogs; exit 130' INT
trap 'stop_hogs; exit 143' TERM
trap 'stop_hogs; exit 129' HUP

for _ in $(seq "$n"); do
  python3 -c 'import os
p = os.getppid()
while os.getppid() == p:
    pass' &
  hogs+=($!)
done
echo "[cpu-hogs] $n busy loops started (pids ${hogs[*]}); load: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
t0=$SECONDS
"$@"
rc=$?
echo "[cpu-hogs] command exited $rc after $((SECONDS - t0)) s; load: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
exit $rc
