"""Run configuration: defaults, TOML round trip, clear errors for bad values."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bagbot.config import RUN_FORMAT_VERSION, RunConfig
from plugins.errors import ConfigError


def test_defaults_round_trip_through_toml(tmp_path):
    """The resolved config written as TOML reads back equal."""
    config = RunConfig().replace(
        train={"learner_params": {"update_rule": "last"}, "seed": 5}
    )
    path = tmp_path / "run.toml"
    path.write_text(config.to_toml())
    assert RunConfig.load(path) == config


@settings(max_examples=30, deadline=None)
@given(
    steps=st.integers(1, 10_000),
    seed=st.integers(0, 2**40),
    noise=st.floats(0.0, 10.0),
    bag=st.sampled_from(["bag1", "bag2", "bag3"]),
)
def test_any_valid_config_round_trips(tmp_path_factory, steps, seed, noise, bag):
    """Every valid combination survives TOML unchanged."""
    config = RunConfig().replace(
        train={"steps_per_state": steps, "seed": seed},
        sim={"outcome_noise": noise, "bag": bag},
    )
    path = tmp_path_factory.mktemp("c") / "c.toml"
    path.write_text(config.to_toml())
    assert RunConfig.load(path) == config


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[train]\nsteps_per_state = 0\n", "train.steps_per_state"),
        ("[train]\nsteps_per_state = 2.5\n", "train.steps_per_state"),
        ("[train]\nschedule = 'sometimes'\n", "train.schedule"),
        ("[sim]\nplanning = 'maybe'\n", "sim.planning"),
        ("[sim]\ndepth_noise_m = -1.0\n", "sim.depth_noise_m"),
        ("[eval]\nattempts = 0\n", "eval.attempts"),
        ("[timing]\ngripper_overhead_s = nan\n", "timing.gripper_overhead_s"),
        ("[train]\nlearnr = 'pi-learning'\n", "train.learnr"),
        ("colour = 'red'\n", "colour"),
        ("format_version = 99\n", "format_version"),
    ],
)
def test_bad_values_name_the_key(tmp_path, text, key):
    """A bad value raises ConfigError naming the offending key."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        RunConfig.load(path)
    assert info.value.key == key
    assert key in str(info.value)


def test_unreadable_and_invalid_files(tmp_path):
    """A missing file or broken TOML is a ConfigError naming the file."""
    with pytest.raises(ConfigError, match="cannot read"):
        RunConfig.load(tmp_path / "nope.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[train\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        RunConfig.load(broken)


def test_format_version_is_current():
    """A fresh config carries the current run format."""
    assert RunConfig().to_dict()["format_version"] == RUN_FORMAT_VERSION


def test_a_seed_among_the_learner_params_of_a_new_run_is_refused(tmp_path, capsys):
    """--learner-param seed=7 (or a --config's): refused naming its source, the key and --seed; no run made."""
    from bagbot.cli.main import main

    run = tmp_path / "run"
    argv = ["train", "--steps-per-state", "1", "--run-dir", str(run)]
    assert main([*argv, "--learner-param", "seed=7", "--seed", "3"]) == 2
    err = capsys.readouterr().err
    assert "--learner-param" in err and "train.learner_params.seed" in err
    assert "--seed" in err and not run.exists()
    cfg = tmp_path / "ls.toml"
    cfg.write_text("[train.learner_params]\nseed = 7\n", encoding="utf-8")
    assert main([*argv, "--config", str(cfg)]) == 2
    assert str(cfg) in capsys.readouterr().err and not run.exists()
    # another parameter whose name ends in "seed" does not make the flag the source
    assert main([*argv, "--config", str(cfg), "--learner-param", "myseed=1"]) == 2
    err = capsys.readouterr().err
    assert str(cfg) in err and "in --learner-param" not in err
    # a config object (an old run directory's, a plugin's) still takes it
    assert RunConfig().replace(train={"learner_params": {"seed": 7}})


def test_steps_per_state_among_the_learner_params_is_taken():
    """A plugin without a settings class gets N only as --learner-param steps_per_state (documented)."""
    config = RunConfig().replace(train={"learner_params": {"steps_per_state": 100}})
    assert config.train.learner_params == {"steps_per_state": 100}


def test_a_world_that_is_no_name_is_refused_naming_the_file(tmp_path):
    """A run config holding world = 5: ConfigError naming that file and the key world."""
    p = tmp_path / "ag.toml"
    p.write_text("world = 5\n", encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        RunConfig.load(p)
    assert err.value.key == "world" and str(p) in str(err.value)
    assert "5 is not a world name" in str(err.value)


def test_the_files_a_config_names_are_kept_absolute(tmp_path, monkeypatch):
    """Relative file settings become absolute against the current folder; names and "" stay."""
    monkeypatch.chdir(tmp_path)
    config = RunConfig.from_mapping(
        {
            "sim": {"bag": "prof/p.toml"},
            "real": {
                "cell_config": "cell.toml",
                "ca_file": "ca.pem",
                "bag": "bag2",
                "camera": "files",
                "camera_options": {"color": "shots/0*.png", "loop": False},
            },
            "physics": {"cell_config": "c.toml"},
        }
    )
    assert config.sim.bag == str(tmp_path / "prof" / "p.toml")
    assert config.real.cell_config == str(tmp_path / "cell.toml")
    assert config.real.ca_file == str(tmp_path / "ca.pem")
    assert config.real.bag == "bag2" and config.real.tunnel == ""
    assert config.real.camera_options == {
        "color": str(tmp_path / "shots" / "0*.png"),
        "loop": False,
    }
    assert config.physics.cell_config == str(tmp_path / "c.toml")
    assert RunConfig.from_mapping({}).sim.bag == "bag1"


def test_a_run_on_a_profile_file_resumes_from_another_folder(tmp_path, monkeypatch):
    """--bag prof.toml: the run records the file's absolute path, so a resume elsewhere reads that file."""
    from bagbot.cli.main import main
    from perception.handeye import dump_toml
    from perception.profiles import BAG2

    start, elsewhere = tmp_path / "start", tmp_path / "elsewhere"
    start.mkdir(), elsewhere.mkdir()
    (start / "prof.toml").write_text(dump_toml({"bag": BAG2.to_dict()}))
    monkeypatch.chdir(start)
    quick = ["--observer", "oracle", "--planning", "skip", "--steps-per-state", "1"]
    run = tmp_path / "run"
    argv = ["train", *quick, "--bag", "prof.toml", "--max-records", "1"]
    assert main([*argv, "--run-dir", str(run)]) == 0
    assert f'bag = "{start / "prof.toml"}"' in (run / "config.toml").read_text()
    monkeypatch.chdir(elsewhere)  # no prof.toml here
    assert main(["train", "--resume", str(run)]) == 0
