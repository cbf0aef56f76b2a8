"""Command-line options the experiment commands share: the protocol's roads and episodes."""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence


def add_protocol_arguments(parser: argparse.ArgumentParser, *, episodes: int,
                           episode_seconds: float, roads: str) -> None:
    """``--vehicle``, ``--episodes``, ``--seed`` (of ``roads``), ``--episode-seconds`` and
    ``--out`` (required) on ``parser``."""
    from agents.training import VEHICLES

    parser.add_argument("--vehicle", default="passenger_car_25ms", choices=list(VEHICLES))
    parser.add_argument("--episodes", type=int, default=episodes, help="episodes per cell")
    parser.add_argument("--seed", type=int, default=0, help=f"selects the {roads}")
    parser.add_argument("--episode-seconds", type=float, default=episode_seconds)
    parser.add_argument("--out", required=True)


def check_protocol_arguments(parser: argparse.ArgumentParser,
                             args: argparse.Namespace) -> None:
    """Exit through ``parser.error`` naming the value unless ``--episodes`` >= 1,
    ``--seed`` >= 0 and ``--episode-seconds`` > 0."""
    if args.episodes < 1 or args.seed < 0 or not args.episode_seconds > 0:
        parser.error(f"--episodes must be >= 1 (got {args.episodes}), --seed >= 0 (got "
                     f"{args.seed}), --episode-seconds > 0 (got {args.episode_seconds})")


def command_line(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> str:
    """The command as a user types it: the parser's ``prog`` and the arguments (``argv``, or
    the process's own when None), quoted for a shell."""
    return f"{parser.prog} " + shlex.join(list(sys.argv[1:] if argv is None else argv))
