#!/usr/bin/env bash
# The Python bindings' CI: build and install the package (pip + maturin) into a fresh venv,
# then run its tests against the release CLI binary. Run from the repository root, after
# `cargo build --release` (the tests compare with target/release/uuvlmi, or $UUVLMI_BIN).
# Needs python3 with venv and pip; maturin, numpy and pytest come from the package index.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

# maturin builds through cargo, which honours CARGO_TARGET_DIR. With the repository's target/,
# most registry crates compiled by the root's `--workspace --all-targets` build are reused
# (same versions: python/Cargo.lock started as a copy of Cargo.lock; same features: see
# python/Cargo.toml). Still compiled here: pyo3, the crates whose build hash pyo3 changes
# (it enables once_cell's default features: gemm, faer, clarabel) and the repository's own
# crates (lapack-faer, lmi, uuvlmi: cargo hashes path crates by their path relative to the
# workspace root, so each workspace gets its own copy). Later runs reuse all of it.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
export UUVLMI_BIN="${UUVLMI_BIN:-$CARGO_TARGET_DIR/release/uuvlmi}"

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "== python bindings: venv in $tmp"
python3 -m venv "$tmp/venv"
py="$tmp/venv/bin/python"
started=$(date +%s)
"$py" -m pip install --quiet --disable-pip-version-check ./python pytest
echo "pip install ./python pytest: $(( $(date +%s) - started )) s"
"$py" -c 'import uuvlmi; print("uuvlmi", uuvlmi.__version__, "from", uuvlmi.__file__)'

echo "== python bindings: tests"
# From a folder outside the source tree, so `import uuvlmi` is the installed package.
(cd "$tmp" && "$py" -m pytest "$repo/python/tests" -q -p no:cacheprovider)
