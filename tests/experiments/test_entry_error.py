"""The entry-error command: its exact-sample reading against delayed signals, one short
cell end to end, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.entry_error import exact_read_entries, main


def _delayed(front: np.ndarray, lag: float) -> np.ndarray:
    """A record whose rear column is ``front`` ``lag`` samples later (``lag`` an integer)."""
    d = int(lag)
    rear = np.concatenate([np.full(d, front[0]), front[:-d]])
    return np.column_stack([front, rear])


def test_exact_read_at_an_integer_delay_is_the_oracle_entry():
    rng = np.random.default_rng(3)
    road = _delayed(np.cumsum(rng.standard_normal(600)), 9.0)
    t = np.arange(100, 580)
    for i in range(1, 10):  # entry 9 reads at the delay itself: the newest front sample
        np.testing.assert_allclose(exact_read_entries(road, np.full(600, 9.0), t, i),
                                   road[t + i, 1] - road[t, 1], rtol=0, atol=1e-12)


def test_exact_read_at_a_fractional_delay_follows_a_slow_sine():
    lag, dt, f = 8.67, 0.01, 1.5
    k = np.arange(800)
    road = np.column_stack([np.sin(2 * np.pi * f * k * dt),
                            np.sin(2 * np.pi * f * (k - lag) * dt)])
    t = np.arange(50, 780)
    w = 2 * np.pi * f * dt
    # 4-point Lagrange (entries 1-7), error of order w^4 / 24; linear within the newest
    # sample (entry 8, 0.67 samples back), w^2 mu (1 - mu) / 2
    for i, bound in ((1, w**4 / 24), (4, w**4 / 24), (8, w**2 * 0.67 * 0.33 / 2)):
        err = exact_read_entries(road, np.full(800, lag), t, i) - (road[t + i, 1] - road[t, 1])
        assert np.abs(err).max() < 1.05 * bound
    with pytest.raises(ValueError, match="entry 1 reads outside the record"):
        exact_read_entries(road, np.full(800, lag), np.arange(0, 10), 1)


def test_one_short_cell(tmp_path, capsys):
    out = tmp_path / "ee"
    res = main(["--class", "C", "--speed", "20", "--seed", "1", "--episode-seconds", "20",
                "--score-seconds", "8", "--out", str(out)])
    record = json.loads((out / "results.json").read_text())
    assert record["command"].startswith("python -m experiments.entry_error --class C")
    assert record["estimator_options"] == {}  # the estimator's defaults
    assert not list(out.glob("*.tmp"))
    assert res["delay"]["true"] == pytest.approx(13.0)  # the paper's car at 20 m/s
    assert res["entries"] == list(range(1, len(res["observed"]) + 1))
    # At an integer delay the estimator's reading of the exact samples is the oracle entry.
    assert min(res["exact_read"]) == pytest.approx(1.0, abs=1e-9)
    for key in ("observed", "no_noise", "exact_read_estimated_delay", "sample_bound"):
        assert all(0.0 <= m <= 1.0 + 1e-12 for m in res[key])
    assert max(res["observed"]) < 1.0
    assert len(res["front_error"]) == len(res["road_rms"]) == 6
    # The paper's car: m_w / k_w, -k_b / k_w, -b_b / k_w on both axles.
    assert res["coefficients"] == [pytest.approx([36 / 1e5, -16000 / 1e5, -100 / 1e5])] * 2
    # At a whole-sample delay, without noise, the fitted a_1 and a_2 are the vehicle's to 5 %.
    ratio = np.array(res["coefficient_ratio_no_noise"]["mean"])
    assert ratio.shape == (2, 3)
    np.testing.assert_allclose(ratio[:, :2], 1.0, atol=0.05)
    printed = capsys.readouterr().out
    assert "| 5-10 |" in printed and "| a_1 |" in printed


@pytest.mark.parametrize("argv, message", [
    (["--score-seconds", "50", "--episode-seconds", "40"], "--score-seconds"),
    (["--seed", "-1"], "--seed"),
    (["--speed", "0"], "--speed"),
    (["--fit-band", "0.01,20"], "--fit-band 0.01,20: f_hp"),
    (["--fit-shelf", "2,0.25", "--fit-band", "0.01,20"],
     "--fit-band 0.01,20, --fit-shelf 2,0.25: f_hp"),
    (["--fit-shelf", "2,0"], "0 < GAIN < 1"),
    (["--car", "sports"], "--car"),
    (["--settle", "7"], "--settle 7: warmup=10.0 s leaves less than"),
    (["--speed-bias", "nan"], "--speed-bias"),
])
def test_bad_input_names_the_option(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit):
        main(argv + ["--out", str(tmp_path / "out")])
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_perturbed_car_a_speed_bias_and_settle_reach_the_drive(tmp_path):
    from estimators.identification import perturbed_params
    from experiments.entry_error import linearised_coefficients

    args = ["--class", "C", "--speed", "20", "--seed", "1", "--episode-seconds", "20",
            "--score-seconds", "8", "--car", "perturbed"]
    res = main(args + ["--speed-bias", "-0.03", "--out", str(tmp_path / "ee")])
    assert res["car"] == "perturbed" and res["speed_bias"] == -0.03
    # Scored against the perturbed vehicle's coefficients, which differ from the paper's.
    assert res["coefficients"] == linearised_coefficients(perturbed_params())
    assert res["coefficients"] != [pytest.approx([36 / 1e5, -16000 / 1e5, -100 / 1e5])] * 2
    # The perturbed car is the one driven: without noise its a_2 is fitted within 2 % (the
    # paper's car driven would give k_b / k_w 15 % off the perturbed one's).
    ratio = np.array(res["coefficient_ratio_no_noise"]["mean"])
    np.testing.assert_allclose(ratio[:, 1], 1.0, atol=0.02)
    record = json.loads((tmp_path / "ee" / "results.json").read_text())
    assert "--car perturbed --speed-bias -0.03" in record["command"]
    # The bias and settle reach the estimator: each changes the entries.
    plus = main(args + ["--speed-bias", "0.03", "--out", str(tmp_path / "plus")])
    later = main(args + ["--speed-bias", "-0.03", "--settle", "3",
                         "--out", str(tmp_path / "later")])
    assert later["estimator_options"] == {"settle": 3.0}
    assert plus["observed"] != res["observed"]
    assert later["observed"] != res["observed"]


def test_run_rejects_an_unknown_car():
    from experiments.entry_error import run

    with pytest.raises(ValueError, match="car must be one of"):
        run(car="sports")
