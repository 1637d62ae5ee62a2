# ruff: noqa
"""Probe (issue #19): does the held-out field score peg-insert-side near misses like insertions?

    python benchmarks/mt10-heldout/probes/peg_terminal_values.py [--seeds 1 2] [--episodes 50] [--near 0.15 0.2]
        [--deterministic] [--out records.npz]

Hand-run probe, not a benchmark. For each seed and each PF-GRPO arm of bench_heldout.py on
peg-insert-side-v3 (pf_grpo_heldout, pf_grpo_scalar_heldout, pf_grpo_all), it loads the run's FINAL
model (``pfrl_gym-MetaWorld-MT10-v3.zip``: policy, Progress Field with its target head, prototypes),
then rolls out ``--episodes`` episodes of ``pfrl_gym/MetaWorld-MT10-v3`` with
``start_tasks: [peg-insert-side-v3]`` (the run's own env: ``ActionChunkWrapper(InstructionWrapper(env), 5)``
from the zoo's ``env_setup``; reset seed ``k`` is variation ``k`` of the task), with SAMPLED chunks at
the run's temperature (1.0), as PF-GRPO's rollouts are.

Per episode it records success, Meta-World's ``obj_to_target`` (scaled distance of the peg head to the
target inside the hole; success is ``obj_to_target <= 0.07`` at any env step) after every chunk, and the
run's field values, read as PF-GRPO reads them (target head, features = the final policy's trunk):

- ``V_p``: ``V_bar(o_t, prototype)`` for every decision observation, successes included (the goal failures'
  ``A_prog`` is measured toward; for successes it is what the prototype says of their terminal);
- ``A_prog`` as used in training: goal = own terminal for successes (``V_bar(o_T) = 0``), prototype for
  failures; ``progress_credit: episode`` gives every chunk the episode's mean, reported here ("A_ep").

Episodes are grouped into successes, near misses (failed, min ``obj_to_target`` < ``--near``) and far
failures. Also reported: Spearman of terminal ``V_p`` with ``-final obj_to_target`` over all episodes
(and over failures only), and AUCs: P(V_p(terminal of a success) > V_p(terminal of a near miss)) and
P(near miss > far failure). A "cross" table scores the pooled episodes of all three arms (same seed)
with every arm's field, each reading them through its own policy's trunk, so the heads are compared on
the same episodes.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

import pfrl_gym  # noqa: F401  (registers the envs)
from pfrl_gym.algos.pf_grpo import PFGRPO
from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.progress import advantages_from_values
from pfrl_gym.progress.metrics import rank_correlation
from pfrl_gym.wrappers.instruction import flatten_observations
from pfrl_gym.wrappers.success import read_success
from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.runs import Run
from pfrl_gym.zoo.train import env_setup

ROOT = Path(__file__).resolve().parents[1] / "runs" / "peg-insert-side-v3"
TASK = "peg-insert-side-v3"
ARMS = ("pf_grpo_heldout", "pf_grpo_scalar_heldout", "pf_grpo_all")
SHORT = {
    "pf_grpo_heldout": "field, other 9",
    "pf_grpo_scalar_heldout": "scalar, other 9",
    "pf_grpo_all": "field, all 10",
}
LAST = 10  # "the last 10 chunk steps": the last 10 decision observations, terminal included


def run_dir(arm: str, seed: int) -> Path | None:
    runs = sorted((ROOT / arm / f"seed{seed}" / "logs" / "pf_grpo").glob("pfrl_gym-MetaWorld-MT10-v3_*"))
    return runs[-1] if runs else None


def load(arm: str, seed: int):
    """The run's final model (one small group env, no worker processes) and its zoo env setup."""
    folder = run_dir(arm, seed)
    if folder is None:
        return None, None, None
    run = Run.load(folder)
    path = run.model_file("final")
    model = PFGRPO.load(path, device="cpu", n_groups=1, group_size=1, n_workers=1)
    model.policy.set_training_mode(False)
    return model, env_setup(get_algo("pf_grpo"), run.options.env_id, run.config), path


@torch.no_grad()
def rollout(model: PFGRPO, env, seed: int, deterministic: bool = False) -> dict:
    """One episode (sampled chunks, or the mode): flat decision observations, success, obj_to_target after each chunk."""
    obs, _ = env.reset(seed=seed)
    space = env.observation_space
    flat = [flatten_observations(space, {k: v[None] for k, v in obs.items()})[0]]
    distance, grasped, success, done = [], False, False, False
    low, high = env.action_space.low, env.action_space.high
    while not done:
        action, _, _ = model.policy.forward(
            torch.as_tensor(flat[-1][None]), deterministic=deterministic, temperature=model.temperature
        )
        obs, _, terminated, truncated, info = env.step(np.clip(action[0].numpy(), low, high))
        flat.append(flatten_observations(space, {k: v[None] for k, v in obs.items()})[0])
        distance.append(float(info["obj_to_target"]))
        grasped = grasped or bool(info.get("grasp_success", 0.0))
        success = success or read_success(info)
        done = terminated or truncated
    flat = np.asarray(flat, np.float32)
    state = flat[:, -39:]  # Meta-World's 39 numbers after the instruction ids: hand 0:3, peg (pegGrasp) 4:7, hole 36:39
    peg_z = state[:, 6]
    return {
        "seed": seed,
        "flat": flat,
        "lifted_ever": bool(peg_z.max() > peg_z[0] + 0.02),
        "lifted_end": bool(peg_z[-1] > peg_z[0] + 0.02),
        "hand_to_peg_end": float(np.linalg.norm(state[-1, 0:3] - state[-1, 4:7])),
        "success": success,
        "first_d": distance[0],  # after the first chunk: about where the peg started
        "final_d": distance[-1],
        "min_d": min(distance),
        "grasped": grasped,
        "chunks": len(distance),
    }


@torch.no_grad()
def score(model: PFGRPO, episodes: list[dict]) -> list[dict]:
    """The field's values of each episode toward the prototype, and its A_prog as PF-GRPO computes it."""
    field, encoder = model.progress_field, model._encoder()
    assert field.prototype_ready(TASK), "the task has no prototype in this run"
    features = [encoder(torch.as_tensor(e["flat"])).numpy() for e in episodes]
    # success=False: every episode scored toward the task prototype (the failures' goal)
    to_proto = field.trajectory_values([Trajectory(h, False, TASK) for h in features])
    # as used: successes toward their own terminal, failures toward the prototype
    used = field.trajectory_values([Trajectory(h, e["success"], TASK) for h, e in zip(features, episodes)])
    steps = [len(h) - 1 for h in features]
    a_prog = advantages_from_values(used, steps, stride=1)
    return [
        {
            "v_T": float(vp[-1]),
            "v_last": float(vp[-LAST:].mean()),
            "v_0": float(vp[0]),
            "a_ep": float(a.mean()),  # progress_credit: episode, what every chunk of the episode gets
            "a_sum": float(a.sum()),
        }
        for vp, a in zip(to_proto, a_prog)
    ]


def category(e: dict, near: float) -> str:
    if e["success"]:
        return "success"
    return "near miss" if e["min_d"] < near else "far failure"


def auc(pos: list[float], neg: list[float]) -> float:
    """P(a random pos value > a random neg value), ties half."""
    if not pos or not neg:
        return float("nan")
    p, n = np.asarray(pos)[:, None], np.asarray(neg)[None, :]
    return float((p > n).mean() + 0.5 * (p == n).mean())


def table(rows: list[tuple[str, int, list[dict], list[dict]]], near: float, title: str) -> str:
    """One block per (arm, seed): group means, then the separation statistics."""
    out = [
        f"### {title}",
        "",
        "| arm | seed | group | n | final d | min d | V_p(o_T) | V_p last 10 | V_p(o_0) | A_ep (used) | sum A_prog (used) |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    stats = [
        "",
        "| arm | seed | n (S/near/far) | AUC V_p(o_T) success > near | AUC near > far | AUC success > far "
        "| Spearman V_p(o_T), -final d: all | failures only | AUC A_ep success > near |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for arm, seed, eps, scores in rows:
        groups = {
            g: [i for i, e in enumerate(eps) if category(e, near) == g] for g in ("success", "near miss", "far failure")
        }
        for g, idx in groups.items():
            if not idx:
                out.append(f"| {SHORT[arm]} | {seed} | {g} | 0 | | | | | | | |")
                continue
            m = lambda key, src: np.mean([src[i][key] for i in idx])
            out.append(
                f"| {SHORT[arm]} | {seed} | {g} | {len(idx)} | {m('final_d', eps):.3f} | {m('min_d', eps):.3f} | "
                f"{m('v_T', scores):.2f} | {m('v_last', scores):.2f} | {m('v_0', scores):.2f} | "
                f"{m('a_ep', scores):+.3f} | {m('a_sum', scores):+.1f} |"
            )
        vt = {g: [scores[i]["v_T"] for i in idx] for g, idx in groups.items()}
        ae = {g: [scores[i]["a_ep"] for i in idx] for g, idx in groups.items()}
        fail = groups["near miss"] + groups["far failure"]
        all_rho = rank_correlation([s["v_T"] for s in scores], [-e["final_d"] for e in eps])
        fail_rho = rank_correlation([scores[i]["v_T"] for i in fail], [-eps[i]["final_d"] for i in fail])
        counts = "/".join(str(len(groups[g])) for g in groups)
        stats.append(
            f"| {SHORT[arm]} | {seed} | {counts} | {auc(vt['success'], vt['near miss']):.2f} | "
            f"{auc(vt['near miss'], vt['far failure']):.2f} | {auc(vt['success'], vt['far failure']):.2f} | "
            f"{all_rho:+.2f} | {fail_rho:+.2f} | {auc(ae['success'], ae['near miss']):.2f} |"
        )
    return "\n".join(out + stats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--episodes", type=int, default=50, help="episodes per run: variations 0..N-1")
    parser.add_argument(
        "--near", type=float, nargs="+", default=[0.15], help="near miss: failed, min obj_to_target below"
    )
    parser.add_argument(
        "--deterministic", action="store_true", help="the policy's mode (the evaluation's) instead of samples"
    )
    parser.add_argument("--out", default=None, help="also save the per-episode records here (.npz)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    started = time.perf_counter()
    own, cross, records = [], [], {}
    for seed in args.seeds:
        models, pooled = {}, []
        for arm in ARMS:
            model, setup, path = load(arm, seed)
            if model is None:
                print(f"{arm} seed {seed}: no run folder with a model; skipped")
                continue
            print(f"{arm} seed {seed}: {path}", flush=True)
            models[arm] = model
            env = setup.make()
            torch.manual_seed(10_000 + seed)  # the sampled chunks; the same stream for every arm
            eps = [rollout(model, env, k, args.deterministic) for k in range(args.episodes)]
            env.close()
            for e in eps:
                e["policy"] = arm
            own.append((arm, seed, eps, score(model, eps)))
            pooled += eps
            rate = np.mean([e["success"] for e in eps])
            failed = sorted((e for e in eps if not e["success"]), key=lambda e: e["min_d"])
            chunks = np.mean([e["chunks"] for e in eps if e["success"]] or [np.nan])
            print(f"  successes: mean {chunks:.1f} chunks; failures (d after chunk 1 / min d / final d, g: grasped):")
            print(
                f"    lifted the peg (2 cm) at some point: {sum(e['lifted_ever'] for e in failed)}/{len(failed)}, "
                f"lifted at the end: {sum(e['lifted_end'] for e in failed)}/{len(failed)}, hand within 4 cm of the peg "
                f"at the end: {sum(e['hand_to_peg_end'] < 0.04 for e in failed)}/{len(failed)}"
            )
            print(
                "   ",
                ", ".join(
                    f"{e['first_d']:.2f}/{e['min_d']:.2f}/{e['final_d']:.2f}{'g' if e['grasped'] else ''}"
                    for e in failed
                ),
            )
            print(
                f"  {'deterministic' if args.deterministic else 'sampled'} success {rate:.2f} ({len(eps)} episodes), {time.perf_counter() - started:.0f} s",
                flush=True,
            )
        for arm, model in models.items():  # every arm's field on the same pooled episodes
            cross.append((arm, seed, pooled, score(model, pooled)))
        for arm, seed_, eps, scores in own:
            if seed_ == seed:
                records[f"{arm}_seed{seed}"] = np.array(
                    [(e["seed"], e["success"], e["first_d"], e["final_d"], e["min_d"], e["grasped"], e["lifted_ever"], e["lifted_end"], e["hand_to_peg_end"], e["chunks"], s["v_T"], s["v_last"],
                      s["v_0"], s["a_ep"], s["a_sum"]) for e, s in zip(eps, scores)], dtype=np.float64)  # fmt: skip
        del models
    kind = "deterministic" if args.deterministic else "sampled"
    for near in args.near:
        print()
        print(table(own, near, f"Each arm's own {kind} rollouts, scored by its own field (near miss: min d < {near})"))
        print()
        print(
            table(
                cross,
                near,
                f"Cross: the pooled {kind} rollouts of the three arms (per seed), scored by each arm's field (near miss: min d < {near})",
            )
        )
    if args.out:
        np.savez(args.out, columns=np.array(["variation", "success", "first_d", "final_d", "min_d", "grasped", "lifted_ever", "lifted_end", "hand_to_peg_end", "chunks", "v_T",
                                             "v_last", "v_0", "a_ep", "a_sum"]), **records)  # fmt: skip
    print(f"\n{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
