#!/usr/bin/env bash
# SIGINT during a long render: clpt must finish the launch in flight, write what it has, exit 130.
set -u
clpt=$1 out=$2 device=$3
rm -f "$out"
"$clpt" render -o "$out" --spp 1000000 --width 64 --height 64 --device "$device" --quiet &
pid=$!
# Interrupt once it renders. A background job of a non-interactive shell starts with SIGINT ignored
# until clpt installs its handler (after loading and building the kernel), so a signal sent too early
# is lost: repeat it every 2 s until clpt exits (at most 60 s).
sleep 4
for _ in $(seq 30); do
  kill -INT "$pid" 2>/dev/null || break
  sleep 2
  kill -0 "$pid" 2>/dev/null || break
done
wait "$pid"
rc=$?
echo "exit code $rc"
[ "$rc" -eq 130 ] || { echo "expected exit code 130"; exit 1; }
[ -s "$out" ] || { echo "$out was not written"; exit 1; }
echo "ok: interrupted render wrote $out"
