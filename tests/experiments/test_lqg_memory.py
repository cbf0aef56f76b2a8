"""experiments.lqg_memory: LQG's seat a_w against the length of the drive before scoring."""

import json

import pytest

from experiments import lqg_memory


def test_the_table_holds_every_controller_and_burn_in(tmp_path):
    out = tmp_path / "memory"
    assert lqg_memory.main(["--vehicle", "paper", "--burn-ins", "0,2", "--episodes", "1",
                            "--episode-seconds", "1", "--out", str(out)]) == 0
    rows = {r["controller"]: r for r in json.loads((out / "results.json").read_text())["rows"]}
    assert set(rows) == {"passive", "skyhook", "lqr", "lqr, kalman_accel_noise 0"}
    assert all(set(r["seat_a_w"]) == {"0", "2"} for r in rows.values())
    assert rows["lqr, kalman_accel_noise 0"]["slowest_error_mode_s"] > 60.0
    assert rows["lqr"]["slowest_error_mode_s"] < rows["lqr, kalman_accel_noise 0"][
        "slowest_error_mode_s"]
    assert "| B = 0 s | B = 2 s |" in (out / "results.md").read_text()


@pytest.mark.parametrize("argv", [["--burn-ins", "10,-1"], ["--burn-ins", "ten"],
                                  ["--burn-ins", "nan"], ["--episodes", "0"]])
def test_bad_arguments_are_refused(argv, tmp_path):
    with pytest.raises(SystemExit):
        lqg_memory.main([*argv, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()
