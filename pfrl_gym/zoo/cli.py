"""``pfrl-zoo``: train, collect, enjoy, plot and the whole PF-RL pipeline from the command line.

::

    pfrl-zoo train --algo pf_awr --env pfrl_gym/PointReach-v0 --demos 100 --demo-noise 0.3
    pfrl-zoo train --algo pf_grpo --env pfrl_gym/PointReach-v0 --pretrained logs/pf_awr/pfrl_gym-PointReach-v0_1
    pfrl-zoo train --resume logs/ppo/pfrl_gym-PointReach-v0_1
    pfrl-zoo collect --env pfrl_gym/MetaWorld-reach-v3 -n 50 --noise 0.1
    pfrl-zoo enjoy --algo pf_awr --env pfrl_gym/PointReach-v0 --video reach.mp4
    pfrl-zoo plot curves logs/pf_awr/pfrl_gym-PointReach-v0_1 logs/bc/pfrl_gym-PointReach-v0_1 -o curves.png
    pfrl-zoo plot value logs/pf_awr/pfrl_gym-PointReach-v0_1 --seeds 0 1 2 -o value.png
    pfrl-zoo pipeline --env pfrl_gym/MetaWorld-reach-v3
    pfrl-zoo benchmark --suite mw-dev --jobs 2

User errors (unknown env, algo or hyperparameter, a pretrained model for other spaces, ...)
print one line, ``pfrl-zoo: error: ...``, and exit with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

from rl_zoo3.utils import StoreDict

from pfrl_gym.zoo.benchmark.command import add_benchmark_parser

if TYPE_CHECKING:
    from pfrl_gym.zoo.runs import TrainOptions

__all__ = ["build_parser", "main"]

TRACEBACK_VARIABLE = "PFRL_ZOO_TRACEBACK"
# the --algo choices, without importing the registry; a test checks them against it
_ALGO_NAMES = ("pf_grpo", "grpo", "pf_awr", "bc", "pf_awr_online", "ppo", "sac")


class KeyValues(StoreDict):
    """rl-zoo's ``key:value`` list action (values evaluated as Python, as rl-zoo does), with an error
    that names the bad pair instead of a traceback."""

    def __call__(self, parser, namespace, values, option_string=None):
        import rl_zoo3.utils

        from pfrl_gym.zoo.errors import ZooError

        for pair in values:
            key, separator, value = pair.partition(":")
            if not separator or not key:
                raise ZooError(f"{option_string} {pair}: write key:value pairs, e.g. learning_rate:0.001")
            try:  # what rl-zoo's StoreDict does with it below, in its module's names
                eval(value, vars(rl_zoo3.utils))  # noqa: S307
            except Exception as error:  # noqa: BLE001
                raise ZooError(
                    f"{option_string} {pair}: {value!r} is not a value ({type(error).__name__}); write a number, "
                    "True/False, a quoted string ('text'), a list or dict(...)"
                ) from None
        super().__call__(parser, namespace, values, option_string)


def _add_env_kwargs(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--env-kwargs",
        type=str,
        nargs="+",
        action=KeyValues,
        default={},
        help="gym.make keyword arguments for the training and evaluation envs, e.g. reward_type:'sparse'",
    )


def _train_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("train", help="train one algorithm on one env (or --resume a run)")
    parser.add_argument("--algo", type=str, help=f"algorithm: {', '.join(_ALGO_NAMES)}")
    parser.add_argument("--env", type=str, help="env id, e.g. pfrl_gym/PointReach-v0 or pfrl_gym/MetaWorld-reach-v3")
    parser.add_argument(
        "-n",
        "--n-timesteps",
        type=int,
        default=-1,
        help="override n_timesteps (env steps; gradient steps for pf_awr and bc)",
    )
    parser.add_argument("-f", "--log-folder", type=str, default="logs", help="log folder")
    parser.add_argument("--seed", type=int, default=-1, help="random seed (-1: draw one, saved in args.yml)")
    parser.add_argument(
        "-tb", "--tensorboard-log", type=str, default="", help="TensorBoard folder (default: the run folder)"
    )
    parser.add_argument(
        "--eval-freq", type=int, default=25_000, help="evaluate every n timesteps (<= 0: never); also once at the end"
    )
    parser.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="evaluation episodes (default: each Meta-World variation once, else 20)",
    )
    parser.add_argument("--save-freq", type=int, default=-1, help="checkpoint every n timesteps (<= 0: never)")
    parser.add_argument(
        "--keep-checkpoints", type=int, default=3, help="complete checkpoints kept, the newest (0: all; default 3)"
    )
    parser.add_argument(
        "-params",
        "--hyperparams",
        type=str,
        nargs="+",
        action=KeyValues,
        default={},
        help="override hyperparameters, e.g. learning_rate:0.001 batch_size:128",
    )
    parser.add_argument(
        "-conf", "--conf-file", type=str, default=None, help="hyperparameter YAML (default: zoo_configs/<algo>.yml)"
    )
    _add_env_kwargs(parser)
    parser.add_argument(
        "-P", "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="show a progress bar with steps, loss and time left (default: when stderr is a terminal)",
    )  # fmt: skip
    parser.add_argument("--dataset", type=str, default=None, help="demonstration dataset (Minari path or id)")
    parser.add_argument("--demos", type=int, default=None, help="collect N scripted-expert demos into the run")
    parser.add_argument("--demo-noise", type=float, default=None, help="action-noise std of those demos")
    parser.add_argument(
        "--pretrained",
        type=str,
        default=None,
        help="pf_grpo/grpo/pf_awr_online: start from this pf_awr or bc run folder (or its .zip)",
    )
    parser.add_argument(
        "--resume",
        nargs="?",
        const="latest",
        default=None,
        metavar="RUN",
        help="continue RUN (default: the latest --algo/--env run) from its last checkpoint",
    )
    parser.add_argument("--device", type=str, default="auto", help="torch device (cpu, cuda, auto)")
    parser.add_argument(
        "--num-threads",
        type=int,
        default=1,
        help="torch threads (1 is fastest for these small models on CPU; -1: torch's default)",
    )
    parser.add_argument(
        "--workers",
        type=_worker_count,
        default=None,
        help="pf_grpo/grpo/pf_awr_online: processes the rollout envs step in (the n_workers key), N or 'auto' "
        "(one per usable CPU: the pf_grpo/grpo default on Meta-World and ALOHA); the same episodes for any N",
    )
    parser.add_argument("--verbose", type=int, default=1, help="0: quiet, 1: progress and logs")
    several = parser.add_argument_group("several seeds (docs/scaling.md)")
    several.add_argument(
        "--seeds", type=int, nargs="+", default=None, metavar="SEED", help="one ordinary run per seed (not with --seed)"
    )
    several.add_argument("--jobs", type=int, default=1, help="--seeds runs at a time in local processes")
    several.add_argument("--ray", action="store_true", help="run each seed as a Ray task (pfrl-gym[ray])")
    several.add_argument(
        "--ray-address", type=str, default=None, help="Ray cluster to join, e.g. auto (default: a local instance)"
    )
    parser.set_defaults(handler=_train)


def _collect_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("collect", help="collect scripted-expert demonstrations as a Minari dataset")
    parser.add_argument("--env", type=str, required=True, help="env id with a registered scripted expert")
    parser.add_argument("-n", "--episodes", type=int, default=100, help="episodes to collect")
    parser.add_argument("--noise", type=float, default=0.0, help="std of the Gaussian action noise")
    parser.add_argument("--seed", type=int, default=0, help="reset seed of the first episode")
    parser.add_argument("--path", type=str, default=None, help="dataset folder (default: Minari's root)")
    parser.add_argument("--dataset-id", type=str, default=None, help="Minari dataset id")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    parser.add_argument(
        "--steps-after-success",
        type=int,
        default=0,
        help="keep the expert acting N steps past each episode's first success (the env must take "
        "terminate_on_success=False)",
    )
    _add_env_kwargs(parser)
    parser.set_defaults(handler=_collect)


def _run_selection(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", type=str, default=None, help="algorithm of the run")
    parser.add_argument("--env", type=str, default=None, help="env id of the run")
    parser.add_argument("-f", "--log-folder", type=str, default="logs", help="log folder")
    parser.add_argument("--exp-id", type=int, default=0, help="run number k of <Env>_<k> (0: the latest)")


def _enjoy_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("enjoy", help="evaluate a run: success rate over N episodes, optional video")
    parser.add_argument("run", nargs="?", default=None, help="run folder (or select it with --algo/--env)")
    _run_selection(parser)
    parser.add_argument(
        "--load", choices=("final", "best", "last-checkpoint"), default="final", help="which model of the run"
    )
    parser.add_argument(
        "-n", "--n-episodes", type=int, default=None, help="episodes (default: each Meta-World variation once, else 20)"
    )
    parser.add_argument("--stochastic", action="store_true", help="sample actions instead of the mode")
    parser.add_argument("--video", type=str, default=None, help="write the first episodes to this .mp4")
    parser.add_argument("--video-episodes", type=int, default=1, help="episodes in the video")
    parser.set_defaults(handler=_enjoy)


def _plot_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("plot", help="learning curves, or the Progress Field's value along episodes")
    kinds = parser.add_subparsers(dest="kind", required=True)
    curves = kinds.add_parser("curves", help="learning curves of one or several runs (PNG)")
    curves.add_argument("runs", nargs="+", help="run folders")
    curves.add_argument("-o", "--output", type=str, default="curves.png", help="PNG file")
    curves.add_argument(
        "--key",
        type=str,
        default="eval/success_rate",
        help="eval/success_rate, eval/mean_reward, train/episode_reward or a progress.csv column",
    )
    curves.set_defaults(handler=_plot_curves)
    value = kinds.add_parser("value", help="V(o_t, o_g) along chosen episodes of a PF run (PNG)")
    value.add_argument("run", help="a pf_awr, bc, pf_grpo or grpo run folder")
    value.add_argument("-o", "--output", type=str, default="value.png", help="PNG file")
    value.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="roll the run's policy out from these reset seeds (default: 3 evaluation seeds)",
    )
    value.add_argument("--stochastic", action="store_true", help="sample the rollouts' actions")
    value.add_argument("--dataset", type=str, default=None, help="plot episodes of this dataset instead")
    value.add_argument("--episodes", type=int, nargs="+", default=[0, 1, 2], help="dataset episode indices")
    value.add_argument(
        "--load", choices=("final", "best", "last-checkpoint"), default="final", help="which model of the run"
    )
    value.set_defaults(handler=_plot_value)


def _pipeline_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("pipeline", help="the paper's recipe: demos -> PF-AWR -> PF-GRPO")
    parser.add_argument("--env", type=str, required=True, help="env id with a scripted expert")
    parser.add_argument("-f", "--log-folder", type=str, default="logs", help="log folder")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--demos", type=int, default=None, help="expert demos (default: pf_awr config's demos)")
    parser.add_argument("--demo-noise", type=float, default=None, help="their action noise (default: config)")
    parser.add_argument("--awr-timesteps", type=int, default=-1, help="PF-AWR gradient steps (default: config)")
    parser.add_argument("--grpo-timesteps", type=int, default=-1, help="PF-GRPO env steps (default: config)")
    parser.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="evaluation episodes per stage (default: each Meta-World variation once, else 20)",
    )
    parser.add_argument("--online-algo", choices=("pf_grpo", "grpo"), default="pf_grpo", help="online stage")
    _add_env_kwargs(parser)
    parser.add_argument(
        "-P", "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="show progress bars (default: when stderr is a terminal)",
    )  # fmt: skip
    parser.add_argument("--device", type=str, default="auto", help="torch device")
    parser.add_argument("--num-threads", type=int, default=1, help="torch threads (-1: torch's default)")
    parser.add_argument("--verbose", type=int, default=0, help="1: the stages' training logs too")
    parser.set_defaults(handler=_pipeline)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pfrl-zoo", description="Progress Field RL in the style of rl-baselines3-zoo."
    )
    subparsers = parser.add_subparsers(dest="command", required=True)
    for add in (_train_parser, _collect_parser, _enjoy_parser, _plot_parser, _pipeline_parser, add_benchmark_parser):
        add(subparsers)
    return parser


# ----------------------------------------------------------------------------------- handlers


def _worker_count(text: str) -> int | str:
    """``--workers``: a positive int or ``auto``."""
    if text == "auto":
        return text
    try:
        count = int(text)
    except ValueError:
        count = 0
    if count < 1:
        raise argparse.ArgumentTypeError(f"must be a positive int or 'auto', got {text!r}")
    return count


#: algorithms whose group envs can step in worker processes (``--workers``)
WORKER_ALGOS = ("pf_grpo", "grpo", "pf_awr_online")
_RESUME_KEEPS = ("resume", "n_timesteps", "log_folder", "algo", "env", "device", "num_threads", "handler", "command")


def _train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pfrl_gym.zoo.errors import ZooError
    from pfrl_gym.zoo.train import resume, train

    if args.resume is not None:
        defaults = vars(parser.parse_args(["train"]))
        changed = [key for key, value in vars(args).items() if key not in _RESUME_KEEPS and value != defaults[key]]
        if changed:
            flags = ", ".join("--" + key.replace("_", "-") for key in changed)
            raise ZooError(f"--resume continues a run with its saved flags; drop {flags} (only -n may change)")
        run_dir = _latest_run(args) if args.resume == "latest" else args.resume
        resume(run_dir, args.n_timesteps)
        return 0
    if args.algo is None or args.env is None:
        raise ZooError("train needs --algo and --env (or --resume RUN)")
    if args.seeds is not None:
        return _train_seeds(args, _train_options(args))
    if args.jobs != 1 or args.ray or args.ray_address is not None:
        raise ZooError("--jobs, --ray and --ray-address dispatch the runs of --seeds; add --seeds S1 S2 ...")
    train(_train_options(args))
    return 0


def _train_options(args: argparse.Namespace) -> TrainOptions:
    from pfrl_gym.zoo.errors import ZooError
    from pfrl_gym.zoo.runs import TrainOptions

    hyperparams = dict(args.hyperparams)
    if args.workers is not None:
        if args.algo not in WORKER_ALGOS:
            raise ZooError(f"--workers steps the rollout envs of {', '.join(WORKER_ALGOS)}; {args.algo} has none")
        hyperparams["n_workers"] = args.workers
    return TrainOptions(
        algo=args.algo,
        env_id=args.env,
        n_timesteps=args.n_timesteps,
        log_folder=args.log_folder,
        seed=args.seed,
        tensorboard_log=args.tensorboard_log,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        save_freq=args.save_freq,
        keep_checkpoints=None if args.keep_checkpoints == 0 else args.keep_checkpoints,
        hyperparams=hyperparams,
        conf_file=args.conf_file,
        env_kwargs=args.env_kwargs,
        progress=args.progress,
        dataset=args.dataset,
        demos=args.demos,
        demo_noise=args.demo_noise,
        pretrained=args.pretrained,
        device=args.device,
        verbose=args.verbose,
    )


def _train_seed(options: TrainOptions, num_threads: int) -> tuple[str, str]:
    """One ``--seeds`` run in a worker process: its run folder and last evaluation, as plain strings.

    Plain strings, because under ``python -m pfrl_gym.zoo.cli`` this module is ``__main__``, whose
    classes a spawned worker could not send back.
    """
    from pfrl_gym.zoo.train import train

    if num_threads > 0:
        import torch

        torch.set_num_threads(num_threads)
    result = train(options)
    return str(result.run.path), result.last_eval.summary() if result.last_eval else "not evaluated"


def _absolute_paths(options: TrainOptions) -> TrainOptions:
    """``options`` with its folder and file flags made absolute, so that a worker anywhere finds them.

    ``--dataset`` and ``--pretrained`` change only when they name an existing path (a dataset may be a Minari id).
    """
    outputs = {name: getattr(options, name) for name in ("log_folder", "tensorboard_log") if getattr(options, name)}
    inputs = {
        name: value
        for name in ("conf_file", "dataset", "pretrained")
        if (value := getattr(options, name)) is not None and os.path.exists(value)
    }
    return replace(options, **{name: os.path.abspath(value) for name, value in {**outputs, **inputs}.items()})


def _train_seeds(args: argparse.Namespace, options: TrainOptions) -> int:
    """``train --seeds``: each seed an ordinary run, dispatched by :func:`~pfrl_gym.zoo.executors.make_executor`.

    Prints one line per seed as it finishes; exit status 1 if any seed failed (the others still finish).
    """
    from concurrent.futures import as_completed

    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import resolve_config
    from pfrl_gym.zoo.envs import check_env_id
    from pfrl_gym.zoo.errors import ZooError
    from pfrl_gym.zoo.executors import (
        RunResources,
        failure_message,
        make_executor,
        with_worker_share,
        workers_per_run,
    )

    if args.seed != -1:
        raise ZooError(f"--seed {args.seed} and --seeds both choose seeds; keep one")
    repeated = sorted({seed for seed in args.seeds if args.seeds.count(seed) > 1})
    if repeated:
        raise ZooError(f"--seeds repeats {', '.join(map(str, repeated))}; give each seed once")
    spec = get_algo(options.algo)  # flag mistakes fail here once, not in every worker
    check_env_id(options.env_id)
    config = resolve_config(
        spec, options.env_id, options.conf_file, options.hyperparams, options.env_kwargs, options.n_timesteps
    )
    # seeds side by side share the CPUs an n_workers: auto run would take alone
    share = workers_per_run(args.jobs, args.ray)
    options = replace(options, hyperparams=with_worker_share(options.hyperparams, config.hyperparams, share))
    resources = RunResources(
        cpus=float(max(args.num_threads, 1)), gpus=1.0 if options.device.startswith("cuda") else 0.0
    )
    options = _absolute_paths(options)  # Ray workers do not run in this directory
    executor = make_executor(args.jobs, ray=args.ray, ray_address=args.ray_address)
    failed = 0
    try:
        futures = {
            executor.submit(_train_seed, replace(options, seed=seed), args.num_threads, resources=resources): seed
            for seed in args.seeds
        }
        for future in as_completed(futures):
            try:
                run_dir, evaluation = future.result()
                print(f"seed {futures[future]}: {run_dir}: {evaluation}", flush=True)
            except Exception as error:  # noqa: BLE001  (reported; the other seeds go on)
                failed += 1
                print(f"seed {futures[future]}: failed: {failure_message(error)}", flush=True)
    finally:
        executor.shutdown()
    print(f"{len(args.seeds) - failed}/{len(args.seeds)} seeds finished", flush=True)
    return 1 if failed else 0


def _latest_run(args: argparse.Namespace) -> str:
    """``<log folder>/<algo>/<EnvName>_<k>`` for ``--exp-id k`` (0: the latest)."""
    from huggingface_sb3 import EnvironmentName

    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.envs import check_env_id
    from pfrl_gym.zoo.errors import ZooError
    from pfrl_gym.zoo.runs import latest_run_id

    if args.algo is None or args.env is None:
        raise ZooError("name the run: give its folder, or --algo and --env (and --exp-id)")
    get_algo(args.algo)
    check_env_id(args.env)
    log_path = os.path.join(args.log_folder, args.algo)
    env_name = EnvironmentName(args.env)
    exp_id = getattr(args, "exp_id", 0) or latest_run_id(log_path, str(env_name))
    if exp_id == 0:
        raise ZooError(f"no {args.algo} run on {args.env} in {log_path}; train one first")
    return os.path.join(log_path, f"{env_name}_{exp_id}")


def _collect(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pfrl_gym.zoo.collect import collect

    collect(
        args.env,
        args.episodes,
        args.noise,
        args.seed,
        args.path,
        args.dataset_id,
        args.env_kwargs,
        args.overwrite,
        steps_after_success=args.steps_after_success,
    )
    return 0


def _enjoy(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pfrl_gym.zoo.enjoy import enjoy

    enjoy(
        args.run or _latest_run(args),
        load=args.load,
        n_episodes=args.n_episodes,
        deterministic=not args.stochastic,
        video=args.video,
        video_episodes=args.video_episodes,
    )
    return 0


def _plot_curves(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pfrl_gym.zoo.plot import plot_curves

    plot_curves(args.runs, args.output, args.key)
    return 0


def _plot_value(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pfrl_gym.zoo.plot import plot_value

    plot_value(
        args.run,
        args.output,
        seeds=args.seeds,
        deterministic=not args.stochastic,
        dataset=args.dataset,
        episodes=args.episodes,
        load=args.load,
    )
    return 0


def _pipeline(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pfrl_gym.zoo.pipeline import PipelineOptions, run_pipeline

    run_pipeline(
        PipelineOptions(
            env_id=args.env,
            log_folder=args.log_folder,
            seed=args.seed,
            demos=args.demos,
            demo_noise=args.demo_noise,
            awr_timesteps=args.awr_timesteps,
            grpo_timesteps=args.grpo_timesteps,
            eval_episodes=args.eval_episodes,
            online_algo=args.online_algo,
            env_kwargs=args.env_kwargs,
            progress=args.progress,
            device=args.device,
            verbose=args.verbose,
        )
    )
    return 0


def _one_line(error: BaseException) -> str:
    text = str(error).strip() or type(error).__name__
    return " ".join(text.split())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pfrl-zoo`` console script; returns the exit status."""
    from pfrl_gym.zoo.errors import ZooError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if getattr(args, "num_threads", 1) > 0:
            import torch

            torch.set_num_threads(getattr(args, "num_threads", 1))
        from pfrl_gym.zoo.algos import register_with_rl_zoo

        register_with_rl_zoo()  # rl-zoo's own tools in this process see the PF algorithms too
        return args.handler(args, parser)
    except (ZooError, ValueError, FileNotFoundError, FileExistsError) as error:
        if os.environ.get(TRACEBACK_VARIABLE):
            raise
        hint = "" if isinstance(error, ZooError) else f" (set {TRACEBACK_VARIABLE}=1 for the traceback)"
        print(f"pfrl-zoo: error: {_one_line(error)}{hint}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
