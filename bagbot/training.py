"""Training over the four steps of the bagging task: the schedule, step records, checkpoints.

**Schedule.** ``schedule = "per-state"`` (the paper's experiments): N
training steps in s0, then N in s1, s2 and s3, the world set to that step's
start state before each one (the authors' human refolds or re-opens the bag).
``schedule = "episodes"`` runs whole episodes from step 1 instead.

**Statuses.** A step whose execution fails (connection lost, driver error,
the operator declined the motion) is logged ``failed`` and never counted or
learned from, and ``train.max_failed_in_a_row`` of them in a row stop the
run (:class:`~bagbot.run_errors.RunStoppedError`, after the last is logged);
a step the human gate rejects is logged ``rejected``, likewise.
A plan the planner refuses (nothing moved) is a training step with the
state's minimum reward.

Every record is appended to the run directory's log and followed by an
atomic checkpoint (learner, world generators and hidden state, position,
totals, log offset), so :func:`bagbot.resume.resume` continues exactly. The
two are one commit: Ctrl-C is held back until both are written
(:mod:`bagbot.interrupts`). The run holds the run directory's lock
(:mod:`bagbot.run_lock`) from its creation (or resume) to its end.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bagbot import task
from bagbot.action_cap import check_before_world, check_with_world, learner_cap
from bagbot.checkpoint import save_checkpoint, write_atomic
from bagbot.config import RunConfig
from bagbot.interrupts import deferred_interrupt
from bagbot.pipeline import FAILED, INFEASIBLE, Loop
from bagbot.run_dir import LEARNER_NAME, SUMMARY_NAME, create_run_dir
from bagbot.run_errors import RunStoppedError
from bagbot.run_lock import RunLock
from bagbot.run_parts import (
    Gate,
    action_space,
    infeasible_reward,
    make_learner,
    make_world,
    reset_world,
    reward_scales,
    robot_time_s,
    set_up_step,
)
from bagbot.runlog import LOG_NAME, StepLog
from plugins.observation import Observation
from plugins.states import ACTIVE_STATES

#: Called after every record: (record, position, total training steps).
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
        cap, who = learner_cap(self.learner), f"the learner {config.train.learner!r}"
        check_before_world(config, cap, who)
        self.world = make_world(config, config.train.seed, plugins)
        self.loop = Loop(config, self.world)
        check_with_world(config, self.loop.observer, cap, who, self.world)
        self.scales = reward_scales(self.world)
        self.position = Position()
        self.totals = Totals()
        self.steplog: StepLog | None = None
        self.lock: RunLock | None = None
        self.curve: list[dict[str, Any]] = []
        # executions failed in a row; a resume reads it from the log's records
        # (failures_in_a_row), so a killed run goes on as the unbroken one would
        self.failed_in_a_row = 0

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

    def step(self) -> dict[str, Any]:
        """Take one training step; append its record; checkpoint."""
        c = self.config.train
        timings: dict[str, float] = {}
        t_start = time.perf_counter()
        setup_tries = 0
        if c.schedule == "per-state":
            start_step = self.position.stage + 1
            obs, setup_tries = set_up_step(self.world, self.loop, start_step, timings)
        else:
            if not self.position.in_episode:
                reset_world(self.world, start_step=1)  # again if the set-up diverged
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
        if getattr(self.world, "link", None) is not None:
            record["link"] = self.world.link  # the real cell: secure or not, and how
        space = action_space(obs)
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
        # what `bagbot view` draws: the perceived scene and the executed plan
        record["view"] = {"scene": self.loop.last_scene, "track": result.track}
        step_time = robot_time_s(self.config, result.motion_s, result.gripper_events)
        record["robot_time_s"] = round(step_time, 4)
        self.totals.robot_time_s += step_time
        self.totals.motion_s += result.motion_s
        if result.status == FAILED:
            self.totals.failed += 1
            self.position.in_episode = False  # the real cell needs a new set-up
            if result.declined:
                record["declined"] = True  # the operator's no: not counted in a row
            self._finish_record(record, timings, t_start, counted=False, obs=obs)
            if not result.declined:
                self.failed_in_a_row += 1
            if self.failed_in_a_row >= c.max_failed_in_a_row:
                where = str(self.run_dir) if self.run_dir is not None else ""
                raise RunStoppedError(
                    where, self.failed_in_a_row, c.max_failed_in_a_row, result.message
                )
            return record
        self.failed_in_a_row = 0
        if result.status == INFEASIBLE:
            self.totals.infeasible += 1
            next_obs = obs
            reward = infeasible_reward(self.config, obs.state)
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
            obs.state,
            space,
            index,
            float(reward),
            next_obs.state,
            action_space(next_obs),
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
            with deferred_interrupt():  # the record and its checkpoint: one commit
                self._checkpoint(self.steplog.append(record))
        if self.progress is not None:
            self.progress(record, pos, self.total_steps)

    def _checkpoint(self, log_offset: int) -> None:
        """Save learner, world, position and totals with the log offset they match."""
        assert self.run_dir is not None and self.steplog is not None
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
                "log_sha256": self.steplog.sha256,
            },
        )

    # ------------------------------------------------------------ run

    def open_run_dir(self, fresh: bool, lock: RunLock | None = None) -> None:
        """Create (fresh, taking the lock) or reopen (under ``lock``) the run directory's log."""
        if self.run_dir is None:
            return
        self.lock = create_run_dir(self.run_dir, self.config) if fresh else lock
        try:
            self.steplog = StepLog(self.run_dir / LOG_NAME)
            if fresh:
                # An initial checkpoint: a run killed before its first step resumes from zero.
                self._checkpoint(0)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Close the log and release the run directory's lock (idempotent)."""
        if self.steplog is not None:
            self.steplog.close()
            self.steplog = None
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    def run(self, max_records: int | None = None) -> dict[str, Any]:
        """Train until done (or ``max_records`` more records); return the summary."""
        count = 0
        try:
            self.loop.prepare()
            while not self.finished():
                if max_records is not None and count >= max_records:
                    break
                self.step()
                count += 1
            summary = self.summary()
            if self.run_dir is not None and self.finished():
                from learners.persistence import save_learner

                save_learner(self.learner, self.run_dir / LEARNER_NAME)
                write_atomic(self.run_dir / SUMMARY_NAME, json.dumps(summary, indent=2))
        finally:
            self.close()
            close = getattr(self.world, "close", None)
            if callable(close):
                close()  # the real cell's camera, arm and gripper connections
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


def failures_in_a_row(records: list[dict[str, Any]]) -> int:
    """Failed executions at the log's end, in a row (declines and unreadable set-ups skipped).

    An executed, refused or rejected step ends the row, as in :meth:`Trainer.step`.
    """
    count = 0
    for record in reversed(records):
        status = record.get("status")
        if status == "unobservable" or (status == "failed" and record.get("declined")):
            continue
        if status != "failed":
            break
        count += 1
    return count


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
