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
    [physics]                   # world = "mujoco" only
    timestep_s = 0.002
    [perception]                # the perceiver (not its table plane: the world's)
    carry_height_m = 0.55
    [perception.segmentation]
    bag_hsv_lower = [0, 0, 110]
    [real]                      # world = "real" only
    camera = "realsense"
    host = "192.168.1.10"
    cell_config = "cell.toml"

Unknown keys and values of the wrong type or range raise
:class:`~plugins.errors.ConfigError` naming the key; nothing is written.

Each section is owned by the part that uses it: ``[sim]`` by the sim world
(:mod:`bagbot.sim.settings`), ``[task]`` by the reward (:mod:`bagbot.task`),
``[real]`` by the real cell (:mod:`bagbot.real_settings`), ``[physics]`` by the
physics world (:mod:`bagbot.physics.settings`), ``[perception]`` by the
perceiver (:mod:`bagbot.perception_section`); the run's own
``[train]``, ``[eval]`` and ``[timing]`` are defined here. All but
``[perception]`` (the perception wing's own dataclass) are
:class:`plugins.checks.Section` dataclasses.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

from bagbot.perception_section import TABLE_PLANE, PerceptionSection
from bagbot.physics.settings import PhysicsSettings
from bagbot.real_settings import RealSettings
from bagbot.sim.settings import SimSettings
from bagbot.task import TaskSettings
from perception.settings import PerceptionSettings
from plugins.checks import Section, check_choice, check_number, read_document, shown
from plugins.errors import ConfigError

#: Version of the run-directory layout (config, log and checkpoint schema).
RUN_FORMAT_VERSION = 1


def is_run_format(version: object) -> bool:
    """Whether ``version`` is this run format: the integer itself (``true`` and ``1.0`` equal 1 in Python)."""
    return type(version) is int and version == RUN_FORMAT_VERSION


@dataclasses.dataclass(frozen=True)
class TrainSettings(Section):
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
        max_failed_in_a_row: The run stops (:class:`bagbot.run_errors.RunStoppedError`)
            when this many executions in a row failed (a driver that lost the
            arm, a physics that diverged), instead of setting up and failing
            forever; ``bagbot train --resume`` continues it.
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
    max_failed_in_a_row: int = 3

    def __post_init__(self) -> None:
        src = "train settings"
        if not isinstance(self.learner, str) or not self.learner:
            raise ConfigError(
                src, f"{self.learner!r} is not a learner name", key="train.learner"
            )
        if not isinstance(self.learner_params, Mapping):
            raise ConfigError(src, "must be a table", key="train.learner_params")
        object.__setattr__(self, "learner_params", dict(self.learner_params))
        check_number(src, "train.steps_per_state", self.steps_per_state, 1, 1e6, True)
        check_choice(src, "train.schedule", self.schedule, ("per-state", "episodes"))
        check_number(src, "train.episodes", self.episodes, 1, 1e6, True)
        check_number(
            src,
            "train.max_actions_per_episode",
            self.max_actions_per_episode,
            1,
            1e4,
            True,
        )
        check_number(src, "train.seed", self.seed, 0, 2**63 - 1, True)
        if not isinstance(self.human_gate, bool):
            raise ConfigError(
                src, f"{self.human_gate!r} is not true/false", key="train.human_gate"
            )
        check_number(
            src, "train.infeasible_reward_s0_s2", self.infeasible_reward_s0_s2, -10, 10
        )
        check_number(
            src, "train.max_failed_in_a_row", self.max_failed_in_a_row, 1, 1000, True
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict."""
        out = super().to_dict()
        out["learner_params"] = dict(self.learner_params)
        return out


@dataclasses.dataclass(frozen=True)
class EvalSettings(Section):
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
        check_number(src, "eval.attempts", self.attempts, 1, 1e6, True)
        check_number(
            src, "eval.max_actions_per_step", self.max_actions_per_step, 1, 100, True
        )
        check_number(src, "eval.seed_offset", self.seed_offset, 0, 2**62, True)


@dataclasses.dataclass(frozen=True)
class TimingSettings(Section):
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
            check_number(src, f"timing.{name}", getattr(self, name), 0.0, 600.0)
        check_number(
            src, "timing.nominal_tcp_speed_m_s", self.nominal_tcp_speed_m_s, 1e-3, 10.0
        )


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
    physics: PhysicsSettings = dataclasses.field(default_factory=PhysicsSettings)
    perception: PerceptionSettings = dataclasses.field(
        default_factory=PerceptionSettings
    )
    format_version: int = RUN_FORMAT_VERSION

    SECTIONS: ClassVar[
        tuple[tuple[str, type[Section] | type[PerceptionSection]], ...]
    ] = (
        ("sim", SimSettings),
        ("task", TaskSettings),
        ("train", TrainSettings),
        ("eval", EvalSettings),
        ("timing", TimingSettings),
        ("real", RealSettings),
        ("physics", PhysicsSettings),
        ("perception", PerceptionSection),
    )

    def __post_init__(self) -> None:
        if not isinstance(self.world, str) or not self.world:
            raise ConfigError(
                "config", f"{self.world!r} is not a world name", key="world"
            )
        if self.perception.table_z_m != PerceptionSettings().table_z_m:
            # it would not survive config.toml: the world's table plane is used
            raise ConfigError("config", TABLE_PLANE, key="perception.table_z_m")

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
        if not is_run_format(version):
            raise ConfigError(
                source,
                f"format_version {version!r} is not this bagbot's {RUN_FORMAT_VERSION}",
                key="format_version",
            )
        kwargs: dict[str, Any] = {"world": data.get("world", "sim")}
        world = kwargs["world"]
        if not isinstance(world, str) or not world:  # named with its file here
            raise ConfigError(
                source, f"{shown(world)} is not a world name", key="world"
            )
        for name, section in cls.SECTIONS:
            kwargs[name] = section.from_mapping(data.get(name, {}), source)
        return cls(**kwargs)

    @classmethod
    def load(cls, path: str | Path) -> RunConfig:
        """Read a TOML file (or a JSON file, by its suffix)."""
        path = Path(path)
        data = read_document(path, "run configuration (TOML, or JSON by its suffix)")
        return cls.from_mapping(data, str(path))

    def replace(self, **sections: Mapping[str, Any]) -> RunConfig:
        """A copy with some section fields changed, validated (e.g. ``train={...}``)."""
        data = self.to_dict()
        for name, changes in sections.items():
            if name == "world":
                data["world"] = changes
                continue
            _merge(
                data.setdefault(name, {}),
                {k: v for k, v in dict(changes).items() if v is not None},
            )
        return RunConfig.from_mapping(data, "overrides")

    def to_dict(self) -> dict[str, Any]:
        """Nested JSON-ready dict."""
        out: dict[str, Any] = {
            "format_version": self.format_version,
            "world": self.world,
        }
        for name, section in self.SECTIONS:
            value = getattr(self, name)
            out[name] = (
                PerceptionSection.to_dict(value)
                if section is PerceptionSection
                else value.to_dict()
            )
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


def _merge(into: dict[str, Any], changes: Mapping[str, Any]) -> None:
    """Update ``into`` with ``changes``, nested tables key by key (not replaced whole)."""
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = value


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


__all__ = [
    "RUN_FORMAT_VERSION",
    "EvalSettings",
    "RunConfig",
    "TimingSettings",
    "TrainSettings",
]
