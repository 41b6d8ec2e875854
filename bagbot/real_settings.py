"""The ``[real]`` settings: the real cell's camera, arm driver, gripper and cell config."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any

from bagbot.sim.settings import unknown_bag
from perception.profiles import BUILTIN_PROFILES, names_a_profile
from plugins.checks import Section, check_number, kept_absolute
from plugins.errors import ConfigError

#: The options of the "files" camera that name files, kept absolute.
FILES_CAMERA_PATHS = ("color", "depth", "intrinsics")


@dataclasses.dataclass(frozen=True)
class RealSettings(Section, Mapping[str, Any]):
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
        tunnel: ``USER@ROBOT_PC[:PORT]``: the arm's SSH tunnel ("": none).
        ca_file: CA file of the arm's wss:// link ("": none).
        insecure: Plain ws:// / Modbus TCP to a non-loopback host was allowed
            (``--insecure``); recorded so the run config says the link was insecure.
            Key paths and passphrases are never fields here (docs/security.md).
        accept_table_mismatch: Start although the measured table is not the
            cell's ``table_z_m`` (the ``--accept-table-mismatch`` flag).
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
    tunnel: str = ""
    ca_file: str = ""
    insecure: bool = False
    accept_table_mismatch: bool = False

    def __post_init__(self) -> None:
        src = "real settings"
        for name in ("camera", "driver", "gripper"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise ConfigError(
                    src, f"{value!r} is not a registry name", key=f"real.{name}"
                )
        for name in ("host", "gripper_port", "cell_config", "bag", "tunnel", "ca_file"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(
                    src, f"{getattr(self, name)!r} is not a string", key=f"real.{name}"
                )
        if self.bag and not names_a_profile(self.bag):
            raise ConfigError(src, unknown_bag(self.bag), key="real.bag")
        check_number(src, "real.port", self.port, 0, 65535, True)
        if self.tunnel:
            from motion.drivers.link import parse_tunnel

            parse_tunnel(self.tunnel)  # a password in it is refused, never echoed
        for name in ("yes", "insecure", "accept_table_mismatch"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    src,
                    f"{getattr(self, name)!r} is not true/false",
                    key=f"real.{name}",
                )
        if not isinstance(self.camera_options, Mapping):
            raise ConfigError(src, "must be a table", key="real.camera_options")
        options = dict(self.camera_options)
        if self.camera == "files":  # its image and intrinsics paths (globs too)
            for key in FILES_CAMERA_PATHS:
                if isinstance(options.get(key), str):
                    options[key] = kept_absolute(options[key])
        object.__setattr__(self, "camera_options", options)
        # the files a run starts with are the ones its resume reads, from any folder
        for name in ("cell_config", "ca_file"):
            object.__setattr__(self, name, kept_absolute(getattr(self, name)))
        if self.bag not in BUILTIN_PROFILES:
            object.__setattr__(self, "bag", kept_absolute(self.bag))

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
