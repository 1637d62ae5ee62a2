"""ChunkedPolicy action heads and trunks: behaviour cloning on PointReach expert chunks.

Trains BC (the head's native imitation loss) for a fixed number of gradient steps with
every (trunk, head) pair on the same noisy expert demos, then evaluates success over
held-out reset seeds, deterministic and sampled (temperature 1), and times training.
Also times the transformer trunk's state tokenisation (values per state token) on a
Meta-World-sized (39-d) state. Writes ``benchmarks/policy_heads.md``::

    python benchmarks/bench_policy_heads.py
    python benchmarks/bench_policy_heads.py --steps 300 --seeds 0   # quick look
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.algos.chunk_data import collect_expert_chunks
from pfrl_gym.algos.policies import DEFAULT_ACTION_HEAD, ChunkedPolicy
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import InstructionWrapper, tokenize_instruction
from pfrl_gym.zoo.provenance import git_commit

ENV_ID = "pfrl_gym/PointReach-v0"
EVAL_SEED_OFFSET = 10_000  # evaluation resets never reuse a training seed


def make_env(chunk_size: int) -> gym.Env:
    return InstructionWrapper(ActionChunkWrapper(gym.make(ENV_ID), chunk_size=chunk_size))


def train_bc(
    policy: ChunkedPolicy, observations: dict, actions: np.ndarray, steps: int, batch_size: int, seed: int
) -> tuple[float, float]:
    """``steps`` Adam(W) steps of the mean imitation loss; returns (wall seconds, final full-data loss)."""
    observations = {key: th.as_tensor(value, device=policy.device) for key, value in observations.items()}
    actions_t = th.as_tensor(actions, device=policy.device)
    generator = th.Generator().manual_seed(seed)
    policy.set_training_mode(True)
    start = time.perf_counter()
    for _ in range(steps):
        index = th.randint(len(actions_t), (batch_size,), generator=generator)
        loss = policy.imitation_loss({key: value[index] for key, value in observations.items()}, actions_t[index])
        policy.optimizer.zero_grad()
        loss.mean().backward()
        policy.optimizer.step()
    elapsed = time.perf_counter() - start
    with th.no_grad():
        final_loss = policy.imitation_loss(observations, actions_t).mean().item()
    return elapsed, final_loss


def success_rate(policy: ChunkedPolicy, chunk_size: int, n_episodes: int, deterministic: bool, seed: int) -> float:
    env = make_env(chunk_size)
    th.manual_seed(seed)
    successes = 0
    for episode in range(n_episodes):
        observation, _ = env.reset(seed=EVAL_SEED_OFFSET + episode)
        done, info = False, {}
        while not done:
            action, _ = policy.predict(observation, deterministic=deterministic)
            observation, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        successes += bool(info.get("is_success", False))
    return successes / n_episodes


def tokenisation_speed(token_dims: list[int], batch_size: int, repeats: int) -> list[tuple[int, int, float]]:
    """(values per token, sequence length, ms per forward+backward) on a 39-d state, 5-word instruction."""
    space = spaces.Dict(
        {"instruction": spaces.Box(0, 4095, (16,), np.int64), "state": spaces.Box(-1, 1, (39,), np.float32)}
    )
    action_space = spaces.Box(-1, 1, (16,), np.float32)
    observations = {
        "instruction": th.as_tensor(np.tile(tokenize_instruction("pick the puck and place it"), (batch_size, 1))),
        "state": th.rand(batch_size, 39) * 2 - 1,
    }
    actions = th.rand(batch_size, 16) * 2 - 1
    rows = []
    for token_dim in token_dims:
        policy = ChunkedPolicy(space, action_space, trunk="transformer", state_token_dim=token_dim)
        for i in range(repeats + 2):  # two warm-up steps
            if i == 2:
                start = time.perf_counter()
            policy.imitation_loss(observations, actions).mean().backward()
        elapsed_ms = (time.perf_counter() - start) / repeats * 1000
        rows.append((token_dim, 1 + 5 + policy.trunk.n_state_tokens, elapsed_ms))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chunk-size", type=int, default=4)
    parser.add_argument("--episodes", type=int, default=100, help="expert demo episodes")
    parser.add_argument("--noise", type=float, default=0.1, help="expert action noise std")
    parser.add_argument("--steps", type=int, default=600, help="gradient steps per run")
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="training seeds")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "policy_heads.md")
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    observations, actions, expert_success = collect_expert_chunks(
        ENV_ID, args.episodes, args.chunk_size, noise=args.noise, seed=0
    )
    env = make_env(args.chunk_size)
    results = []
    for trunk in ("mlp", "transformer"):
        for head in ("gaussian", "tokens"):
            runs = []
            for seed in args.seeds:
                th.manual_seed(seed)
                policy = ChunkedPolicy(
                    env.observation_space, env.action_space, lr_schedule=lambda _: args.lr, trunk=trunk,
                    action_head=head,
                )  # fmt: skip
                wall, loss = train_bc(policy, observations, actions, args.steps, args.batch_size, seed)
                deterministic = success_rate(policy, args.chunk_size, args.eval_episodes, True, seed)
                sampled = success_rate(policy, args.chunk_size, args.eval_episodes, False, seed)
                runs.append((wall, loss, deterministic, sampled))
                print(f"{trunk:11s} {head:8s} seed {seed}: train {wall:6.1f}s loss {loss:7.3f} "
                      f"success det {deterministic:.2f} sampled {sampled:.2f}", flush=True)  # fmt: skip
            n_params = sum(parameter.numel() for parameter in policy.parameters())
            results.append((trunk, head, n_params, *np.mean(runs, axis=0), np.min([r[2] for r in runs])))
    speed = tokenisation_speed([1, 4, 8, 16], args.batch_size, repeats=5)

    by_head = {head: np.mean([row[5] for row in results if row[1] == head]) for head in ("gaussian", "tokens")}
    sampled_by_head = {head: np.mean([row[6] for row in results if row[1] == head]) for head in ("gaussian", "tokens")}
    winner = max(by_head, key=lambda head: (by_head[head], sampled_by_head[head]))
    command = shlex.join(["python", *sys.argv])
    lines = [
        "# ChunkedPolicy action heads: BC on PointReach expert chunks",
        "",
        f"- command: `{command}`",
        f"- git commit: {git_commit()}",
        f"- machine: {platform.platform()}, {platform.machine()}, nproc={os.cpu_count()}, "
        f"torch threads={args.threads}, torch {th.__version__}",
        f"- date: {datetime.date.today().isoformat()}",
        f"- data: {args.episodes} expert episodes (noise {args.noise}, expert success {expert_success:.2f}), "
        f"chunk {args.chunk_size}, {len(actions)} chunk samples; {args.steps} steps of batch "
        f"{args.batch_size}, AdamW lr {args.lr}; default sizes "
        "(transformer d_model 128 x 2 layers x 4 heads, state_token_dim 8; MLP 256x2; 256 bins)",
        f"- evaluation: {args.eval_episodes} held-out reset seeds, deterministic and sampled "
        f"(temperature 1); numbers are means over training seeds {args.seeds}",
        "",
        "| trunk | head | params | train wall (s) | ms/step | final BC loss | success (det.) | "
        "min over seeds (det.) | success (sampled) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for trunk, head, n_params, wall, loss, deterministic, sampled, worst in results:
        lines.append(
            f"| {trunk} | {head} | {n_params:,} | {wall:.1f} | {wall / args.steps * 1000:.1f} | {loss:.3f} | "
            f"{deterministic:.2f} | {worst:.2f} | {sampled:.2f} |"
        )
    lines += [
        "",
        "BC losses are not comparable across heads (Gaussian NLL vs summed token cross-entropy). "
        "Wall times come from a shared machine: compare them within one run only.",
        "",
        f"**Winner (mean deterministic success over trunks, then sampled): `{winner}`** "
        f"(gaussian {by_head['gaussian']:.2f} / sampled {sampled_by_head['gaussian']:.2f}, "
        f"tokens {by_head['tokens']:.2f} / sampled {sampled_by_head['tokens']:.2f}). "
        f"`DEFAULT_ACTION_HEAD` in pfrl_gym/algos/policies.py is `{DEFAULT_ACTION_HEAD}`"
        + ("." if winner == DEFAULT_ACTION_HEAD else " (does NOT match this run: revisit the default)."),
        "",
        "## Transformer state tokenisation (39-d state, 5-word instruction, batch "
        f"{args.batch_size}, forward+backward of the imitation loss)",
        "",
        "| values per state token | sequence length | ms per step |",
        "|---|---|---|",
        *[f"| {token_dim} | {length} | {ms:.1f} |" for token_dim, length, ms in speed],
        "",
    ]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
