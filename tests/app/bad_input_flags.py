"""The bad-input table, part three: flag values of every command, and plugin learners."""

from __future__ import annotations

from bad_input_cases import (
    CALIBRATE,
    COLOURS,
    DRY_RUN,
    EXECUTE,
    NOT_TOML,
    NOT_UTF8,
    PERCEIVE,
    QUICK_TRAIN,
    Case,
)
from bad_input_more import EXPERIMENT, GOOD_SAMPLES, TRAIN_REAL

NUMBERS = {"nan": "nan", "inf": "inf", "neg": "-1", "huge": "1e300", "zero": "0"}
DEMO = ("demo", "--planning", "skip", "--budgets", "1", "--out", "out")
TOY = ("demo", "--toy", "--runs", "1", "--steps-per-state", "2")
POSES = {"poses.toml": "[[pose]]\nq_rad = [0, 0.5, 0, -1.2, 0, 1, 0]\n"}
COLLECT = (
    *CALIBRATE,
    "--collect",
    "poses.toml",
    "--host",
    "127.0.0.1",
    "--port",
    "{port}",
)


def _flag_numbers(
    command: str, argv: tuple[str, ...], flag: str, skip: str, files=None
) -> list[Case]:
    """``flag`` set to each bad number (those in ``skip`` are valid for it)."""
    return [
        Case(
            "flag-number",
            f"{command}{flag}={bad}",
            (*argv, f"{flag}={value}"),
            dict(files or {}),
            (f"{flag}|{flag.lstrip('-').replace('-', '_')}",),
        )
        for bad, value in NUMBERS.items()
        if bad not in skip.split(",")
    ]


def flag_cases() -> list[Case]:
    """Flag values: numbers out of range or not finite, unknown names, malformed lists."""
    cases: list[Case] = []
    for command, argv, flag, skip in (
        ("dry-run", DRY_RUN, "--height", ""),
        ("dry-run", DRY_RUN, "--joint-velocity-scale", ""),
        ("execute", EXECUTE, "--height", ""),
        ("execute", EXECUTE, "--playback-speed-scale", ""),
        ("calibrate", CALIBRATE, "--square", ""),
        ("calibrate", CALIBRATE, "--marker", ""),
        ("calibrate", COLLECT, "--settle", "zero"),
        ("demo", DEMO, "--jobs", "nan,inf,huge"),
        ("experiment", EXPERIMENT, "--jobs", "nan,inf,huge"),
        ("experiment", EXPERIMENT, "--seeds", "nan,inf,huge"),
        ("train", QUICK_TRAIN, "--episodes", "nan,inf"),
        ("train", QUICK_TRAIN[:-2], "--attempts", "nan,inf"),
        ("train", QUICK_TRAIN, "--seed", "nan,inf,zero"),
        ("toy", TOY[:2] + TOY[4:], "--runs", "nan,inf,huge"),
        ("toy", TOY[:4], "--steps-per-state", "nan,inf,huge"),
        ("toy", TOY, "--seed", "nan,inf,zero,huge"),
        ("train-real", TRAIN_REAL[:-2], "--port", "nan,inf"),
        ("execute", EXECUTE[:-3], "--port", "nan,inf,zero"),
    ):
        files = GOOD_SAMPLES_FILES if command == "calibrate" else None
        if argv is COLLECT:
            files = {**GOOD_SAMPLES_FILES, **POSES}
        cases += _flag_numbers(command, argv, flag, skip, files)
    cases += [
        Case(
            "flag-number",
            "experiment--attempts=0",
            (*EXPERIMENT[:-2], "--attempts", "0"),
            {},
            ("--attempts|attempts",),
        ),
        Case(
            "flag-number",
            "train--steps-per-state=0",
            (*QUICK_TRAIN[:-4], "--steps-per-state", "0"),
            {},
            ("--steps-per-state",),
        ),
        Case(
            "flag-number",
            "train--seed=-1",
            (*QUICK_TRAIN[:-4], "--seed", "-1"),
            {},
            ("--seed",),
        ),
        Case(
            "flag-number",
            "train--attempts=0",
            (*QUICK_TRAIN[:-4], "--attempts", "0"),
            {},
            ("--attempts",),
        ),
        Case(
            "flag-number",
            "train-real--port=70000",
            (*TRAIN_REAL[:-2], "--port", "70000"),
            {},
            ("--port|port",),
        ),
        Case(
            "flag-number",
            "execute--port=70000",
            (*EXECUTE[:-3], "--port", "70000"),
            {},
            ("--port",),
        ),
        Case(
            "flag-number",
            "calibrate--port=70000",
            (*COLLECT[:-1], "70000"),
            {**GOOD_SAMPLES_FILES, **POSES},
            ("--port",),
        ),
    ]
    for command, argv, flag in (
        ("dry-run", DRY_RUN[:2] + DRY_RUN[4:], "--at"),
        ("dry-run", DRY_RUN, "--to"),
        ("execute", EXECUTE[:2] + EXECUTE[4:], "--at"),
    ):
        for bad, value in (
            ("text", "x"),
            ("two", "1,2"),
            ("four", "1,2,3,4"),
            ("nan", "nan,0,0.1"),
            ("inf", "0.5,inf,0.1"),
            ("huge", "1e300,0,0.1"),
            ("empty", ""),
        ):
            cases.append(
                Case(
                    "flag-point",
                    f"{command}{flag}={bad}",
                    (*argv, f"{flag}={value}"),
                    {},
                    (flag,),
                )
            )
    names = [
        ("dry-run-primitive", ("dry-run", "fly", *DRY_RUN[2:]), "fly"),
        ("dry-run-pair", ("dry-run", "grasp+drag", *DRY_RUN[2:]), "grasp+drag"),
        ("dry-run-empty-primitive", ("dry-run", "", *DRY_RUN[2:]), "PRIMITIVE"),
        ("execute-primitive", ("execute", "fly", *EXECUTE[2:]), "fly"),
        ("execute-no-at", (*EXECUTE[:2], *EXECUTE[4:]), "--at"),
        ("execute-driver", (*EXECUTE, "--driver", "nope"), "nope"),
        ("execute-gripper", (*EXECUTE, "--gripper", "nope"), "nope"),
        ("perceive-previous-s9", (*PERCEIVE, "--previous", "s9"), "--previous"),
        ("perceive-previous-s4", (*PERCEIVE, "--previous", "s4"), "--previous"),
        ("perceive-bag", (*PERCEIVE, "--bag", "nope"), "nope"),
        ("train-learner", (*QUICK_TRAIN, "--learner", "nope"), "nope"),
        ("train-world", (*QUICK_TRAIN, "--world", "nope"), "nope"),
        ("train-bag", (*QUICK_TRAIN, "--bag", "nope"), "nope"),
        ("train-camera", (*TRAIN_REAL[:6], "nope", *TRAIN_REAL[7:]), "nope"),
        ("train-driver", (*TRAIN_REAL, "--driver", "nope"), "nope"),
        ("train-gripper", (*TRAIN_REAL, "--gripper", "nope"), "nope"),
        ("experiment-learners", (*EXPERIMENT[:7], "nope", *EXPERIMENT[8:]), "nope"),
        (
            "experiment-learners-empty",
            (*EXPERIMENT[:7], "", *EXPERIMENT[8:]),
            "--learners",
        ),
        ("experiment-bags", (*EXPERIMENT[:9], "nope", *EXPERIMENT[10:]), "nope"),
        ("experiment-bag", (*EXPERIMENT, "--bag", "nope"), "nope"),
        (
            "experiment-budgets-text",
            (*EXPERIMENT[:5], "x", *EXPERIMENT[6:]),
            "--budgets",
        ),
        (
            "experiment-budgets-zero",
            (*EXPERIMENT[:5], "0", *EXPERIMENT[6:]),
            "--budgets",
        ),
        (
            "experiment-budgets-empty",
            (*EXPERIMENT[:5], "", *EXPERIMENT[6:]),
            "--budgets",
        ),
        ("demo-budgets-text", (*DEMO[:4], "x", *DEMO[5:]), "--budgets"),
        ("demo-budgets-zero", (*DEMO[:4], "0,1", *DEMO[5:]), "--budgets"),
        ("demo-budgets-empty", (*DEMO[:4], ",", *DEMO[5:]), "--budgets"),
        ("demo-seed", (*DEMO, "--seed", "-1"), "--seed"),
        ("demo-learner-without-toy", (*DEMO, "--learner", "q-learning"), "--learner"),
        ("toy-learner", (*TOY, "--learner", "nope"), "nope"),
        ("calibrate-board-zero", (*CALIBRATE, "--board", "0x0"), "--board"),
        ("calibrate-board-text", (*CALIBRATE, "--board", "ax5"), "--board"),
        ("calibrate-board-three", (*CALIBRATE, "--board", "7x5x3"), "--board"),
        ("calibrate-marker-above-square", (*CALIBRATE, "--marker", "0.05"), "--marker"),
        ("calibrate-dictionary", (*CALIBRATE, "--dictionary", "nope"), "nope"),
        (
            "calibrate-camera-option",
            (*COLLECT, "--camera-option", "x"),
            "--camera-option",
        ),
        ("calibrate-camera", (*COLLECT, "--camera", "nope"), "nope"),
    ]
    names += [
        ("execute-tunnel-empty", (*EXECUTE, "--tunnel", ""), "--tunnel"),
        ("execute-ca-file-empty", (*EXECUTE, "--ca-file", ""), "--ca-file"),
        ("execute-ca-file-missing", (*EXECUTE, "--ca-file", "ca.pem"), "ca.pem"),
        ("train-ca-file-empty", (*TRAIN_REAL, "--ca-file", ""), "--ca-file"),
        ("calibrate-tunnel-empty", (*COLLECT, "--tunnel", ""), "--tunnel"),
    ]
    ray = (*EXPERIMENT, "--executor", "ray", "--address")
    names += [  # refused before Ray is imported: the same line with or without it
        ("experiment-executor", (*EXPERIMENT, "--executor", "nope"), "--executor"),
        ("experiment-address-empty", (*ray, ""), "--address"),
        ("experiment-address-no-port", (*ray, "head"), "--address='head'"),
        ("experiment-address-scheme", (*ray, "http://head:6379"), "--address"),
        ("experiment-address-port", (*ray, "head:70000"), "65535"),
        ("experiment-address-ip", (*ray, "300.1.2.3:6379"), "300.1.2.3"),
        ("experiment-address-closed", (*ray, "127.0.0.1:{port}"), "no Ray head"),
        ("experiment-address-local", (*EXPERIMENT, "--address", "a:1"), "--executor"),
        ("experiment-address-jobs", (*ray, "a:1", "--jobs", "2"), "--jobs"),
    ]  # fmt: skip
    names += [  # --colours is a mode of its own: the others are refused by name
        ("calibrate-colours-empty", ("calibrate", "--colours", ""), "--colours=''"),
        ("calibrate-colours-table", (*COLOURS, "--table"), "--table"),
        ("calibrate-colours-dir", (*COLOURS, "--dir", "cal"), "--dir"),
        ("calibrate-colours-collect", (*COLOURS, "--collect", "poses.toml"), "--collect"),
        ("calibrate-colours-cell-config", (*COLOURS, "--cell-config", "c.toml"), "--cell-config"),
        ("calibrate-colours-host", (*COLOURS, "--host", "127.0.0.1"), "--host"),
        ("calibrate-out-without-colours", (*CALIBRATE, "--out", "p.toml"), "--out"),
        ("calibrate-overlay-without-colours", (*CALIBRATE, "--overlay", "x.png"), "--overlay"),
    ]  # fmt: skip
    for name, argv, expect in names:
        files = {**GOOD_SAMPLES_FILES, **POSES} if argv[0] == "calibrate" else {}
        cases.append(Case("flag-name", name, argv, files, (expect,)))
    # --collect into a new --dir: a refused link or camera leaves no folder behind
    fresh = (*COLLECT[:2], "o/rr3", *COLLECT[3:])
    frames = ("--camera", "files", "--camera-option", "color={m}/s1_color.png")
    for name, argv, expect in (
        ("plain-ws-off-loopback", (*fresh[:-3], "10.1.2.3", *frames), "ws://10.1.2.3"),
        ("closed-port", (*fresh, *frames), "127.0.0.1"),
        ("no-camera-frames", (*fresh, *frames[:3], "color=none/*.png"), "'files'"),
        ("no-realsense-or-no-device", fresh, "'realsense'"),
    ):  # fmt: skip
        cases.append(Case("collect-dir", name, argv, dict(POSES), (expect,)))
    return cases


GOOD_SAMPLES_FILES = {
    "cal/samples.json": GOOD_SAMPLES,
    "cal/000.png": "@copy:{m}/s1_color.png",
}

PLUGIN_CONFIG = '[train]\nlearner = "{learner}"\nsteps_per_state = 1\n[train.learner_params]\n{params}\n[sim]\nobserver = "oracle"\nplanning = "skip"\n'


TABLE = ("calibrate", "--table", "--cell-config", "calib.toml", "--camera", "files")
TABLE += ("--camera-option", "color={m}/s1_color.png", "--camera-option")
TABLE += (
    "depth={m}/s1_depth.png",
    "--camera-option",
    "intrinsics={m}/s1_intrinsics.json",
)


def table_cases() -> list[Case]:
    """``calibrate --table``: its frame count and its cell config."""
    cases = [
        Case(
            "flag-number",
            f"calibrate--table--frames={v}",
            (*TABLE, "--frames", v),
            {},
            ("--frames",),
        )
        for v in ("0", "-1", "101")
    ]
    for defect, files in (
        ("not-utf8", {"c.toml": NOT_UTF8}),
        ("not-toml", {"c.toml": NOT_TOML}),
        ("missing", {}),
        ("folder", {"c.toml": "@dir"}),
    ):
        argv = (*TABLE[:3], "c.toml", *TABLE[4:])
        cases.append(
            Case(f"file:{defect}", "calibrate-table-cell", argv, files, ("c.toml",))
        )
    return cases


EVALUATE = ("evaluate", "{m}/run", "--observer", "oracle", "--planning", "skip")


def evaluate_cases() -> list[Case]:
    """``evaluate RUN_DIR`` (a trained run) with bad flags and a bad --config."""
    cases = [
        Case(
            "flag-number",
            f"evaluate{flag}={value}",
            (*EVALUATE, flag, value),
            {},
            (f"{flag}|{flag[2:]}",),
        )
        for flag, value in (
            ("--attempts", "0"),
            ("--attempts", "-1"),
            ("--attempts", "1e300"),
            ("--seed", "-1"),
            ("--port", "70000"),
        )
    ]
    cases += [
        Case(
            "flag-name",
            f"evaluate{flag}={value}",
            (*EVALUATE, flag, value),
            {},
            (expect,),
        )
        for flag, value, expect in (
            ("--bag", "nope", "nope"),
            ("--world", "nope", "nope"),
            ("--config", "", "--config"),
            ("--cell", "", "--cell"),
        )
    ]
    # evaluate runs on the run directory's own config: it takes no --config (argparse refuses it)
    cases.append(
        Case(
            "flag-name",
            "evaluate--config",
            (*EVALUATE, "--config", "c.toml"),
            {"c.toml": "[eval]\nattempts = 3\n"},
            ("c.toml",),
        )
    )
    return cases


def plugin_cases() -> list[Case]:
    """Plugin learners given keywords their factory does not take."""
    cases = []
    for learner, params in (
        ("strict-plugin", "bogus = 1"),
        ("strict-plugin", "temperature = 0.5\nwarmth = 2"),
        ("kwargs-plugin", "bogus = 1"),
    ):
        text = PLUGIN_CONFIG.format(learner=learner, params=params)
        key = params.splitlines()[-1].split()[0]
        cases.append(
            Case(
                "plugin-learner",
                f"train-{learner}-{key}",
                (*QUICK_TRAIN[:3], "--config", "c.toml"),
                {"c.toml": text},
                (key,),
                plugin=True,
            )
        )
    cases.append(
        Case(
            "plugin-learner",
            "toy-seedless-plugin",
            (*TOY, "--learner", "seedless-plugin"),
            {},
            ("seed",),
            plugin=True,
        )
    )
    cases.append(  # a factory that makes no learner: refused before the run directory
        Case(
            "plugin-learner",
            "train-number-plugin",
            (*QUICK_TRAIN, "--learner", "number-plugin"),
            {},
            ("number-plugin", "lacks", "select"),
            plugin=True,
        )
    )
    return cases
