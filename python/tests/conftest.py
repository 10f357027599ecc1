"""Shared fixtures: the repository, the `wtln` binary, a short scenario."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def wtln_bin() -> Path:
    """The release binary `cargo test --release` built (or $WTLN_BIN)."""
    path = Path(os.environ.get("WTLN_BIN", REPO / "target" / "release" / "wtln"))
    if not path.exists():
        pytest.fail(f"{path} is missing: build it with `cargo build --release` (or set WTLN_BIN)")
    return path


@pytest.fixture(scope="session")
def short_scenario(tmp_path_factory) -> Path:
    """The paper's scenario with a 5 s timeout, so episodes end within 10 steps."""
    path = tmp_path_factory.mktemp("scenario") / "short.toml"
    path.write_text(
        'name = "short"\nseed = 2022\nmaps_per_count = 4\nobstacle_counts = [1, 2, 3]\n'
        "[episode]\nt_max_s = 5.0\n"
    )
    return path


def run(cmd, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, check=False, **kwargs)
