"""The ``rover-rescue`` command line.

Each subcommand's arguments are declared here and its work lives in the module
that owns the domain; modules are imported only when their subcommand runs, so
``rover-rescue detect replay`` never loads PyBullet or torch.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import pickle
import sys
import zipfile
from collections.abc import Callable, Sequence

from agents.app.bag_options import add_demo_bag_option, add_detect_run_parser, add_record_format_option


def _int_at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (argparse names the option in its error)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
        return value

    return parse


def _float_in(low: float, high: float = math.inf, *, low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` with ``low_open``)."""
    if math.isinf(high):
        bounds = f"finite and {'>' if low_open else '>='} {low:g}"
    else:
        bounds = f"in {'(' if low_open else '['}{low:g}, {high:g}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or value < low or value > high or (low_open and value == low):
            raise argparse.ArgumentTypeError(f"must be a number {bounds}, got {text!r}")
        return value

    return parse


COUNT, POSITIVE, NON_NEGATIVE = _int_at_least(1), _float_in(0.0, low_open=True), _int_at_least(0)
UNIT = _float_in(0.0, 1.0)


def _noise_levels(text: str) -> float | tuple[float, ...]:
    """``--bc-noise``: one level (``0.2``) or comma-separated levels (``0.2,0.3``)."""
    try:
        levels = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be numbers separated by commas, got {text!r}") from None
    return levels[0] if len(levels) == 1 else levels


def _net_arch(text: str) -> tuple[int, ...]:
    """``--net-arch``: comma-separated hidden layer sizes (``256,256``)."""
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be integers separated by commas, got {text!r}") from None


def _entropy(text: str) -> float | str:
    """``--ent-coef``: a number, or ``auto`` / ``auto_<initial value>`` (SAC, TQC)."""
    if text.startswith("auto"):
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a number, 'auto' or 'auto_<number>', got {text!r}"
        ) from None


def _lazy(target: str) -> Callable[[argparse.Namespace], int | None]:
    module_name, func_name = target.split(":")

    def run(args: argparse.Namespace) -> int | None:
        return getattr(importlib.import_module(module_name), func_name)(args)

    return run


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rover-rescue",
        description="Planetary rovers that detect their own entrapment and rescue each other.",
        epilog=EXIT_STATUS,
    )
    parser.add_argument(
        "--debug", action="store_true", help=f"show the traceback of an error (or {DEBUG_VARIABLE}=1)"
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    _add_data_parsers(sub)
    _add_train_parser(sub)
    _add_evaluate_parser(sub)

    return parser


def _add_fit_parser(detect) -> None:
    """``detect fit``: the sim model at one speed, or ``--speed-aware`` over speeds."""
    fit = detect.add_parser("fit", help="record scenarios, fit a model, evaluate it on held-out seeds")
    fit.add_argument("--seeds", type=COUNT, default=4, help="training seeds per scenario")
    fit.add_argument("--eval-seeds", type=COUNT, default=4, help="held-out seeds per scenario")
    fit.add_argument(
        "--duration",
        type=POSITIVE,
        default=None,
        help="simulated seconds per recording (default: each scenario's)",
    )
    fit.add_argument("--out", default="out/fit", help="output folder")
    fit.add_argument("--json", action="store_true", help="print the result as JSON only")
    fit.add_argument(
        "--speed-aware",
        action="store_true",
        help="fit the speed-aware model (sim_speed) on every scenario at 0.05-0.5 m/s, both ways",
    )
    fit.add_argument("--cache", default=None, help="with --speed-aware: cache the recordings in this folder")
    fit.set_defaults(func=_lazy("rescue_env.data.fitting:cli_fit"))


def _add_data_parsers(sub) -> None:
    """``detect replay``, ``detect fit``, ``record`` and ``demo``."""
    detect = sub.add_parser("detect", help="entrapment detector tools").add_subparsers(
        dest="detect_command", required=True
    )
    replay = detect.add_parser("replay", help="replay the paper's experiment through the detectors")
    replay.add_argument("--out", default="out/replay", help="output folder")
    replay.add_argument("--seed", type=NON_NEGATIVE, default=0, help="seed of the trace")
    replay.add_argument(
        "--source",
        choices=["synthetic", "sim"],
        default=None,
        help="trace source: synthetic noise model or a PyBullet recording (default: sim if available)",
    )
    replay.add_argument(
        "--truth",
        choices=["formal", "physical"],
        default=None,
        help="ground truth to score against: formal (entrapped_truth, the formal criterion) or physical "
        "(stuck_truth, from the contacts; sim traces only) (default: physical where the trace has it)",
    )
    replay.set_defaults(func=_lazy("rescue_env.data.replay:cli_replay"))
    add_detect_run_parser(detect, _lazy)

    _add_fit_parser(detect)

    record = sub.add_parser("record", help="drive one rover through a scenario and log its sensors")
    record.add_argument(
        "--scenario",
        required=True,
        choices=["flat", "rocky", "high_centered", "jiggling"],
        help="what to drive through",
    )
    record.add_argument(
        "--seed", type=NON_NEGATIVE, default=0, help="seed of the scenario and the sensor noise"
    )
    record.add_argument(
        "--duration", type=POSITIVE, default=None, help="simulated seconds (default: the scenario's)"
    )
    record.add_argument(
        "--out", required=True, help="output file (.npz; with --format: .mcap, .bag or a folder)"
    )
    record.add_argument(
        "--speed",
        type=POSITIVE,
        default=None,
        metavar="MPS",
        help="commanded speed in m/s, up to the rover's 0.30 (default: the nominal 0.25); a slower drive "
        "onto a hazard lasts longer by default",
    )
    record.add_argument(
        "--reverse", action="store_true", help="drive backwards (onto a hazard lying behind the start)"
    )
    record.add_argument(
        "--manoeuvres",
        action="store_true",
        help="flat and rocky: starts from rest and stops, full-lock arcs, reversing and speed steps "
        "instead of the meander",
    )
    record.add_argument("--csv", default=None, help="also export the log as CSV to this path")
    add_record_format_option(record)
    record.set_defaults(func=_lazy("rescue_env.data.recording:cli_record"))

    _add_demo_parser(sub)


def _add_demo_parser(sub) -> None:
    demo = sub.add_parser("demo", help="run the scripted rescue end to end and write video, plots, timeline")
    demo.add_argument(
        "--seed", type=NON_NEGATIVE, default=0, help="seed of the mission (layout, noise, radio)"
    )
    demo.add_argument(
        "--scenario",
        choices=["high_centered", "jiggling"],
        default="high_centered",
        help="the hazard: a ledge that high-centres the victim, or a sand hollow it digs into",
    )
    demo.add_argument("--rescuer", default="scripted", help="scripted, learned, or a path to an SB3 policy")
    demo.add_argument(
        "--out", default=None, help="output folder (default: out/demo/SCENARIO-seedSEED, one per run)"
    )
    demo.add_argument("--no-video", action="store_true", help="skip the video")
    from agents.app.video_config import parse_fps, parse_resolution  # standard library only: cheap

    demo.add_argument(
        "--resolution",
        type=parse_resolution,
        default="1280x720",
        metavar="WxH",
        help="video frame size in pixels, even numbers from 640x360 to 3840x2160",
    )
    demo.add_argument(
        "--fps",
        type=parse_fps,
        default="20",
        help="video frames per second (one frame per 0.1 s control step: 20 fps plays at 2x real time)",
    )
    demo.add_argument("--json", action="store_true", help="print summary.json to stdout and nothing else")
    demo.add_argument(
        "--max-cycles",
        type=COUNT,
        default=None,
        help="cap on control steps of 0.1 s (default: the mission's 1800)",
    )
    _add_set_option(demo)
    add_demo_bag_option(demo)
    demo.set_defaults(func=_lazy("agents.app.demo:cli_demo"))


def _add_set_option(parser) -> None:
    """``--set FIELD=VALUE`` (repeatable), read by :func:`agents.app.settings.mission_settings`."""
    parser.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="set a MissionConfig field, dotted for nested ones (channel.drop_probability=0.6, "
        "layout.hazard_yaw_jitter_rad=0.6, world.ridge_height_m=0.1, tow.victim_side=rear); repeatable",
    )


def _add_train_parser(sub) -> None:
    train = sub.add_parser("train", help="train a rescuer policy with Stable-Baselines3 (SAC, TQC, PPO)")
    train.add_argument(
        "--algo", choices=["ppo", "sac", "tqc"], default="ppo", help="the algorithm (tqc: sb3-contrib's)"
    )
    train.add_argument(
        "--task",
        choices=["goal", "approach"],
        default=None,
        help="goal: RoverRescue/ApproachGoal-v0 (the default); approach: RoverRescue/Approach-v0 "
        "(the default with --bc-episodes, which only it has)",
    )
    train.add_argument("--her", action="store_true", help="hindsight relabelling (goal task, sac or tqc)")
    train.add_argument(
        "--timesteps",
        type=COUNT,
        default=None,
        help="env steps to train to in all (default 200000; --engine rllib 20000; --resume: the run's own)",
    )
    train.add_argument("--n-envs", type=COUNT, default=None, help="env workers (sb3; default 2)")
    train.add_argument("--seed", type=NON_NEGATIVE, default=0, help="seed of the model and of the workers")
    train.add_argument("--out", default="out/train", help="run folder (models, logs, training.json)")
    train.add_argument(
        "--eval-freq", type=NON_NEGATIVE, default=10_000, help="timesteps between evaluations (0: none)"
    )
    train.add_argument("--eval-episodes", type=COUNT, default=10, help="held-out episodes per evaluation")
    train.add_argument(
        "--max-steps",
        type=COUNT,
        default=None,
        help="time limit of training episodes (goal: actions, default 150; approach: control steps, 600)",
    )
    train.add_argument(
        "--near-start-probability",
        type=UNIT,
        default=None,
        help="chance that a training episode starts the rescuer behind the victim (curriculum; "
        "evaluations never do)",
    )
    train.add_argument(
        "--torch-threads", type=COUNT, default=None, help="threads of the gradient steps (default 1)"
    )
    train.add_argument(
        "--max-wall-minutes",
        type=POSITIVE,
        default=None,
        help="stop learning after this many wall minutes (then the final evaluation)",
    )
    _add_hyperparameter_options(train)
    train.add_argument(
        "--bc-episodes",
        type=NON_NEGATIVE,
        default=0,
        help="scripted demonstrations to behaviour-clone before PPO fine-tunes (approach task; "
        "default: 0, none)",
    )
    train.add_argument(
        "--bc-noise",
        type=_noise_levels,
        default=0.0,
        help="noise std on the demonstrations' executed throttle and steering, or comma-separated "
        "levels for equal blocks of the episodes, e.g. 0.2,0.3 (default: 0)",
    )
    _add_rllib_train_options(train)
    train.set_defaults(func=_lazy("agents.app.train_commands:cli_train"))


def _add_hyperparameter_options(train) -> None:
    hyper = train.add_argument_group("hyperparameters (default: the algorithm's, see agents.training.config)")
    hyper.add_argument("--learning-rate", type=POSITIVE, default=None, help="optimiser step size")
    hyper.add_argument("--batch-size", type=COUNT, default=None, help="samples per gradient step")
    hyper.add_argument("--gamma", type=UNIT, default=None, help="discount per decision")
    hyper.add_argument("--net-arch", type=_net_arch, default=None, help="hidden layer sizes, e.g. 256,256")
    hyper.add_argument("--ent-coef", type=_entropy, default=None, help="a number, auto or auto_<initial>")
    hyper.add_argument(
        "--tau", type=_float_in(0.0, 1.0, low_open=True), default=None, help="target averaging (sac, tqc)"
    )
    hyper.add_argument("--buffer-size", type=COUNT, default=None, help="replay transitions (sac, tqc)")
    hyper.add_argument(
        "--learning-starts", type=NON_NEGATIVE, default=None, help="random steps first (sac, tqc)"
    )
    hyper.add_argument("--train-freq", type=COUNT, default=None, help="env steps per training round")
    hyper.add_argument(
        "--gradient-steps", type=_int_at_least(-1), default=None, help="per training round, -1: as many"
    )
    hyper.add_argument("--n-sampled-goal", type=COUNT, default=None, help="HER goals per transition")
    hyper.add_argument(
        "--goal-selection-strategy", choices=["future", "final", "episode"], default=None, help="HER goals"
    )


def _add_rllib_train_options(train) -> None:
    rllib = train.add_argument_group(
        "RLlib (--engine rllib: multi-agent PPO on the whole mission, one policy shared by all rovers; "
        "--timesteps, --seed, --out, --learning-rate, --gamma and --batch-size also apply)"
    )
    rllib.add_argument(
        "--engine",
        choices=["sb3", "rllib"],
        default="sb3",
        help="sb3: Stable-Baselines3 on an approach task (the default); rllib: Ray RLlib on the mission",
    )
    rllib.add_argument(
        "--env-runners", type=NON_NEGATIVE, default=1, help="Ray actors sampling episodes (default 1)"
    )
    rllib.add_argument(
        "--address", default=None, help="Ray cluster to join (default: RAY_ADDRESS, else a local Ray)"
    )
    rllib.add_argument(
        "--resume", default=None, metavar="DIR", help="continue the run in DIR to --timesteps env steps"
    )


def _add_evaluate_parser(sub) -> None:
    evaluate = sub.add_parser("evaluate", help="evaluate rescuer policies side by side on the same seeds")
    evaluate.add_argument(
        "--policy",
        default="learned",
        help="learned, clone, scripted or a path; on the goal task several, comma-separated "
        "(the scripted rescuer is always compared)",
    )
    evaluate.add_argument(
        "--task",
        choices=["goal", "approach", "mission"],
        default="goal",
        help="goal: ApproachGoal-v0 (default); approach: Approach-v0; mission: the whole team on "
        "Mission-v0 (--policy scripted or an RLlib run folder)",
    )
    evaluate.add_argument(
        "--episodes", type=COUNT, default=50, help="seeded episodes per policy (and scenario)"
    )
    evaluate.add_argument(
        "--seed", type=NON_NEGATIVE, default=1000, help="the first seed (held out from training)"
    )
    evaluate.add_argument("--json", action="store_true", help="print the report as one JSON line")
    evaluate.add_argument(
        "--workers", type=COUNT, default=1, help="processes (seeded episodes: same results)"
    )
    evaluate.add_argument(
        "--fidelity",
        choices=["default", "fast"],
        default=None,
        help="the goal task's mission preset (default: fast, the task's own)",
    )
    _add_set_option(evaluate)  # --task mission only: the goal and approach tasks fix their mission
    evaluate.set_defaults(func=_lazy("agents.app.train_commands:cli_evaluate"))


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Adds each option's default to its help, unless the help already says it or there is none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        unset = action.default is None or action.default is False or action.default == argparse.SUPPRESS
        if "default" in text or unset or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """One line for a mistake in the arguments, as for every other user error (argparse adds the usage).

    Subcommand parsers are of this class too, so they share the error line and the help format.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"rover-rescue: error: {message} (see {self.prog} --help)\n")


#: What a user's mistake raises: a bad value (``ValueError``), a file that is missing, unreadable,
#: corrupt or foreign, an optional library that is not installed.
USER_ERRORS = (ValueError, OSError, EOFError, ImportError, zipfile.BadZipFile, pickle.UnpicklingError)
DEBUG_VARIABLE = "ROVER_RESCUE_DEBUG"
EXIT_STATUS = """exit status:
  0    success
  1    the mission failed (demo: the victim was not freed)
  2    a usage or input error (one line on stderr; --debug shows the traceback)
  128+N  train stopped by signal N (130 Ctrl-C, 143 SIGTERM); continue with train --resume DIR"""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rover-rescue")
    except PackageNotFoundError:
        return "unknown (not installed)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; a user error is one line ``rover-rescue: error: ...`` and exit status 2.

    ``--debug`` (or ``ROVER_RESCUE_DEBUG=1``) lets the exception and its traceback through instead.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except USER_ERRORS as error:
        if args.debug or os.environ.get(DEBUG_VARIABLE, "") not in ("", "0"):
            raise
        sys.stderr.write(f"rover-rescue: error: {describe_error(error)}\n")
        return 2
    return int(result or 0)


def describe_error(error: BaseException) -> str:
    """The one-line message of a user error: the file and the problem for OS errors."""
    if isinstance(error, FileExistsError) and error.filename is not None:
        return f"{error.filename}: exists and is not a folder (an output path needs a folder there)"
    if isinstance(error, NotADirectoryError) and error.filename is not None:
        return f"{error.filename}: a part of this path is a file, not a folder"
    if isinstance(error, OSError) and error.filename is not None:
        reason = error.strerror or type(error).__name__
        return f"{error.filename}: {reason}"
    text = " ".join(str(error).split()) or type(error).__name__
    if isinstance(error, ImportError) and error.name and "install" not in text:
        return f"{text} (an optional dependency: see the README's install notes)"
    return text


if __name__ == "__main__":
    sys.exit(main())
