"""``python -m experiments.closed_loop_preview --agent DIR``: the estimated preview's quality
while a controller drives, against passive driving.

The estimated preview is scored by ``python -m experiments.online_quality`` on its own
drives. Here the same roads are driven twice by the same blind controller, once with the
``"oracle"`` observation and once with ``"estimated"`` (the registered id's measurement:
sensor noise x1, the odometry-like speed; the controller reads only the blind part, so both
drives are the same motion), and every preview entry of the estimated observation is
compared with the oracle's same entry: the correlation and the RMS ratio estimate/true,
over 10 s after a 5 s settling, 8 roads per cell (training-range seeds). Controllers:
``passive`` and the blind agent or classical controller ``--agent`` (a train.py run
directory or a controller name).

Writes ``results.md`` and ``results.json`` to ``--out`` (atomically).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

ENTRIES = {"preview 1": 12, "preview 5": 16, "preview 10": 21, "front - rear now": 32}


def drive(policy, mode: str, road_class: str, speed: float, seeds: list[int],
          steps: int = 1500) -> np.ndarray:
    """Observations (steps, n, n_obs) of ``mode`` with ``policy`` acting on the blind part."""
    from road_env.config import REGISTERED_KWARGS
    from road_env.observation import N_BLIND
    from road_env.vector_env import HalfCarVectorEnv

    env = HalfCarVectorEnv(num_envs=len(seeds), **{**REGISTERED_KWARGS, "observation": mode,
                                                   "road_class": road_class, "speed": speed,
                                                   "episode_seconds": steps * 0.01})
    obs, _ = env.reset(seed=seeds)
    policy.reset()
    start = np.ones(len(seeds), dtype=bool)
    out = []
    for _ in range(steps):
        blind = obs[:, :N_BLIND]
        a, _ = policy.predict(blind, episode_start=start)
        start[:] = False
        obs, *_ = env.step(np.asarray(a, dtype=np.float64))
        out.append(obs.copy())
    env.close()
    return np.array(out)


def main(argv: list[str] | None = None) -> int:
    """Drive, compare, write the tables; returns the exit code."""
    from agents.baselines import CONTROLLERS, make_controller
    from agents.training import load_agent, tuning_seeds, write_json_atomic, write_text_atomic

    parser = argparse.ArgumentParser(prog="python -m experiments.closed_loop_preview",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--agent", required=True,
                        help="a blind train.py run directory or a blind controller name")
    parser.add_argument("--out", default="results/closed_loop_preview")
    args = parser.parse_args(argv)
    agent = (make_controller(args.agent) if args.agent in CONTROLLERS
             else load_agent(args.agent))
    if agent.observation != "blind":
        parser.error(f"--agent must act on the blind observation, got {agent.observation!r}")
    seeds = tuning_seeds(7, 8)
    rows = []
    for name, policy in (("passive", make_controller("passive")), (args.agent, agent)):
        for c in ("A", "C", "E"):
            for v in (10.0, 20.0, 30.0):
                o = drive(policy, "oracle", c, v, seeds)[500:]
                e = drive(policy, "estimated", c, v, seeds)[500:]
                row = {"controller": name, "road_class": c, "speed": v}
                for label, k in ENTRIES.items():
                    row[f"{label} corr"] = float(np.corrcoef(o[..., k].ravel(),
                                                             e[..., k].ravel())[0, 1])
                    row[f"{label} rms ratio"] = float(e[..., k].std() / o[..., k].std())
                rows.append(row)
    command = "python -m experiments.closed_loop_preview " + " ".join(
        sys.argv[1:] if argv is None else argv)
    head = "| controller | class | speed | " + " | ".join(
        f"{label}: corr, rms ratio" for label in ENTRIES) + " |"
    lines = ["# The estimated preview while a controller drives", "",
             f"Command: `{command}`", "",
             "Correlation of each estimated preview entry with the oracle's same entry, and "
             "the RMS ratio estimate/true, on the same drive (8 roads per cell, 10 s after 5 s).",
             "", head, "|---|---|---|" + "---|" * len(ENTRIES)]
    for r in rows:
        lines.append(f"| {r['controller']} | {r['road_class']} | {r['speed']:g} | " + " | ".join(
            f"{r[f'{label} corr']:.2f}, {r[f'{label} rms ratio']:.2f}" for label in ENTRIES)
            + " |")
    write_text_atomic(f"{args.out}/results.md", "\n".join(lines) + "\n")
    write_json_atomic(f"{args.out}/results.json", {"command": command, "rows": rows})
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
