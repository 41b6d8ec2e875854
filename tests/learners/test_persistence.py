"""Saving and loading learners: round trips, atomic writes and every kind of bad file."""

import json

import pytest

import learners.plugin
from learners.errors import LearnerSaveError
from learners.persistence import dumps, load_learner, loads, save_learner
from learners.pi_learning import PiLearner
from learners.q_learning import QLearner
from learners.testing import ScriptedTask, run
from plugins import StateFileError, load_plugins

REGISTRY = load_plugins([("bagbot.learners", learners.plugin)], autoload=False).learners


def _trained(name="pi-learning", **kwargs):
    learner = REGISTRY.create(name, seed=3, **kwargs)
    run(learner, ScriptedTask(11), 60)
    return learner


def _document(learner):
    return json.loads(dumps(learner))


def test_document_layout():
    """The file holds schema, version, learner name, hyperparameters and state."""
    doc = _document(_trained(update_rule="last"))
    assert doc["schema"] == "bagbot.learner"
    assert doc["schema_version"] == 1
    assert doc["learner"] == "pi-learning"
    assert doc["hyperparameters"]["update_rule"] == "last"
    assert set(doc["state"]) == {"settings", "rng", "states"}
    assert doc["state"]["rng"]["bit_generator"] == "PCG64"


@pytest.mark.parametrize("name", REGISTRY.names())
def test_save_load_round_trip(tmp_path, name):
    """save_learner then load_learner gives the same state and the same next choices."""
    learner = _trained(name)
    path = save_learner(learner, tmp_path / "learner.json")
    loaded = load_learner(path, REGISTRY)
    assert type(loaded) is type(learner)
    assert loaded.state_dict() == learner.state_dict()
    assert run(loaded, ScriptedTask(5), 40) == run(learner, ScriptedTask(5), 40)


def test_atomic_save_leaves_no_temp_and_keeps_old_file_on_failure(tmp_path):
    """No temporary files remain; an unsaveable learner leaves the old file intact."""
    path = tmp_path / "pi.json"
    save_learner(_trained(), path)
    save_learner(_trained(), path)
    assert [p.name for p in tmp_path.iterdir()] == ["pi.json"]
    before = path.read_text()

    class Broken(PiLearner):
        def state_dict(self):
            out = super().state_dict()
            out["bad"] = float("nan")
            return out

    with pytest.raises(LearnerSaveError):
        save_learner(Broken(seed=0), path)
    assert path.read_text() == before
    with pytest.raises(LearnerSaveError, match="missing"):
        save_learner(_trained(), tmp_path / "missing" / "pi.json")


def _damage(doc, how):
    if how == "schema":
        doc["schema"] = "someone.else"
    elif how == "version":
        doc["schema_version"] = 2
    elif how == "version-type":
        doc["schema_version"] = "1"
    elif how == "table-length":
        doc["state"]["states"]["s0"]["pi"] = doc["state"]["states"]["s0"]["pi"][:-1]
    elif how == "table-size":
        doc["state"]["states"]["s0"]["size"] = 80
    elif how == "terminal-state":
        doc["state"]["states"]["s4"] = doc["state"]["states"]["s0"]
    elif how == "nan-value":
        doc["state"]["states"]["s0"]["pi"][0] = "NaN"
    elif how == "negative-count":
        doc["state"]["states"]["s0"]["visits"][0] = -1
    elif how == "rng":
        doc["state"]["rng"] = {"bit_generator": "MT19937", "state": {}}
    elif how == "rng-damaged":
        doc["state"]["rng"]["state"] = {"state": "x"}
    elif how == "settings":
        doc["state"]["settings"]["update_rule"] = "paper"
    elif how == "hyperparameters":
        doc["hyperparameters"]["update_rule"] = "median"
    elif how == "no-state":
        del doc["state"]
    return doc


@pytest.mark.parametrize(
    ("how", "reason"),
    [
        ("schema", "not a bagbot learner file"),
        ("version", "newer"),
        ("version-type", "schema_version"),
        ("table-length", "s0.pi"),
        ("table-size", "s0.pi"),
        ("terminal-state", "s4"),
        ("nan-value", "finite"),
        ("negative-count", "visits"),
        ("rng", "PCG64"),
        ("rng-damaged", "rng"),
        ("settings", "update_rule"),
        ("hyperparameters", "median"),
        ("no-state", "no state"),
    ],
)
def test_bad_documents_raise_state_file_error(tmp_path, how, reason):
    """Each kind of damage is a StateFileError naming the file and the reason."""
    doc = _damage(_document(_trained()), how)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(StateFileError) as info:
        load_learner(path, REGISTRY)
    assert info.value.path == str(path)
    assert reason in info.value.reason


@pytest.mark.parametrize(
    "text", ["", "{not json", "[1, 2, 3]", '"text"', b"\xff\xfe\x00garbage"]
)
def test_not_a_learner_file(text):
    """Empty, truncated, non-object or binary content is a StateFileError."""
    with pytest.raises(StateFileError) as info:
        loads(text, REGISTRY, path="x.json")
    assert info.value.path == "x.json"


def test_truncated_file(tmp_path):
    """A file cut in half (a crash of a non-atomic writer) is reported, not half-loaded."""
    path = tmp_path / "cut.json"
    path.write_text(dumps(_trained())[:500])
    with pytest.raises(StateFileError, match="not valid JSON"):
        load_learner(path, REGISTRY)


def test_missing_file(tmp_path):
    """A missing file says so."""
    with pytest.raises(StateFileError, match="no such file"):
        load_learner(tmp_path / "nope.json", REGISTRY)


def test_other_learner_name_rejected():
    """A Pi-learning file does not load into Q-learning, nor an unregistered name."""
    text = dumps(_trained())
    with pytest.raises(StateFileError, match="'pi-learning', not 'q-learning'"):
        loads(text, QLearner)
    doc = json.loads(text)
    doc["learner"] = "sarsa"
    with pytest.raises(StateFileError, match=r"sarsa.*not registered"):
        loads(json.dumps(doc), REGISTRY)
