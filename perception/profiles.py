"""Bag profiles: the thresholds and maxima of the paper's Table 5, per bag, in m^2.

The state classifier (Eq. 1) compares areas against A_th
(``area_threshold_m2``) and A_oth (``opening_threshold_m2``); the rewards
(Eq. 6) divide by A_bmax and A_omax. Areas are square metres on the table
plane, so a profile holds for any camera: each frame converts them to its own
pixels (:meth:`BagProfile.pixels`, :mod:`perception.metric`). Table 5's pixel
figures were converted once with the paper's camera geometry
(:data:`perception.metric.PAPER_PX_PER_M2`); the ``*_px`` properties give them
back. Users add their own bags as TOML files with the same keys (``*_m2``, or
``*_px`` with the ``reference_px_per_m2`` they were measured at).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from perception.metric import PAPER_PX_PER_M2
from perception.settings_io import from_mapping, read_toml, to_mapping
from plugins.checks import check_table, expect_number
from plugins.errors import ConfigError, InvalidValueError, UnknownNameError

#: Largest area accepted in pixels (a 16k x 16k frame), and table-plane density.
MAX_AREA_PX = 2.7e8
MAX_PX_PER_M2 = 1e12

#: The four areas of a profile (m^2 field names).
AREA_KEYS = (
    "area_threshold_m2",
    "opening_threshold_m2",
    "bag_area_max_m2",
    "opening_area_max_m2",
)
#: A table-plane area above this is surely a pixel count passed as m^2.
_MAX_AREA_M2 = 4.0


@dataclass(frozen=True)
class ProfilePixels:
    """A profile's four areas in one frame's pixels."""

    area_threshold_px: float
    opening_threshold_px: float
    bag_area_max_px: float
    opening_area_max_px: float


@dataclass(frozen=True)
class BagProfile:
    """One bag's geometry and the area thresholds tuned for it (Table 5), in m^2.

    Attributes:
        name: The name users pick it by ("bag1").
        area_threshold_m2: A_th: above it the bag counts as unfolded.
        opening_threshold_m2: A_oth: above it the opening is large enough.
        bag_area_max_m2: A_bmax: the bag's area when fully unfolded.
        opening_area_max_m2: A_omax: the largest opening area reached.
        opening_length_m: Length of the opening's rim, metres.
        width_m: Width of the bag, metres.
        material: Fabric ("cotton", "polyester").
        label_count: Number of green labels sewn around the opening, if known
            (only used to say "3 of 6 labels seen" in reasons).
    """

    name: str
    area_threshold_m2: float
    opening_threshold_m2: float
    bag_area_max_m2: float
    opening_area_max_m2: float
    opening_length_m: float = 0.0
    width_m: float = 0.0
    material: str = ""
    label_count: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InvalidValueError("name", self.name, "a non-empty bag name")
        for key in (*AREA_KEYS, "opening_length_m", "width_m"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidValueError(key, value, "a number")
            value = float(value)
            if not math.isfinite(value) or value < 0:
                raise InvalidValueError(key, value, "a finite number >= 0")
            object.__setattr__(self, key, value)
        for key in AREA_KEYS:
            if getattr(self, key) > _MAX_AREA_M2:
                raise InvalidValueError(
                    key,
                    getattr(self, key),
                    f"an area in m^2 on the table (at most {_MAX_AREA_M2}); pixel "
                    "figures go through BagProfile.from_pixels or the *_px keys",
                )
        for key in ("bag_area_max_m2", "opening_area_max_m2"):
            if getattr(self, key) <= 0:
                raise InvalidValueError(key, getattr(self, key), "a maximum area > 0")
        if self.area_threshold_m2 >= self.bag_area_max_m2:
            raise InvalidValueError(
                "area_threshold_m2",
                self.area_threshold_m2,
                f"less than bag_area_max_m2={self.bag_area_max_m2}",
            )
        if self.opening_threshold_m2 >= self.opening_area_max_m2:
            raise InvalidValueError(
                "opening_threshold_m2",
                self.opening_threshold_m2,
                f"less than opening_area_max_m2={self.opening_area_max_m2}",
            )
        if self.label_count is not None and (
            isinstance(self.label_count, bool) or self.label_count < 1
        ):
            raise InvalidValueError("label_count", self.label_count, "an integer >= 1")

    @classmethod
    def from_pixels(
        cls,
        name: str,
        area_threshold_px: float,
        opening_threshold_px: float,
        bag_area_max_px: float,
        opening_area_max_px: float,
        *args: Any,
        px_per_m2: float = PAPER_PX_PER_M2,
        **kwargs: Any,
    ) -> BagProfile:
        """A profile from pixel areas measured at ``px_per_m2`` (default: the paper's)."""
        if not (math.isfinite(px_per_m2) and px_per_m2 > 0):
            raise InvalidValueError("px_per_m2", px_per_m2, "a density > 0 px/m^2")
        values = []
        for key, value in zip(
            (
                "area_threshold_px",
                "opening_threshold_px",
                "bag_area_max_px",
                "opening_area_max_px",
            ),
            (
                area_threshold_px,
                opening_threshold_px,
                bag_area_max_px,
                opening_area_max_px,
            ),
            strict=True,
        ):
            expect_number(
                key, value, 0.0, MAX_AREA_PX, low_open=True, what="an area in pixels"
            )
            values.append(float(value) / px_per_m2)
        return cls(name, *values, *args, **kwargs)

    def pixels(self, px_per_m2: float) -> ProfilePixels:
        """The four areas in the pixels of a frame with ``px_per_m2`` on the table."""
        if not (math.isfinite(px_per_m2) and px_per_m2 > 0):
            raise InvalidValueError("px_per_m2", px_per_m2, "a density > 0 px/m^2")
        return ProfilePixels(*(getattr(self, k) * px_per_m2 for k in AREA_KEYS))

    # The paper's pixels (its camera geometry), for code that works in them.
    @property
    def area_threshold_px(self) -> float:
        """A_th in the paper's pixels (``PAPER_PX_PER_M2``)."""
        return self.area_threshold_m2 * PAPER_PX_PER_M2

    @property
    def opening_threshold_px(self) -> float:
        """A_oth in the paper's pixels."""
        return self.opening_threshold_m2 * PAPER_PX_PER_M2

    @property
    def bag_area_max_px(self) -> float:
        """A_bmax in the paper's pixels."""
        return self.bag_area_max_m2 * PAPER_PX_PER_M2

    @property
    def opening_area_max_px(self) -> float:
        """A_omax in the paper's pixels."""
        return self.opening_area_max_m2 * PAPER_PX_PER_M2

    def scaled(self, area_factor: float, name: str | None = None) -> BagProfile:
        """The same bag with every area ``area_factor`` times larger."""
        if not area_factor > 0:
            raise InvalidValueError("area_factor", area_factor, "a factor > 0")
        return BagProfile(
            name or self.name,
            *(getattr(self, k) * area_factor for k in AREA_KEYS),
            self.opening_length_m,
            self.width_m,
            self.material,
            self.label_count,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict (areas in m^2)."""
        return to_mapping(self)  # an unset label_count is left out

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> BagProfile:
        """Build from a table of the field names; a broken value is a ConfigError.

        Areas may be given as ``*_px`` instead of ``*_m2``, measured at
        ``reference_px_per_m2`` (default: the paper's camera).
        """
        data = dict(data)
        try:
            density = expect_number(
                "reference_px_per_m2",
                data.pop("reference_px_per_m2", PAPER_PX_PER_M2),
                0.0,
                MAX_PX_PER_M2,
                low_open=True,
                what="a density in px/m^2",
            )
            for key in AREA_KEYS:
                px_key = key.replace("_m2", "_px")
                if px_key in data:
                    if key in data:
                        raise InvalidValueError(
                            px_key, data[px_key], f"either {key} or {px_key}"
                        )
                    # judged as the user wrote it, in pixels, before converting
                    value = expect_number(
                        px_key,
                        data.pop(px_key),
                        0.0,
                        MAX_AREA_PX,
                        low_open=True,
                        what="an area in pixels",
                    )
                    data[key] = float(value) / float(density)
            return from_mapping(cls, data, source)
        except InvalidValueError as exc:
            raise ConfigError(source, str(exc), exc.name) from exc

    @classmethod
    def from_toml(cls, path: str | Path) -> BagProfile:
        """Read a bag profile from ``[bag]`` (or the top level) of a TOML file."""
        data = read_toml(path)
        table = check_table(str(path), "bag", data.get("bag", data))
        if "name" not in table:
            table = {**table, "name": Path(path).stem}
        return cls.from_dict(table, source=str(path))


# The paper's Table 5: pixels of its 640x480 frames, converted once with its
# camera geometry (PAPER_PX_PER_M2, perception.metric).
BAG1 = BagProfile.from_pixels("bag1", 25000, 150, 34000, 3900, 0.30, 0.35, "cotton")
BAG2 = BagProfile.from_pixels("bag2", 18000, 50, 28000, 3200, 0.25, 0.25, "polyester")
BAG3 = BagProfile.from_pixels("bag3", 25000, 150, 34000, 3900, 0.33, 0.26, "cotton")

BUILTIN_PROFILES: dict[str, BagProfile] = {p.name: p for p in (BAG1, BAG2, BAG3)}


def names_a_profile(name_or_path: str) -> bool:
    """Whether ``name_or_path`` is a built-in profile's name or a profile file's path.

    The rule :func:`load_profile` applies, without reading the file: settings
    check it when they are loaded, so an unknown name is named with its key.
    """
    path = Path(name_or_path)
    return (
        name_or_path in BUILTIN_PROFILES
        or path.suffix.lower() == ".toml"
        or path.exists()
    )


def load_profile(name_or_path: str | Path) -> BagProfile:
    """A built-in profile by name ("bag1"), or one read from a TOML file.

    Raises:
        UnknownNameError: for a name that is neither built in nor a file.
        ConfigError: for a TOML file that is missing keys or broken.
    """
    text = str(name_or_path)
    if text in BUILTIN_PROFILES:
        return BUILTIN_PROFILES[text]
    path = Path(text)
    if path.suffix.lower() == ".toml" or path.exists():
        return BagProfile.from_toml(path)
    raise UnknownNameError("bag profile", text, BUILTIN_PROFILES)
