#!/usr/bin/env bash
# The Python front's tests (python/tests): a virtual environment in
# target/python-venv with the `wtln` package built from python/ by maturin,
# gymnasium, pytest, tqdm and PyTorch (for the TorchScript round trip), then
# pytest. Runs after `cargo test --release`, whose binary the tests call.
#
# Environment:
#   WTLN_VENV   the virtual environment (default target/python-venv)
#   PYTHON      interpreter that makes it (default python3, 3.9 or newer)
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${WTLN_VENV:-target/python-venv}"
[[ -x "$venv/bin/python" ]] || "${PYTHON:-python3}" -m venv "$venv"
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
# torch 2.13.0 is the libtorch that tch links (scripts/setup-libtorch.sh).
"${pip[@]}" install "./python[test,examples]" "torch==2.13.0"
exec "$venv/bin/pytest" -q python/tests
