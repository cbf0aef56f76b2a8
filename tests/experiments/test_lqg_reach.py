"""experiments.lqg_reach: the LQG clone on the agent's inputs, its table and bad input."""

import json

import pytest

from experiments import lqg_reach


def test_the_clone_on_the_agents_inputs_drives_nearly_as_lqg_does(tmp_path):
    """The memoryless least-squares clone explains most of LQG's actions (R^2 0.71 and 0.78
    on the passenger car) and drives the scoring roads within about 8 % of its seat a_w."""
    out = tmp_path / "reach"
    assert lqg_reach.main(["--episodes", "1", "--out", str(out)]) == 0
    rows = {r["controller"]: r for r in json.loads((out / "results.json").read_text())["rows"]}
    clone, lqr = rows["clone of lqr"], rows["lqr"]
    assert min(clone["r2"]) > 0.6
    assert clone["seat_a_w"] < 1.15 * lqr["seat_a_w"]
    assert rows["passive"]["seat_a_w"] > 1.5 * lqr["seat_a_w"]
    assert "| clone of lqr |" in (out / "results.md").read_text()


@pytest.mark.parametrize("argv", [["--episodes", "0"], ["--speeds", "fast"],
                                  ["--speeds", "100"], ["--speeds", "nan"], ["--classes", "Z"],
                                  ["--classes", ","], ["--agents", "no/such/run"],
                                  ["--vehicle", "tank"]])
def test_bad_arguments_are_refused(argv, tmp_path, capsys):
    with pytest.raises(SystemExit):
        lqg_reach.main([*argv, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_ppo_from_the_clone_starts_where_the_clone_is(tmp_path):
    out = tmp_path / "reach"
    assert lqg_reach.main(["--classes", "C", "--speeds", "20", "--episodes", "1",
                           "--ppo-steps", "16384", "--critic-steps", "16384",
                           "--out", str(out)]) == 0
    rows = {r["controller"]: r for r in json.loads((out / "results.json").read_text())["rows"]}
    start = rows["ppo-from-clone-start (last)"]
    assert start["seat_a_w"] == pytest.approx(rows["clone of lqr"]["seat_a_w"], rel=0.05)
    assert "ppo-from-clone (kept)" in rows
    # The finished run is scored again; another run in its place is refused.
    assert lqg_reach.main(["--classes", "C", "--speeds", "20", "--episodes", "1",
                           "--ppo-steps", "16384", "--critic-steps", "16384",
                           "--out", str(out)]) == 0
    with pytest.raises(ValueError, match="finished run"):
        lqg_reach.main(["--classes", "C", "--speeds", "20", "--episodes", "1",
                        "--ppo-steps", "32768", "--critic-steps", "16384", "--out", str(out)])
