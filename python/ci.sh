#!/usr/bin/env bash
# The Python bindings' CI: build and install the package (pip + maturin) into a fresh venv,
# then run its tests against the release CLI binary. Run from the repository root, after
# `cargo build --release` (the tests compare with target/release/uuvlmi, or $UUVLMI_BIN).
# Needs python3 with venv and pip; maturin, numpy, pytest and mypy come from the package index, and
# so do dask, distributed and pyarrow (the `dask` extra: the campaign tests on a LocalCluster). The
# extra adds about 15 s to the install below with pip's cache warm (33 s to fetch and install the
# three cold) and about 10 s of tests (python/tests/test_campaign.py).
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
"$py" -m pip install --quiet --disable-pip-version-check "./python[dask]" pytest mypy
echo "pip install ./python[dask] pytest mypy: $(( $(date +%s) - started )) s"
"$py" -c 'import uuvlmi; print("uuvlmi", uuvlmi.__version__, "from", uuvlmi.__file__)'

echo "== python bindings: types (mypy $("$py" -m mypy --version | cut -d' ' -f2))"
# --strict: every function annotated, no implicit Any from untyped calls, no unused
# `type: ignore`, ... (mypy --help lists the flags it turns on). Three checks, each failing CI:
# - the wrapper's source against the native module's stub (python/src/uuvlmi/_uuvlmi.pyi);
# - the stub against the compiled module (stubtest imports the installed extension: every
#   function on both sides, argument names, kinds (positional-only) and defaults; not their
#   types, which the compiled module does not declare);
# - a user's code against the installed package (python/tests/typing_client.py, run from
#   outside the source tree so `uuvlmi` is the installed one: it needs the py.typed marker, and
#   its `type: ignore`s must each be an error, e.g. a misspelt keyword).
mypy=("$py" -m mypy --strict --cache-dir "$tmp/mypy-cache")
(cd "$tmp" && "${mypy[@]}" "$repo/python/src/uuvlmi")
(cd "$tmp" && "$py" -m mypy.stubtest --concise uuvlmi._uuvlmi && echo "stubtest: uuvlmi._uuvlmi matches its stub")
(cd "$tmp" && "${mypy[@]}" "$repo/python/tests/typing_client.py")

echo "== python bindings: tests"
# From a folder outside the source tree, so `import uuvlmi` is the installed package.
(cd "$tmp" && "$py" -m pytest "$repo/python/tests" -q -p no:cacheprovider)
