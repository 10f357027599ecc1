"""The way back: a policy trained in Python and exported as TorchScript runs
as a named row of `wtln table`, with its feasibility mask."""

import csv
import sys

import pytest

from conftest import REPO, run

torch = pytest.importorskip("torch", reason="the TorchScript round trip needs PyTorch (scripts/test-python.sh installs it)")


def test_a_dagger_policy_trained_for_a_few_steps_runs_as_a_table_row(wtln_bin, tmp_path):
    policy = tmp_path / "mine.pt"
    trained = run(
        [sys.executable, REPO / "python/examples/dagger_mcts.py", "--out", policy,
         "--rounds", "1", "--steps", "4", "--envs", "2", "--epochs", "1"],
        cwd=tmp_path,
    )
    assert trained.returncode == 0, trained.stderr
    assert f"mine={policy.resolve()}" in trained.stdout

    out = tmp_path / "table"
    table = run(
        [wtln_bin, "table", "--maps", "1", "--obstacles", "1,2", "--planners", f"mine={policy}", "--out", out],
        cwd=REPO,
    )
    assert table.returncode == 0, table.stderr
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert [(r["planner"], r["obstacles"]) for r in rows] == [("mine", "1"), ("mine", "2")]
    assert all(float(r["min_clearance_m"]) > 0.0 for r in rows)


def test_the_mask_reaches_a_six_input_module(wtln_bin, tmp_path):
    class MaskChecked(torch.nn.Module):
        def forward(self, maps, local, state, h, c, feasible):
            if feasible.shape != (1, 289):
                raise ValueError("no mask")
            # Stay (the centre point) only when it is the sole feasible point.
            delta = torch.zeros(1, 2) + (feasible.sum() - 1.0).clamp(0.0, 1.0)
            return delta, h, c

    policy = tmp_path / "masked.pt"
    torch.jit.script(MaskChecked()).save(str(policy))
    table = run(
        [wtln_bin, "table", "--maps", "1", "--obstacles", "1", "--planners", f"masked={policy}", "--out", tmp_path / "t"],
        cwd=REPO,
    )
    assert table.returncode == 0, table.stderr
