"""Atomic output files of the experiment commands (the writers of :mod:`agents.training`)."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

from agents.training import write_bytes_atomic as atomic_write
from agents.training import write_text_atomic as atomic_write_text

__all__ = ["atomic_write", "atomic_write_text", "figure_bytes", "write_report"]


def figure_bytes(fig: Any) -> bytes:
    """A matplotlib figure as PNG bytes (110 dpi)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_report(out: Path, text: str, record: dict[str, Any]) -> None:
    """``out/results.md`` (``text``) and ``out/results.json`` (``record``), each written
    atomically; ``out`` is created if missing."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "results.md", text)
    atomic_write_text(out / "results.json", json.dumps(record, indent=1))


def publish_table(out: Path, title: str, command: str, about: str, table: str,
                  record: dict[str, Any]) -> str:
    """The report of a command that makes one table: ``# title``, the command, ``about``
    and the table, written with ``record`` (the command added) by :func:`write_report` and
    printed; returns its text."""
    text = f"# {title}\n\nCommand: `{command}`\n\n{about}\n\n{table}\n"
    write_report(out, text, {"command": command, **record})
    print(text)
    return text
