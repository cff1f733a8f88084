"""Shared helpers of the Python tests."""

import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


def infimix_cli():
    """The `infimix` binary, to compare with the Rust library's results:
    $INFIMIX_BIN, or the workspace's target/release or target/debug build
    (`cargo test --workspace` builds target/debug/infimix). Without one the
    comparison tests are skipped, with the reason."""
    given = os.environ.get("INFIMIX_BIN")
    if given:
        if not os.access(given, os.X_OK):
            raise FileNotFoundError(f"INFIMIX_BIN={given} is not an executable")
        return given
    for profile in ("release", "debug"):
        exe = REPO / "target" / profile / "infimix"
        if os.access(exe, os.X_OK):
            return str(exe)
    pytest.skip("no infimix binary: run `cargo build -p infimix-cli` or set INFIMIX_BIN")
