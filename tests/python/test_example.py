"""examples/python/score_and_train.py end to end on a real OTDF target file (small settings)."""
import json
import os
import subprocess
import sys

import pytest

import otdf  # noqa: F401  (the module must import)

SOURCE_DIR = os.environ.get("OTDF_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED = os.environ.get("OTDF_SHARED", os.environ.get("OTDF_SHARED_DEFAULT", os.path.join(SOURCE_DIR, "..", "shared")))
TARGET = os.path.join(SHARED, "data", "otdf-target", "hopper_kinematic_medium.hdf5")


@pytest.mark.skipif(not os.path.exists(TARGET), reason=f"no real target data ({TARGET})")
def test_score_and_train_example(tmp_path):
    out = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "examples", "python", "score_and_train.py"),
                          "--target", TARGET, "--out", str(tmp_path), "--source-rows", "1500", "--steps", "40",
                          "--eval-episodes", "2", "--horizon", "50", "--small-nets", "--threads", "1"],
                         check=True, capture_output=True, text=True)
    r = json.loads(out.stdout)
    assert r["robot"] == "hopper" and r["shift"] == "kinematic" and r["source_rows"] == 1500
    # the official source reading drops the time-limit rows (horizon 50) and the last row
    assert 1500 - 1500 // 50 <= r["scored_rows"] < 1500
    assert r["target_rows"] > 1000 and r["score_max"] <= 0 and r["train_steps"] == 40
    assert r["eval_mean_return"] == r["eval_mean_return"]  # a number, not NaN
    assert "score" in out.stderr  # progress on stderr
