#!/usr/bin/env bash
# Split-and-merge through the CLI (issue 9): two parts of one image merge into the same partial
# file, byte for byte, as the whole range rendered at once (same launch size; the part after the
# first is one launch, see README "Render farms and several devices"); overlapping parts are an
# error naming both files.
set -u
clpt=$1 out=$2 device=$3
mkdir -p "$out"
rm -f "$out"/pm_*.exr "$out"/pm_*.png
common=(--width 24 --height 16 --seed 9 --samples-per-launch 2 --device "$device" --quiet)
fail() { echo "FAIL: $*"; exit 1; }
"$clpt" render "${common[@]}" --samples-from 0 --samples-to 4 --partial "$out/pm_a.part.exr" || fail "part a"
"$clpt" render "${common[@]}" --samples-from 4 --samples-to 6 --partial "$out/pm_b.part.exr" || fail "part b"
"$clpt" render "${common[@]}" --samples-to 6 --partial "$out/pm_whole.part.exr" || fail "whole"
"$clpt" merge "$out/pm_b.part.exr" "$out/pm_a.part.exr" -o "$out/pm_merged.part.exr" || fail "merge"
cmp "$out/pm_merged.part.exr" "$out/pm_whole.part.exr" || fail "merged parts differ from the whole"
"$clpt" merge "$out/pm_a.part.exr" "$out/pm_b.part.exr" -o "$out/pm_merged.png" --tonemap agx || fail "merge to png"
[ -s "$out/pm_merged.png" ] || fail "pm_merged.png not written"
msg=$("$clpt" merge "$out/pm_a.part.exr" "$out/pm_whole.part.exr" -o "$out/pm_x.png" 2>&1)
rc=$?
echo "$msg"
[ "$rc" -eq 1 ] || fail "overlapping parts: exit $rc, expected 1"
[[ "$msg" == *pm_a.part.exr*pm_whole.part.exr*overlap* ]] || fail "overlap message does not name both files"
echo "ok: merged parts equal the whole; overlap refused"
