#!/usr/bin/env bash
# Builds the Python package infimix and runs its tests, in a virtual
# environment: .ci/run calls it after the Rust tests; run it by hand the same way.
#
#   crates/infimix-py/run-tests.sh            # venv in $INFIMIX_PY_VENV (default: a temporary one)
#
# The crate is outside the Cargo workspace (see its Cargo.toml), so it has its
# own Cargo.lock; it builds into target/infimix-py at the checkout's root (its
# .cargo/config.toml). Cargo runs without --locked here: when the library
# gains a dependency, the crate's Cargo.lock gains it too (its other pins stay),
# instead of this step failing until someone refreshes it. mypy checks the
# installed package, the tests and examples/python against the package's types,
# and stubtest checks python/infimix/_core.pyi against the compiled module; an
# error fails the run. Prints pytest's summary line last.
set -euo pipefail
cd "$(dirname "$0")"

venv="${INFIMIX_PY_VENV:-}"
if [ -z "$venv" ]; then
  venv=$(mktemp -d)/venv
fi
# The versions these tests were run with (December 2026).
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
  maturin==1.16.0 numpy==2.4.6 scipy==1.17.1 scikit-learn==1.9.1 pytest==9.2.0 mypy==2.5.0

echo "== infimix-py: cargo fmt --check, clippy"
cargo fmt --check
export PYO3_PYTHON="$venv/bin/python"
cargo clippy --all-targets -- -D warnings

echo "== infimix-py: maturin build, pip install"
wheels=$(mktemp -d)
"$venv/bin/maturin" build --release --quiet --interpreter "$venv/bin/python" --out "$wheels"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$wheels"/infimix-*.whl
rm -rf "$wheels"

echo "== infimix-py: mypy, stubtest"
# Configured in pyproject.toml ([tool.mypy]); run here, in the crate's
# directory, `infimix` is the installed wheel (python/ is not on the path), so
# the checks see what a user's mypy sees. The cache is kept out of the tree.
mypy_cache=$(mktemp -d)
"$venv/bin/mypy" --cache-dir "$mypy_cache" -p infimix
"$venv/bin/mypy" --cache-dir "$mypy_cache" tests ../../examples/python
# stubtest writes .mypy_cache into its working directory whatever it is told,
# so it runs in the cache's.
python=$(cd "$venv/bin" && pwd)/python
(cd "$mypy_cache" && "$python" -m mypy.stubtest --mypy-config-file "$OLDPWD/pyproject.toml" infimix._core)
rm -rf "$mypy_cache"

echo "== infimix-py: pytest"
# `import infimix` is the installed wheel (the sources are under python/, not on sys.path).
"$venv/bin/python" -m pytest -q -p no:cacheprovider tests
