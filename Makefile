# Firmament developer commands. Every target sets itself up (tools/bootstrap.sh): Python 3.13,
# .venv with the pinned requirements-dev.txt, and Mesa's EGL/GL when missing.
PY := .venv/bin/python
PYTEST := $(PY) -m pytest -q -p no:cacheprovider
export PYTHONDONTWRITEBYTECODE := 1
# numpy picks SIMD kernels per CPU (math and numpy differ by ulps, differently on each path): the
# core tier also runs with numpy's optional CPU features off, so both paths are tested everywhere.
BASELINE_FEATURES := X86_V3 X86_V4 AVX512_ICL AVX512_SPR
BASELINE_SIMD := NPY_DISABLE_CPU_FEATURES="$(BASELINE_FEATURES)"

.PHONY: setup test test-core test-blender test-gpu dist validate demo bench clean luts cloud-noise bench-sky bench-probes bench-gi bench-engine bench-clouds gltf-gallery mutants

setup:
	@bash tools/bootstrap.sh

# the core tier's two runs go beside the blender tier (tools/test_tiers.sh), the gpu tier after
test: setup
	@bash tools/test_tiers.sh "$(PYTEST)" "$(BASELINE_FEATURES)"

test-core: setup
	$(PYTEST) tests/core
	$(BASELINE_SIMD) $(PYTEST) tests/core

test-blender: setup
	$(PYTEST) tests/blender

test-gpu: setup
	$(PYTEST) tests/gpu

dist: setup
	$(PY) tools/dist.py dist

validate: dist

demo: setup
	$(PY) tools/demo.py out/demo

bench: setup
	$(PY) tools/bench.py

clean:
	rm -rf dist build out wheels

luts: setup
	$(PY) tools/make_luts.py data

cloud-noise: setup
	$(PY) tools/make_cloud_noise.py data

bench-sky: setup
	$(PY) tools/bench_sky.py

bench-probes: setup
	$(PY) tools/bench_probes.py

# the engine's GI and EEVEE's against Cycles full GI on the engine GI test's scenes (~7 min; 13 on shared cores)
bench-gi: setup
	$(PY) tools/bench_gi.py

bench-engine: setup
	$(PY) tools/bench_engine.py

bench-clouds: setup
	$(PY) tools/bench_clouds.py

gltf-gallery: setup
	$(PY) tools/gltf_gallery.py

# plausible regressions the suite must kill (by hand and before a release, not in CI; ~5 min)
mutants: setup
	$(PY) tools/mutants.py
