#!/usr/bin/env bash
# Runs every test of the project: the Rust workspace (unit, integration, doc tests) and the
# Python package's pytest suite in a fresh virtual environment. Needs only cargo, python3 and
# the package registries.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== hygiene: rustfmt and clippy"
cargo fmt --all --check
cargo clippy --workspace --all-targets --release --quiet -- -D warnings

echo "== cargo test (workspace)"
cargo test --workspace --release

echo "== python: venv, build, pytest"
VENV="${TPKIT_VENV:-target/py-venv}"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet "maturin>=1.16,<2" "numpy>=1.22" "pytest>=7" \
  scipy cvxpy clarabel control teneva distributed "hypothesis>=6" \
  matplotlib mypy numpydoc pdoc   # the cross-check peers (teneva: the TT-cross of benches/compare.py; distributed: the Dask executor test), the fuzz test, the plots, the stub and docstring checks, the API reference
rm -rf target/wheels
"$VENV/bin/python" -m maturin build --release --quiet -m py/Cargo.toml -o target/wheels
"$VENV/bin/python" -m pip install --quiet --force-reinstall --no-deps target/wheels/*.whl
echo "== benches/compare.py --smoke (the peer comparison must not rot)"
"$VENV/bin/python" benches/compare.py --smoke
echo "== benches/main_job.py --runs 1 (the main job's phase timer must not rot either)"
"$VENV/bin/python" benches/main_job.py --runs 1 target/release/tpkit target/release/tpkit   # twice: the ratio lines too
echo "== stubtest: _tpkit.pyi against the built module"
VENV_PY="$(cd "$VENV/bin" && pwd)/python"   # absolute, without resolving the venv's symlink
(cd "$(mktemp -d)" && "$VENV_PY" -m mypy.stubtest tpkit._tpkit)
echo "== API reference: target/api-docs/index.html from the docstrings (a warning fails the build)"
rm -rf target/api-docs
"$VENV_PY" -W error -m pdoc tpkit --docformat numpy -o target/api-docs
echo "== pytest"
"$VENV/bin/python" -m pytest -q py/tests
