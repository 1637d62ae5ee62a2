"""ChunkedPolicy: both heads' probabilities, the stopped-gradient features, SB3 integration, fitting."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.evaluation import evaluate_policy

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.algos.chunk_data import chunk_actions, collect_expert_chunks
from pfrl_gym.algos.policies import ChunkedPolicy
from pfrl_gym.algos.trunks import ContextEmbedding, ObservationLayout
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import InstructionWrapper, flatten_observations, tokenize_instruction

ENV_ID = "pfrl_gym/PointReach-v0"
CHUNK = 4
SMALL = {
    "transformer": dict(trunk="transformer", d_model=32, n_layers=1, n_heads=2, state_token_dim=2),
    "mlp": dict(trunk="mlp", d_model=16, mlp_hidden=(64, 64)),
}
HEADS = ("gaussian", "tokens")


def make_env() -> gym.Env:
    return InstructionWrapper(ActionChunkWrapper(gym.make(ENV_ID), chunk_size=CHUNK))


def make_policy(trunk: str = "mlp", head: str = "gaussian", env: gym.Env | None = None, **kwargs) -> ChunkedPolicy:
    env = env or make_env()
    th.manual_seed(0)
    return ChunkedPolicy(env.observation_space, env.action_space, action_head=head, **SMALL[trunk], **kwargs)


@pytest.fixture(scope="module")
def demos():
    observations, actions, success_rate = collect_expert_chunks(ENV_ID, n_episodes=30, chunk_size=CHUNK, noise=0.1)
    assert success_rate > 0.9
    return observations, actions


def batch(demos, n: int = 32):
    observations, actions = demos
    return {key: value[:n] for key, value in observations.items()}, actions[:n]


# --- probabilities -----------------------------------------------------------------------------------


@pytest.mark.parametrize("temperature", [1.0, 1.7])
def test_gaussian_log_prob_and_entropy_match_torch_normal(demos, temperature):
    policy = make_policy(head="gaussian", log_std_init=-0.7)
    observations, actions = batch(demos)
    log_prob, entropy = policy.evaluate_actions(observations, actions, temperature=temperature)
    h = policy.features(observations)
    reference = th.distributions.Normal(policy.head.mean(h), math.exp(-0.7) * temperature)
    actions = th.as_tensor(actions)
    th.testing.assert_close(log_prob, reference.log_prob(actions).sum(-1))
    th.testing.assert_close(entropy, reference.entropy().sum(-1))
    deterministic, mode_log_prob, _ = policy(observations, deterministic=True, temperature=temperature)
    th.testing.assert_close(deterministic, policy.head.mean(h))
    th.testing.assert_close(mode_log_prob, reference.log_prob(deterministic).sum(-1))


def test_gaussian_log_std_is_clamped():
    policy = make_policy(head="gaussian", log_std_init=-50.0)
    observations = {"instruction": np.zeros((1, 16), np.int64), "state": np.zeros((1, 4), np.float32)}
    _, entropy = policy.evaluate_actions(observations, np.zeros((1, 2 * CHUNK), np.float32))
    per_dim = 0.5 * math.log(2 * math.pi * math.e) - 5.0  # entropy at the LOG_STD_MIN = -5 floor
    assert entropy.item() == pytest.approx(2 * CHUNK * per_dim, rel=1e-5)


@pytest.mark.parametrize("temperature", [1.0, 0.5])
def test_token_log_prob_matches_manual_log_softmax_over_bins(demos, temperature):
    policy = make_policy(head="tokens", n_bins=16)
    with th.no_grad():  # sharpen the initially near-uniform logits so the check is not trivial
        policy.head.logits.weight.mul_(300.0)
    observations, actions = batch(demos)
    log_prob, entropy = policy.evaluate_actions(observations, actions, temperature=temperature)
    h = policy.features(observations)
    log_p = th.log_softmax(policy.head.logits(h).view(len(h), 2 * CHUNK, 16) / temperature, dim=-1)
    bins = np.clip(np.floor((actions + 1.0) / (2.0 / 16)), 0, 15).astype(np.int64)  # low = -1, width = 2 / 16
    expected = log_p.gather(-1, th.as_tensor(bins).unsqueeze(-1)).squeeze(-1).sum(-1)
    th.testing.assert_close(log_prob, expected)
    th.testing.assert_close(entropy, -(log_p.exp() * log_p).sum(-1).sum(-1))
    deterministic, _, _ = policy(observations, deterministic=True)
    centres = -1.0 + (log_p.argmax(-1).float() + 0.5) * (2.0 / 16)
    th.testing.assert_close(deterministic, centres)


def test_token_bins_round_trip_and_cover_the_bounds():
    policy = make_policy(head="tokens", n_bins=256)
    bins = th.arange(256).repeat(2 * CHUNK, 1).T  # every bin of every dimension
    centres = policy.head.bin_centres(bins)
    th.testing.assert_close(policy.head.to_bins(centres), bins, rtol=0, atol=0)
    assert centres.min() > -1.0 and centres.max() < 1.0
    extremes = th.tensor([[-1.0, 1.0] * CHUNK, [-3.0, 3.0] * CHUNK])  # at and beyond the bounds
    assert policy.head.to_bins(extremes)[:, 0].tolist() == [0, 0]
    assert policy.head.to_bins(extremes)[:, 1].tolist() == [255, 255]


@pytest.mark.parametrize("head", HEADS)
@pytest.mark.parametrize("temperature", [1.0, 1.6])
def test_sampled_log_prob_is_the_log_prob_of_the_returned_actions(demos, head, temperature):
    policy = make_policy(head=head)
    observations, _ = batch(demos)
    th.manual_seed(1)
    actions, log_prob, h = policy(observations, temperature=temperature)
    th.testing.assert_close(log_prob, policy.log_prob(observations, actions, temperature=temperature))
    assert not h.requires_grad and h.shape == (32, policy.features_dim)
    if head == "tokens":  # samples are bin centres
        th.testing.assert_close(policy.head.bin_centres(policy.head.to_bins(actions)), actions)


@pytest.mark.parametrize("head", HEADS)
def test_imitation_loss_is_minus_log_prob(demos, head):
    policy = make_policy(head=head)
    observations, actions = batch(demos)
    loss = policy.imitation_loss(observations, actions)
    assert loss.shape == (32,) and loss.requires_grad
    th.testing.assert_close(loss, -policy.log_prob(observations, actions))


def test_temperature_changes_sampling_spread():
    policy = make_policy(head="tokens", n_bins=8)
    with th.no_grad():
        policy.head.logits.bias.copy_(th.linspace(0.0, 3.0, 8).repeat(2 * CHUNK))
    observations = {"instruction": np.zeros((400, 16), np.int64), "state": np.zeros((400, 4), np.float32)}
    cold, _, _ = policy(observations, temperature=0.05)
    hot, _, _ = policy(observations, temperature=5.0)
    assert (cold == cold.max()).float().mean() > 0.99  # cold sampling is the argmax bin
    assert hot.std() > 5 * cold.std()


# --- features for the Progress Field -----------------------------------------------------------------


@pytest.mark.parametrize("trunk", SMALL)
def test_features_have_no_grad_and_match_the_flat_form(demos, trunk):
    env = make_env()
    policy = make_policy(trunk, env=env)
    observations, _ = batch(demos)
    features = policy.features(observations)
    assert not features.requires_grad and features.shape == (32, policy.features_dim)
    flat = th.as_tensor(flatten_observations(env.observation_space, observations))
    th.testing.assert_close(policy.flat_encoder(flat), features)
    th.testing.assert_close(policy.flat_encoder(flat.double().numpy()), features)
    other_tokens = np.tile(tokenize_instruction("push the block"), (32, 1))
    other = {**observations, "instruction": other_tokens}
    assert not th.allclose(policy.features(other), features)  # the instruction matters


@pytest.mark.parametrize("trunk", SMALL)
def test_task_index_observations(trunk):
    space = spaces.Dict({"state": spaces.Box(-1, 1, (5,), np.float32), "task": spaces.Discrete(3)})
    action_space = spaces.Box(-1, 1, (6,), np.float32)
    policy = ChunkedPolicy(space, action_space, **SMALL[trunk])
    state = np.random.default_rng(0).uniform(-1, 1, (6, 5)).astype(np.float32)
    task = np.array([0, 1, 2, 0, 1, 2])
    features = policy.features({"state": state, "task": task})
    flat = flatten_observations(space, {"state": state, "task": task})
    th.testing.assert_close(policy.flat_encoder(th.as_tensor(flat)), features)
    th.testing.assert_close(policy.features({"state": state, "task": task[:, None].astype(np.float32)}), features)
    swapped = policy.features({"state": state, "task": (task + 1) % 3})
    assert not th.allclose(swapped, features)


def test_pooled_context_is_the_mean_of_the_non_padding_embeddings():
    layout = ObservationLayout.from_space(make_env().observation_space)
    embedding = ContextEmbedding(layout, 8)
    tokens = th.as_tensor(np.stack([tokenize_instruction("reach the goal"), tokenize_instruction("push")]))
    tokens = th.cat([tokens, th.zeros(1, tokens.shape[1], dtype=th.long)])  # a row of padding only
    embedded, keep = embedding(tokens)
    keep = keep.unsqueeze(-1).float()
    expected = (embedded * keep).sum(dim=1) / keep.sum(dim=1).clamp(min=1.0)
    th.testing.assert_close(embedding.pooled(tokens), expected)
    assert th.all(embedding.pooled(tokens)[2] == 0)


def test_box_observations_and_flat_form_coincide():
    env = ActionChunkWrapper(gym.make(ENV_ID), chunk_size=CHUNK)
    policy = ChunkedPolicy(env.observation_space, env.action_space, **SMALL["transformer"])
    state = th.rand(7, 4)
    th.testing.assert_close(policy.flat_encoder(state), policy.features(state))
    actions, log_prob, _ = policy(state)
    assert actions.shape == (7, 2 * CHUNK) and log_prob.shape == (7,)


def test_bad_spaces_and_arguments_raise_value_errors():
    env = make_env()
    with pytest.raises(ValueError, match="trunk"):
        ChunkedPolicy(env.observation_space, env.action_space, trunk="rnn")
    with pytest.raises(ValueError, match="action_head"):
        ChunkedPolicy(env.observation_space, env.action_space, action_head="flow")
    with pytest.raises(ValueError, match="'state'"):
        ChunkedPolicy(spaces.Dict({"image": spaces.Box(0, 1, (3,))}), env.action_space)
    with pytest.raises(ValueError, match="bounded"):
        ChunkedPolicy(env.observation_space, spaces.Box(-np.inf, np.inf, (2,)), action_head="tokens")
    policy = make_policy()
    observations = {"instruction": np.zeros((2, 16), np.int64), "state": np.zeros((2, 4), np.float32)}
    with pytest.raises(ValueError, match="8 values per chunk"):
        policy.log_prob(observations, np.zeros((2, 3), np.float32))
    with pytest.raises(ValueError, match="flatdim"):
        policy.features(th.zeros(2, 5))
    with pytest.raises(ValueError, match="temperature"):
        policy(observations, temperature=0.0)


# --- SB3 integration ---------------------------------------------------------------------------------


@pytest.mark.parametrize("head", HEADS)
def test_predict_and_evaluate_policy_on_chunked_instruction_env(head):
    env = make_env()
    policy = make_policy("transformer", head, env=env)
    observation, _ = env.reset(seed=0)
    action, _ = policy.predict(observation, deterministic=True)
    assert action.shape == (2 * CHUNK,) and env.action_space.contains(action)
    rewards, lengths = evaluate_policy(policy, env, n_eval_episodes=2, return_episode_rewards=True, warn=False)
    assert len(rewards) == 2 and all(0 < length <= 50 for length in lengths)


@pytest.mark.parametrize("trunk", SMALL)
@pytest.mark.parametrize("head", HEADS)
def test_save_load_gives_identical_outputs(tmp_path, demos, trunk, head):
    policy = make_policy(trunk, head)
    with th.no_grad():  # move off the initialisation so a fresh policy would differ
        for parameter in policy.parameters():
            parameter.add_(0.1 * th.randn_like(parameter))
    policy.save(tmp_path / "policy.pt")
    loaded = ChunkedPolicy.load(tmp_path / "policy.pt", device="cpu")
    assert (loaded.trunk_type, loaded.action_head_type) == (trunk, head)
    observations, actions = batch(demos)
    th.testing.assert_close(loaded.log_prob(observations, actions), policy.log_prob(observations, actions))
    th.testing.assert_close(loaded(observations, deterministic=True)[0], policy(observations, deterministic=True)[0])
    th.testing.assert_close(loaded.features(observations), policy.features(observations))


@pytest.mark.skipif(not th.cuda.is_available(), reason="needs CUDA")
@pytest.mark.parametrize("head", HEADS)
def test_runs_on_cuda(demos, head):
    policy = make_policy("transformer", head).to("cuda")
    observations, actions = batch(demos)
    actions_out, log_prob, h = policy(observations)
    assert actions_out.device.type == log_prob.device.type == h.device.type == "cuda"
    policy.imitation_loss(observations, actions).mean().backward()
    flat = th.as_tensor(flatten_observations(make_env().observation_space, observations))
    assert policy.flat_encoder(flat).device.type == "cpu"


# --- fitting ------------------------------------------------------------------------------------------


def test_chunk_actions_pads_with_the_last_action():
    actions = np.arange(10, dtype=np.float32).reshape(5, 2)
    chunks = chunk_actions(actions, 2)
    np.testing.assert_array_equal(chunks, [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 8, 9]])


@pytest.mark.parametrize("trunk", SMALL)
@pytest.mark.parametrize("head", HEADS)
def test_behaviour_cloning_fits_expert_chunks(demos, trunk, head):
    observations, actions = demos
    policy = make_policy(trunk, head, n_bins=32, optimizer_kwargs={"weight_decay": 0.0})
    for group in policy.optimizer.param_groups:
        group["lr"] = 3e-3
    observations = {key: th.as_tensor(value) for key, value in observations.items()}
    actions = th.as_tensor(actions)
    initial_loss = policy.imitation_loss(observations, actions).mean().item()
    initial_error = (policy(observations, deterministic=True)[0] - actions).abs().mean().item()
    generator = th.Generator().manual_seed(0)
    for _ in range(200):
        index = th.randint(len(actions), (64,), generator=generator)
        loss = policy.imitation_loss({key: value[index] for key, value in observations.items()}, actions[index])
        policy.optimizer.zero_grad()
        loss.mean().backward()
        policy.optimizer.step()
    final_loss = policy.imitation_loss(observations, actions).mean().item()
    final_error = (policy(observations, deterministic=True)[0] - actions).abs().mean().item()
    assert final_loss < initial_loss - 1.0
    assert final_error < 0.5 * initial_error and final_error < 0.3


def test_per_task_statistics_standardise_each_task_by_its_own_data_and_survive_save_load(tmp_path):
    space = spaces.Dict({"state": spaces.Box(-10, 10, (3,), np.float32), "task": spaces.Discrete(3)})
    action_space = spaces.Box(-1, 1, (2,), np.float32)
    rng = np.random.default_rng(0)
    # task 0's states sit around 5 with spread 0.1, task 1's around -3 with spread 2; task 2 is never seen
    states = np.concatenate([5 + 0.1 * rng.standard_normal((50, 3)), -3 + 2 * rng.standard_normal((50, 3))])
    tasks = np.repeat([0, 1], 50)
    flat = flatten_observations(space, {"state": states.astype(np.float32), "task": tasks})
    policy = ChunkedPolicy(space, action_space, trunk="mlp", mlp_hidden=(16,), per_task_statistics=True)
    policy.fit_data_statistics(flat)
    assert policy.task_contexts.tolist() == [[0], [1]]
    th.testing.assert_close(policy.task_state_loc[0], th.as_tensor(states[:50].mean(0), dtype=th.float32))
    th.testing.assert_close(policy.task_state_scale[1], th.as_tensor(states[50:].std(0, ddof=1), dtype=th.float32))
    probe = {"state": np.full((3, 3), 5.0, np.float32), "task": np.array([0, 1, 2])}
    loc, scale = policy._state_statistics(policy._task_rows(policy.layout.split(probe, policy.device)[1]))
    th.testing.assert_close(loc[0], policy.task_state_loc[0])
    th.testing.assert_close(loc[1], policy.task_state_loc[1])
    th.testing.assert_close(loc[2], policy.state_loc)  # an unseen task: the pooled statistics
    th.testing.assert_close(scale[2], policy.state_scale)
    pooled = ChunkedPolicy(space, action_space, trunk="mlp", mlp_hidden=(16,))
    pooled.load_state_dict(policy.state_dict(), strict=False)
    pooled.task_contexts = pooled.task_contexts[:0]  # the same weights without the per-task rows
    assert not th.allclose(pooled.features(probe), policy.features(probe))

    policy.save(tmp_path / "policy.pt")
    loaded = ChunkedPolicy.load(tmp_path / "policy.pt", device="cpu")
    assert loaded.per_task_statistics
    th.testing.assert_close(loaded.features(probe), policy.features(probe))
    th.testing.assert_close(loaded(flat, deterministic=True)[0], policy(flat, deterministic=True)[0])


def test_task_input_layers_give_each_task_of_the_data_its_own_first_layer(tmp_path):
    space = spaces.Dict({"state": spaces.Box(-10, 10, (3,), np.float32), "task": spaces.Discrete(4)})
    action_space = spaces.Box(-1, 1, (2,), np.float32)
    rng = np.random.default_rng(0)
    states = rng.standard_normal((90, 3)).astype(np.float32)
    flat = flatten_observations(space, {"state": states, "task": np.repeat([0, 1, 2], 30)})
    targets = th.as_tensor(np.tanh(states[:, :2] * np.repeat([1.0, -1.0, 0.5], 30)[:, None]), dtype=th.float32)
    policy = ChunkedPolicy(space, action_space, trunk="mlp", mlp_hidden=(16,), task_input_layers=3)
    with pytest.raises(ValueError, match="holds 3 tasks but the policy has task_input_layers=2"):
        ChunkedPolicy(space, action_space, trunk="mlp", mlp_hidden=(16,), task_input_layers=2).fit_data_statistics(flat)
    policy.fit_data_statistics(flat)
    assert policy.task_contexts.tolist() == [[0], [1], [2]] and len(policy.task_state_loc) == 0  # pooled statistics
    shared = ChunkedPolicy(space, action_space, trunk="mlp", mlp_hidden=(16,))
    shared.load_state_dict({k: v for k, v in policy.state_dict().items() if k != "trunk.task_input"}, strict=False)
    th.testing.assert_close(shared.features(flat), policy.features(flat))  # dW starts at zero

    policy.imitation_loss(flat[:30], targets[:30]).mean().backward()  # task 0's rows only
    grad = policy.trunk.task_input.grad
    assert grad[0].abs().sum() > 0 and grad[1:].abs().sum() == 0
    for _ in range(200):
        policy.optimizer.zero_grad()
        policy.imitation_loss(flat, targets).mean().backward()
        policy.optimizer.step()
    probe = {"state": np.ones((4, 3), np.float32), "task": np.array([0, 1, 2, 3])}
    h = policy.features(probe)
    assert not th.allclose(h[0], h[1])
    state, context = policy.layout.split(probe, policy.device)
    with th.no_grad():
        shared_only = policy.trunk((state - policy.state_loc) / policy.state_scale, context)  # no task rows
    th.testing.assert_close(h[3], shared_only[3])  # a task the data did not hold: the shared first layer only
    assert not th.allclose(h[0], shared_only[0])

    policy.save(tmp_path / "policy.pt")
    loaded = ChunkedPolicy.load(tmp_path / "policy.pt", device="cpu")
    assert loaded.task_input_layers == 3
    th.testing.assert_close(loaded(flat, deterministic=True)[0], policy(flat, deterministic=True)[0])
    with pytest.raises(ValueError, match="needs the MLP trunk"):
        ChunkedPolicy(space, action_space, trunk="transformer", task_input_layers=3)


def test_a_policy_saved_before_per_task_statistics_loads_unchanged(demos):
    policy = make_policy("mlp", "gaussian")
    old_state = {k: v for k, v in policy.state_dict().items() if not k.startswith("task_")}
    fresh = make_policy("mlp", "gaussian")
    fresh.load_state_dict(old_state)  # strict: the missing per-task rows are none fitted
    observations, _ = batch(demos)
    assert len(fresh.task_contexts) == 0
    th.testing.assert_close(fresh.features(observations), policy.features(observations))
