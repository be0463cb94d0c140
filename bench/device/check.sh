#!/usr/bin/env bash
# The checks for a machine with an NVIDIA GPU: which GL the harness gets there, the test suite on
# the NVIDIA EGL driver, `phongpack check` on the bundled models (and PHONGPACK_EXTRA_MODELS),
# and the benchmark at 1024x1024 and 3840x2160 with 1, 4 and 16 lights next to pyrender.
#
#   make device-check              a GPU machine with network: the .venv as `make test` makes it
#   bash bench/device/check.sh     a GPU machine with no network: the wheels and GL packages that
#                                  bench/device/prepare.sh put in .whl/ and .gl/ beside the tree
#
# Everything goes to $OUT (or out/device): info.txt, tests.txt, check.txt, bench.txt and
# summary.txt (one line per step with its exit status). Every step runs even when one before it
# failed; the script's exit status is the number of steps that failed.
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${OUT:-out/device}
mkdir -p "$out"
summary="$out/summary.txt"
: > "$summary"
failed=0

step() {  # step NAME LOG COMMAND...: runs COMMAND, its output to LOG, a summary line
  local name=$1 log=$2; shift 2
  local start=$SECONDS
  "$@" > "$log" 2>&1
  local rc=$?
  [ $rc -eq 0 ] || failed=$((failed + 1))
  printf '%-28s exit %-3s %4ss  %s\n' "$name" "$rc" "$((SECONDS - start))" "$(basename "$log")" | tee -a "$summary"
}

# GL loaders (libEGL, GLVND) where the image has only the driver; the NVIDIA EGL vendor file.
if compgen -G '.gl/*.deb' >/dev/null; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
[ -f "$vendor" ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$vendor

# Python: this checkout's .venv, else the carried wheels installed into /tmp/site.
if [ -x .venv/bin/python ] && .venv/bin/python -c 'import phongpack' 2>/dev/null; then
  py=.venv/bin/python
elif compgen -G '.whl/*.whl' >/dev/null; then
  py=python3
  "$py" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/*.whl \
    || { echo "device-check: installing the wheels in .whl failed" >&2; exit 2; }
  export PYTHONPATH=/tmp/site
  export PATH=/tmp/site/bin:$PATH
else
  echo "device-check: no .venv with phongpack and no wheels in .whl; run make device-check, or bash bench/device/prepare.sh on a machine with network first" >&2
  exit 2
fi
export PYTHONUNBUFFERED=1

{ command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv; } > "$out/gpu.txt" 2>&1
step "phongpack info" "$out/info.txt" "$py" -m phongpack info
# The harness must be on the GPU, desktop GL and OpenGL ES both, not on a software rasteriser
# that happens to be there too (OSMesa is always llvmpipe: its block is not read).
egl_renderers=$(awk '/^backend /{keep = ($2 == "egl:" || $2 == "egl,")} keep && /^  renderer:/' "$out/info.txt")
echo "$egl_renderers" > "$out/egl-renderers.txt"
if [ "$(grep -c . "$out/egl-renderers.txt")" -lt 2 ] || grep -q -i 'llvmpipe\|softpipe\|swrast\|swiftshader' "$out/egl-renderers.txt"; then
  echo "device-check: EGL did not give the GPU for both desktop GL and OpenGL ES (see $out/egl-renderers.txt)" | tee -a "$summary"
  failed=$((failed + 1))
fi
# Left out there: the tests that drive Chromium (a GPU image has none) and the one that builds
# the wheel offline (it needs this checkout's build tools); neither touches the GPU's GL.
ignored=(--ignore=tests/test_report.py --ignore=tests/test_packaging.py --ignore=tests/test_webgl2.py)
step "tests (NVIDIA EGL)" "$out/tests.txt" "$py" -m pytest -q -n 8 -p no:cacheprovider "${ignored[@]}"
check_models() {
  local rc=0 m
  # The bundled demo models (phongpack.resources.DEMO_MODELS) and every model file in the extra folder.
  local models
  models=$("$py" -c 'from phongpack.resources import DEMO_MODELS, models_dir; print("\n".join(str(models_dir() / m) for m in DEMO_MODELS))')
  if [ -n "${PHONGPACK_EXTRA_MODELS:-}" ]; then
    models+=$'\n'$(ls "$PHONGPACK_EXTRA_MODELS"/*.{obj,ply,stl,glb,gltf,off} 2>/dev/null)
  fi
  while IFS= read -r m; do
    [ -f "$m" ] || continue
    echo "== $m"
    "$py" -m phongpack check "$m" --size 512x512 || rc=1
  done <<< "$models"
  return $rc
}
step "check (models)" "$out/check.txt" check_models
step "bench 1024, 3840x2160" "$out/bench.txt" "$py" bench/bench_render.py --sizes 1024 3840x2160 --lights 1 4 16
cat "$out/gpu.txt" >> "$summary"
exit $failed
