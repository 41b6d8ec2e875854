"""Training and evaluation over the four steps of the bagging task.

**Training** follows the paper's experiments by default (``schedule =
"per-state"``): N training steps in s0, then N in s1, s2 and s3, the world set
to that step's start state before each one (the authors' human refolds or
re-opens the bag). ``schedule = "episodes"`` runs whole episodes from step 1
instead. A step whose execution fails (connection lost, driver error) is
logged with status ``failed`` and never counted or learned from; a step the
human gate rejects is logged ``rejected``, likewise. A plan the planner
refuses (nothing moved) is a training step with the state's minimum reward.

**Run directory**: ``config.toml`` (the resolved config), ``meta.json``,
``steps.jsonl`` (one record per step, fsync'ed) and ``checkpoint.json``
(atomic, after every record: learner, world generators and hidden state,
position, totals, log offset). :func:`resume` reloads all of it, cuts the log
back to the checkpoint's offset and continues; the result equals the
uninterrupted run's (same seed).

**Evaluation** (:func:`evaluate`): K attempts per step (the world set to the
step's start, one greedy action, success if the step's goal state is
reached), and K attempts from step 1 and from step 2 (greedy actions until a
terminal state; a step that does not advance within
``eval.max_actions_per_step`` actions fails the attempt).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bagbot import __version__, task
from bagbot.checkpoint import load_checkpoint, save_checkpoint, write_atomic
from bagbot.config import RUN_FORMAT_VERSION, RunConfig
from bagbot.pipeline import EXECUTED, FAILED, INFEASIBLE, Loop
from bagbot.runlog import LOG_NAME, StepLog, read_log
from plugins.actions import ActionSpace
from plugins.errors import BagbotError, ConfigError, StateFileError
from plugins.observation import Observation
from plugins.states import ACTIVE_STATES, TaskState

log = logging.getLogger(__name__)

CONFIG_NAME = "config.toml"
META_NAME = "meta.json"
SUMMARY_NAME = "summary.json"
LEARNER_NAME = "learner.json"
#: World set-ups tried before accepting a state perception did not expect.
SETUP_TRIES = 5

Gate = Callable[[dict[str, Any]], bool]
Progress = Callable[[dict[str, Any], "Position", int], None]


@dataclass
class Position:
    """Where a training run is: stage (state index or episode), counts, records."""

    stage: int = 0
    done_in_stage: int = 0
    steps: int = 0
    records: int = 0
    episode_actions: int = 0
    in_episode: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


@dataclass
class Totals:
    """Running totals of a training run."""

    robot_time_s: float = 0.0
    motion_s: float = 0.0
    rewards: dict[str, list[float]] = field(
        default_factory=lambda: {s.label: [] for s in ACTIVE_STATES}
    )
    successes: dict[str, list[bool]] = field(
        default_factory=lambda: {s.label: [] for s in ACTIVE_STATES}
    )
    failed: int = 0
    rejected: int = 0
    infeasible: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


def make_learner(config: RunConfig, plugins: Any = None) -> Any:
    """The configured learner, seeded from the run seed."""
    from bagbot.registry import default_plugins

    plugins = plugins or default_plugins()
    factory = plugins.learners.get(config.train.learner)
    kwargs: dict[str, Any] = {"seed": config.train.seed}
    fields = getattr(getattr(factory, "settings_class", None), "field_names", None)
    if fields is not None and "steps_per_state" in fields():
        kwargs["steps_per_state"] = config.train.steps_per_state
    kwargs.update(config.train.learner_params)
    return plugins.learners.create(config.train.learner, **kwargs)


def make_world(config: RunConfig, seed: int, plugins: Any = None) -> Any:
    """The configured world from the registry, seeded."""
    from bagbot.registry import default_plugins

    plugins = plugins or default_plugins()
    return plugins.worlds.create(config.world, config=config, seed=seed)


def robot_time_s(
    config: RunConfig, motion_s: float, gripper_events: int, observations: int = 2
) -> float:
    """Estimated robot time of one step: motion + perception + gripper + settling."""
    t = config.timing
    return (
        motion_s
        + observations * t.perception_overhead_s
        + gripper_events * t.gripper_overhead_s
        + t.settle_overhead_s
    )


def _space(obs: Observation) -> ActionSpace | None:
    if obs.state.is_terminal or not obs.primary_points or not obs.complementary_points:
        return None
    return ActionSpace.for_observation(obs)


def _scales(world: Any) -> task.RewardScales:
    p = world.profile
    return task.RewardScales(p.bag_area_max_px, p.opening_area_max_px)


class Trainer:
    """One training run (see module docstring). Use :func:`train` / :func:`resume`."""

    def __init__(
        self,
        config: RunConfig,
        run_dir: str | Path | None = None,
        plugins: Any = None,
        gate: Gate | None = None,
        progress: Progress | None = None,
    ) -> None:
        self.config = config
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.plugins = plugins
        self.gate = gate
        self.progress = progress
        self.learner = make_learner(config, plugins)
        self.world = make_world(config, config.train.seed, plugins)
        self.loop = Loop(config, self.world)
        self.scales = _scales(self.world)
        self.position = Position()
        self.totals = Totals()
        self.steplog: StepLog | None = None
        self.curve: list[dict[str, Any]] = []

    # ------------------------------------------------------------ plan

    @property
    def total_steps(self) -> int:
        """Training steps the run will take."""
        c = self.config.train
        if c.schedule == "per-state":
            return c.steps_per_state * len(ACTIVE_STATES)
        return c.episodes

    def finished(self) -> bool:
        """True when every planned training step (or episode) is done."""
        c = self.config.train
        if c.schedule == "per-state":
            return self.position.stage >= len(ACTIVE_STATES)
        return self.position.stage >= c.episodes

    # ------------------------------------------------------------ steps

    def _setup(
        self, start_step: int, timings: dict[str, float]
    ) -> tuple[Observation, int]:
        expected = task.STEP_START_STATE[start_step]
        obs = None
        for tries in range(1, SETUP_TRIES + 1):
            self.world.reset(start_step=start_step)
            obs = self.loop.observe(timings)
            if obs.state == expected and _space(obs) is not None:
                return obs, tries
        assert obs is not None
        return obs, SETUP_TRIES

    def step(self) -> dict[str, Any]:
        """Take one training step; append its record; checkpoint."""
        c = self.config.train
        timings: dict[str, float] = {}
        t_start = time.perf_counter()
        setup_tries = 0
        if c.schedule == "per-state":
            start_step = self.position.stage + 1
            obs, setup_tries = self._setup(start_step, timings)
        else:
            if not self.position.in_episode:
                self.world.reset(start_step=1)
                self.position.in_episode = True
                self.position.episode_actions = 0
            obs = self.loop.observe(timings)
        record: dict[str, Any] = {
            "kind": "train",
            "record": self.position.records,
            "stage": self.position.stage,
            "setup_tries": setup_tries,
            "observation": obs.summary(),
        }
        space = _space(obs)
        if space is None:
            record["status"] = "unobservable"
            self._finish_record(record, timings, t_start, counted=False, obs=obs)
            return record
        t0 = time.perf_counter()
        index = self.learner.select(obs.state, space)
        timings["select_ms"] = (time.perf_counter() - t0) * 1e3
        action = space.action(index, obs)
        record["action"] = action.to_dict()
        result = self.loop.act(action)
        timings.update(result.timings_ms)
        record.update(
            status=result.status,
            plan=result.plan_summary,
            outcome=result.outcome,
            message=result.message,
            motion_s=round(result.motion_s, 4),
        )
        step_time = robot_time_s(self.config, result.motion_s, result.gripper_events)
        record["robot_time_s"] = round(step_time, 4)
        self.totals.robot_time_s += step_time
        self.totals.motion_s += result.motion_s
        if result.status == FAILED:
            self.totals.failed += 1
            self.position.in_episode = False  # the real cell needs a new set-up
            self._finish_record(record, timings, t_start, counted=False, obs=obs)
            return record
        if result.status == INFEASIBLE:
            self.totals.infeasible += 1
            next_obs = obs
            reward = (
                task.minimum_reward(obs.state, self.config.task)
                if obs.state == TaskState.OBJECT_IN_OPENING
                else c.infeasible_reward_s0_s2
            )
        else:
            next_obs = self.loop.observe(timings)
            reward = task.reward(obs, next_obs, self.scales, self.config.task)
        record["next_observation"] = next_obs.summary()
        record["reward"] = round(float(reward), 6)
        record["success"] = task.step_succeeded(obs.state, next_obs.state)
        if self.gate is not None and c.human_gate and not self.gate(record):
            record["status"] = "rejected"
            self.totals.rejected += 1
            self._finish_record(record, timings, t_start, counted=False, obs=obs)
            return record
        t0 = time.perf_counter()
        self.learner.update(
            obs.state, space, index, float(reward), next_obs.state, _space(next_obs)
        )
        timings["update_ms"] = (time.perf_counter() - t0) * 1e3
        label = obs.state.label
        self.totals.rewards[label].append(float(reward))
        self.totals.successes[label].append(bool(record["success"]))
        if c.schedule == "episodes":
            self.position.episode_actions += 1
            if (
                next_obs.state.is_terminal
                or self.position.episode_actions >= c.max_actions_per_episode
            ):
                self.position.in_episode = False
        self._finish_record(record, timings, t_start, counted=True, obs=obs)
        return record

    def _finish_record(
        self,
        record: dict[str, Any],
        timings: dict[str, float],
        t_start: float,
        counted: bool,
        obs: Observation,
    ) -> None:
        c = self.config.train
        pos = self.position
        record["counted"] = counted
        if counted:
            record["step"] = pos.steps
            pos.steps += 1
            if c.schedule == "per-state":
                pos.done_in_stage += 1
                if pos.done_in_stage >= c.steps_per_state:
                    pos.stage += 1
                    pos.done_in_stage = 0
            elif not pos.in_episode:
                pos.stage += 1
        elif c.schedule == "episodes" and record.get("status") == "unobservable":
            pos.in_episode = False
        timings["step_ms"] = (time.perf_counter() - t_start) * 1e3
        record["timings_ms"] = {k: round(v, 3) for k, v in timings.items()}
        pos.records += 1
        if counted:
            self.curve.append(
                {
                    "state": obs.state.label,
                    "reward": record["reward"],
                    "success": record["success"],
                }
            )
        if self.steplog is not None and self.run_dir is not None:
            self._checkpoint(self.steplog.append(record))
        if self.progress is not None:
            self.progress(record, pos, self.total_steps)

    def _checkpoint(self, log_offset: int) -> None:
        """Save learner, world, position and totals with the log offset they match."""
        assert self.run_dir is not None
        save_checkpoint(
            self.run_dir,
            {
                "learner": self.learner.state_dict(),
                "learner_name": self.config.train.learner,
                "world": self.world.state_dict(),
                "position": self.position.to_dict(),
                "totals": self.totals.to_dict(),
                "curve": self.curve,
                "log_offset": log_offset,
                "log_records": self.position.records,
            },
        )

    # ------------------------------------------------------------ run

    def open_run_dir(self, fresh: bool) -> None:
        """Create (fresh) or reopen the run directory's log."""
        if self.run_dir is None:
            return
        if fresh:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            existing = [p.name for p in self.run_dir.iterdir()]
            if existing:
                raise ConfigError(
                    str(self.run_dir),
                    f"run directory is not empty ({', '.join(sorted(existing)[:4])}); use --resume or another --run-dir",
                )
            write_atomic(self.run_dir / CONFIG_NAME, self.config.to_toml())
            meta = {
                "format_version": RUN_FORMAT_VERSION,
                "bagbot_version": __version__,
                "created": time.time(),
            }
            write_atomic(self.run_dir / META_NAME, json.dumps(meta, indent=2))
        self.steplog = StepLog(self.run_dir / LOG_NAME)
        if fresh:
            # An initial checkpoint: a run killed before its first step resumes from zero.
            self._checkpoint(0)

    def run(self, max_records: int | None = None) -> dict[str, Any]:
        """Train until done (or ``max_records`` more records); return the summary."""
        self.loop.prepare()
        count = 0
        try:
            while not self.finished():
                if max_records is not None and count >= max_records:
                    break
                self.step()
                count += 1
        finally:
            if self.steplog is not None:
                self.steplog.close()
                self.steplog = None
        summary = self.summary()
        if self.run_dir is not None and self.finished():
            from learners.persistence import save_learner

            save_learner(self.learner, self.run_dir / LEARNER_NAME)
            write_atomic(self.run_dir / SUMMARY_NAME, json.dumps(summary, indent=2))
        return summary

    def summary(self) -> dict[str, Any]:
        """Training figures: per-step mean reward and success, robot time."""
        per_state = {}
        for s in ACTIVE_STATES:
            rewards = self.totals.rewards[s.label]
            succ = self.totals.successes[s.label]
            per_state[s.label] = {
                "steps": len(rewards),
                "mean_reward": sum(rewards) / len(rewards) if rewards else 0.0,
                "success_rate": sum(succ) / len(succ) if succ else 0.0,
            }
        return {
            "learner": self.config.train.learner,
            "steps_per_state": self.config.train.steps_per_state,
            "seed": self.config.train.seed,
            "steps": self.position.steps,
            "records": self.position.records,
            "finished": self.finished(),
            "failed": self.totals.failed,
            "rejected": self.totals.rejected,
            "infeasible": self.totals.infeasible,
            "total_reward": sum(v["mean_reward"] for v in per_state.values()),
            "per_state": per_state,
            "robot_time_s": self.totals.robot_time_s,
            "motion_s": self.totals.motion_s,
        }


def train(
    config: RunConfig,
    run_dir: str | Path | None = None,
    plugins: Any = None,
    gate: Gate | None = None,
    progress: Progress | None = None,
    max_records: int | None = None,
) -> Trainer:
    """Start a fresh training run (in ``run_dir`` if given) and run it."""
    trainer = Trainer(config, run_dir, plugins, gate, progress)
    trainer.open_run_dir(fresh=True)
    trainer.run(max_records)
    return trainer


def load_run_config(run_dir: str | Path) -> RunConfig:
    """The resolved config of a run directory; clear errors for foreign or broken ones."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise StateFileError(str(run_dir), "not a run directory")
    meta_path = run_dir / META_NAME
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StateFileError(
            str(meta_path), "missing: not a bagbot run directory"
        ) from None
    except (OSError, ValueError) as exc:
        raise StateFileError(str(meta_path), f"unreadable ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format_version") != RUN_FORMAT_VERSION:
        version = meta.get("format_version") if isinstance(meta, dict) else None
        raise StateFileError(
            str(meta_path),
            f"run format {version!r}; this bagbot reads run format {RUN_FORMAT_VERSION}",
        )
    return RunConfig.load(run_dir / CONFIG_NAME)


def resume(
    run_dir: str | Path,
    plugins: Any = None,
    gate: Gate | None = None,
    progress: Progress | None = None,
    max_records: int | None = None,
) -> Trainer:
    """Continue a killed run exactly where its last checkpoint left it."""
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    checkpoint = load_checkpoint(run_dir)
    if checkpoint.get("learner_name") != config.train.learner:
        raise StateFileError(
            str(run_dir),
            f"checkpoint learner {checkpoint.get('learner_name')!r} is not the config's {config.train.learner!r}",
        )
    scan = read_log(run_dir / LOG_NAME)
    if scan.valid_bytes < checkpoint["log_offset"]:
        raise StateFileError(
            str(run_dir / LOG_NAME),
            "holds fewer steps than the checkpoint: the log was damaged",
        )
    trainer = Trainer(config, run_dir, plugins, gate, progress)
    trainer.learner.load_state_dict(checkpoint["learner"])
    trainer.world.load_state_dict(checkpoint["world"])
    trainer.position = Position(**checkpoint["position"])
    totals = Totals()
    for key, value in checkpoint.get("totals", {}).items():
        setattr(totals, key, value)
    trainer.totals = totals
    trainer.curve = list(checkpoint.get("curve", []))
    dropped = StepLog.truncate_to(run_dir / LOG_NAME, int(checkpoint["log_offset"]))
    if dropped:
        log.warning(
            "resume: %d bytes after the checkpoint (torn or unsaved steps) removed",
            dropped,
        )
    trainer.open_run_dir(fresh=False)
    trainer.run(max_records)
    return trainer


# ---------------------------------------------------------------- evaluation


@dataclass
class EvalResult:
    """Evaluation figures: successes per step and from steps 1 and 2."""

    attempts: int
    per_step: dict[int, int] = field(default_factory=dict)
    per_step_reward: dict[int, float] = field(default_factory=dict)
    from_step: dict[int, int] = field(default_factory=dict)
    robot_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "attempts": self.attempts,
            "per_step": {str(k): v for k, v in self.per_step.items()},
            "per_step_reward": {str(k): v for k, v in self.per_step_reward.items()},
            "from_step": {str(k): v for k, v in self.from_step.items()},
            "robot_time_s": self.robot_time_s,
        }


class Evaluator:
    """Greedy evaluation of a trained learner on a fresh world."""

    def __init__(
        self,
        config: RunConfig,
        learner: Any,
        plugins: Any = None,
        world: Any = None,
        on_attempt: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self.config = config
        self.learner = learner
        seed = config.train.seed + config.eval.seed_offset
        self.world = world if world is not None else make_world(config, seed, plugins)
        self.loop = Loop(config, self.world)
        self.scales = _scales(self.world)
        self.on_attempt = on_attempt
        self.robot_time_s = 0.0

    def _greedy_step(self, obs: Observation) -> tuple[Observation, float, bool]:
        space = _space(obs)
        if space is None:
            return obs, 0.0, False
        index = self.learner.greedy(obs.state, space)
        result = self.loop.act(space.action(index, obs))
        self.robot_time_s += robot_time_s(
            self.config, result.motion_s, result.gripper_events
        )
        if result.status != EXECUTED:
            return obs, task.minimum_reward(obs.state, self.config.task), False
        nxt = self.loop.observe()
        return nxt, task.reward(obs, nxt, self.scales, self.config.task), True

    def _start(self, step: int) -> Observation:
        expected = task.STEP_START_STATE[step]
        obs = None
        for _ in range(SETUP_TRIES):
            self.world.reset(start_step=step)
            obs = self.loop.observe()
            if obs.state == expected and _space(obs) is not None:
                break
        assert obs is not None
        return obs

    def per_step(self, step: int) -> tuple[int, float]:
        """Successes of K single-action attempts at ``step``, and their mean reward."""
        wins, rewards = 0, []
        goal = task.STEP_GOAL_STATE[step]
        for attempt in range(self.config.eval.attempts):
            obs = self._start(step)
            ok = False
            for _ in range(self.config.eval.max_actions_per_step):
                nxt, r, _executed = self._greedy_step(obs)
                rewards.append(r)
                if nxt.state == goal:
                    ok = True
                    break
                if nxt.state != obs.state:
                    break
                obs = nxt
            wins += ok
            if self.on_attempt:
                self.on_attempt(
                    {
                        "kind": "per-step",
                        "step": step,
                        "attempt": attempt,
                        "success": ok,
                    }
                )
        return wins, (sum(rewards) / len(rewards) if rewards else 0.0)

    def from_step(self, step: int) -> int:
        """Successes of K whole attempts from ``step`` to s4."""
        wins = 0
        for attempt in range(self.config.eval.attempts):
            obs = self._start(step)
            tries = 0
            while not obs.state.is_terminal:
                nxt, _r, _executed = self._greedy_step(obs)
                if nxt.state == obs.state:
                    tries += 1
                    if tries >= self.config.eval.max_actions_per_step:
                        break
                else:
                    tries = 0
                    if int(nxt.state) < int(obs.state) and not nxt.state.is_terminal:
                        break  # fell back a step: the attempt failed
                obs = nxt
            ok = obs.state == TaskState.SUCCESS
            wins += ok
            if self.on_attempt:
                self.on_attempt(
                    {
                        "kind": "from-step",
                        "step": step,
                        "attempt": attempt,
                        "success": ok,
                    }
                )
        return wins

    def run(
        self,
        steps: tuple[int, ...] = (1, 2, 3, 4),
        from_steps: tuple[int, ...] = (1, 2),
    ) -> EvalResult:
        """Every per-step and from-step evaluation."""
        self.loop.prepare()
        result = EvalResult(self.config.eval.attempts)
        for step in steps:
            result.per_step[step], result.per_step_reward[step] = self.per_step(step)
        for step in from_steps:
            result.from_step[step] = self.from_step(step)
        result.robot_time_s = self.robot_time_s
        return result


def evaluate(
    config: RunConfig, learner: Any, plugins: Any = None, **kwargs: Any
) -> EvalResult:
    """Evaluate a copy of ``learner`` greedily (the original's generator is untouched)."""
    copy = make_learner(config, plugins)
    copy.load_state_dict(learner.state_dict())
    try:
        return Evaluator(config, copy, plugins, **kwargs).run()
    except BagbotError:
        raise
