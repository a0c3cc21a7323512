#!/usr/bin/env bash
# SIGINT during a long render: clpt must finish the launch in flight, write what it has, exit 130.
set -u
clpt=$1 out=$2 device=$3
rm -f "$out"
"$clpt" render -o "$out" --spp 1000000 --width 64 --height 64 --device "$device" --quiet &
pid=$!
# Wait until it renders (the kernel may need compiling first), then interrupt.
sleep 8
kill -INT "$pid"
wait "$pid"
rc=$?
echo "exit code $rc"
[ "$rc" -eq 130 ] || { echo "expected exit code 130"; exit 1; }
[ -s "$out" ] || { echo "$out was not written"; exit 1; }
echo "ok: interrupted render wrote $out"
