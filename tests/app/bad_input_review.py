"""The bad-input table, part six (a tester's pass): blank values, comma lists, integer flags, evaluate's flags.

The blank-value cases are generated from the parser itself: every text flag
and argument of every command, given as '', so a flag added later is covered
without being listed here.
"""

from __future__ import annotations

import argparse

from bad_input_cases import DRY_RUN, EXECUTE, QUICK_TRAIN, Case
from bad_input_more import EXPERIMENT

from bagbot.cli.checks import EMPTY_ALLOWED
from bagbot.cli.main import build_parser

#: A value each positional argument is given while another value is blanked.
POSITIONAL = {
    "PRIMITIVE": "grasp",
    "STATE": "s1",
    "COLOR": "c.png",
    "NAME": "q-learning",
}


def _commands(
    parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
) -> list[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """(command words, parser) of every command and sub-command."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out.append(((*path, name), sub))
                out += _commands(sub, (*path, name))
    return out


def _is_text(action: argparse.Action) -> bool:
    """A flag or argument that takes free text (no number type, no choices, not a switch)."""
    return (
        action.nargs != 0
        and action.type in (None, str)
        and not action.choices
        and action.dest not in EMPTY_ALLOWED | {"help", "version"}
        and not isinstance(action, argparse._SubParsersAction)
    )


def _positional_value(action: argparse.Action) -> str:
    if action.choices:
        return str(next(iter(action.choices)))
    return POSITIONAL.get(str(action.metavar), "x")


def blank_cases() -> list[Case]:
    """'' for every text flag and argument of every command (refused by name)."""
    cases = []
    for words, parser in _commands(build_parser()):
        if any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
            continue  # its sub-commands are cases of their own
        positionals = [a for a in parser._actions if not a.option_strings]
        for action in parser._actions:
            if not _is_text(action):
                continue
            argv = list(words)
            for p in positionals:
                argv.append("" if p is action else _positional_value(p))
            if action.option_strings:
                argv += [action.option_strings[-1], ""]
                name = action.option_strings[-1]
            else:
                name = str(action.metavar or action.dest)
            cases.append(
                Case("blank", f"{' '.join(words)}:{name}", tuple(argv), {}, (name,))
            )
    return cases


def list_cases() -> list[Case]:
    """Comma lists with an empty or a repeated item."""
    cases = []
    for flag, bad in (
        ("--budgets", "1,,2"),
        ("--budgets", "10,"),
        ("--budgets", "10,10"),
        ("--budgets", "10,010"),
        ("--learners", "pi-learning,,q-learning"),
        ("--learners", "q-learning,q-learning"),
        ("--bags", "bag1,"),
        ("--bags", ",bag2"),
    ):
        cases.append(
            Case(
                "comma-list",
                f"experiment{flag}={bad}",
                (*EXPERIMENT, flag, bad),
                {},
                (flag,),
            )
        )
    for bad in ("1,,2", "1,1", ","):
        cases.append(
            Case(
                "comma-list",
                f"demo--budgets={bad}",
                ("demo", "--budgets", bad),
                {},
                ("--budgets",),
            )
        )
    return cases


def integer_cases() -> list[Case]:
    """Integer flags out of either bound."""
    huge = str(2**80)
    argvs = {
        "render--seed-huge": ("render", "s1", "--seed", huge),
        "demo--seed-huge": ("demo", "--seed", huge),
        "demo--jobs-huge": ("demo", "--jobs", "100000"),
        "demo-toy--runs-huge": ("demo", "--toy", "--runs", "100000"),
        "demo-toy--seed-huge": ("demo", "--toy", "--seed", huge),
        "experiment--seeds-huge": (*EXPERIMENT, "--seeds", "100000"),
        "experiment--jobs-zero": (*EXPERIMENT, "--jobs", "0"),
        "train--max-records-zero": (*QUICK_TRAIN, "--max-records", "0"),
    }
    return [
        Case("flag-int", name, argv, {}, (argv[-2],)) for name, argv in argvs.items()
    ]


def evaluate_flag_cases() -> list[Case]:
    """Evaluate's flags name themselves, and a flag that would do nothing is refused."""
    run = ("evaluate", "{m}/run")
    return [
        Case(
            "evaluate-flag",
            "attempts-zero",
            (*run, "--attempts", "0"),
            {},
            ("--attempts",),
        ),
        Case("evaluate-flag", "seed-negative", (*run, "--seed", "-5"), {}, ("--seed",)),
        Case(
            "evaluate-flag",
            "host-on-sim",
            (*run, "--host", "10.0.0.1"),
            {},
            ("--host",),
        ),
        Case("evaluate-flag", "yes-on-sim", (*run, "--yes"), {}, ("--yes",)),
        Case(
            "ignored-flag",
            "train--episodes-per-state",
            (*QUICK_TRAIN, "--episodes", "5"),
            {},
            ("--episodes",),
        ),
    ]


def planner_flag_cases() -> list[Case]:
    """The planner's refusals name the flag the user typed, not the planner's parameter."""
    dry = ("dry-run", "grasp+lift", "--at", "0.55,0,0.02", "--json")
    cases = [
        ("outside-box", ("dry-run", "grasp", "--at", "5,0,0.02"), "--at"),
        ("below-table", ("dry-run", "grasp", "--at", "0.55,0,-0.5"), "--at"),
        ("lift-no-height", dry, "--height"),
        ("drag-no-to", ("dry-run", "scratch+drag", "--at", "0.55,0,0.02"), "--to"),
        ("height-without-lift", (*DRY_RUN, "--height", "0.1"), "--height"),
        ("height-and-to", (*dry, "--height", "0.1", "--to", "0.5,0,0.1"), "--to"),
        (
            "execute-height-and-to",
            (
                "execute",
                "grasp+lift",
                *EXECUTE[2:],
                "--height",
                "0.1",
                "--to",
                "0.5,0,0.1",
            ),
            "--to",
        ),
    ]
    return [Case("planner-flag", name, argv, {}, (flag,)) for name, argv, flag in cases]


def placement_cases() -> list[Case]:
    """-v after the command, and a --learner given twice."""
    return [
        Case("verbose-after", "view", ("view", "-v", "nothing"), {}, ("nothing",)),
        Case("verbose-after", "render", ("render", "-v", "s9"), {}, ("s9",)),
        Case(
            "repeated",
            "demo-toy--learner",
            ("demo", "--toy", "--learner", "ucb1", "--learner", "ucb1"),
            {},
            ("--learner", "ucb1"),
        ),
    ]


def interrupted_run_cases() -> list[Case]:
    """`bagbot view` of a run stopped early, or of another command's folder, says which and what next."""
    config = "@copy:{m}/run/config.toml"
    return [
        Case(
            "view-run",
            "stopped-before-first-step",
            ("view", "r"),
            {"r/lock": "", "r/config.toml": config},
            ("--resume r",),
        ),
        Case(
            "view-run",
            "stopped-before-config",
            ("view", "r"),
            {"r/lock": ""},
            ("--run-dir r",),
        ),
        Case(
            "view-run",
            "log-is-a-folder",
            ("view", "r"),
            {"r/config.toml": config, "r/steps.jsonl": "@dir"},
            ("steps.jsonl", "folder"),
        ),
        Case(
            "view-run",
            "experiment-output",
            ("view", "r"),
            {"r/summary.json": "{}", "r/fig6_learning_curves.png": "x"},
            ("steps.jsonl", "not a run directory"),
        ),
    ]


def driver_option_cases() -> list[Case]:
    """A connection flag given to the dry-run driver, which takes none (named, not a TypeError)."""
    base = ("execute", "home", "--driver", "dry-run", "--yes")
    return [
        Case(
            "driver-option",
            "host",
            (*base, "--host", "127.0.0.1"),
            names=("host", "dry-run"),
        ),
        Case(
            "driver-option",
            "port",
            (*base, "--port", "9090"),
            names=("port", "dry-run"),
        ),
    ]


def bag_name_cases() -> list[Case]:
    """A bag profile that is neither built in nor a file, refused at load with its key and file."""
    return [
        Case(
            "bag-name",
            "sim",
            (*QUICK_TRAIN, "--config", "c.toml"),
            files={"c.toml": '[sim]\nbag = "bag7"\n'},
            names=("sim.bag", "bag7", "c.toml", "bag1"),
        ),
        Case(
            "bag-name",
            "real",
            (*QUICK_TRAIN, "--config", "c.toml"),
            files={"c.toml": '[real]\nbag = "bag9"\n'},
            names=("real.bag", "bag9", "c.toml"),
        ),
        Case(
            "bag-name", "flag", (*QUICK_TRAIN, "--bag", "bag7"), names=("--bag", "bag7")
        ),
    ]


def workspace_cases() -> list[Case]:
    """A cell whose workspace box leaves out the home pose's TCP: the box is named, not only start_q."""
    return [
        Case(
            "workspace",
            "below-home",
            ("dry-run", "grasp", "--at", "0.55,0,0.02", "--cell", "c.toml"),
            files={"c.toml": "workspace_max_m = [0.85, 0.45, 0.1]\n"},
            names=("workspace_max_m", "home pose", "[0.85, 0.45, 0.1]"),
        )
    ]


def flag_usage_cases() -> list[Case]:
    """A flag where it does not belong, or one missing: the flag and the rule, checked first."""
    cal = ("calibrate",)
    return [
        Case(
            "flag-usage",
            "hue-range",
            (*cal, "--colours", "none.png", "--object-hue", "500"),
            names=("--object-hue", "179"),
        ),
        Case(
            "flag-usage",
            "hue-alone",
            (*cal, "--label-hue", "5"),
            names=("--label-hue", "--colours"),
        ),
        Case(
            "flag-usage",
            "bag-alone",
            (*cal, "--bag", "bag2", "--cell-config", "c.toml"),
            names=("--bag", "--colours"),
        ),
        Case(
            "flag-usage",
            "table-dir",
            (*cal, "--table", "--dir", "d"),
            names=("--table", "--dir"),
        ),
        Case("flag-usage", "no-cell", cal, names=("--cell-config", "missing")),
        Case(
            "flag-usage",
            "lift-no-height",
            ("dry-run", "lift"),
            names=("--height", "missing"),
        ),
        Case(
            "flag-usage", "grasp-no-at", ("dry-run", "grasp"), names=("--at", "missing")
        ),
    ]


def execute_point_cases() -> list[Case]:
    """The point flags of execute, refused before anything connects (nothing listens on the port)."""
    arm = ("--host", "127.0.0.1", "--port", "{port}", "--yes")
    return [
        Case(
            "execute-point",
            "lift-at",
            ("execute", "lift", "--at", "0.55,0,0.02", "--height", "0.1", *arm),
            names=("--at", "lift alone"),
        ),
        Case(
            "execute-point",
            "lift-no-height",
            ("execute", "lift", *arm),
            names=("--height", "missing"),
        ),
        Case(
            "execute-point",
            "height-no-lift",
            ("execute", "grasp", "--at", "0.55,0,0.02", "--height", "0.1", *arm),
            names=("--height", "LIFT"),
        ),
        Case(
            "execute-point",
            "outside-box",
            ("execute", "grasp", "--at", "0.95,0,0.02", *arm),
            names=("--at", "workspace box"),
        ),
        Case(
            "execute-point",
            "home-at",
            ("execute", "home", "--at", "0.5,0,0.02", *arm),
            names=("--at", "home"),
        ),
        Case(
            "execute-point",
            "gripper-port-alone",
            ("execute", "home", "--gripper-port", "/dev/ttyUSB0", *arm),
            names=("--gripper-port", "--gripper"),
        ),
    ]


def overwrite_cases() -> list[Case]:
    """An output naming a file the command reads, or a cell config as a profile: refused, nothing lost."""
    shot = {"shot.png": "@copy:{m}/s1_color.png"}
    long = "a" * 300
    return [
        Case(
            "overwrite",
            "calibrate-overlay",
            ("calibrate", "--colours", "shot.png", "--overlay", "shot.png"),
            files=shot,
            names=("--overlay", "--colours"),
        ),
        Case(
            "overwrite",
            "perceive-overlay",
            ("perceive", "shot.png", "--overlay", "./shot.png"),
            files=shot,
            names=("--overlay", "COLOR"),
        ),
        Case(
            "overwrite",
            "profile-into-cell",
            ("calibrate", "--colours", "shot.png", "--out", "calib.toml"),
            files=shot,
            names=("--out", "cell config", "calib.toml"),
        ),
        Case(
            "long-name", "evaluate", ("evaluate", long), names=("File name too long",)
        ),
        Case(
            "long-name",
            "render",
            ("render", "s0", "--out", long),
            names=("File name too long",),
        ),
        Case(
            "long-name",
            "overlay",
            ("perceive", "shot.png", "--overlay", long + ".png"),
            files=shot,
            names=("--overlay", "255 bytes"),
        ),
    ]


def review_cases() -> list[Case]:
    """Every case of this part."""
    return [
        *blank_cases(),
        *list_cases(),
        *integer_cases(),
        *evaluate_flag_cases(),
        *planner_flag_cases(),
        *placement_cases(),
        *interrupted_run_cases(),
        *driver_option_cases(),
        *bag_name_cases(),
        *workspace_cases(),
        *flag_usage_cases(),
        *execute_point_cases(),
        *overwrite_cases(),
    ]
