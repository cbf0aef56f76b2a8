"""``python -m road_env.demo``: a passive-suspension episode on a class-C road, with its
ISO 2631-1 comfort report (driver seat, Wk weighting)."""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import road_env  # noqa: F401  (registers the environment)
from road_env.comfort import iso2631
from road_env.observation import BODY_ACC_SCALE, DEFLECTION_SCALE


def run(road_class: str = "C", speed: float = 20.0, seconds: float = 10.0, seed: int = 0
        ) -> dict[str, float]:
    """Drive the paper's car passively; returns the seat comfort report and travel figures."""
    # control_dt = sim_dt = 1 ms so that the seat acceleration is recorded at 1 kHz; exact
    # sensors, so that the report is of the car's true motion.
    env = gym.make("road_env/HalfCar-v0", road_class=road_class, speed=speed,
                   episode_seconds=seconds, control_dt=1e-3, observation="blind",
                   max_episode_steps=round(seconds / 1e-3), sensor_noise=0.0,
                   speed_bias_range=0.0, speed_noise=0.0)
    obs, _ = env.reset(seed=seed)
    seat, travel, reward = [obs[6] * BODY_ACC_SCALE], [obs[:2] * DEFLECTION_SCALE], 0.0
    while True:
        obs, r, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        seat.append(obs[6] * BODY_ACC_SCALE)
        travel.append(obs[:2] * DEFLECTION_SCALE)
        reward += r
        if terminated or truncated:
            break
    report = iso2631(np.asarray(seat, dtype=np.float64), 1e-3)
    travel_arr = np.asarray(travel)
    print(f"Passive suspension, paper's vehicle, ISO 8608 class {road_class} road at "
          f"{speed:g} m/s for {seconds:g} s (seed {seed})")
    print(report)
    print(f"suspension travel RMS (front, rear): {travel_arr.std(axis=0).round(4).tolist()} m,"
          f" max |travel| {np.abs(travel_arr).max():.4f} m")
    print(f"episode return: {reward:.2f}" + (f"  (ended: {info['error']})" if terminated
                                             else ""))
    return {"a_w": report.a_w, "vdv": report.vdv, "travel_max": float(np.abs(travel_arr).max())}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road-class", default="C")
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    run(args.road_class, args.speed, args.seconds, args.seed)


if __name__ == "__main__":
    main()
