"""Progress Field core speed: updates/s, sampling cost against buffer size, memory per step.

    python benchmarks/bench_progress_core.py [--device cpu] [--updates 60]

Writes benchmarks/progress_core.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from _report import write_report

from pfrl_gym.data import Trajectory, TrajectoryBuffer
from pfrl_gym.progress import ProgressField


def filled_field(feature_dim: int, transitions: int, device: str, length: int = 100) -> ProgressField:
    rng = np.random.default_rng(0)
    field = ProgressField(feature_dim=feature_dim, capacity=transitions + transitions // length + 1, device=device)
    chunk = rng.standard_normal((length + 1, feature_dim)).astype(np.float32)
    for i in range(transitions // length):
        field.add(Trajectory(chunk, success=i % 2 == 0, task=i % 5))
    return field


def time_updates(field: ProgressField, updates: int, batch_size: int = 256) -> float:
    for _ in range(3):
        field.update(batch_size)
    start = time.perf_counter()
    for _ in range(updates):
        field.update(batch_size)
    return (time.perf_counter() - start) / updates


def time_sampling(buffer: TrajectoryBuffer, draws: int = 200, batch_size: int = 256) -> float:
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(draws):
        batch = buffer.sample(batch_size, rng)
        buffer.observations[np.concatenate([batch.t, batch.t_next, batch.u, batch.g])]
    return (time.perf_counter() - start) / draws


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--updates", type=int, default=60)
    args = parser.parse_args()

    rows = []
    for feature_dim in (39, 512):
        field = filled_field(feature_dim, 10_000, args.device)
        seconds = time_updates(field, args.updates)
        rows.append(f"| {feature_dim} | 256 | {1 / seconds:.1f} | {1000 * seconds:.1f} |")

    size_rows = []
    for transitions in (10_000, 1_000_000):
        field = filled_field(39, transitions, args.device)
        update_ms = 1000 * time_updates(field, args.updates)
        sample_ms = 1000 * time_sampling(field.buffer)
        bytes_per_step = field.buffer.observations.nbytes / field.buffer.capacity
        size_rows.append(
            f"| {transitions:,} | {field.buffer.num_steps:,} | {update_ms:.1f} | {sample_ms:.3f} "
            f"| {bytes_per_step:.0f} |"
        )

    body = f"""
Default head (residual MLP, hidden 512, 2 blocks, 32-d output), all four loss terms, AdamW,
device `{args.device}`; one update = sample 256 tuples, features for o_t, o_t+, o_u, o_g,
online + target forward, backward, AdamW step, target soft update, prototype EMA.

## Updates per second at batch 256

| feature dim F | batch | updates/s | ms/update |
|---:|---:|---:|---:|
{chr(10).join(rows)}

## Buffer size: update and sampling time (F = 39)

Sampling is a `searchsorted` over cumulative transition counts plus one fancy-index
gather, so it must not grow with the number of stored transitions.

| stored transitions | stored steps | ms/update | ms/sample+gather (256 tuples) | buffer bytes per stored step |
|---:|---:|---:|---:|---:|
{chr(10).join(size_rows)}

Memory: the buffer is one preallocated float32 array, 4 x F bytes per stored step
(156 B at F = 39), plus 4 int64 per stored trajectory.
"""
    write_report("progress_core.md", "Progress Field core: speed and memory", body)


if __name__ == "__main__":
    torch.manual_seed(0)
    torch.set_num_threads(1)
    main()
