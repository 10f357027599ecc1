#!/usr/bin/env bash
# Install libtorch 2.13.0 (the exact version tch 0.26.0 accepts) from PyPI into
# a cache outside the work tree and print the LIBTORCH path (the only line on
# stdout; pip's output goes to stderr). Safe to rerun: it installs only once.
#
#   export LIBTORCH="$(scripts/setup-libtorch.sh)" && cargo build
#
# Environment:
#   LIBTORCH         if set to an existing dir, it is printed and nothing is done
#   WTLN_TORCH_DIR   install dir (default ~/.cache/where-to-look-next/torch-2.13.0)
#   WTLN_TORCH_FULL  1 = also install every CUDA wheel (~4.7 GB, for GPU use);
#                    default is the CPU-only subset (~1.2 GB)
#   PYTHON           interpreter that runs pip (default python3)
set -euo pipefail

# .cargo/config.toml points cargo at <project>/.libtorch; link it to the install.
link_into_project() {
  local project
  project="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)"
  ln -sfn "$1" "$project/.libtorch"
}

if [[ -n "${LIBTORCH:-}" && "$LIBTORCH" != *"/.libtorch" ]]; then
  if [[ -d "$LIBTORCH" ]]; then link_into_project "$LIBTORCH"; echo "$LIBTORCH"; exit 0; fi
  echo "setup-libtorch: LIBTORCH=$LIBTORCH is not a directory; ignoring it" >&2
fi

dir="${WTLN_TORCH_DIR:-$HOME/.cache/where-to-look-next/torch-2.13.0}"
if [[ "${WTLN_TORCH_FULL:-0}" == 1 ]]; then
  args=(torch==2.13.0)
else
  # PyPI's only Linux x86_64 build of 2.13.0 is the CUDA one. On CPU,
  # libtorch_cpu.so needs just libcudart.so.13 and libcupti.so.13 (readelf -d),
  # found through its rpath $ORIGIN/../../nvidia/cu13/lib, so skip the other
  # CUDA wheels (cuDNN, cuBLAS, NCCL, ...). libtorch_cuda.so then cannot load,
  # which does not matter: tch binaries link it --as-needed, i.e. not at all.
  args=(--no-deps torch==2.13.0 nvidia-cuda-runtime==13.0.96 nvidia-cuda-cupti==13.0.85)
fi
marker="$dir/.setup-libtorch-done"   # records what was installed

mkdir -p "$(dirname "$dir")"
exec 9>"$dir.lock" && flock 9        # one installer at a time
if [[ ! -f "$marker" || "$(cat "$marker")" != "${args[*]}" ]]; then
  if [[ -e "$dir" && ! -f "$marker" && ! -d "$dir/torch" ]]; then
    echo "setup-libtorch: $dir exists and is not a torch install; move it away" >&2
    exit 1
  fi
  # Install beside the target, then rename: an interrupted install never looks
  # finished (pip --target would also skip dirs left over from a failed run).
  tmp="$dir.partial"
  rm -rf "$tmp"
  echo "setup-libtorch: installing ${args[*]} into $dir (minutes)" >&2
  "${PYTHON:-python3}" -m pip install --target "$tmp" --no-cache-dir \
    --only-binary=:all: --disable-pip-version-check --root-user-action=ignore \
    "${args[@]}" >&2
  test -f "$tmp/torch/lib/libtorch_cpu.so" && test -d "$tmp/torch/include/torch"
  echo "${args[*]}" > "$tmp/.setup-libtorch-done"
  rm -rf "$dir"
  mv "$tmp" "$dir"
fi
# Canonical path, so an rpath built from it sits beside the real nvidia/ dir.
real="$(cd "$dir/torch" && pwd -P)"
link_into_project "$real"
echo "$real"
