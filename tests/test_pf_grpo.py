"""PF-GRPO (online PF-RL, eq. sim_advantage / eq. grpo): groups, the GRPO path, A_prog only, persistence, learning."""

from __future__ import annotations

import copy
import dataclasses
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import Recorder, instructed_bc_checkpoint
from stable_baselines3.common.logger import Logger

from pfrl_gym.algos.groups import GroupEpisode, make_group_vec_env
from pfrl_gym.algos.pf_awr import PFAWR
from pfrl_gym.algos.pf_grpo import (
    PFGRPO,
    dense_levels,
    dense_reward_agreement,
    graded_rewards,
    grpo_advantages,
)
from pfrl_gym.data import Trajectory
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper

POINT_REACH = "pfrl_gym/PointReach-v0"
H = 2
#: a small, quick online configuration for the unit tests
QUICK = dict(n_groups=2, group_size=4, pf_updates_per_iteration=5, pf_batch_size=64, n_epochs=2, batch_size=64)


def parameters(model) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in model.policy.parameters()])


@pytest.fixture(scope="module")
def weak_bc(point_reach_demos, tmp_path_factory) -> str:
    """A small instruction-conditioned BC checkpoint (150 steps), H = 2: it succeeds sometimes."""
    return instructed_bc_checkpoint(
        point_reach_demos[:20],
        tmp_path_factory.mktemp("bc") / "bc.zip",
        150,
        learning_rate=1e-3,
        policy_kwargs=dict(trunk="mlp", d_model=16, mlp_hidden=(64, 64)),
        pf_updates_per_step=1,  # the field trains beside the policy, one update per BC step
        final_field_updates=0,
    )


def quick_model(weak_bc, **kwargs) -> PFGRPO:
    model = PFGRPO.from_pretrained(weak_bc, POINT_REACH, **{**QUICK, "seed": 0, **kwargs})
    model.set_logger(Logger(None, []))
    return model


def test_grpo_advantage_is_zero_for_uniform_groups():
    successes = np.array([[1, 1, 1, 1], [0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 0, 0]], dtype=bool)
    advantages = grpo_advantages(successes)
    np.testing.assert_array_equal(advantages[:2], 0.0)
    np.testing.assert_allclose(advantages[2], np.array([3.0, -1.0, -1.0, -1.0]) / np.sqrt(3.0), rtol=1e-5)
    np.testing.assert_allclose(advantages[3], [1.0, 1.0, -1.0, -1.0], rtol=1e-5)
    np.testing.assert_allclose(advantages[2:].mean(axis=1), 0.0, atol=1e-6)


def test_advantage_normalizations_scale_groups_as_documented():
    # a group split by success, an all-fail group whose graded failures differ by a hair, a uniform group
    rewards = np.array([[1.0, 0.0, 0.0, 0.0], [0.31, 0.30, 0.30, 0.30], [0.0, 0.0, 0.0, 0.0]])
    per_group = grpo_advantages(rewards, "group")
    np.testing.assert_allclose(per_group[0], per_group[1], rtol=1e-3)  # the hair weighs as much as a success
    per_iteration = grpo_advantages(rewards, "iteration")
    signal = per_iteration[:2]
    np.testing.assert_allclose(signal.std(), 1.0, rtol=1e-4)  # unit scale over the groups with a signal
    np.testing.assert_allclose(per_iteration[1] / per_iteration[0], 0.01, rtol=1e-3)  # each at its own spread
    np.testing.assert_allclose(grpo_advantages(rewards, "none")[0], [0.75, -0.25, -0.25, -0.25], rtol=1e-6)
    for normalization in ("group", "iteration", "none"):
        np.testing.assert_array_equal(grpo_advantages(rewards, normalization)[2], 0.0)
        np.testing.assert_allclose(grpo_advantages(rewards, normalization).mean(axis=1), 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="advantage normalization"):
        grpo_advantages(rewards, "batch")


def test_groups_share_starts_and_runs_are_deterministic(weak_bc):
    def run():
        # sampling draws from torch's global generator, which the constructor seeds (as in SB3)
        model = quick_model(weak_bc)
        first_iteration = model.collect_and_score()
        return first_iteration, parameters(model.learn(1500, log_interval=0)), model.iteration

    (episodes, stats, advantages, _), trained, iterations = run()
    starts = np.array([e.observations[0] for e in episodes]).reshape(2, 4, -1)
    np.testing.assert_array_equal(starts, np.broadcast_to(starts[:, :1], starts.shape))  # same start per group
    assert not np.array_equal(starts[0, 0], starts[1, 0])
    assert len({e.observations[-1].tobytes() for e in episodes}) > 2  # but sampled rollouts differ
    (again, stats_again, advantages_again, _), trained_again, iterations_again = run()
    np.testing.assert_array_equal(stats.successes, stats_again.successes)
    for a, b, x, y in zip(episodes, again, advantages, advantages_again, strict=True):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(x, y)
    assert iterations == iterations_again >= 2
    assert torch.equal(trained, trained_again)


def test_lambda_zero_is_exactly_grpo(weak_bc):
    model = quick_model(weak_bc, lambda_prog=0.0)
    episodes, stats, advantages, _ = model.collect_and_score()
    assert stats.successes.any() and not stats.successes.all()
    # the advantage of every decision step is its group-normalised success
    group_advantage = grpo_advantages(stats.successes).reshape(-1)
    for j, (episode, advantage) in enumerate(zip(episodes, advantages, strict=True)):
        np.testing.assert_array_equal(advantage, np.full(episode.num_steps, group_advantage[j], np.float32))
    # ... and the update is the clipped surrogate of eq. grpo on it, step for step (hand-written here)
    reference, before = copy.deepcopy(model.policy), parameters(model)
    rng_state = torch.get_rng_state()
    model.train(episodes, advantages)
    assert not torch.equal(parameters(model), before)
    torch.set_rng_state(rng_state)
    observations = torch.as_tensor(np.concatenate([e.observations[:-1] for e in episodes]))
    actions = torch.as_tensor(np.concatenate([e.actions for e in episodes]))
    old_log_probs = torch.as_tensor(np.concatenate([e.log_probs for e in episodes]))
    advantage = torch.as_tensor(np.repeat(group_advantage, [e.num_steps for e in episodes]))
    for _ in range(model.n_epochs):
        for index in torch.randperm(len(advantage)).split(model.batch_size):
            log_prob = reference.evaluate_actions(observations[index], actions[index])[0]
            ratio = torch.exp(log_prob - old_log_probs[index])
            clipped = torch.clamp(ratio, 1 - 0.2, 1 + 0.28)
            loss = -torch.min(ratio * advantage[index], clipped * advantage[index]).mean()
            reference.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(reference.parameters(), 1.0)
            reference.optimizer.step()
    for mine, theirs in zip(model.policy.parameters(), reference.parameters(), strict=True):
        assert torch.equal(mine, theirs)


def test_lambda_zero_does_no_field_work_and_training_the_field_changes_nothing(weak_bc):
    trained, fields = {}, {}
    for name, kwargs in {
        "grpo": dict(lambda_prog=0.0),
        "grpo_field": dict(lambda_prog=0.0, train_field=True),
        "pf_grpo": dict(lambda_prog=1.0),
    }.items():
        model = quick_model(weak_bc, **kwargs)
        start = (model.progress_field.num_updates, len(model.progress_field.buffer))
        trained[name] = parameters(model.learn(1500, log_interval=0))
        fields[name] = (start, (model.progress_field.num_updates, len(model.progress_field.buffer)), model.iteration)
    (updates, stored), after, _ = fields["grpo"]
    assert after == (updates, stored)  # plain GRPO neither adds rollouts to the field nor updates it
    for name in ("grpo_field", "pf_grpo"):
        _, (updates_now, stored_now), iterations = fields[name]
        assert (updates_now, stored_now) == (updates + 5 * iterations, stored + 8 * iterations), name
    assert torch.equal(trained["grpo"], trained["grpo_field"])  # the field it trains is read by nothing
    assert not torch.equal(trained["grpo"], trained["pf_grpo"])


def test_phase_seconds_and_grpo_metrics(weak_bc):
    phases = ("rollout", "field_update", "scoring", "diagnostics")
    for kwargs, expected in (
        (dict(lambda_prog=0.0), ("rollout",)),
        (dict(lambda_prog=0.0, train_field=True), phases),
        (dict(lambda_prog=1.0), phases),
    ):
        metrics = quick_model(weak_bc, **kwargs).collect_and_score()[3]
        timed = {key for key in metrics if key.startswith("time/")}
        assert timed == {f"time/{phase}_s" for phase in expected}, kwargs
        assert all(metrics[key] >= 0 for key in timed)
        has_voc = "progress/voc_success" in metrics or "progress/voc_failure" in metrics
        assert has_voc == (len(expected) > 1), kwargs
        assert ("progress/advantage_mean" in metrics) == (kwargs["lambda_prog"] != 0), kwargs


def test_progress_only_advantage(weak_bc):
    model = quick_model(weak_bc, use_grpo_advantage=False, lambda_prog=2.0)
    episodes, stats, advantages, metrics = model.collect_and_score()
    cached = [Trajectory(e.features, e.success, e.task) for e in episodes]
    progress = model.progress_field.advantages(cached, stride=1)
    for advantage, expected in zip(advantages, progress, strict=True):
        np.testing.assert_allclose(advantage, 2.0 * expected, rtol=1e-6)
    # prototypes come from the BC demos, so failed rollouts are scored too: A_prog has signal where GRPO has none
    assert model.progress_field.prototype_ready("point-reach") and metrics["progress/failures_scored"] == 1.0
    failed = [a for a, e in zip(advantages, episodes, strict=True) if not e.success]
    assert failed and all(np.abs(a).max() > 0 for a in failed)
    with pytest.raises(ValueError, match="no advantage"):
        quick_model(weak_bc, use_grpo_advantage=False, lambda_prog=0.0)


def test_learn_logs(weak_bc):
    model = quick_model(weak_bc)
    recorder = Recorder()
    model.set_logger(Logger(None, [recorder]))
    model.learn(1000, log_interval=1)
    assert len(recorder.rows) == model.iteration >= 2
    for key in (
        "rollout/success_rate",
        "rollout/all_fail_groups",
        "rollout/uniform_groups",
        "progress/td_loss",
        "progress/advantage_mean",
        "progress/voc_success",
        "train/approx_kl",
        "train/clip_fraction",
        "train/policy_loss",
        "time/fps",
        "time/rollout_s",
        "time/field_update_s",
        "time/policy_update_s",
    ):
        values = [row[key] for row in recorder.rows if key in row]
        assert values and np.isfinite(values).all(), key
    assert recorder.rows[-1]["time/total_timesteps"] == model.num_timesteps


def test_progress_bar_counts_env_steps(weak_bc, capsys):
    """SB3's own bar needs a VecEnv and counts n_envs per call; PF-GRPO's counts its env steps."""
    model = quick_model(weak_bc)
    model.learn(600, progress_bar=True)
    assert model.num_timesteps >= 600


def test_save_load_resume(weak_bc, tmp_path):
    model = quick_model(weak_bc)
    model.learn(1000, log_interval=0)
    saved_iteration, saved_steps = model.iteration, model.num_timesteps
    model.save(tmp_path / "grpo.zip")
    loaded = PFGRPO.load(tmp_path / "grpo.zip", device="cpu")
    assert (loaded.iteration, loaded.num_timesteps, loaded.chunk_size) == (saved_iteration, saved_steps, H)
    assert torch.equal(parameters(loaded), parameters(model))
    field, loaded_field = model.progress_field, loaded.progress_field
    assert loaded_field.num_updates == field.num_updates == 150 + 5 * saved_iteration  # BC steps + online
    assert len(loaded_field.buffer) == len(field.buffer) == 20 + 8 * saved_iteration  # demos + rollouts
    rows = field.buffer.num_steps
    np.testing.assert_array_equal(loaded_field.buffer.observations[:rows], field.buffer.observations[:rows])
    stored = [Trajectory(o, ok, task) for o, ok, task in field.buffer.trajectories()]
    before, after = field.advantages(stored, model._encoder()), loaded_field.advantages(stored, loaded._encoder())
    for x, y in zip(before, after, strict=True):
        np.testing.assert_array_equal(x, y)
    # more learning continues the iteration counter, hence the groups' reset seeds
    loaded.set_logger(Logger(None, []))
    loaded.learn(1, log_interval=0, reset_num_timesteps=False)
    assert loaded.iteration == saved_iteration + 1 and loaded.num_timesteps > saved_steps
    np.testing.assert_array_equal(loaded.group_env.group_seeds, loaded.group_env.iteration_seeds(saved_iteration))
    assert len(loaded.progress_field.buffer) == len(field.buffer) + 8


def test_failure_targets_apply_to_a_pretrained_field(weak_bc):
    model = PFGRPO.from_pretrained(weak_bc, POINT_REACH, **QUICK, field_kwargs={"failure_targets": "none"})
    assert model.progress_field.config.failure_targets == "none"
    assert PFGRPO.from_pretrained(weak_bc, POINT_REACH, **QUICK).progress_field.config.failure_targets == "terminal"


def test_from_pretrained_rejects_another_env(weak_bc):
    plain = make_group_vec_env(POINT_REACH, 2, 4, chunk_size=H, instruction=False)
    with pytest.raises(ValueError, match="same env id"):
        PFGRPO.from_pretrained(weak_bc, plain)


def held_out_success(policy, deterministic: bool, n_episodes: int = 100) -> float:
    """Success over ``n_episodes`` held-out starts (seeds 10000, 10001, ...), sampled with a fixed generator."""
    evaluation = make_group_vec_env(POINT_REACH, n_episodes, 1, chunk_size=H, seed=10_000, instruction=False)

    def act(observations):
        with torch.no_grad():
            actions, log_probs, _ = policy.forward(observations, deterministic=deterministic)
        return actions.numpy(), log_probs.numpy(), None

    rng_state = torch.get_rng_state()
    torch.manual_seed(1)
    try:
        return evaluation.collect_episodes(act, iteration=0, terminal_features=False)[1].success_rate
    finally:
        torch.set_rng_state(rng_state)


def test_pf_grpo_raises_success_from_weak_bc(point_reach_demos, tmp_path):
    """From a 100-step BC policy (state observations), 20k env steps of PF-GRPO raise held-out success."""
    env = ActionChunkWrapper(gym.make(POINT_REACH), H)
    bc = PFAWR(
        "ChunkedPolicy",
        env,
        point_reach_demos[:40],
        beta=None,
        batch_size=64,
        learning_rate=1e-3,
        policy_kwargs=dict(trunk="mlp"),
        field_kwargs=dict(hidden_dim=128),
        seed=0,
    )
    bc.learn(100, log_interval=0).save(tmp_path / "bc.zip")
    before = held_out_success(bc.policy, deterministic=False), held_out_success(bc.policy, deterministic=True)
    groups = make_group_vec_env(POINT_REACH, 4, 8, chunk_size=H, seed=0, instruction=False)
    model = PFGRPO.from_pretrained(tmp_path / "bc.zip", groups, lambda_prog=1.0, seed=0)
    recorder = Recorder()
    model.set_logger(Logger(None, [recorder]))
    model.learn(20_000, log_interval=1)
    after = held_out_success(model.policy, deterministic=False), held_out_success(model.policy, deterministic=True)
    rollout = [row["rollout/success_rate"] for row in recorder.rows]
    assert after[0] > before[0] + 0.1, (before, after)
    assert after[1] >= before[1], (before, after)
    assert np.mean(rollout[-4:]) > np.mean(rollout[:2]) + 0.05, rollout


# --- guards of the update (issue #16) ------------------------------------------------------------------


def test_target_kl_stops_the_epochs_early(weak_bc):
    episodes, stats, advantages, _ = quick_model(weak_bc).collect_and_score()
    free = quick_model(weak_bc, n_epochs=6, learning_rate=3e-3).train(episodes, advantages, stats)
    guarded = quick_model(weak_bc, n_epochs=6, learning_rate=3e-3, target_kl=1e-4).train(episodes, advantages, stats)
    assert free["train/epochs"] == 6 and free["train/early_stopped"] == 0.0
    assert guarded["train/early_stopped"] == 1.0 and guarded["train/epochs"] < 6
    assert guarded["train/n_updates"] < free["train/n_updates"]


def test_an_iteration_without_signal_leaves_the_policy_alone(weak_bc):
    """All-zero advantages (e.g. every group failed under GRPO) take no optimiser step: Adam's momentum from
    the iteration before would otherwise keep moving the policy."""
    model = quick_model(weak_bc, lambda_prog=0.0)
    episodes, stats, advantages, _ = model.collect_and_score()
    model.train(episodes, [a + 1.0 for a in advantages], stats)  # an update with a signal leaves momentum behind
    before = [p.detach().clone() for p in model.policy.parameters()]
    updates = model._n_updates
    silent = model.train(episodes, [np.zeros_like(a) for a in advantages], stats)
    assert silent["train/no_signal"] == 1.0 and silent["train/epochs"] == 0.0 and model._n_updates == updates
    for old, new in zip(before, model.policy.parameters(), strict=True):
        torch.testing.assert_close(new.detach(), old, rtol=0, atol=0)
    entropy_only = quick_model(weak_bc, lambda_prog=0.0, ent_coef=0.01)  # the entropy term still has a gradient
    assert entropy_only.train(episodes, [np.zeros_like(a) for a in advantages], stats)["train/no_signal"] == 0.0


def test_log_std_learning_rate_moves_the_log_std_alone_and_survives_save_and_load(weak_bc, tmp_path):
    episodes, stats, advantages, _ = quick_model(weak_bc).collect_and_score()

    def weights(model) -> dict[str, torch.Tensor]:
        return {name: p.detach().clone() for name, p in model.policy.named_parameters()}

    moved = {}
    for rate in (None, 0.05):
        model = quick_model(weak_bc, learning_rate=1e-6, log_std_learning_rate=rate)
        before = weights(model)
        model.train(episodes, advantages, stats)
        rates = sorted(group["lr"] for group in model.policy.optimizer.param_groups)
        assert rates == ([1e-6] if rate is None else [1e-6, 0.05])  # the schedule leaves the own rate alone
        change = {name: (value - before[name]).abs().max().item() for name, value in weights(model).items()}
        moved[rate] = change.pop("head.log_std")
        assert max(change.values()) < 1e-3  # the rest still takes steps of lr 1e-6
    assert moved[None] < 1e-4 and moved[0.05] > 1e-2, moved
    model.save(tmp_path / "pf_grpo.zip")
    loaded = PFGRPO.load(tmp_path / "pf_grpo.zip", env=POINT_REACH)
    assert loaded.log_std_learning_rate == 0.05
    assert sorted(group["lr"] for group in loaded.policy.optimizer.param_groups) == [1e-6, 0.05]
    with pytest.raises(ValueError, match="log_std_learning_rate must be positive"):
        quick_model(weak_bc, log_std_learning_rate=0.0)


def test_dual_clip_bounds_the_loss_of_a_huge_ratio_with_a_negative_advantage():
    from pfrl_gym.algos.pf_grpo import clipped_surrogate

    ratio = torch.tensor([1e6, 1e6, 0.5, 1.1])
    advantage = torch.tensor([-2.0, 1.0, -2.0, 1.0])
    plain = clipped_surrogate(ratio, advantage, 0.2, 0.28)
    dual = clipped_surrogate(ratio, advantage, 0.2, 0.28, dual_clip=3.0)
    assert plain[0] == -2e6  # unbounded without the dual clip
    assert dual[0] == -6.0  # c * A
    torch.testing.assert_close(dual[1:], plain[1:])  # positive advantages and small ratios are unchanged
    assert dual[1] == pytest.approx(1.28)


def test_progress_options_give_their_documented_statistics():
    from pfrl_gym.algos.pf_grpo import shape_progress_advantages

    progress = [np.array([-1.0, -3.0, 1.0]), np.array([-1.0, 0.0]), np.array([5.0, -2.0, -2.0, 3.0]), np.array([0.5])]
    groups = [0, 0, 1, 1]
    raw = shape_progress_advantages(progress, groups)
    for got, want in zip(raw, progress, strict=True):
        np.testing.assert_allclose(got, want)  # the paper's A_prog, untouched
    centred = shape_progress_advantages(progress, groups, baseline="group")
    for group in (0, 1):
        pooled = np.concatenate([centred[i] for i in range(4) if groups[i] == group])
        assert abs(pooled.mean()) < 1e-6
    normalised = shape_progress_advantages(progress, groups, baseline="group", scaling="std")
    for group in (0, 1):
        pooled = np.concatenate([normalised[i] for i in range(4) if groups[i] == group])
        assert abs(pooled.mean()) < 1e-6 and pooled.std() == pytest.approx(1.0, rel=1e-4)
    whole = np.concatenate(shape_progress_advantages(progress, groups, baseline="iteration", scaling="std"))
    assert abs(whole.mean()) < 1e-6 and whole.std() == pytest.approx(1.0, rel=1e-4)
    clipped = np.concatenate(shape_progress_advantages(progress, groups, clip=1.5))
    assert clipped.max() == 1.5 and clipped.min() == -1.5
    with pytest.raises(ValueError, match="baseline"):
        shape_progress_advantages(progress, groups, baseline="batch")


def test_episode_aggregation_weighs_every_rollout_the_same(weak_bc):
    model = quick_model(weak_bc, loss_aggregation="episode", skip_uniform_groups=True)
    episodes, stats, _, _ = model.collect_and_score()
    weights = model.sample_weights(episodes, stats)
    lengths = [e.num_steps for e in episodes]
    per_episode = np.add.reduceat(weights, np.cumsum([0, *lengths[:-1]]))
    mixed = [bool(stats.successes[e.group].any() and not stats.successes[e.group].all()) for e in episodes]
    kept = per_episode[np.array(mixed)]
    assert len(kept) and np.allclose(kept, kept[0], rtol=1e-5)  # each kept episode weighs the same
    assert np.all(per_episode[~np.array(mixed)] == 0)  # uniform groups are skipped
    assert weights[weights > 0].mean() == pytest.approx(1.0, rel=1e-5)


def _first_iteration(weak_bc, **kwargs):
    """One scored iteration of a quick PF-GRPO model from the weak BC start, after a short field warm-up.

    ``quick_model`` seeds torch's sampler, so two calls draw the same rollouts whatever the advantage options.
    """
    model = quick_model(weak_bc, **kwargs)
    model.warm_up_field(50, 64, model._encoder())
    return model.collect_and_score()


@pytest.mark.parametrize("failure_goal", ["none", "group"])
def test_failure_goals(weak_bc, failure_goal):
    episodes, stats, advantages, _ = _first_iteration(weak_bc, failure_goal=failure_goal)
    _, _, prototype_advantages, _ = _first_iteration(weak_bc)
    group_advantage = grpo_advantages(stats.successes).reshape(-1)
    mixed = stats.successes.any(axis=1) & ~stats.successes.all(axis=1)
    assert (~stats.successes).any(), "the weak BC start should fail some rollouts"
    for j, episode in enumerate(episodes):
        if episode.success:  # successes are scored toward their own terminal in every variant
            np.testing.assert_allclose(advantages[j], prototype_advantages[j], atol=1e-5)
        elif failure_goal == "none":
            np.testing.assert_allclose(advantages[j], group_advantage[j], atol=1e-6)  # A_prog = 0
        elif not mixed[episode.group]:  # no success in the group: the task prototype, as the paper
            np.testing.assert_allclose(advantages[j], prototype_advantages[j], atol=1e-5)
    if failure_goal == "group" and mixed.any():
        j = next(j for j, e in enumerate(episodes) if not e.success and mixed[e.group])
        assert not np.allclose(advantages[j], prototype_advantages[j])
    with pytest.raises(ValueError, match="failure_goal"):
        quick_model(weak_bc, failure_goal="nearest")


def _episode(rewards, success, group=0) -> GroupEpisode:
    steps = len(rewards)
    return GroupEpisode(
        observations=np.zeros((steps + 1, 1), np.float32),
        actions=np.zeros((steps, 1), np.float32),
        log_probs=np.zeros(steps, np.float32),
        features=None,
        success=success,
        env_steps=steps,
        episode_return=float(np.sum(rewards)),
        group=group,
        env_index=0,
        task="t",
        instruction=None,
        seed=0,
        rewards=np.asarray(rewards, np.float32),
    )


def test_dense_reward_agreement():
    rising = np.arange(5, dtype=np.float32)
    episodes = [_episode(rising, True), _episode(rising, False), _episode(rising[::-1].copy(), False)]
    values = [np.arange(6, dtype=np.float32) - 5.0, np.arange(6.0) - 9.0, np.arange(6.0) - 7.0]
    metrics = dense_reward_agreement(episodes, values)
    assert metrics["progress/dense_corr_success"] == pytest.approx(1.0)
    assert metrics["progress/dense_corr_failure"] == pytest.approx(0.0)  # one agrees, one is reversed
    # per-chunk changes: values and rewards rise by constant steps (no order among the changes) -> 0
    assert metrics["progress/dense_step_corr_success"] == pytest.approx(0.0)
    wobbly = np.array([0.0, 2.0, 1.0, 3.0, 2.0], np.float32)
    along = dense_reward_agreement([_episode(wobbly, False)], [np.concatenate([[0.0], wobbly - 9.0])])
    assert along["progress/dense_step_corr_failure"] == pytest.approx(1.0)
    # the failure ending at the higher reward (4 vs 0) has the lower final value (-4 vs -2): ranked backwards
    assert metrics["progress/failure_ranking_corr"] == pytest.approx(-1.0)
    assert dense_reward_agreement([_episode(np.ones(5), False)], [values[1]]) == {}  # a sparse (constant) reward
    assert "progress/dense_corr_failure" not in dense_reward_agreement(episodes, [values[0], None, None])


@pytest.mark.parametrize("progress_groups", ["uniform", "mixed"])
def test_progress_only_in_chosen_groups(weak_bc, progress_groups):
    episodes, stats, advantages, _ = _first_iteration(weak_bc, progress_groups=progress_groups)
    _, _, everywhere, _ = _first_iteration(weak_bc)
    group_advantage = grpo_advantages(stats.successes).reshape(-1)
    mixed = stats.successes.any(axis=1) & ~stats.successes.all(axis=1)
    assert mixed.any() and not mixed.all(), "the first iteration should hold a mixed and a uniform group"
    for j, episode in enumerate(episodes):
        if mixed[episode.group] == (progress_groups == "uniform"):  # A_GRPO alone (0 in a uniform group)
            np.testing.assert_allclose(advantages[j], group_advantage[j], atol=1e-6)
        else:
            np.testing.assert_allclose(advantages[j], everywhere[j], atol=1e-5)
            assert not np.allclose(advantages[j], group_advantage[j]), "A_prog should be added here"
    with pytest.raises(ValueError, match="progress_groups"):
        quick_model(weak_bc, progress_groups="successful")
    with pytest.raises(ValueError, match="progress_horizon"):
        quick_model(weak_bc, progress_horizon=0)


def test_episode_credit_gives_every_chunk_its_episode_mean(weak_bc):
    from pfrl_gym.algos.pf_grpo import episode_progress

    progress = [np.array([-1.0, 3.0, -5.0, 7.0], np.float32), np.zeros(0, np.float32), np.array([2.0], np.float32)]
    credited = episode_progress(progress)
    np.testing.assert_array_equal(credited[0], np.full(4, 1.0, np.float32))  # the sum (4) is kept
    assert credited[1].size == 0 and credited[2][0] == 2.0
    assert progress[0][1] == 3.0, "the input is not changed"

    episodes, stats, per_episode, _ = _first_iteration(weak_bc, progress_credit="episode")
    _, _, per_chunk, _ = _first_iteration(weak_bc)
    group_advantage = grpo_advantages(stats.successes).reshape(-1)
    for j in range(len(episodes)):
        chunk_progress = per_chunk[j] - group_advantage[j]  # the same rollouts: same seeds, same start policy
        np.testing.assert_allclose(per_episode[j], group_advantage[j] + chunk_progress.mean(), atol=1e-5)
    assert any(np.ptp(p) > 0 for p in per_chunk) and all(np.ptp(p) < 1e-5 for p in per_episode)
    with pytest.raises(ValueError, match="progress_credit"):
        quick_model(weak_bc, progress_credit="step")


def test_graded_rewards_credit_failures_by_their_closest_approach():
    successes = np.array([[True, False, False, False]])
    values = [
        np.array([-4.0, -2.0, 0.0]),  # the success: 1 whatever its values
        np.array([-8.0, -2.0, -6.0]),  # got 6 of 8 closer at best -> 0.5 * 0.75
        np.array([-8.0, -9.0, -10.0]),  # never closer -> 0
        None,  # no goal yet -> 0
    ]
    np.testing.assert_allclose(graded_rewards(successes, values, 0.5), [[1.0, 0.375, 0.0, 0.0]])
    np.testing.assert_array_equal(graded_rewards(successes, values, 0.0), successes.astype(float))
    with pytest.raises(ValueError, match="failure_credit"):
        graded_rewards(successes, values, 1.0)


def test_dense_levels_credit_failures_against_the_best_approach_of_the_iteration():
    episodes = [SimpleNamespace(rewards=np.array(r, dtype=np.float32)) for r in ([1, 5, 10], [2, 6, 4], [3, 2, 1])]
    levels, goal_level = dense_levels(episodes)
    assert goal_level == 10.0
    successes = np.array([[True, False, False]])
    # (6 - 2) / (10 - 2) of the way at best -> 0.5 * 0.5; the third never rose above its start -> 0
    np.testing.assert_allclose(graded_rewards(successes, levels, 0.5, goal_level), [[1.0, 0.25, 0.0]])
    with pytest.raises(ValueError, match="sparse reward"):
        dense_levels([SimpleNamespace(rewards=np.zeros(3, dtype=np.float32))] * 2)
    with pytest.raises(ValueError, match="env rewards"):
        dense_levels([SimpleNamespace(rewards=None)])


def test_failure_credit_gives_all_fail_groups_a_signal(weak_bc):
    model = quick_model(weak_bc, lambda_prog=0.0, failure_credit=0.5)
    assert model.trains_field  # the field is read, so it trains
    model.warm_up_field(50, 64, model._encoder())
    episodes, stats, advantages, metrics = model.collect_and_score()
    assert 0.0 <= metrics["rollout/failure_credit_mean"] < 0.5
    all_failed = ~stats.successes.any(axis=1)
    assert all(np.ptp(advantage) == 0 for advantage in advantages)  # lambda_prog = 0: one value per rollout
    assert all_failed.any(), "the weak BC start should fail a whole group in the first iteration"
    g = int(np.flatnonzero(all_failed)[0])
    group = [advantages[j][0] for j, e in enumerate(episodes) if e.group == g]
    assert np.ptp(group) > 0  # binary GRPO gives this group zeros


def test_dense_progress_is_the_change_of_the_chunk_reward():
    from pfrl_gym.algos.pf_grpo import dense_progress

    progress = dense_progress([_episode([1.0, 3.0, 2.0, 6.0], True), _episode([5.0, 4.0], False)])
    np.testing.assert_allclose(progress[0], [0.0, 2.0, -1.0, 4.0])
    np.testing.assert_allclose(progress[1], [0.0, -1.0])
    with pytest.raises(ValueError, match="sparse"):
        dense_progress([_episode(np.zeros(4), False), _episode(np.ones(3), False)])
    with pytest.raises(ValueError, match="env rewards"):
        dense_progress([dataclasses.replace(_episode([1.0, 2.0], True), rewards=None)])


def test_dense_progress_source_replaces_the_field_term(weak_bc):
    from pfrl_gym.algos.pf_grpo import dense_progress, shape_progress_advantages

    model = quick_model(weak_bc, progress_source="dense", progress_scaling="std", lambda_prog=0.5)
    model.warm_up_field(20, 64, model._encoder())
    episodes, stats, advantages, metrics = model.collect_and_score()
    groups = [e.group for e in episodes]
    oracle = shape_progress_advantages(dense_progress(episodes), groups, "none", "std")
    group_advantage = grpo_advantages(stats.successes).reshape(-1)
    for j in range(len(episodes)):
        np.testing.assert_allclose(advantages[j], group_advantage[j] + 0.5 * oracle[j], atol=1e-5)
    assert np.concatenate(oracle).std() == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(ValueError, match="progress_source"):
        quick_model(weak_bc, progress_source="reward")


class _ScriptedField:
    """prototype_values from a script: row j of the iteration gets values[j][t] at its t-th call."""

    def __init__(self, values):
        self.values, self.calls = values, {}

    def prototype_values(self, rows, tasks, encoder=None):
        out = []
        for j in self.index.tolist():
            t = self.calls[j] = self.calls.get(j, -1) + 1
            out.append(self.values[j][t])
        return np.array(out, dtype=np.float32)


def test_stall_stopper_ends_a_rollout_after_patience_steps_without_a_new_best():
    from pfrl_gym.algos.pf_grpo.stall import ProgressStallStopper

    nan = float("nan")
    field = _ScriptedField([[0.0, 1.0, 1.0, 0.5, 2.0, 2.0, 2.0], [nan] * 7, [3.0, 2.0, 1.0]])
    stopper = ProgressStallStopper(field, patience=2)
    stopper.begin(["a", "a", "b"])
    rows = np.zeros((3, 4), dtype=np.float32)
    seen = []
    index = np.arange(3)
    for _ in range(7):
        field.index = index
        stop = stopper(index, rows[index], rows[index])
        seen.append(dict(zip(index.tolist(), stop.tolist(), strict=True)))
        index = index[~stop]
    # row 0: best 1.0 at t=1, no new best at t=2, 3 -> stop at t=3 (equal is not a new best)
    assert [s.get(0) for s in seen] == [False, False, False, True, None, None, None]
    assert all(s.get(1) is False for s in seen)  # no prototype: never stopped
    assert [s.get(2) for s in seen[:3]] == [False, False, True]
    for bad in (0, -3, 1.5, True):
        with pytest.raises(ValueError, match="stall patience"):
            ProgressStallStopper(field, patience=bad)
    with pytest.raises(ValueError, match="returned none"):
        stopper(np.arange(1), None, rows[:1])


def test_stall_patience_ends_rollouts_and_saves_env_steps(weak_bc):
    with pytest.raises(ValueError, match="stall patience"):
        quick_model(weak_bc, stall_patience=0)
    plain = quick_model(weak_bc, lambda_prog=0.0)
    model = quick_model(weak_bc, lambda_prog=0.0, stall_patience=1)
    assert model.trains_field and not plain.trains_field  # the stopper reads the field, so it trains
    for m in (plain, model):
        m.warm_up_field(50, 64, m._encoder())
    _, plain_stats, _, _ = plain.collect_and_score()
    episodes, stats, advantages, metrics = model.collect_and_score()
    assert stats.stopped.any() and plain_stats.stopped is None
    assert stats.total_env_steps < plain_stats.total_env_steps
    assert not stats.successes[stats.stopped].any()  # a stopped rollout had not succeeded
    assert [len(a) for a in advantages] == [e.num_steps for e in episodes]


def test_success_replay_keeps_successes_first_in_first_out_with_their_weights():
    from pfrl_gym.algos.pf_grpo.success_replay import SuccessReplay

    replay = SuccessReplay(capacity=5, beta=1.0, weight_max=2.0, seed=0)
    episodes = [_episode([0.0, 0.0, 0.0], True), _episode([0.0, 0.0], False), _episode([0.0, 0.0], True)]
    progress = [np.array([0.0, 1.0, -1.0]), np.zeros(2), np.array([5.0, np.log(1.5)])]
    assert replay.add(episodes, progress) == 5 and len(replay) == 5  # the failure is not stored
    _, _, weights = replay.sample(200, "cpu")
    expected = {1.0, float(np.e**-1), 2.0, 1.5}  # exp(A / beta), clipped at weight_max = 2 (exp(1), exp(5))
    assert {round(w, 5) for w in weights.tolist()} == {round(w, 5) for w in expected}
    replay.add([_episode([0.0, 0.0], True)], [np.zeros(2)])
    assert len(replay) == 4 and replay.summary()["replay/episodes"] == 2  # the oldest episode left
    with pytest.raises(ValueError, match="A_prog"):
        replay.add(episodes, None)
    with pytest.raises(ValueError, match="empty"):
        SuccessReplay(10).sample(4, "cpu")


def test_success_replay_term_joins_the_update_and_is_not_saved(weak_bc, tmp_path):
    model = quick_model(weak_bc, success_replay_coef=0.5, success_replay_beta=1.5)
    episodes, stats, advantages, metrics = model.collect_and_score()
    assert stats.successes.any(), "the weak BC start should succeed sometimes"
    successful_steps = sum(e.num_steps for e in episodes if e.success)
    assert metrics["replay/steps"] == successful_steps
    with_replay = model.train(episodes, advantages, stats)
    assert np.isfinite(with_replay["train/replay_loss"])
    plain = quick_model(weak_bc)
    plain_episodes, plain_stats, plain_advantages, plain_metrics = plain.collect_and_score()
    assert "replay/steps" not in plain_metrics
    assert "train/replay_loss" not in plain.train(plain_episodes, plain_advantages, plain_stats)
    assert not torch.equal(parameters(model), parameters(plain)), "the replay term changes the update"
    model.save(tmp_path / "replay.zip")
    loaded = PFGRPO.load(tmp_path / "replay.zip")
    assert loaded.success_replay_coef == 0.5 and len(loaded.success_replay) == 0
    with pytest.raises(ValueError, match="success_replay_beta"):
        quick_model(weak_bc, lambda_prog=0.0, success_replay_coef=0.5, success_replay_beta=1.5)
    with pytest.raises(ValueError, match="success_replay_coef"):
        quick_model(weak_bc, success_replay_coef=-1.0)


def test_success_replay_phase_imitates_the_stored_successes(weak_bc):
    model = quick_model(weak_bc, success_replay_steps=30, success_replay_learning_rate=1e-3)
    episodes, stats, advantages, _ = model.collect_and_score()
    assert stats.successes.any(), "the weak BC start should succeed sometimes"
    before = float(model._success_replay_loss(model.success_replay, 512).detach())
    metrics = model.train(episodes, advantages, stats)
    assert "train/replay_loss" not in metrics  # no in-loss term without success_replay_coef
    assert metrics["train/replay_phase_loss_last"] < metrics["train/replay_phase_loss_first"]
    assert float(model._success_replay_loss(model.success_replay, 512).detach()) < before
    with pytest.raises(ValueError, match="success_replay_steps"):
        quick_model(weak_bc, success_replay_steps=-1)


@pytest.mark.parametrize("trains_log_std", [True, False])
def test_success_replay_phase_moves_the_log_std_only_when_told(weak_bc, trains_log_std):
    model = quick_model(weak_bc, success_replay_steps=20, success_replay_trains_log_std=trains_log_std)
    episodes, stats, _, _ = model.collect_and_score()  # scoring fills the store
    assert stats.successes.any(), "the weak BC start should succeed sometimes"
    log_std, trunk = model.policy.head.log_std.detach().clone(), parameters(model)
    model._train_on_success_replay(model.success_replay, episodes)
    assert not torch.equal(parameters(model), trunk), "the phase moves the policy"
    assert torch.equal(model.policy.head.log_std.detach(), log_std) is not trains_log_std
    assert all(p.grad is None for p in model.policy.parameters()), "no gradient is left for the surrogate"


def test_success_replay_target_kl_ends_the_phase_once_the_policy_has_moved_that_far(weak_bc):
    free = quick_model(weak_bc, success_replay_steps=60, success_replay_learning_rate=1e-3)
    episodes, stats, _, _ = free.collect_and_score()
    assert stats.successes.any(), "the weak BC start should succeed sometimes"
    unbounded = free._train_on_success_replay(free.success_replay, episodes)
    assert unbounded["train/replay_phase_steps"] == 60 and unbounded["train/replay_phase_kl"] > 0
    bound = unbounded["train/replay_phase_kl"] / 4  # reached well before the 60 steps
    capped = quick_model(
        weak_bc, success_replay_steps=60, success_replay_learning_rate=1e-3, success_replay_target_kl=bound
    )
    episodes, _, _, _ = capped.collect_and_score()
    metrics = capped._train_on_success_replay(capped.success_replay, episodes)
    assert metrics["train/replay_phase_steps"] < 60 and metrics["train/replay_phase_steps"] % 10 == 0
    assert metrics["train/replay_phase_kl"] > bound  # the check that ended it
    with pytest.raises(ValueError, match="success_replay_target_kl"):
        quick_model(weak_bc, success_replay_steps=10, success_replay_target_kl=0.0)
