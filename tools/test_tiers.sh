#!/usr/bin/env bash
# `make test`: the four test runs, the core tier's two beside the blender tier.
#
# The core tier (pure numpy, one Python thread) runs twice: with numpy's SIMD kernels for this CPU
# and with its baseline ones (NPY_DISABLE_CPU_FEATURES, given as $2). On the project's 2 cores it
# runs beside the blender tier, which spends much of its time in Blender's single-threaded Python
# between Cycles renders; the gpu tier (llvmpipe uses every core) runs last, alone. The core tier's
# output is printed after the blender tier's, whole. Exit status 1 if any run failed.
set -u
pytest_cmd=$1
baseline_simd=$2
log=$(mktemp)
trap 'rm -f "$log"' EXIT
( $pytest_cmd tests/core && env NPY_DISABLE_CPU_FEATURES="$baseline_simd" $pytest_cmd tests/core ) >"$log" 2>&1 &
core=$!
$pytest_cmd tests/blender
blender_rc=$?
wait "$core"
core_rc=$?
echo "---- tests/core (twice: this CPU's numpy kernels, then the baseline ones) ----"
cat "$log"
$pytest_cmd tests/gpu
gpu_rc=$?
echo "make test: core $core_rc, blender $blender_rc, gpu $gpu_rc (0 = passed)"
[ "$core_rc" -eq 0 ] && [ "$blender_rc" -eq 0 ] && [ "$gpu_rc" -eq 0 ]
