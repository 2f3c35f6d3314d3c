#!/usr/bin/env bash
# The Python bindings' CI: build and install the package (pip + maturin) into a fresh venv,
# then run its tests against the release CLI binary. Run from the repository root, after
# `cargo build --release` (the tests compare with target/release/uuvlmi, or $UUVLMI_BIN).
# Needs python3 with venv and pip; maturin, numpy and pytest come from the package index.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

# maturin builds through cargo, which honours CARGO_TARGET_DIR. With the repository's target/,
# the registry crates compiled by the root's `--workspace --all-targets` release build are
# reused where their build hash matches (same versions: python/Cargo.lock started as a copy of
# Cargo.lock; same features: see python/Cargo.toml). Still compiled here (about 25 crates):
# pyo3 with its macros; the crates whose hash PyO3's macros change (they enable features of
# `syn` 3 that the root's graph lacks, so every proc macro built on it compiles again, and the
# crates using those: serde, thiserror, clap, npyz, faer, clarabel); the repository's own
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
