"""The render settings, declared once.

Every render setting is one :class:`Setting` of :data:`SETTINGS`: its name,
which is the Python API's keyword (``whitted.render(scene, spp=4)``), the
command line's option (``--spp``, ``_`` written ``-``) and the key of
``assignment.toml``; the field of :class:`Settings` that carries it in a
scene; its kind and range; its default; its meaning; its USD attribute. From
the declaration follow:

* :class:`Settings`, the settings of a :class:`~whitted.core.ir.SceneIR` (one
  field per setting the scene carries), and its checks,
  :func:`validate_settings`;
* the Python API's checks of its keyword arguments (:mod:`whitted.options`);
* the command line's options (:func:`whitted.cli.common.scene_options`);
* the settings ``assignment.toml`` accepts and their checks
  (:mod:`whitted.batch.assignment`);
* the compiler's reads of the ``RenderSettings`` prim
  (:mod:`whitted.compiler.settings`);
* the table of render settings in ``docs/python-api.md``
  (:func:`whitted.core.ir.doc.settings_markdown`, ``python tools/ir_doc.py``).

``tests/test_settings.py`` fails when one of them differs from the declaration.
Every reader words a value's rule the same way (:attr:`Setting.rule`), so a
message reads ``settings: depth must be an integer from 1 to 64, got 65`` from
the API, ``... depth: 65 must be an integer from 1 to 64`` from
``assignment.toml`` and ``/R.whitted:maxDepth = 65: must be an integer from 1
to 64`` from USD.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .vocabulary import SHADOW_RULES, TEXTURE_FILTERS, IRError

INT64_MAX = 2**63 - 1
"""The largest seed (a 64-bit signed integer): an upper bound that :attr:`Setting.rule` does not spell out."""

KINDS = ("int", "real", "colour", "choice")
"""What a setting holds: an integer, a finite real number, three linear RGB numbers, one of some names."""


@dataclass(frozen=True)
class Setting:
    """One render setting: its names, its values, its default and its meaning.

    ``minimum`` and ``maximum`` bound it inclusively, ``below`` exclusively;
    a colour's three numbers are each at least ``minimum``. ``blank``, for a
    choice, allows ``""`` besides ``choices`` and says what it means.
    ``note`` names a special value (``"0 = off"``) after the range.
    """

    name: str  # the API keyword, the command's option (--name, with - for _) and the assignment.toml key
    field: str | None  # its field of Settings; None for an option of the render the scene does not carry
    kind: str  # one of KINDS
    default: object
    label: str  # how messages name it
    help: str  # its meaning, as the command line's help says it
    minimum: float | None = None
    maximum: float | None = None
    below: float | None = None
    choices: tuple[str, ...] = ()
    blank: str | None = None
    note: str | None = None
    metavar: str | None = None  # the command line's name for the value (a colour's is R G B)
    toml: bool = True  # assignment.toml may give it
    usd: str | None = None  # its attribute on the RenderSettings prim

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"setting {self.name}: unknown kind {self.kind!r}")
        if not self.accepts(self.default):
            raise ValueError(f"setting {self.name}: its default {self.default!r} is not {self.rule}")

    @property
    def flag(self) -> str:
        """The command line's option: ``--shadow-rule``."""
        return "--" + self.name.replace("_", "-")

    @property
    def rule(self) -> str:
        """The values it accepts, in the words of every message: ``an integer from 1 to 64``."""
        if self.kind == "int":
            if self.maximum is not None and self.maximum != INT64_MAX:
                text = f"an integer from {self.minimum} to {self.maximum}"
            elif self.minimum == 0:
                text = "a non-negative integer"
            else:
                text = f"an integer >= {self.minimum}"
        elif self.kind == "real":
            if self.below is not None:
                text = f"a number from {self.minimum:g} to below {self.below:g}"
            else:
                text = f"a finite number >= {self.minimum:g}"
        elif self.kind == "colour":
            text = "three finite non-negative numbers"
        else:
            text = "one of " + ", ".join(self.choices)
            if self.blank is not None:
                text = f'"" ({self.blank}) or {text}'
        return text + (f" ({self.note})" if self.note else "")

    def accepts(self, value) -> bool:
        """Whether ``value`` is of the setting's kind and in its range (a ``bool`` is no number)."""
        if self.kind == "choice":
            return isinstance(value, str) and (value in self.choices or (self.blank is not None and value == ""))
        if self.kind == "colour":
            return isinstance(value, (tuple, list)) and len(value) == 3 and all(self._in_range(v) for v in value)
        if self.kind == "int" and not isinstance(value, int):
            return False
        return self._in_range(value)

    def _in_range(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if isinstance(value, float) and not math.isfinite(value):
            return False
        return (
            (self.minimum is None or value >= self.minimum)
            and (self.maximum is None or value <= self.maximum)
            and (self.below is None or value < self.below)
        )


MAX_RESOLUTION = 16384
"""The most pixels of an image's width and of its height (so an image has at most 16384 x 16384 pixels)."""

SETTINGS: tuple[Setting, ...] = (
    Setting("width", "width", "int", 640, "width", "image width in pixels (alone: keeps the aspect ratio)",
            minimum=1, maximum=MAX_RESOLUTION, usd="resolution"),
    Setting("height", "height", "int", 480, "height", "image height in pixels (alone: keeps the aspect ratio)",
            minimum=1, maximum=MAX_RESOLUTION, usd="resolution"),
    Setting("depth", "max_depth", "int", 5, "depth", "max recursion depth; 1 = no reflection or refraction",
            minimum=1, maximum=64, usd="whitted:maxDepth"),
    Setting("spp", "samples_per_pixel", "int", 1, "samples per pixel", "samples per pixel (stratified, jittered)",
            minimum=1, maximum=4096, usd="whitted:samplesPerPixel"),
    Setting("seed", "seed", "int", 0, "seed", "seed of the sample jitter",
            minimum=0, maximum=INT64_MAX, usd="whitted:seed"),
    Setting("background", "background", "colour", (0.0, 0.0, 0.0), "background", "linear RGB of escaped rays",
            minimum=0, toml=False, usd="whitted:backgroundColor"),
    Setting("ambient", "ambient", "colour", (1.0, 1.0, 1.0), "ambient", "ambient light Ia, linear RGB",
            minimum=0, toml=False, usd="whitted:ambientLight"),
    Setting("shadow_rule", "shadow_rule", "choice", "opaque", "shadow rule",
            "opaque: anything blocks; transmissive: occluders pass kt", choices=SHADOW_RULES, usd="whitted:shadowRule"),
    Setting("texture_filter", "texture_filter", "choice", "", "texture filter",
            "filter every texture this way (default: each texture's own)", choices=TEXTURE_FILTERS,
            blank="each texture's own"),
    Setting("min_weight", "min_weight", "real", 1e-5, "min weight",
            "adaptive depth control: spawn no ray whose weight is below W in every channel (scene default 1e-5; 0 = off)",
            minimum=0, below=1, note="0 = no cut-off", metavar="W", toml=False, usd="whitted:minWeight"),
    Setting("ray_budget", "ray_budget", "int", 4096, "ray budget",
            "stop with an error when more than N rays per sample would be traced (scene default 4096; 0 = no limit)",
            minimum=0, note="0 = no limit", metavar="N", toml=False, usd="whitted:rayBudget"),
    Setting("adaptive_threshold", "adaptive_threshold", "real", 0.0, "adaptive threshold",
            "adaptive supersampling (Whitted 1980): trace pixel corners and cut a pixel whose corners differ by more "
            "than T (sRGB-encoded, any channel) into quarters, up to 3 times; needs --spp 1 (default 0 = off)",
            minimum=0, note="0 = off", metavar="T", toml=False),
    Setting("precision", None, "choice", "float64", "precision", "floating-point precision (default float64)",
            choices=("float64", "float32")),
)
"""Every render setting, in the order of :class:`Settings`' fields and of the command line's options."""

SCENE_SETTINGS: tuple[Setting, ...] = tuple(s for s in SETTINGS if s.field is not None)
"""The settings a scene carries (the fields of :class:`Settings`), in their order."""

BY_NAME: dict[str, Setting] = {s.name: s for s in SETTINGS}
"""Each setting by its name (``"spp"``)."""

_PYTHON_TYPES = {"int": int, "real": float, "colour": tuple[float, float, float], "choice": str}


def _replace(self, **changes):
    """A copy with the given fields changed (``None`` values are ignored)."""
    return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


Settings = dataclasses.make_dataclass(
    "Settings",
    [(s.field, _PYTHON_TYPES[s.kind], dataclasses.field(default=s.default)) for s in SCENE_SETTINGS],
    frozen=True,
    namespace={
        "__module__": __name__,
        "__doc__": "Render settings, all overridable from the command line: one field per entry of SCENE_SETTINGS.",
        "replace": _replace,
    },
)


def validate_settings(s: Settings) -> None:
    """Raise :class:`IRError` naming the first setting that is out of range."""
    for setting in SCENE_SETTINGS:
        value = getattr(s, setting.field)
        if not setting.accepts(value):
            raise IRError(f"settings: {setting.label} must be {setting.rule}, got {value!r}")
    if s.adaptive_threshold > 0 and s.samples_per_pixel != 1:
        raise IRError(
            f"settings: adaptive supersampling (threshold {s.adaptive_threshold:g}) chooses its own samples and does not "
            f"combine with {s.samples_per_pixel} samples per pixel; use 1 spp"
        )
