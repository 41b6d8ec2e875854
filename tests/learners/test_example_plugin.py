"""A learner from another distribution (examples/bagbot-example-learner) found by entry point.

The example is made discoverable without network or installation: a
``.dist-info`` directory (METADATA + entry_points.txt, what pip would write)
in a temporary site directory, and the example's source directory, both on
sys.path. ``importlib.metadata`` then sees the distribution
``bagbot-example-learner`` with its entry point in the group ``bagbot``.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from bagbot import registry
from learners.persistence import dumps, loads
from learners.testing import check_learner
from plugins import ActionSpace, TaskState

EXAMPLE_DIR = (
    Path(__file__).resolve().parents[2] / "examples" / "bagbot-example-learner"
)
DIST = "bagbot-example-learner"


def _write_dist_info(site: Path) -> Path:
    info = site / "bagbot_example_learner-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {DIST}\nVersion: 0.1.0\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text(
        "[bagbot]\nexample = bagbot_example_learner\n", encoding="utf-8"
    )
    return site


@pytest.fixture
def example_site(tmp_path, monkeypatch):
    """The example distribution, visible to importlib.metadata for this test only."""
    site = _write_dist_info(tmp_path / "site")
    monkeypatch.syspath_prepend(str(EXAMPLE_DIR))
    monkeypatch.syspath_prepend(str(site))
    yield site
    for name in [m for m in sys.modules if m.startswith("bagbot_example_learner")]:
        del sys.modules[name]


def test_listed_with_its_distribution(example_site):
    """With autoload on, the registry lists softmax, provided by bagbot-example-learner."""
    learners = registry.load(autoload=True).learners
    entry = learners.entry("softmax")
    assert entry.provider == DIST
    assert "softmax" in entry.description
    assert learners.entry("pi-learning").provider == "bagbot"


def test_absent_with_autoload_off(example_site):
    """With autoload off only the built-ins are registered."""
    assert "softmax" not in registry.load(autoload=False).learners


def test_usable_by_name_and_conformant(example_site):
    """Picked by name it learns, saves and loads through the registry, and passes the check."""
    learners = registry.load(autoload=True).learners
    learner = learners.create("softmax", seed=4, temperature=0.05)
    space = ActionSpace.default(TaskState.OPENED)
    for _ in range(50):
        action = learner.select(TaskState.OPENED, space)
        reward = 1.0 if action == 6 else 0.0
        learner.update(
            TaskState.OPENED,
            space,
            action,
            reward,
            TaskState.OBJECT_IN_OPENING,
            ActionSpace.default(TaskState.OBJECT_IN_OPENING),
        )
    loaded = loads(dumps(learner), learners)
    assert loaded.greedy(TaskState.OPENED, space) == 6
    check_learner(learners.get("softmax"))


def test_cli_lists_it_in_a_subprocess(tmp_path):
    """`bagbot learners list` in a fresh process shows it with autoload on, not with it off."""
    site = _write_dist_info(tmp_path / "site")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(site), str(EXAMPLE_DIR), env.get("PYTHONPATH", "")]
    ).rstrip(os.pathsep)
    command = [sys.executable, "-m", "bagbot.cli.main", "learners", "list"]
    env["BAGBOT_DISABLE_PLUGIN_AUTOLOAD"] = "0"
    shown = subprocess.run(
        command, env=env, capture_output=True, text=True, timeout=120
    )
    assert shown.returncode == 0, shown.stderr
    row = next(line for line in shown.stdout.splitlines() if line.startswith("softmax"))
    assert DIST in row
    env["BAGBOT_DISABLE_PLUGIN_AUTOLOAD"] = "1"
    hidden = subprocess.run(
        command, env=env, capture_output=True, text=True, timeout=120
    )
    assert hidden.returncode == 0, hidden.stderr
    assert "softmax" not in hidden.stdout
    assert "pi-learning" in hidden.stdout
