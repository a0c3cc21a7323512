#!/usr/bin/env bash
# clpt on the GPU machine (NVIDIA's OpenCL driver): register the NVIDIA ICD, build clpt there from
# Debian's -dev packages unpacked under /tmp, run the ctest suite on the NVIDIA device, run the
# benchmarks on NVIDIA and on PoCL, render the default scene on both, and write logs and a summary
# under $OUT. One `device` call does all of it.
#
#   bash tests/gpu/run.sh DEBS_DIR SHARED_DIR
#
# DEBS_DIR: the .deb files of libglm-dev libtinygltf-dev libtinygltf2d nlohmann-json3-dev libstb-dev
#           libstb0 libtinyexr-dev libtinyexr1d libgtest-dev (`apt-get download` them on Debian 12).
# SHARED_DIR: a copy of the project's shared folder (scenes/, references/) or a subset of it.
#
# With the `device` tool (which copies the working tree, uncommitted edits included), run the
# committed tree: here `git archive -o .gpu/src.tar HEAD`, then in one call with carry [".gpu"]:
#   r=$(pwd); mkdir -p /tmp/src && tar -xf .gpu/src.tar -C /tmp/src && cd /tmp/src &&
#   bash tests/gpu/run.sh $r/.gpu/debs $r/.gpu/shared
# $OUT gets summary.md (everything measured), logs.tar.gz and the two renders.
#
# CLPT_GPU_SECTIONS (default "ctest bench pt multi") picks what runs after the build, so that the
# work can be split over several 10-minute calls; CLPT_GPU_DEADLINE (default 580 s) caps the whole
# script, every step's timeout cut to the time left:
#   ctest   the ctest suite on NVIDIA (PoCL as the equivalence tests' second device), CLPT_GPU_CTEST_JOBS
#           jobs at once (default 8)
#   bench   clpt_bench (its sections CLPT_GPU_BENCH_ONLY, default issue #3's, "all": all but features; CLPT_GPU_BENCH_TIMEOUT, default
#           240 s; CLPT_GPU_FEATURE_SCENES: --feature-scenes) and clpt_trace_bench on each of
#           CLPT_GPU_DEVICES (default "nvidia cpu")
#   pt      clpt_bench --only pt (1080p path tracing, time to relMSE 1e-3 at 512²) on NVIDIA, once per
#           BVH layout in CLPT_GPU_PT_BVH (default "binary"; "binary wide" adds the 8-wide BVH)
#   multi   NVIDIA, PoCL and both together (issue #9), CLPT_GPU_MULTI_TIME seconds each (default 6)
#   variants clpt_trace_bench --variants all on NVIDIA (traversal variants, issue #3)
#   trace   clpt_trace_bench on NVIDIA, DamagedHelmetGrid, once per ';'-separated argument list of
#           CLPT_GPU_TRACE_RUNS (default "--variants all"), e.g. "--variants a,b;--variants a,b --tile 8"
#   leaf    clpt_trace_bench --leaf 1|2|4|8 on NVIDIA: the BVH's leaf size, four variants
#   widek   clpt_trace_bench --wide-children 8|4 --work on NVIDIA: the wide BVH's node width
#   stack   clpt_bench --only stack on NVIDIA: the path tracer's traversal (slot, t-near, while-while, wide),
#           work-group shapes and the wavefront kernels, 1080p (CLPT_GPU_STACK_TIMEOUT, default 420 s;
#           CLPT_GPU_STACK_VARIANTS: clpt_bench's --stack-variants keys, default all)
#   compile clpt_bench --only build on NVIDIA with the driver's own cache off (CUDA_CACHE_DISABLE=1):
#           cold and cached kernel builds of the megakernel and the wavefront kernels (one program,
#           and six built at once), without and
#           with CLPT_PT_NEE_LOOP=1; then ptxas's registers and spills (-cl-nv-verbose)
#   peer    Mitsuba 3 cuda_ad_rgb against clpt at 1920x1080, max depth 65 (needs CLPT_GPU_MITSUBA:
#           a .tar.xz of a site-packages folder holding mitsuba and drjit for the machine's Python)
#   ab      CLPT_GPU_AB_KERNELS (other commits' kernels/ folders) against this tree's, same host
#   hostile the hostile-ray stress tests on NVIDIA, failures in full
#   diag    where a test's time goes on NVIDIA: References.CornellBoxAgreesWithMitsuba alone, with each
#           integrator, every program load timed (CLPT_KERNEL_LOG=time); the driver's JIT cache
#   stress  the stress suite's long run on NVIDIA (CLPT_STRESS_LONG=1, CLPT_GPU_STRESS_FACTOR, default 8;
#           CLPT_GPU_STRESS_TIMEOUT, default 420 s; CLPT_GPU_STRESS_FILTER: a --gtest_filter, e.g.
#           'Degenerate.*:Scale*' for the rendered paths without the host-checked ray sections)
set -uo pipefail
debs=$(realpath "${1:?DEBS_DIR}")
shared=$(realpath "${2:?SHARED_DIR}")
out=${OUT:-/tmp/clpt-gpu-out}
src=$(pwd)
build=/tmp/clpt-gpu-build
deps=/tmp/clpt-gpu-deps
rm -rf "$build"
mkdir -p "$out" "$out/logs"
summary=$out/summary.md
: > "$summary"
note() { echo "$*" | tee -a "$summary"; }
sections=" ${CLPT_GPU_SECTIONS:-ctest bench pt multi} "
want() { [[ "$sections" == *" $1 "* ]]; }
# The whole script ends within CLPT_GPU_DEADLINE seconds (default 580, inside the device tool's
# 10-minute call): every step's timeout is capped by the time left, so a call that runs out still
# writes its summary, and a cut step shows as exit 124.
script_start=$(date +%s)
deadline=${CLPT_GPU_DEADLINE:-580}
cap() {
  local left=$(( deadline - ($(date +%s) - script_start) - 10 ))
  (( left < 1 )) && left=1
  (( $1 < left )) && echo "$1" || echo "$left"
}
helmet=$shared/scenes/DamagedHelmet/DamagedHelmet.cam.gltf
hdr=$shared/scenes/HDRI/courtyard.hdr

# ---- NVIDIA's OpenCL next to PoCL (GPU.md: the ICD is not registered there) ----
mkdir -p /tmp/vendors
echo /usr/lib/libnvidia-opencl.so.1 > /tmp/vendors/nvidia.icd
cp /etc/OpenCL/vendors/*.icd /tmp/vendors/ 2>/dev/null
export OCL_ICD_VENDORS=/tmp/vendors
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader > "$out/logs/gpu.txt" 2>&1
note "# clpt on the GPU machine"
note ""
note "GPU: $(cat "$out/logs/gpu.txt")"

# ---- Dependencies: Debian packages unpacked (never into /) ----
rm -rf "$deps" && mkdir -p "$deps"
for d in "$debs"/*.deb; do dpkg -x "$d" "$deps"; done
export LD_LIBRARY_PATH=$deps/usr/lib/x86_64-linux-gnu${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
export PKG_CONFIG_SYSROOT_DIR=$deps PKG_CONFIG_PATH=$deps/usr/lib/x86_64-linux-gnu/pkgconfig

# ---- Build ----
t0=$(date +%s)
gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S "$src" -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release -DCLPT_WERROR=ON \
  -DCMAKE_PREFIX_PATH="$deps/usr" -DCLPT_SHARED_DIR="$shared" -DCLPT_TEST_DEVICE=nvidia \
  > "$out/logs/configure.log" 2>&1 || { note "configure FAILED (logs/configure.log)"; tail -30 "$out/logs/configure.log"; exit 1; }
cmake --build "$build" -j "$(nproc)" > "$out/logs/build.log" 2>&1 || { note "build FAILED (build.log)"; grep -m20 -B2 -A6 error "$out/logs/build.log"; exit 1; }
note "build: $(( $(date +%s) - t0 )) s"
"$build/host/clpt" info > "$out/logs/info.txt" 2>&1
note ""; note '```'; cat "$out/logs/info.txt" >> "$summary"; note '```'

# ---- Tests on the NVIDIA device ----
rc=0
if want ctest; then
t0=$(date +%s)
# Device B of the equivalence tests: PoCL on this machine's CPUs (NVIDIA vs PoCL Z-test).
# CLPT_GPU_CTEST_JOBS (default 8): ctest's parallel jobs.
CLPT_TEST_DEVICE_B=cpu timeout $(cap 480) ctest --test-dir "$build" -j "${CLPT_GPU_CTEST_JOBS:-8}" --timeout $(cap 300) --output-on-failure > "$out/logs/ctest-nvidia.log" 2>&1
rc=$?
note ""
note "ctest on NVIDIA (exit $rc, $(( $(date +%s) - t0 )) s): $(grep -E 'tests passed' "$out/logs/ctest-nvidia.log")"
grep -E '\(Failed\)|\(SEGFAULT\)|\(Timeout\)|Exception' "$out/logs/ctest-nvidia.log" | tee -a "$summary"
# Where the suite's time goes: the sum of the per-test times and the eight longest tests.
times=$(grep -E 'Test +#[0-9]+:' "$out/logs/ctest-nvidia.log" | awk '{print $(NF-1), $4}')
note "per-test times: $(awk '{s+=$1} END {printf "%.0f s in all", s}' <<< "$times");" \
  "longest: $(sort -rn <<< "$times" | head -8 | awk '{printf "%s %s s, ", $2, $1}')"
fi

# ---- Where a test's time goes (one test alone, each program load timed) ----
if want diag; then
  note ""; note "### diag: HOME=${HOME:-unset} CUDA_CACHE_PATH=${CUDA_CACHE_PATH:-unset} CUDA_CACHE_MAXSIZE=${CUDA_CACHE_MAXSIZE:-unset}"
  note "JIT cache: $(du -sh "${CUDA_CACHE_PATH:-${HOME:-/nonexistent}/.nv/ComputeCache}" 2>&1 | tail -1)"
  for wf in 1 0; do
    t0=$(date +%s.%N)
    CLPT_PT_WAVEFRONT=$wf CLPT_KERNEL_LOG=time timeout $(cap 120) "$build/tests/test_references" \
      --gtest_filter=References.CornellBoxAgreesWithMitsuba > "$out/logs/diag-wf$wf.log" 2> "$out/logs/diag-wf$wf.err"
    rc_=$?
    note "CLPT_PT_WAVEFRONT=$wf References.CornellBoxAgreesWithMitsuba: exit $rc_, $(awk "BEGIN {printf \"%.1f\", $(date +%s.%N) - $t0}") s;" \
      "$(grep -c 'from the cache' "$out/logs/diag-wf$wf.err") programs from the cache in" \
      "$(grep 'from the cache' "$out/logs/diag-wf$wf.err" | awk '{s+=$(NF-2)} END {print s+0}') s," \
      "$(grep -c 'compiled in' "$out/logs/diag-wf$wf.err") compiled in" \
      "$(grep 'compiled in' "$out/logs/diag-wf$wf.err" | awk '{s+=$(NF-2)} END {print s+0}') s"
    grep -h "renders of" "$out/logs/diag-wf$wf.log" | tee -a "$summary"
  done
  note "JIT cache after: $(du -sh "${CUDA_CACHE_PATH:-${HOME:-/nonexistent}/.nv/ComputeCache}" 2>&1 | tail -1)"
fi

# ---- Benchmarks and renders, NVIDIA and PoCL ----
# CLPT_GPU_DEVICES="nvidia" skips the PoCL benchmarks. Order: NVIDIA's benchmarks, the 1080p path
# tracing (pt), then PoCL's, so that a call that runs out of time loses the PoCL rows first.
# Unset CLPT_GPU_BENCH_ONLY: what issue #3 asks for, so that the default sections fit one call: on
# NVIDIA the kernel builds (cold and cached), 512² samples/s and each scene's upload, the BVH,
# Cornell against Mitsuba, the longest launch at 4K (watchdogs); on PoCL 512² samples/s and the
# BVH. CLPT_GPU_BENCH_ONLY=all: every section but "features" (about 75 s a scene on NVIDIA, most of
# it compiling: CLPT_GPU_BENCH_ONLY=features).
bench_device() {
  local dev=$1 only=${CLPT_GPU_BENCH_ONLY:-} build_kernels=${CLPT_BENCH_BUILD_KERNELS:-}
  [ -z "$only" ] && { [ "$dev" = nvidia ] && only=build,spp,bvh,error,launch || only=spp,bvh; }
  [ "$only" = all ] && only=build,spp,bvh,error,launch,sampler,textures,layout,env
  # The default leaves out the cold build of the six wavefront programs at once (opt-in; the
  # compile section has it).
  [ -z "${CLPT_GPU_BENCH_ONLY:-}" ] && build_kernels=${build_kernels:-nosplit}
  CLPT_BENCH_BUILD_KERNELS=$build_kernels timeout $(cap "${CLPT_GPU_BENCH_TIMEOUT:-240}") "$build/tests/bench/clpt_bench" --device "$dev" --shared "$shared" --seconds 3 \
    ${only:+--only "$only"} ${CLPT_GPU_FEATURE_SCENES:+--feature-scenes "$CLPT_GPU_FEATURE_SCENES"} \
    > "$out/logs/bench-$dev.md" 2>&1
  rc_=$?; note ""; note "### clpt_bench --device $dev (exit $rc_)"; cat "$out/logs/bench-$dev.md" >> "$summary"
  # CLPT_GPU_TRACE=0 skips the traversal benchmark (a call that only wants clpt_bench's sections);
  # CLPT_GPU_TRACE_ARGS adds options to it (e.g. "--tile 8 --variants base,whilewhile").
  if [ "${CLPT_GPU_TRACE:-1}" != 0 ]; then
    timeout $(cap 240) "$build/tests/bench/clpt_trace_bench" --device "$dev" ${CLPT_GPU_TRACE_ARGS:-} "$shared/scenes/DamagedHelmet/DamagedHelmet.cam.gltf" \
      "$shared/scenes/MetalRoughSpheresGrid/PBR_RoughnessMetallicLevels.cam.gltf" \
      "$shared/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf" > "$out/logs/trace-$dev.md" 2>&1
    rc_=$?; note ""; note "### clpt_trace_bench --device $dev (exit $rc_)"; cat "$out/logs/trace-$dev.md" >> "$summary"
  fi
  timeout $(cap 60) "$build/host/clpt" render --device "$dev" -o "$out/cornell-$dev.exr" --spp 256 --width 256 --height 256 \
    --seed 1 --quiet >> "$out/logs/render.log" 2>&1
  note "render cornell-$dev.exr: exit $?"
}
bench_devices=" ${CLPT_GPU_DEVICES:-nvidia cpu} "
want bench && [[ "$bench_devices" == *" nvidia "* ]] && bench_device nvidia
# Path tracing at 1080p and time to a target error (issue #3): the GPU only (minutes on a CPU).
# CLPT_GPU_PT_BVH (default "binary") lists the BVH layouts to run it with (binary, wide: CLPT_BVH).
if want pt; then
for bvh in ${CLPT_GPU_PT_BVH:-binary}; do
  CLPT_BVH=$bvh timeout $(cap 200) "$build/tests/bench/clpt_bench" --device nvidia --shared "$shared" --seconds 3 --only pt \
    > "$out/logs/bench-pt-$bvh.md" 2>&1
  rc_=$?; note ""; note "### CLPT_BVH=$bvh clpt_bench --device nvidia --only pt (exit $rc_)"; cat "$out/logs/bench-pt-$bvh.md" >> "$summary"
done
fi
want bench && [[ "$bench_devices" == *" cpu "* ]] && bench_device cpu
# The path tracer's traversal stack (issue #3), NVIDIA only.
if want compile; then
  # The single kernel, the wavefront (the GPU default) as one program and as six built at once
  # (CLPT_PT_WAVEFRONT_BUILD=split), then the single kernel with its lights in one rolled loop
  # (CLPT_PT_NEE_LOOP=1) and with ptxas at -O1: less code or less optimisation to compile.
  n=0
  for run in "0 - both" "1 - mega" "0 -cl-nv-opt-level=1 mega"; do
    set -- $run; n=$((n + 1)); opts=$2; [ "$opts" = - ] && opts=
    CLPT_PT_NEE_LOOP=$1 CLPT_KERNEL_OPTIONS=$opts CLPT_BENCH_BUILD_KERNELS=$3 CUDA_CACHE_DISABLE=1 timeout $(cap 240) \
      "$build/tests/bench/clpt_bench" --device nvidia --shared "$shared" --only build > "$out/logs/bench-compile-$n.md" 2>&1
    rc_=$?; note ""; note "### CLPT_PT_NEE_LOOP=$1 CLPT_KERNEL_OPTIONS='$opts' CUDA_CACHE_DISABLE=1 clpt_bench --only build (exit $rc_)"
    grep -E '^\|' "$out/logs/bench-compile-$n.md" >> "$summary"
  done
  # ptxas's registers, spills and stack per kernel (-cl-nv-verbose), the helmet under the HDRI
  # (the render kernel, then the wavefront kernels).
  for wf in 0 1; do
    CLPT_PT_WAVEFRONT=$wf CLPT_KERNEL_OPTIONS=-cl-nv-verbose CLPT_KERNEL_LOG=1 timeout $(cap 120) "$build/host/clpt" render \
      "$helmet" --hdri "$hdr" --device nvidia --width 64 --height 64 --spp 1 --cache-dir '' -o /tmp/clpt-gpu-nv.exr \
      > "$out/logs/ptxas-wf$wf.log" 2>&1
    rc_=$?; note ""; note "ptxas, CLPT_PT_WAVEFRONT=$wf (exit $rc_):"; note '```'
    grep -E "Compiling entry|Function properties|registers|spill|stack frame" "$out/logs/ptxas-wf$wf.log" | head -40 >> "$summary"; note '```'
  done
fi
if want stack; then
  timeout $(cap "${CLPT_GPU_STACK_TIMEOUT:-420}") "$build/tests/bench/clpt_bench" --device nvidia --shared "$shared" --seconds 3 --only stack \
    ${CLPT_GPU_STACK_VARIANTS:+--stack-variants "$CLPT_GPU_STACK_VARIANTS"} \
    > "$out/logs/bench-stack.md" 2>&1
  rc_=$?; note ""; note "### clpt_bench --device nvidia --only stack (exit $rc_)"; cat "$out/logs/bench-stack.md" >> "$summary"
fi
# The peer on the same card (issue #3): Mitsuba 3 cuda_ad_rgb and clpt, 1920x1080, max depth 65.
if want peer && [ -n "${CLPT_GPU_MITSUBA:-}" ]; then
  site=/tmp/clpt-gpu-mitsuba && rm -rf "$site" && mkdir -p "$site" && tar -xJf "$CLPT_GPU_MITSUBA" -C "$site"
  note ""; note "### Peer: Mitsuba 3 cuda_ad_rgb vs clpt, 1920x1080, max depth 65"
  for sc in CornellBox/CornellBox.gltf DamagedHelmetGrid/DamagedHelmetGrid.gltf; do
    [ -f "$shared/scenes/$sc" ] || continue
    PYTHONPATH=$site CLPT_MITSUBA_VARIANT=cuda_ad_rgb timeout $(cap 150) python3 "$src/tests/gpu/mitsuba_peer.py" \
      "$shared/scenes/$sc" --width 1920 --height 1080 --max-depth 65 --spp 16 --calls 8 \
      > "$out/logs/peer-mitsuba-${sc%%/*}.log" 2>&1
    note "mitsuba $sc (exit $?): $(tail -1 "$out/logs/peer-mitsuba-${sc%%/*}.log")"
    # The single kernel with both samplers, then the wavefront kernels (CLPT_PT_WAVEFRONT=1).
    for run in "0 sobol" "0 independent" "1 independent"; do
      set -- $run
      log="$out/logs/peer-clpt-${sc%%/*}-$2-wf$1.log"
      CLPT_PT_WAVEFRONT=$1 timeout $(cap 120) "$build/host/clpt" render "$shared/scenes/$sc" --device nvidia --width 1920 \
        --height 1080 --max-depth 65 --spp 256 --sampler $2 -o /tmp/clpt-gpu-peer.exr > "$log" 2>&1
      note "clpt $sc --sampler $2, CLPT_PT_WAVEFRONT=$1 (exit $?): $(grep -E 'rendered' "$log" | tail -1)"
    done
  done
fi
# Traversal variants (issue #3): every variant of clpt_trace_bench on NVIDIA, hits checked.
if want variants; then
  timeout $(cap 240) "$build/tests/bench/clpt_trace_bench" --device nvidia --variants all --reps 3 "$shared/scenes/DamagedHelmet/DamagedHelmet.cam.gltf" \
    "$shared/scenes/MetalRoughSpheresGrid/PBR_RoughnessMetallicLevels.cam.gltf" \
    "$shared/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf" > "$out/logs/variants.md" 2>&1
  rc_=$?; note ""; note "### clpt_trace_bench --device nvidia --variants all (exit $rc_)"; cat "$out/logs/variants.md" >> "$summary"
fi
# Traversal-only runs on the ~1 M-triangle scene (issue #3's incoherent-ray target), one per list.
if want trace; then
  IFS=';' read -r -a trace_runs <<< "${CLPT_GPU_TRACE_RUNS:---variants all}"
  i=0
  for args in "${trace_runs[@]}"; do
    i=$((i + 1))
    # shellcheck disable=SC2086  # the list's words are clpt_trace_bench's arguments
    timeout $(cap 150) "$build/tests/bench/clpt_trace_bench" --device nvidia --reps 3 $args \
      "$shared/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf" > "$out/logs/trace-run$i.md" 2>&1
    rc_=$?; note ""; note "### clpt_trace_bench --device nvidia --reps 3 $args DamagedHelmetGrid (exit $rc_)"
    cat "$out/logs/trace-run$i.md" >> "$summary"
  done
fi
# BVH leaf size (issue #3): the binary build's leaves split down to 1, 2, 4 (default), 8 triangles.
if want leaf; then
  note ""; note "### clpt_trace_bench --device nvidia --leaf N (BVH leaf size)"
  for n in 1 2 4 8; do
    timeout $(cap 120) "$build/tests/bench/clpt_trace_bench" --device nvidia --leaf $n --reps 3 \
      --variants base,persistent_tnear,whilewhile,wide "$shared/scenes/DamagedHelmet/DamagedHelmet.cam.gltf" \
      "$shared/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf" > "$out/logs/leaf-$n.md" 2>&1
    rc_=$?; note ""; note "--leaf $n (exit $rc_):"; grep -E '^\| (Damaged|base|persistent|whilewhile|wide)' "$out/logs/leaf-$n.md" >> "$summary"
  done
fi
# The wide BVH's node width (issue #3): at most 8 (default) or 4 children a node, the wide traversal
# variants against base, with the host twins' work per ray (--work).
if want widek; then
  note ""; note "### clpt_trace_bench --device nvidia --wide-children K (wide node width)"
  for k in 8 4; do
    timeout $(cap 150) "$build/tests/bench/clpt_trace_bench" --device nvidia --wide-children $k --reps 3 --work \
      --variants base,wide,wide_scalar,wide_bitloop,wide_rayspace_bitloop "$shared/scenes/DamagedHelmet/DamagedHelmet.cam.gltf" \
      "$shared/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf" > "$out/logs/widek-$k.md" 2>&1
    rc_=$?; note ""; note "--wide-children $k (exit $rc_):"; grep -E '^\| ' "$out/logs/widek-$k.md" >> "$summary"
  done
fi
# Several devices (issue #9): NVIDIA alone, PoCL (all CPU cores) alone, both together, for a fixed
# time on DamagedHelmet under the courtyard HDRI at 1920x1080, max depth 8.
if want multi && [ -f "$helmet" ] && [ -f "$hdr" ]; then
  mt=${CLPT_GPU_MULTI_TIME:-6}
  note ""; note "### Several devices: DamagedHelmet + courtyard.hdr, 1920x1080, max depth 8, --time $mt"
  for devs in nvidia cpu nvidia,cpu; do
    timeout $(cap 60) "$build/host/clpt" render "$helmet" --hdri "$hdr" --device "$devs" --width 1920 --height 1080 \
      --max-depth 8 --spp 100000 --time "$mt" -o "/tmp/clpt-gpu-multi-$devs.exr" > "$out/logs/multi-$devs.log" 2>&1
    rc_=$?; note ""; note "--device $devs (exit $rc_):"; note '```'; grep -v '^\[' "$out/logs/multi-$devs.log" | tail -8 >> "$summary"; note '```'
  done
fi
# A/B of kernel trees on NVIDIA in one run (CLPT_GPU_AB_KERNELS: one or more other commits' kernels/
# folders, space-separated, e.g. from `git archive OLD kernels`): DamagedHelmet + courtyard at 1080p,
# depth 8, 4 s each, every tree and then this tree's kernels/, the whole round twice, through
# CLPT_KERNEL_DIR (the host is this tree's).
if want ab && [ -n "${CLPT_GPU_AB_KERNELS:-}" ]; then
  note ""; note "### Kernel A/B on NVIDIA: $CLPT_GPU_AB_KERNELS against this tree's kernels/ ($src/kernels)"
  for round in 1 2; do
    for k in $CLPT_GPU_AB_KERNELS "$src/kernels"; do
      CLPT_KERNEL_DIR=$k timeout $(cap 120) "$build/host/clpt" render "$helmet" --hdri "$hdr" --device nvidia --width 1920 \
        --height 1080 --max-depth 8 --spp 100000 --time 4 -o /tmp/clpt-gpu-ab.exr > "$out/logs/ab.log" 2>&1
      note "$k (exit $?): $(grep rendered "$out/logs/ab.log" | tail -1)"
    done
  done
fi
# The hostile-ray tests alone on NVIDIA, their failures in full (the summary has no room for the
# whole ctest log).
if want hostile; then
  CLPT_TEST_DEVICE=nvidia timeout $(cap 120) "$build/tests/stress/test_stress" --gtest_filter='HostileRays.*' > "$out/logs/hostile.log" 2>&1
  rc_=$?; note ""; note "### HostileRays.* on NVIDIA (exit $rc_)"
  note '```'; grep -E -A8 'Failure|^\[  (PASSED|FAILED|  OK) ' "$out/logs/hostile.log" | head -80 >> "$summary"; note '```'
fi
# The stress suite's long run on NVIDIA (issue #7): paths, NaN/Inf, leaks, self-hits.
if want stress; then
  t0=$(date +%s)
  CLPT_STRESS_LONG=1 CLPT_STRESS_LONG_FACTOR=${CLPT_GPU_STRESS_FACTOR:-8} CLPT_TEST_DEVICE=nvidia \
    timeout $(cap "${CLPT_GPU_STRESS_TIMEOUT:-420}") "$build/tests/stress/test_stress" \
    ${CLPT_GPU_STRESS_FILTER:+--gtest_filter="$CLPT_GPU_STRESS_FILTER"} > "$out/logs/stress-long.log" 2>&1
  rc_=$?; note ""; note "### Stress long run on NVIDIA, factor ${CLPT_GPU_STRESS_FACTOR:-8} (exit $rc_, $(( $(date +%s) - t0 )) s)"
  note '```'; grep -E '^\[  (PASSED|FAILED) |^\[==========\]|in all|rays|paths|self-hit|leak' "$out/logs/stress-long.log" | tail -40 >> "$summary"; note '```'
  tail -c 300000 "$out/logs/stress-long.log" > "$out/stress-long.log"
fi
note ""
note "run.sh: $(( $(date +%s) - script_start )) s in all (CLPT_GPU_DEADLINE $deadline s: a step that ran into it shows exit 124)"
# The device tool brings back at most 8 files of at most 16 MiB: the summary, the renders and one
# archive of logs (1080p images are written under /tmp, not into it; logs are cut to their last MiB).
for f in "$out"/logs/*; do [ -f "$f" ] && [ "$(stat -c %s "$f")" -gt 1048576 ] && { tail -c 1048576 "$f" > "$f.tail" && mv "$f.tail" "$f"; }; done
tar -czf "$out/logs.tar.gz" -C "$out" logs && rm -rf "$out/logs"
exit $rc
