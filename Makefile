# phongpack: the README's two commands are `make demo` (the main job) and `make test`.
# Both install what is missing first: system packages (.ci/system-deps), then the virtual env.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out
SIZE ?= 256x256
# The bundled demo models (phongpack.resources.DEMO_MODELS; a test keeps the two lists equal).
MODELS := models/cube.obj models/quad.obj models/sphere_high.obj models/sphere_low.obj models/torus.obj \
          models/checker.obj models/colored.ply models/two_materials.obj models/scene.glb
# Real models nobody here made, for `make figures` (the README's first picture); unset: skipped.
PHONGPACK_EXTRA_MODELS ?=
VARIANTS := gouraud phong blinn-phong mirror glass dispersion

.PHONY: demo test test-fast test-long system-deps venv webgl-deps dist dist-check models bench figures device-check example-c porting clean

## demo: backends, then every bundled model rendered in every variant into out/ and checked
## pixel by pixel against the oracle (report with pictures in out/check-<model>/); the light
## types under both models checked too, and the porting example against Mesa's glLight
demo: venv
	$(BIN)/phongpack info
	mkdir -p $(OUT)
	@for m in $(MODELS); do n=$$(basename $$m); n=$${n%.*}; for v in $(VARIANTS); do \
	  $(BIN)/phongpack render $$m --shading $$v --size $(SIZE) --overwrite -o $(OUT)/$$n-$$v.png || exit 1; \
	done; done
	@for m in $(MODELS); do n=$$(basename $$m); n=$${n%.*}; \
	  $(BIN)/phongpack check $$m --size $(SIZE) --report $(OUT)/check-$$n --overwrite || exit 1; \
	done
	$(BIN)/phongpack compare --shading gouraud,phong,blinn-phong --diff --pyrender --tile 200x200 \
	  -o $(OUT)/compare.png --html $(OUT)/compare.html --overwrite
	$(BIN)/phongpack compare models/sphere_high.obj models/torus.obj --scene docs/environment.toml \
	  --shading blinn-phong,mirror,glass,dispersion --diff --tile 200x200 -o $(OUT)/environment.png --overwrite
	@for m in models/sphere_low.obj models/torus.obj models/scene.glb; do n=$$(basename $$m); n=$${n%.*}; \
	  $(BIN)/phongpack check $$m --scene docs/lights.toml --size $(SIZE) --report $(OUT)/check-lights-$$n --overwrite || exit 1; \
	  $(BIN)/phongpack check $$m --scene docs/lights-fixed-function.toml --size $(SIZE) --report $(OUT)/check-ff-$$n --overwrite || exit 1; \
	done
	$(BIN)/phongpack compare models/sphere_high.obj models/torus.obj models/sphere_low.obj --scene docs/lights.toml \
	  --shading gouraud,phong,blinn-phong --tile 200x200 -o $(OUT)/lights.png --overwrite
	@$(MAKE) --no-print-directory porting OUT=$(OUT)

## test: the whole test suite but the size tier (what .ci/run calls)
test: venv webgl-deps
	$(BIN)/python -m pytest -q

## test-fast: the inner loop: every test not marked slow (no Chromium, C build, wheel, subprocess
## runs or soak), on both cores
test-fast: venv
	$(BIN)/python -m pytest -q -m "not slow" -n 2

## test-long: the long tier: check of every bundled (and PHONGPACK_EXTRA_MODELS) model at 512 to
## 4096 pixels, the mutants at 2048, and an export of every variant's every option combination in
## both APIs against the pack's program (about 20 minutes on 2 cores with the extra models)
test-long: venv
	$(BIN)/python -m pytest -q -m long -n 2

system-deps:
	@PYTHON=$(PYTHON) bash .ci/system-deps

venv: system-deps $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "phongpack needs Python 3.11+; set PYTHON=python3.11")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

## webgl-deps: three.js for examples/webgl2, as its package-lock.json pins it (tests/test_webgl2.py)
WEBGL_STAMP := examples/webgl2/node_modules/.installed
webgl-deps: system-deps $(WEBGL_STAMP)

$(WEBGL_STAMP): examples/webgl2/package.json examples/webgl2/package-lock.json
	npm ci --prefix examples/webgl2 --no-audit --no-fund
	touch $(WEBGL_STAMP)

## dist: regenerate the self-contained shaders in glsl/dist (checked in)
dist: venv
	$(BIN)/python -m phongpack.gl.dist

dist-check: venv
	$(BIN)/python -m phongpack.gl.dist --check

## models: regenerate the bundled meshes
models: venv
	$(BIN)/python models/make_models.py

## bench: phongpack vs pyrender frames per second (and by triangle count); a million triangles end to end; a 1,000-frame soak; the oracle; check's seconds per megapixel and memory by size; the environment variants; light types; regress, check and plugin throughput; start-up; the C example and the WebGL2 page
bench: venv webgl-deps
	$(BIN)/python bench/bench_render.py
	$(BIN)/python bench/bench_render.py --scale
	$(BIN)/python bench/bench_inputs.py
	$(BIN)/python bench/bench_million.py
	$(BIN)/python bench/soak.py
	$(BIN)/python bench/bench_oracle.py
	$(BIN)/python bench/bench_check.py
	$(BIN)/python bench/bench_environment.py
	$(BIN)/python bench/bench_lights.py
	$(BIN)/python bench/bench_ubo.py
	$(BIN)/python bench/bench_compare.py
	$(BIN)/python bench/bench_regress.py
	$(BIN)/python bench/bench_plugin.py
	$(BIN)/python bench/bench_startup.py
	$(BIN)/python bench/bench_c.py
	$(BIN)/python bench/bench_webgl2.py

## device-check: on a machine with an NVIDIA GPU: which GL the harness gets, the tests on its EGL driver,
## check on the bundled (and extra) models, the benchmark at 1024x1024 and 3840x2160 (out/device/)
device-check: venv
	bash bench/device/check.sh

## figures: the pictures in README.md and docs/ (the real-models grid needs PHONGPACK_EXTRA_MODELS=DIR)
figures: venv
	mkdir -p docs/img
	$(BIN)/phongpack compare --shading gouraud,phong,blinn-phong --diff --pyrender --tile 200x200 \
	  -o docs/img/compare.png --overwrite
	$(BIN)/phongpack compare models/sphere_high.obj models/torus.obj --scene docs/environment.toml \
	  --shading blinn-phong,mirror,glass,dispersion --diff --tile 200x200 -o docs/img/environment.png --overwrite
	$(BIN)/phongpack compare models/sphere_high.obj models/torus.obj models/sphere_low.obj --scene docs/lights.toml \
	  --shading gouraud,phong,blinn-phong --tile 200x200 -o docs/img/lights.png --overwrite
	@if [ -n "$(PHONGPACK_EXTRA_MODELS)" ]; then \
	  $(BIN)/phongpack compare $(PHONGPACK_EXTRA_MODELS)/*.glb $(PHONGPACK_EXTRA_MODELS)/*.obj \
	    $(PHONGPACK_EXTRA_MODELS)/*.ply $(PHONGPACK_EXTRA_MODELS)/*.stl --shading gouraud,phong,blinn-phong \
	    --diff --tile 200x200 \
	    -o docs/img/real-models.png --overwrite && \
	  $(BIN)/phongpack render $(PHONGPACK_EXTRA_MODELS)/fuze.obj --scene docs/fuze_shininess.toml \
	    --size 200x200 --overwrite -o docs/img/fuze-shininess.png; \
	else echo "figures: PHONGPACK_EXTRA_MODELS unset, docs/img/real-models.png left as it is"; fi

## example-c: the C example (examples/c), GL 3.3 core and GLES 3.0 builds, into examples/c/build/
example-c: system-deps
	$(MAKE) -C examples/c

## porting: examples/porting: a legacy glLight program (before.py) and the same scene as a phongpack
## scene file (after.toml) drawn with the Gouraud variant; fails when they differ by more than 1e-4
porting: venv
	mkdir -p $(OUT)
	$(BIN)/python examples/porting/before.py $(OUT)/before.npy
	$(BIN)/phongpack render models/torus.obj --scene examples/porting/after.toml --shading gouraud \
	  --overwrite -o $(OUT)/after.npy
	$(BIN)/python examples/porting/compare.py $(OUT)/before.npy $(OUT)/after.npy

clean:
	rm -rf $(OUT) .pytest_cache
