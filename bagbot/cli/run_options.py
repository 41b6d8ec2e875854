"""Flags shared by ``train``, ``evaluate``, ``demo`` and ``experiment``; the resolved RunConfig.

Precedence: defaults < ``--config FILE.toml`` < flags.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import re
import sys
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from bagbot.cli.checks import flag_int
from bagbot.config import RunConfig
from plugins.checks import toml_loads
from plugins.errors import ConfigError, FlagUsageError, InvalidValueError


def add_run_options(
    parser: argparse.ArgumentParser, training: bool = True, config_file: bool = True
) -> None:
    """Add the config file (unless ``config_file`` is False) and the flags that set its common fields."""
    if config_file:  # evaluate runs on the run directory's own config
        parser.add_argument(
            "--config", metavar="FILE.toml", help="run configuration (TOML)"
        )
    parser.add_argument("--world", help="world name (default: sim)")
    parser.add_argument("--bag", help="bag profile of the sim world: bag1, bag2, bag3")
    parser.add_argument("--seed", type=int, help="seed of the run")
    parser.add_argument(
        "--planning",
        choices=("full", "skip"),
        help="sim: plan + dry-run every action (full) or execute the primitives' targets (skip)",
    )
    parser.add_argument(
        "--observer",
        choices=("perception", "oracle"),
        help="sim: render + perceive (perception) or read the ground truth (oracle)",
    )
    parser.add_argument("--attempts", type=int, help="evaluation attempts per step (K)")
    parser.add_argument(
        "--learner-param",
        action="append",
        metavar="KEY=VALUE",
        help="a learner hyperparameter ([train.learner_params]); VALUE is a TOML "
        'scalar (0.1, 5, true, "text"; a bare word is a string); repeatable',
    )
    if training:
        parser.add_argument("--learner", help="learner name (bagbot learners list)")
        parser.add_argument(
            "--steps-per-state", type=int, help="training steps per state (N)"
        )
        parser.add_argument(
            "--schedule", choices=("per-state", "episodes"), help="training schedule"
        )
        parser.add_argument(
            "--episodes", type=int, help="episodes (schedule = episodes)"
        )
    parser.add_argument(
        "--json", action="store_true", help="print machine-readable JSON only"
    )


def add_real_options(parser: argparse.ArgumentParser) -> None:
    """The real cell's flags (``--world real``); each sets a ``[real]`` field."""
    real = parser.add_argument_group(
        "real cell (--world real; see docs/running-on-the-robot.md)"
    )
    real.add_argument("--camera", help="camera: realsense (default) or files")
    real.add_argument(
        "--camera-file",
        metavar="IMAGE",
        help="files camera: the colour image (a depth file beside it: --depth-file)",
    )
    real.add_argument("--depth-file", metavar="FILE", help="files camera: depth image")
    real.add_argument("--driver", help="arm driver (default lbr-ros2)")
    real.add_argument("--gripper", help="gripper: robotiq (default) or none")
    real.add_argument("--host", help="rosbridge host of the arm")
    real.add_argument("--port", type=int, help="rosbridge port of the arm")
    real.add_argument(
        "--gripper-port",
        metavar="PORT",
        help="gripper serial device or tcp://HOST:PORT (Modbus TCP gateway)",
    )
    add_link_options(real)
    real.add_argument(
        "--cell",
        "--cell-config",
        dest="cell",
        metavar="FILE.toml",
        help="cell config with the calibrated camera (bagbot calibrate writes it)",
    )
    real.add_argument(
        "--yes",
        action="store_true",
        default=None,
        help="move without asking before every plan (the human gate still asks)",
    )
    real.add_argument(
        "--accept-table-mismatch",
        action="store_true",
        default=None,
        help="start although the table the camera measures is not the cell's "
        "table_z_m (or cannot be measured); never carried over to a resume",
    )


def add_link_options(group: Any) -> None:
    """The arm link's security flags (docs/security.md); shared with ``bagbot execute``."""
    group.add_argument(
        "--tunnel",
        metavar="USER@ROBOT_PC[:PORT]",
        help="reach rosbridge (bound to 127.0.0.1 on the robot PC) through an SSH "
        "tunnel; key-based auth, known_hosts checked (--host/--port: rosbridge as "
        "the robot PC sees it)",
    )
    group.add_argument(
        "--ca-file",
        metavar="CA.pem",
        help="connect with wss:// and verify rosbridge's certificate against this "
        "CA file and its name against --host",
    )
    group.add_argument(
        "--insecure",
        action="store_true",
        default=None,
        help="allow plain ws:// and Modbus TCP to a host other than loopback "
        "(unauthenticated: an isolated cell network only); the run records it",
    )


def real_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The ``[real]`` fields the flags set (None: not given)."""
    options = None
    if getattr(args, "camera_file", None) or getattr(args, "depth_file", None):
        options = {"color": args.camera_file}
        if args.depth_file:
            options["depth"] = args.depth_file
    return {
        "camera": getattr(args, "camera", None),
        "camera_options": options,
        "driver": getattr(args, "driver", None),
        "gripper": getattr(args, "gripper", None),
        "host": getattr(args, "host", None),
        "port": getattr(args, "port", None),
        "gripper_port": getattr(args, "gripper_port", None),
        "tunnel": getattr(args, "tunnel", None),
        "ca_file": getattr(args, "ca_file", None),
        "insecure": getattr(args, "insecure", None),
        "cell_config": getattr(args, "cell", None),
        "yes": getattr(args, "yes", None),
        "accept_table_mismatch": getattr(args, "accept_table_mismatch", None),
    }


#: A bare word given as a --learner-param value is taken as a string.
_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")


def parse_learner_param(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` -> (key, value), the value read as a TOML scalar.

    Raises:
        InvalidValueError: naming the text, when it is no ``KEY=VALUE`` or
            the value is no TOML scalar (arrays and tables are refused).
    """
    key, sep, value = str(text).partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value:
        raise InvalidValueError(
            "--learner-param", text, "KEY=VALUE, e.g. --learner-param temperature=0.3"
        )
    if not _BARE_WORD.fullmatch(key):
        raise InvalidValueError(
            "--learner-param", text, "a KEY of letters, digits, '_', '-' or '.'"
        )
    try:
        parsed = toml_loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        if value in ("nan", "inf") or not _BARE_WORD.fullmatch(value):
            raise InvalidValueError(
                "--learner-param",
                text,
                'a TOML scalar VALUE: a number, true/false, "text" or a bare word',
            ) from None
        parsed = value
    if isinstance(parsed, dict | list):
        raise InvalidValueError(
            "--learner-param", text, "a scalar VALUE (no array or table)"
        )
    if isinstance(parsed, float) and not math.isfinite(parsed):
        raise InvalidValueError("--learner-param", text, "a finite number")
    return key, parsed


def learner_params(
    given: list[str] | None, base: dict[str, Any]
) -> dict[str, Any] | None:
    """The config's learner params updated by the ``--learner-param`` flags (None: none given)."""
    if not given:
        return None
    out = dict(base)
    for text in given:
        key, value = parse_learner_param(text)
        out[key] = value
    return out


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """Defaults, then the TOML file, then the flags; validated."""
    # 0 means "the driver's default" in a [real] table, never as a typed flag.
    flag_int("--port", getattr(args, "port", None), 1, 65535)
    config = (
        RunConfig.load(args.config) if getattr(args, "config", None) else RunConfig()
    )
    sim = {"bag": args.bag, "planning": args.planning, "observer": args.observer}
    train = {
        "learner_params": learner_params(
            getattr(args, "learner_param", None), config.train.learner_params
        ),
        "seed": args.seed,
        "learner": getattr(args, "learner", None),
        "steps_per_state": getattr(args, "steps_per_state", None),
        "schedule": getattr(args, "schedule", None),
        "episodes": getattr(args, "episodes", None),
    }
    changes: dict[str, Any] = {
        "sim": sim,
        "train": train,
        "eval": {"attempts": args.attempts},
        "real": real_changes(args),
    }
    if args.world:
        changes["world"] = args.world
    config = apply_flags(config, changes, args)
    if (
        getattr(args, "episodes", None) is not None
        and config.train.schedule != "episodes"
    ):
        raise InvalidValueError(
            "--episodes",
            args.episodes,
            "a flag of --schedule episodes only (this run's schedule is "
            f"{config.train.schedule!r}: --steps-per-state sets its length)",
        )
    if "seed" in config.train.learner_params:  # the learner's would win over --seed
        flags = getattr(args, "learner_param", None) or []
        given = any(parse_learner_param(t)[0] == "seed" for t in flags)
        raise ConfigError(
            "--learner-param" if given else str(args.config),
            "seed is the run's: set it with --seed (or [train] seed), which the "
            "learner is built with",
            key="train.learner_params.seed",
        )
    return config


def apply_flags(
    config: RunConfig, changes: dict[str, Any], args: argparse.Namespace
) -> RunConfig:
    """``config`` with the flags' ``changes``; a refused value names its flag, not its key.

    A real-cell flag on another world would do nothing, so it is refused too
    (``train``, ``evaluate``, ``demo`` and ``experiment`` all come through here).
    """
    try:
        config = config.replace(**changes)
    except ConfigError as exc:
        flag = OVERRIDE_FLAGS.get(exc.key or "") if exc.source == "overrides" else None
        if flag is None:
            raise
        raise ConfigError("command line", exc.reason, key=flag) from None
    if config.world != "real":
        refuse_real_flags(args, config.world)
    if config.world in NO_MODEL_BAG:
        refuse_sim_flags(args, config.world)
    return config


#: The run-config keys the flags set, by dotted key: a refused value names its flag.
OVERRIDE_FLAGS = {
    "sim.bag": "--bag",
    "sim.planning": "--planning",
    "sim.observer": "--observer",
    "train.seed": "--seed",
    "train.learner": "--learner",
    "train.learner_params": "--learner-param",
    "train.steps_per_state": "--steps-per-state",
    "train.schedule": "--schedule",
    "train.episodes": "--episodes",
    "eval.attempts": "--attempts",
    "world": "--world",
}

#: The real cell's flags, by their ``[real]`` field.
REAL_FLAGS = {
    "camera": "--camera",
    "camera_file": "--camera-file",
    "depth_file": "--depth-file",
    "driver": "--driver",
    "gripper": "--gripper",
    "host": "--host",
    "port": "--port",
    "gripper_port": "--gripper-port",
    "tunnel": "--tunnel",
    "ca_file": "--ca-file",
    "insecure": "--insecure",
    "cell": "--cell",
    "yes": "--yes",
    "accept_table_mismatch": "--accept-table-mismatch",
}


def refuse_real_flags(args: argparse.Namespace, world: str) -> None:
    """A real-cell flag on another world does nothing: refuse it by name (exit 2)."""
    for attr, flag in REAL_FLAGS.items():
        value = getattr(args, attr, None)
        if value is not None and value is not False:
            raise FlagUsageError(
                flag,
                f"goes with --world real only (this run's world is {world!r})",
                value,
            )


#: The built-in worlds without a model bag: the loop perceives and plans in full on them
#: (it asks a world for the ModelWorld protocol, so a plugin world is left to its warning).
NO_MODEL_BAG = ("mujoco", "real")
#: The sim flags and the values only a model bag honours.
SIM_ONLY_VALUES = {
    "planning": ("--planning", "skip", "full"),
    "observer": ("--observer", "oracle", "perception"),
}


def refuse_sim_flags(args: argparse.Namespace, world: str) -> None:
    """``--planning skip`` or ``--observer oracle`` on a built-in world without a model bag does nothing: refuse it."""
    for attr, (flag, value, default) in SIM_ONLY_VALUES.items():
        if getattr(args, attr, None) == value:
            raise InvalidValueError(
                flag,
                value,
                f"{default!r} (this run's world is {world!r}: only a world whose bag "
                "is a model, as the sim world's, can skip planning or be read "
                "without perception)",
            )


def quiet_refused_plans(args: argparse.Namespace) -> None:
    """Refused plans are part of learning (logged per step): keep the planner's warnings off unless -v."""
    if not getattr(args, "verbose", 0):
        logging.getLogger("motion.planner").setLevel(logging.ERROR)


def print_json(data: Any) -> None:
    """One JSON document on stdout."""
    print(json.dumps(data, indent=2, sort_keys=True))


def interactive(args: argparse.Namespace) -> bool:
    """True when progress bars may be drawn (a TTY, not --json)."""
    return sys.stdout.isatty() and not getattr(args, "json", False)


@contextmanager
def progress_bar(enabled: bool, total: int, description: str) -> Iterator[Any]:
    """A rich progress bar (state, reward, ETA) or a no-op; yields ``update(**fields)``."""
    if not enabled:
        yield lambda **_: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TextColumn("{task.fields[info]}"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, transient=False) as progress:
        task = progress.add_task(description, total=total, info="")

        def update(
            advance: int = 0, info: str = "", description: str | None = None
        ) -> None:
            kwargs: dict[str, Any] = {"advance": advance, "info": info}
            if description is not None:
                kwargs["description"] = description
            progress.update(task, **kwargs)

        yield update


def robot_time_text(robot_time_s: float, steps: int) -> str:
    """Estimated robot time beside the paper's 173 min for 400 steps."""
    per_step = robot_time_s / steps if steps else 0.0
    return (
        f"estimated robot time: {robot_time_s / 60.0:.1f} min for {steps} steps "
        f"({per_step:.1f} s/step); paper: 173 min for 400 steps (about 26 s/step)"
    )
