# ruff: noqa  (a hand-run probe for issue #17; run it alone on a quiet machine)
"""Where a 2-worker rollout decision step goes: learner forward, sends, and the wait on each worker.

    python benchmarks/probes/rollout_phases.py

Meta-World coffee-pull, 4 groups x 8 envs, chunk 5, an untrained ChunkedPolicy (as
bench_rollout_throughput.py); prints milliseconds per decision step of each phase.
"""
import time, numpy as np, torch as th
import pfrl_gym  # noqa
from pfrl_gym.algos.groups import make_group_vec_env
from pfrl_gym.algos.policies import ChunkedPolicy
from pfrl_gym.algos import rollout_workers as rw
th.set_num_threads(1)
T = {"send": 0.0, "wait0": 0.0, "wait1": 0.0, "policy": 0.0, "n": 0}
STEPPING = [False]  # only the sends and waits of decision steps count, not those of the resets


def timed(method, key):
    """``method`` of WorkerGroupRolloutEnv, adding its seconds to ``T[key(k)]`` during decision steps."""

    def wrapper(self, k, *args):
        start = time.perf_counter()
        result = method(self, k, *args)
        if STEPPING[0]:
            T[key(k)] += time.perf_counter() - start
        return result

    return wrapper


def counted(method):
    def wrapper(self, *args):
        STEPPING[0] = True
        try:
            return method(self, *args)
        finally:
            STEPPING[0] = False
            T["n"] += 1

    return wrapper


def main():
    cls = rw.WorkerGroupRolloutEnv
    cls._send = timed(cls._send, lambda k: "send")
    cls._receive = timed(cls._receive, lambda k: f"wait{k}")
    cls._step_members = counted(cls._step_members)
    env = make_group_vec_env("pfrl_gym/MetaWorld-coffee-pull-v3", 4, 8, chunk_size=5, seed=0, n_workers=2)
    policy = ChunkedPolicy(env.observation_space, env.action_space, lambda _: 1e-4); policy.set_training_mode(False)
    @th.no_grad()
    def act(o):
        a = time.perf_counter(); out = policy.forward(o); T["policy"] += time.perf_counter() - a
        return out[0].numpy(), out[1].numpy(), out[2].numpy()
    env.collect_episodes(act, 0)
    for k in T: T[k] = 0.0 if k != "n" else 0
    t = time.perf_counter(); _, stats = env.collect_episodes(act, 1); wall = time.perf_counter() - t
    env.close()
    n = T["n"]
    print("decisions", n, "wall ms/decision %.1f" % (wall / n * 1000), {k: round(v / n * 1000, 2) for k, v in T.items() if k != "n"}, "steps/s", stats.total_env_steps / wall)


if __name__ == "__main__":
    main()
