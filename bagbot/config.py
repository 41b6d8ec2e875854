"""Run settings: one dataclass per concern, defaults in one place, loadable from TOML.

Everything a ``bagbot train`` / ``evaluate`` / ``demo`` / ``experiment`` flag
sets has a field here; a TOML file sets any subset of them in sections named
after the dataclasses' fields of :class:`RunConfig`::

    world = "sim"
    [train]
    learner = "pi-learning"
    steps_per_state = 100
    seed = 3
    [train.learner_params]
    update_rule = "mean"
    [sim]
    bag = "bag1"
    [timing]
    perception_overhead_s = 0.5
    [real]                      # world = "real" only
    camera = "realsense"
    host = "192.168.1.10"
    cell_config = "cell.toml"

Unknown keys and values of the wrong type or range raise
:class:`~plugins.errors.ConfigError` naming the key; nothing is written.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, ClassVar, Self

from plugins.errors import ConfigError

#: Version of the run-directory layout (config, log and checkpoint schema).
RUN_FORMAT_VERSION = 1


def _check_number(
    source: str, key: str, value: Any, low: float, high: float, integer: bool = False
) -> None:
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok and integer:
        ok = isinstance(value, numbers.Integral)
    if not ok or not math.isfinite(float(value)) or not low <= float(value) <= high:
        kind = "an integer" if integer else "a number"
        raise ConfigError(
            source, f"{value!r} is not {kind} in [{low:g}, {high:g}]", key=key
        )


def _check_choice(source: str, key: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ConfigError(
            source, f"{value!r} is not one of {', '.join(choices)}", key=key
        )


class _Section:
    """Shared TOML/dict plumbing of the settings dataclasses."""

    SECTION = ""

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "config") -> Self:
        """Build from a mapping; unknown keys are a ConfigError."""
        if not isinstance(data, Mapping):
            raise ConfigError(source, f"[{cls.SECTION}] must be a table")
        names = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        for key in data:
            if key not in names:
                raise ConfigError(
                    source,
                    f"unknown key in [{cls.SECTION}]; accepted: {', '.join(names)}",
                    key=f"{cls.SECTION}.{key}",
                )
        values = dict(data)
        for key, value in list(values.items()):
            if isinstance(value, list):
                values[key] = tuple(value)
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(source, exc.reason, key=exc.key) from None

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict (tuples become lists)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


@dataclasses.dataclass(frozen=True)
class SimSettings(_Section):
    """The simulated bag world.

    Attributes:
        bag: Bag profile name ("bag1", "bag2", "bag3").
        observer: "perception" renders RGB-D and runs the perception pipeline on
            it (as on the robot); "oracle" reads the state and points from the
            world's ground truth (tests, quick checks).
        planning: "full" plans every action with the motion planner and runs it
            on the dry-run driver; "skip" executes the action's pose points
            directly by the same primitive rule (same outcome code path).
        yaw_range_rad: Bag yaw on the table is uniform in +-this per episode.
        position_range_m: Bag centre offset from the table centre, +-this (x, y).
        table_center_m: Nominal bag centre on the table (x, y), base frame.
        depth_noise_m: Standard deviation of the rendered depth noise, metres.
        outcome_noise: Scale of the noise on every outcome (1 = calibrated).
        planner_backend: QP backend of the motion planner ("osqp" or "placo").
    """

    SECTION = "sim"
    bag: str = "bag1"
    observer: str = "perception"
    planning: str = "full"
    yaw_range_rad: float = 0.35
    position_range_m: float = 0.04
    table_center_m: tuple[float, float] = (0.55, 0.0)
    depth_noise_m: float = 0.0005
    outcome_noise: float = 1.0
    planner_backend: str = "osqp"

    def __post_init__(self) -> None:
        src = "sim settings"
        if not isinstance(self.bag, str) or not self.bag:
            raise ConfigError(
                src, f"{self.bag!r} is not a bag profile name", key="sim.bag"
            )
        _check_choice(src, "sim.observer", self.observer, ("perception", "oracle"))
        _check_choice(src, "sim.planning", self.planning, ("full", "skip"))
        _check_choice(
            src, "sim.planner_backend", self.planner_backend, ("osqp", "placo")
        )
        _check_number(src, "sim.yaw_range_rad", self.yaw_range_rad, 0.0, math.pi)
        _check_number(src, "sim.position_range_m", self.position_range_m, 0.0, 0.2)
        _check_number(src, "sim.depth_noise_m", self.depth_noise_m, 0.0, 0.05)
        _check_number(src, "sim.outcome_noise", self.outcome_noise, 0.0, 10.0)
        center = tuple(self.table_center_m)
        if len(center) != 2:
            raise ConfigError(
                src, f"{center!r} is not (x, y)", key="sim.table_center_m"
            )
        for v in center:
            _check_number(src, "sim.table_center_m", v, -2.0, 2.0)
        object.__setattr__(self, "table_center_m", tuple(float(v) for v in center))


@dataclasses.dataclass(frozen=True)
class TaskSettings(_Section):
    """Reward of Eq. 6 (as ratios to the bag profile's maxima).

    Attributes:
        place_distance_norm_m: s2 reward is 1 - distance / this (clipped to [0, 1]).
        carry_success_reward: s3 reward when the next state is s4.
        carry_failure_reward: s3 reward otherwise.
    """

    SECTION = "task"
    place_distance_norm_m: float = 0.1
    carry_success_reward: float = 1.0
    carry_failure_reward: float = -0.1

    def __post_init__(self) -> None:
        src = "task settings"
        _check_number(
            src, "task.place_distance_norm_m", self.place_distance_norm_m, 1e-3, 10.0
        )
        _check_number(
            src, "task.carry_success_reward", self.carry_success_reward, -10, 10
        )
        _check_number(
            src, "task.carry_failure_reward", self.carry_failure_reward, -10, 10
        )


@dataclasses.dataclass(frozen=True)
class TrainSettings(_Section):
    """Training.

    Attributes:
        learner: Registry name of the learner.
        learner_params: Extra hyperparameters for the learner factory.
        steps_per_state: N, the training steps per task state (paper: 10/30/50/100).
        schedule: "per-state" (the paper: N steps in s0, then s1, s2, s3, the world
            reset to that step's start each time) or "episodes".
        episodes: Number of episodes when ``schedule = "episodes"``.
        max_actions_per_episode: Cap on the actions of one training episode.
        seed: Seed of the run (world, learner and runner generators derive from it).
        human_gate: Ask "valid step? [y/n]" before each update (real runs).
        infeasible_reward_s0_s2: Reward given when a plan is infeasible in s0..s2.
    """

    SECTION = "train"
    learner: str = "pi-learning"
    learner_params: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    steps_per_state: int = 100
    schedule: str = "per-state"
    episodes: int = 50
    max_actions_per_episode: int = 20
    seed: int = 0
    human_gate: bool = False
    infeasible_reward_s0_s2: float = 0.0

    def __post_init__(self) -> None:
        src = "train settings"
        if not isinstance(self.learner, str) or not self.learner:
            raise ConfigError(
                src, f"{self.learner!r} is not a learner name", key="train.learner"
            )
        if not isinstance(self.learner_params, Mapping):
            raise ConfigError(src, "must be a table", key="train.learner_params")
        object.__setattr__(self, "learner_params", dict(self.learner_params))
        _check_number(src, "train.steps_per_state", self.steps_per_state, 1, 1e6, True)
        _check_choice(src, "train.schedule", self.schedule, ("per-state", "episodes"))
        _check_number(src, "train.episodes", self.episodes, 1, 1e6, True)
        _check_number(
            src,
            "train.max_actions_per_episode",
            self.max_actions_per_episode,
            1,
            1e4,
            True,
        )
        _check_number(src, "train.seed", self.seed, 0, 2**63 - 1, True)
        if not isinstance(self.human_gate, bool):
            raise ConfigError(
                src, f"{self.human_gate!r} is not true/false", key="train.human_gate"
            )
        _check_number(
            src, "train.infeasible_reward_s0_s2", self.infeasible_reward_s0_s2, -10, 10
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict."""
        out = super().to_dict()
        out["learner_params"] = dict(self.learner_params)
        return out


@dataclasses.dataclass(frozen=True)
class EvalSettings(_Section):
    """Evaluation (the paper's Tables 4-5).

    Attributes:
        attempts: K attempts per step, and from step 1 and from step 2.
        max_actions_per_step: Actions allowed per task step within one attempt
            (1: the paper's "within one attempt").
        seed_offset: Evaluation episodes use seed + this, apart from training.
    """

    SECTION = "eval"
    attempts: int = 10
    max_actions_per_step: int = 1
    seed_offset: int = 1_000_003

    def __post_init__(self) -> None:
        src = "eval settings"
        _check_number(src, "eval.attempts", self.attempts, 1, 1e6, True)
        _check_number(
            src, "eval.max_actions_per_step", self.max_actions_per_step, 1, 100, True
        )
        _check_number(src, "eval.seed_offset", self.seed_offset, 0, 2**62, True)


@dataclasses.dataclass(frozen=True)
class TimingSettings(_Section):
    """Estimated robot time per step: plan motion + perception + gripper overhead.

    Attributes:
        perception_overhead_s: Camera capture and perception per observation, s.
        gripper_overhead_s: Per gripper command (open/close), s.
        settle_overhead_s: Fixed settling per step (before/after moves), s.
        nominal_tcp_speed_m_s: With planning skipped, motion time is estimated
            as the TCP path length over this speed.
    """

    SECTION = "timing"
    perception_overhead_s: float = 0.3
    gripper_overhead_s: float = 0.5
    settle_overhead_s: float = 0.5
    nominal_tcp_speed_m_s: float = 0.25

    def __post_init__(self) -> None:
        src = "timing settings"
        for name in (
            "perception_overhead_s",
            "gripper_overhead_s",
            "settle_overhead_s",
        ):
            _check_number(src, f"timing.{name}", getattr(self, name), 0.0, 600.0)
        _check_number(
            src, "timing.nominal_tcp_speed_m_s", self.nominal_tcp_speed_m_s, 1e-3, 10.0
        )


@dataclasses.dataclass(frozen=True)
class RealSettings(_Section, Mapping[str, Any]):
    """The real cell (``world = "real"``): what ``bagbot.real_world.make_real_world`` reads.

    It is also a read-only mapping of the options that are set (empty strings
    and port 0 mean "unset: the driver's or the cell config's default"), so the
    real world's factory reads it as ``config.real``.

    Attributes:
        camera: Camera registry name ("realsense", "files").
        camera_options: Keyword options of the camera (e.g. ``color`` for "files").
        driver: Arm driver registry name ("lbr-ros2").
        gripper: Gripper registry name ("robotiq", or "none").
        host: rosbridge host of the arm ("": the driver's default).
        port: rosbridge port of the arm (0: the driver's default).
        gripper_port: Serial device or ``tcp://HOST:PORT`` of the gripper ("": default).
        cell_config: The cell config TOML (``bagbot calibrate`` writes it).
        bag: Bag profile the perception uses ("": the ``[sim]`` bag).
        yes: Move without asking before every plan (the ``--yes`` flag).
    """

    SECTION = "real"
    camera: str = "realsense"
    camera_options: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    driver: str = "lbr-ros2"
    gripper: str = "robotiq"
    host: str = ""
    port: int = 0
    gripper_port: str = ""
    cell_config: str = ""
    bag: str = ""
    yes: bool = False

    def __post_init__(self) -> None:
        src = "real settings"
        for name in ("camera", "driver", "gripper"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise ConfigError(
                    src, f"{value!r} is not a registry name", key=f"real.{name}"
                )
        for name in ("host", "gripper_port", "cell_config", "bag"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(
                    src, f"{getattr(self, name)!r} is not a string", key=f"real.{name}"
                )
        _check_number(src, "real.port", self.port, 0, 65535, True)
        if not isinstance(self.yes, bool):
            raise ConfigError(src, f"{self.yes!r} is not true/false", key="real.yes")
        if not isinstance(self.camera_options, Mapping):
            raise ConfigError(src, "must be a table", key="real.camera_options")
        object.__setattr__(self, "camera_options", dict(self.camera_options))

    def _options(self) -> dict[str, Any]:
        """The options that are set, as the factory's keywords."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value in ("", 0) and not isinstance(value, bool):
                continue
            out[f.name] = dict(value) if isinstance(value, Mapping) else value
        if self.gripper == "none":
            out["gripper"] = None
        if not out.get("camera_options"):
            out.pop("camera_options", None)
        return out

    def __getitem__(self, key: str) -> Any:
        return self._options()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._options())

    def __len__(self) -> int:
        return len(self._options())

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict."""
        out = super().to_dict()
        out["camera_options"] = dict(self.camera_options)
        return out


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Everything one run needs; what ``config.toml`` in a run directory holds."""

    world: str = "sim"
    sim: SimSettings = dataclasses.field(default_factory=SimSettings)
    task: TaskSettings = dataclasses.field(default_factory=TaskSettings)
    train: TrainSettings = dataclasses.field(default_factory=TrainSettings)
    eval: EvalSettings = dataclasses.field(default_factory=EvalSettings)
    timing: TimingSettings = dataclasses.field(default_factory=TimingSettings)
    real: RealSettings = dataclasses.field(default_factory=RealSettings)
    format_version: int = RUN_FORMAT_VERSION

    SECTIONS: ClassVar[tuple[tuple[str, type[_Section]], ...]] = (
        ("sim", SimSettings),
        ("task", TaskSettings),
        ("train", TrainSettings),
        ("eval", EvalSettings),
        ("timing", TimingSettings),
        ("real", RealSettings),
    )

    def __post_init__(self) -> None:
        if not isinstance(self.world, str) or not self.world:
            raise ConfigError(
                "config", f"{self.world!r} is not a world name", key="world"
            )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "config") -> RunConfig:
        """Build from a nested mapping (a parsed TOML or JSON document)."""
        if not isinstance(data, Mapping):
            raise ConfigError(source, "the document must be a table")
        allowed = {"world", "format_version"} | {name for name, _ in cls.SECTIONS}
        for key in data:
            if key not in allowed:
                raise ConfigError(
                    source,
                    f"unknown key; accepted: {', '.join(sorted(allowed))}",
                    key=key,
                )
        version = data.get("format_version", RUN_FORMAT_VERSION)
        if version != RUN_FORMAT_VERSION:
            raise ConfigError(
                source,
                f"format_version {version!r} is not this bagbot's {RUN_FORMAT_VERSION}",
                key="format_version",
            )
        kwargs: dict[str, Any] = {"world": data.get("world", "sim")}
        for name, section in cls.SECTIONS:
            kwargs[name] = section.from_mapping(data.get(name, {}), source)
        return cls(**kwargs)

    @classmethod
    def load(cls, path: str | Path) -> RunConfig:
        """Read a TOML file (or a JSON file, by its suffix)."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(
                str(path), f"cannot read: {exc.strerror or exc}"
            ) from None
        try:
            if path.suffix == ".json":
                import json

                data = json.loads(text)
            else:
                data = tomllib.loads(text)
        except ValueError as exc:
            raise ConfigError(str(path), f"not valid TOML/JSON: {exc}") from None
        return cls.from_mapping(data, str(path))

    def replace(self, **sections: Mapping[str, Any]) -> RunConfig:
        """A copy with some section fields changed, validated (e.g. ``train={...}``)."""
        data = self.to_dict()
        for name, changes in sections.items():
            if name == "world":
                data["world"] = changes
                continue
            data.setdefault(name, {}).update(
                {k: v for k, v in dict(changes).items() if v is not None}
            )
        return RunConfig.from_mapping(data, "overrides")

    def to_dict(self) -> dict[str, Any]:
        """Nested JSON-ready dict."""
        out: dict[str, Any] = {
            "format_version": self.format_version,
            "world": self.world,
        }
        for name, _ in self.SECTIONS:
            out[name] = getattr(self, name).to_dict()
        return out

    def to_toml(self) -> str:
        """The config as a TOML document (round-trips through :meth:`from_mapping`)."""
        data = self.to_dict()
        lines = [
            f"format_version = {data['format_version']}",
            f"world = {_toml(data['world'])}",
        ]
        for name, _ in self.SECTIONS:
            section = data[name]
            lines.append("")
            lines.append(f"[{name}]")
            nested = {k: v for k, v in section.items() if isinstance(v, dict)}
            for key, value in section.items():
                if key not in nested:
                    lines.append(f"{key} = {_toml(value)}")
            for key, value in nested.items():
                lines.append("")
                lines.append(f"[{name}.{key}]")
                for k, v in value.items():
                    lines.append(f"{k} = {_toml(v)}")
        return "\n".join(lines) + "\n"


def _toml(value: Any) -> str:
    """One TOML value (the subset the settings use)."""
    import json

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise ConfigError("config", f"{value!r} cannot be written as TOML")
