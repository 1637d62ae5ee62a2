"""Provenance header shared by the benchmark scripts (:func:`pfrl_gym.zoo.provenance.provenance`)."""

from __future__ import annotations

from pathlib import Path

from pfrl_gym.zoo.provenance import provenance

__all__ = ["BENCHMARK_DIR", "provenance", "write_report"]

BENCHMARK_DIR = Path(__file__).resolve().parent


def write_report(name: str, title: str, body: str) -> Path:
    path = BENCHMARK_DIR / name
    path.write_text(f"# {title}\n\n{provenance(cwd=BENCHMARK_DIR)}\n\n{body.strip()}\n")
    print(path.read_text())
    return path
