"""A wheel built by maturin installs into a fresh virtual environment, with
no Rust and no checkout, and runs the environment there."""

import subprocess
import sys
import venv

import pytest


def test_a_wheel_installs_into_a_fresh_venv_and_runs(tmp_path, repo):
    pytest.importorskip("maturin")
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "maturin", "build", "--release", "--quiet",
         "--manifest-path", str(repo / "python" / "Cargo.toml"), "--out", str(dist)],
        check=True,
    )
    (wheel,) = dist.glob("wtln-*.whl")
    fresh = tmp_path / "fresh"
    venv.create(fresh, with_pip=True)
    python = fresh / "bin" / "python"
    subprocess.run([python, "-m", "pip", "install", "-q", "--disable-pip-version-check", wheel], check=True)
    probe = (
        "import gymnasium as gym, wtln; "
        "env = gym.make('wtln/Explore-v0', action='grid'); "
        "obs, _ = env.reset(seed=0); "
        "obs, r, *_ = env.step(int(env.unwrapped.action_masks().argmax())); "
        "print(wtln.__version__, obs['maps'].shape, r >= 0)"
    )
    # From outside the checkout, so that nothing of it is importable.
    out = subprocess.run([python, "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.split()[0] == "0.1.0" and out.stdout.strip().endswith("True"), out.stdout
