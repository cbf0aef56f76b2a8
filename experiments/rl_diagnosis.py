"""``python -m experiments.rl_diagnosis``: why PPO fails on this environment with the usual
settings, measured one change at a time.

Each variant is the PPO recipe of ``hyperparams/ppo.yml`` with one setting changed (the
last, ``sb3-defaults``, changes all of them back to stable-baselines3's defaults), trained
by train.py's own path (:func:`train.run`, batched env, blind observation, the paper's car)
for ``--timesteps`` steps on training seed ``--seed``, then scored on the evaluation
protocol's cells on *training-range* roads (those of the controllers' gain search, never
the held-out evaluation roads): the environment's own return per road class (mean over
speeds 10/20/30 m/s and events none/bump/pothole), beside passive, the tuned added damper
(``added-damping``) and the one-line damping policy ``a = -obs[2:4]``.

Writes ``results.md`` and ``results.json`` to ``--out`` (atomically) and each variant's
train.py run directory to ``--out/runs``; a variant whose run directory holds a model is
scored again without training (delete its directory to retrain it). ``--jobs`` variants
train at a time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from agents.hyperparams import FEATURES_WRAPPER, ROADS_WRAPPER, SCALED_REWARD_WRAPPER

ROOT = Path(__file__).resolve().parent.parent
_ROADS = {ROADS_WRAPPER: {
    "classes": "A,B,C,D,E", "speeds": "10:30", "events": "none,bump,pothole",
    "episodes_per_drive": 6}}
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "recipe": ("hyperparams/ppo.yml as it is", {}),
    "gamma-0.99": ("discount 0.99: a 1 s horizon at 100 Hz", {"gamma": 0.99}),
    "gae-0.95": ("GAE lambda 0.95: advantages over about 0.2 s", {"gae_lambda": 0.95}),
    "white-noise": ("no gSDE: independent Gaussian exploration at every 10 ms step "
                    "(std 0.37)", {"use_sde": False,
                                   "policy_kwargs": "dict(log_std_init=-1.0, "
                                                    "net_arch=[64, 64])"}),
    "no-velocity-inputs": ("without the mount-velocity features (the memoryless blind "
                           "observation only)",
                           {"env_wrapper": [_ROADS, SCALED_REWARD_WRAPPER]}),
    "no-road-scale": ("the reward not divided by the road's Gd(n0) v (classes A-E span 256x)",
                      {"env_wrapper": [_ROADS, FEATURES_WRAPPER]}),
    "squash": ("tanh-squashed actions instead of a Gaussian clipped to [-1, 1]",
               {"policy_kwargs": "dict(log_std_init=-2.0, net_arch=[64, 64], "
                                 "squash_output=True)"}),
    "lr-3e-4": ("learning rate 3e-4 (SB3's default)", {"learning_rate": 3e-4}),
    "sb3-defaults": ("SB3's PPO defaults (gamma 0.99, lambda 0.95, lr 3e-4, no gSDE, std 1, "
                     "no normalisation, no road scaling, no velocity inputs; 2048 steps per "
                     "update, minibatch 64), 64 batched envs",
                     {"gamma": 0.99, "gae_lambda": 0.95, "learning_rate": 3e-4,
                      "use_sde": False, "normalize": False, "n_steps": 32,
                      "batch_size": 64, "env_wrapper": [_ROADS],
                      "policy_kwargs": "dict(net_arch=[64, 64])"}),
}


def _train(args: tuple[str, dict[str, Any], int, int, str]) -> dict[str, Any]:
    name, overrides, timesteps, seed, out = args
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import train

    run_dir = Path(out) / "runs" / name
    if (run_dir / "model.zip").exists():
        return {"variant": name, "dir": str(run_dir), "seconds": None}
    if run_dir.exists():
        raise ValueError(f"{run_dir} holds an unfinished run; remove it or use another --out")
    cfg = train.config_from_options({
        "algo": "ppo", "observation": "blind", "seed": seed, "timesteps": timesteps,
        "algo_kwargs": json.dumps(overrides), "final_eval_episodes": 0, "no_compare": True})
    cfg.update(command=f"python -m experiments.rl_diagnosis (variant {name})", name=name,
               torch_threads=1)
    train.prepare_run(cfg, run_dir)
    t0 = time.time()
    train.run(cfg, run_dir, resume=False, progress=False, compare=False)
    return {"variant": name, "dir": str(run_dir), "seconds": round(time.time() - t0, 1)}


class _Linear:
    """``a = -k obs[2:4]``: k = 1 acts as 3000 N s/m of added damping."""

    observation, estimator, actuation, name = "blind", None, "active", "linear"

    def __init__(self, k: float = 1.0) -> None:
        self.k = k

    def reset(self) -> None:
        pass

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.clip(-self.k * obs[:, 2:4], -1.0, 1.0), None


def _class_returns(result: dict[str, Any], protocol: Any) -> dict[str, float]:
    cells = protocol.cells()
    ret = np.asarray(result["metrics"]["return"])
    cell = np.asarray(result["cell"])
    out = {}
    for c in protocol.classes:
        idx = [i for i, (rc, _, _) in enumerate(cells) if rc == c]
        out[c] = float(np.mean(ret[np.isin(cell, idx)]))
    return out


def main(argv: list[str] | None = None) -> int:
    """Train the variants, score them, write the tables; returns the exit code."""
    from agents.baselines import make_controller
    from agents.evaluate import Protocol, rollout
    from agents.training import load_agent, write_json_atomic, write_text_atomic

    parser = argparse.ArgumentParser(prog="python -m experiments.rl_diagnosis",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--timesteps", type=int, default=1_500_000)
    parser.add_argument("--seed", type=int, default=2000, help="training seed")
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help=f"comma-separated, of {list(VARIANTS)}")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per cell")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="results/rl_diagnosis")
    args = parser.parse_args(argv)
    names = [v.strip() for v in args.variants.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or args.timesteps < 1 or args.episodes < 1 or args.jobs < 1:
        parser.error(f"--variants must be of {list(VARIANTS)} (got {bad}), --timesteps, "
                     "--episodes and --jobs >= 1")
    out = Path(args.out)
    work = [(n, VARIANTS[n][1], args.timesteps, args.seed, str(out)) for n in names]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        trained = list(pool.map(_train, work))
    protocol = Protocol(episodes=args.episodes, roads="training")
    refs = {"passive": make_controller("passive"),
            "added-damping": make_controller("added-damping"), "a = -obs[2:4]": _Linear()}
    rows = []
    for label, ctrl in refs.items():
        rows.append({"variant": label, "what": "reference",
                     **_class_returns(rollout(ctrl, protocol, keep_traces=False), protocol)})
    for t in trained:
        agent = load_agent(t["dir"])
        rows.append({"variant": t["variant"], "what": VARIANTS[t["variant"]][0],
                     "train_seconds": t["seconds"],
                     **_class_returns(rollout(agent, protocol, keep_traces=False), protocol)})
    command = "python -m experiments.rl_diagnosis " + " ".join(
        sys.argv[1:] if argv is None else argv)
    lines = ["# Why PPO fails with the usual settings: one change at a time", "",
             f"Command: `{command}`", "",
             f"PPO, blind observation, the paper's car, {args.timesteps} steps, training seed "
             f"{args.seed}; the environment's own return per 10 s episode (higher is better), "
             "mean over the protocol's speeds and events of each class, on training-range "
             f"roads ({args.episodes} per cell).", "",
             "| variant | change | " + " | ".join(f"class {c}" for c in protocol.classes)
             + " |", "|---|---|" + "---|" * len(protocol.classes)]
    for r in rows:
        lines.append(f"| {r['variant']} | {r['what']} | "
                     + " | ".join(f"{r[c]:.0f}" for c in protocol.classes) + " |")
    write_text_atomic(out / "results.md", "\n".join(lines) + "\n")
    write_json_atomic(out / "results.json", {"command": command, "rows": rows,
                                             "timesteps": args.timesteps, "seed": args.seed})
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
