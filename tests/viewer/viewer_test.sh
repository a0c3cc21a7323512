#!/usr/bin/env bash
# The viewer tests: `clpt view` in its scripted mode under Xvfb (Mesa llvmpipe for OpenGL), on the
# test device. Skips (exit 77) where xvfb-run is missing or no OpenGL 3.3 window can be opened.
#   viewer_test.sh TEST CLPT PNG_DIFF OUT_DIR DEVICE SOURCE_DIR
set -u
test=$1 clpt=$2 png_diff=$3 out=$4/$1 device=$5 src=$6
mkdir -p "$out" && cd "$out" && rm -f ./*.png ./*.log
xvfb=(xvfb-run -a -s "-screen 0 1280x1024x24")

skip() { echo "SKIP: $*"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }

# Runs `clpt view ARGS` under Xvfb; its log goes to view.log. Skips when no window can be opened.
view() {
  timeout -k 5 90 "${xvfb[@]}" "$clpt" view --device "$device" "$@" >view.log 2>&1
  local rc=$?
  cat view.log
  if [ $rc -eq 2 ] && grep -q "cannot open a window" view.log; then skip "no OpenGL 3.3 window under Xvfb"; fi
  if grep -q "xvfb-run: error" view.log; then skip "Xvfb did not start"; fi
  return $rc
}

# The samples= of the image lines in view.log, one a line, and the same with generation=.
samples() { sed -n 's/^image .*samples=\([0-9]*\).*generation=\([0-9]*\).*/\2 \1/p' view.log; }

command -v xvfb-run >/dev/null || skip "xvfb-run not found (apt-get install xvfb xauth)"

case $test in
  matches_render)
    # The window's pixels after reaching the sample limit equal `clpt render` of the same view,
    # size, seed and sample count. Both sum the same per-sample values in the same order when the
    # renders are split into launches alike; they may not be (batches differ), and float sums
    # rounded differently can move a pixel by one 8-bit step, so 1/255 is tolerated.
    "$clpt" render --device "$device" --width 96 --height 72 --spp 12 --seed 3 -o render.png --quiet ||
      fail "clpt render failed"
    view --size 96x72 --spp-limit 12 --seed 3 --frames 2 --screenshot view.png || fail "clpt view exited $?"
    "$png_diff" view.png render.png --tolerance 1 --size 96x72 || fail "the window does not show the render"
    ;;
  camera_move)
    view --size 128x96 --script "$src/camera_move.script" || fail "clpt view exited $?"
    # The HUD shows the sample count of the image on screen, which each image line logs.
    before=$(samples | awk '$1 == 0 {n = $2} END {print n + 0}')
    after=$(samples | awk '$1 > 0 {print $2; exit}')
    echo "samples before the move: $before, first image after it: $after"
    [ "$before" -ge 4 ] || fail "expected >= 4 samples before the move"
    [ -n "$after" ] && [ "$after" -lt "$before" ] || fail "the sample count did not drop after the move"
    grep -q "latency_ms=" view.log || fail "no input-to-image latency logged"
    "$png_diff" before.png after.png --expect-different --tolerance 8 || fail "the image did not change"
    grep -q "renderers_created=1 " view.log || fail "the camera move rebuilt the renderer"
    ;;
  resize)
    view --size 128x96 --script "$src/resize.script" || fail "clpt view exited $?"
    "$png_diff" resized.png resized.png --size 200x150 || fail "the screenshot after the resize is not 200x150"
    "$png_diff" resized_again.png resized_again.png --size 120x90 || fail "the second resize is not 120x90"
    grep -Eq "^image .*samples=([3-9]|[1-9][0-9]+) size=120x90" view.log || fail "no converging image at 120x90"
    grep -q "renderers_created=1 " view.log || fail "a resize rebuilt the renderer"
    ;;
  robustness)
    head -c 3000 "$src/../data/cornell_box.glb" >truncated.glb
    view --size 128x96 --script "$src/robustness.script" || fail "clpt view did not exit 0 (closed mid-batch)"
    grep -q "cannot load" view.log || fail "the failed load was not reported"
    grep -Eq "^image .*samples=([3-9]|[1-9][0-9]+)" view.log || fail "rendering stopped after the failed load"
    ;;
  hdri)
    # The scene is lit by its sun (and the background); the HDRI comes by script, then its
    # strength, rotation and the sun's angular diameter. The window must show `clpt render` with
    # the same options.
    cp "$src/../data/scenes/hdri_spot.exr" .
    scene=$src/../data/scenes/sun_only.gltf
    "$clpt" render "$scene" --device "$device" --width 96 --height 72 --spp 8 --seed 3 --hdri hdri_spot.exr \
      --hdri-strength 2.5 --hdri-rotation 40 --sun-angle 10 -o render.png --quiet || fail "clpt render failed"
    view "$scene" --size 96x72 --spp-limit 8 --seed 3 --script "$src/hdri.script" --screenshot view.png ||
      fail "clpt view exited $?"
    "$png_diff" before.png with_hdri.png --expect-different --tolerance 8 || fail "the HDRI did not change the image"
    "$png_diff" with_hdri.png view.png --expect-different --tolerance 8 || fail "strength/rotation/sun angle changed nothing"
    "$png_diff" view.png render.png --tolerance 1 --size 96x72 || fail "the window does not show clpt render --hdri"
    # One renderer; two kernels: the scene's and, once the map came, the one with HDRI code.
    grep -q "renderers_created=1 kernel_builds=2 " view.log || fail "strength, rotation or sun angle rebuilt the kernel"
    grep -q 'hdri="hdri_spot.exr"' view.log || fail "the HDRI is not in use at the end"
    ;;
  hdri_robustness)
    cp "$src/../data/scenes/hdri_spot.exr" .
    echo "this is not an image" >garbage.hdr
    scene=$src/../data/scenes/sun_only.gltf
    env=(--hdri hdri_spot.exr --hdri-strength 2 --hdri-rotation -30 --sun-angle 5)
    "$clpt" render "$scene" --device "$device" --width 96 --height 72 --spp 8 --seed 3 "${env[@]}" -o render.png \
      --quiet || fail "clpt render failed"
    view "$scene" --size 96x72 --spp-limit 8 --seed 3 "${env[@]}" --transparent --script "$src/hdri_robustness.script" \
      --screenshot view.png || fail "clpt view did not exit 0 after bad HDRIs"
    grep -q "^error: cannot load the HDRI: .*no-such-map.hdr.*kept the previous environment" view.log ||
      fail "the missing map was not reported"
    grep -q "^error: cannot load the HDRI: .*garbage.hdr.*kept the previous environment" view.log ||
      fail "the dropped bad map was not reported"
    grep -q "renderers_created=2 " view.log || fail "B did not recreate the renderer (transparent film flag)"
    "$clpt" render "$scene" --device "$device" --width 96 --height 72 --spp 8 --seed 3 --sun-angle 5 \
      -o render_removed.png --quiet || fail "clpt render failed"
    "$png_diff" removed.png render_removed.png --tolerance 1 --size 96x72 ||
      fail "after hdri-remove the window does not show clpt render without the HDRI"
    "$png_diff" view.png render.png --tolerance 1 --size 96x72 ||
      fail "after the bad maps, the new renderer and the map removed and set again the window does not show clpt render with the HDRI"
    ;;
  sun_add)
    # hdri_only.gltf has no directional light; under a grey background the script adds a sun.
    scene=$src/../data/scenes/hdri_only.gltf
    view "$scene" --size 96x72 --spp-limit 8 --seed 3 --background 0.05,0.05,0.05 --script "$src/sun_add.script" \
      --screenshot view.png || fail "clpt view exited $?"
    "$png_diff" before.png with_sun.png --expect-different --tolerance 8 || fail "adding a sun changed nothing"
    grep -q "renderers_created=2 " view.log || fail "adding a sun did not recreate the renderer once"
    grep -q "^error" view.log && fail "adding a sun reported an error"
    ;;
  *) fail "unknown test $test" ;;
esac
echo "ok: viewer.$test"
