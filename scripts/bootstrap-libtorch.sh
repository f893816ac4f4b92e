#!/usr/bin/env bash
# Installs the CPU libtorch that `tch` 0.26 links against (PyTorch 2.13.0) into .libtorch/ inside the
# repository, from the PyPI wheel, without the multi-GB CUDA stack. Idempotent: a complete install is
# left alone. libtorch_cpu.so needs libcudart and libcupti at load time (no GPU is used), so those two
# come from the small NVIDIA runtime wheels.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dest="$repo/.libtorch"
stamp="$dest/.complete-2.13.0"
python=${PYTHON:-python3}

if [ -f "$stamp" ]; then
  exit 0
fi

echo "bootstrap-libtorch: installing torch 2.13.0 CPU libraries into $dest" >&2
rm -rf "$dest"
work="$dest/.wheels"
mkdir -p "$work" "$dest/lib"

"$python" -m pip install --quiet --no-deps --target "$work" \
  "torch==2.13.0" "nvidia-cuda-runtime==13.0.96.*" "nvidia-cuda-cupti==13.0.85.*"

mv "$work/torch/include" "$dest/include"
for lib in libtorch_cpu.so libc10.so libtorch.so libgomp.so.1; do
  src=$(ls "$work/torch/lib/$lib" 2>/dev/null || true)
  [ -n "$src" ] || { echo "bootstrap-libtorch: $lib missing from the torch wheel" >&2; exit 1; }
  mv "$src" "$dest/lib/"
done
for lib in libcudart.so.13 libcupti.so.13; do
  src=$(find "$work/nvidia" -name "$lib" -print -quit)
  [ -n "$src" ] || { echo "bootstrap-libtorch: $lib missing from the NVIDIA wheels" >&2; exit 1; }
  mv "$src" "$dest/lib/"
done
# torch-sys reads the version from build-version when LIBTORCH points at a plain directory.
if [ -f "$work/torch/version.py" ]; then
  "$python" - "$work/torch/version.py" > "$dest/build-version" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
print(re.search(r"__version__\s*=\s*'([^']+)'", text).group(1))
PY
fi
rm -rf "$work"
touch "$stamp"
echo "bootstrap-libtorch: done ($(du -sh "$dest" | cut -f1))" >&2
