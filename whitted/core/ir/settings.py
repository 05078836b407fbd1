"""The render settings a scene carries, and their checks."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .vocabulary import SHADOW_RULES, TEXTURE_FILTERS, IRError


@dataclass(frozen=True)
class Settings:
    """Render settings, all overridable from the command line."""

    width: int = 640
    height: int = 480
    max_depth: int = 5  # 1 = primary rays only; depth d allows d - 1 bounces
    samples_per_pixel: int = 1
    seed: int = 0
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)  # linear RGB
    ambient: tuple[float, float, float] = (1.0, 1.0, 1.0)  # Ia, linear RGB
    shadow_rule: str = "opaque"
    texture_filter: str = ""  # "" = each texture's own filter; or one of TEXTURE_FILTERS for all
    min_weight: float = 1e-5  # adaptive depth control: no ray whose weight (every channel) is below this is spawned
    ray_budget: int = 4096  # most rays (shadow rays aside) traced per primary sample; 0 = no limit
    adaptive_threshold: float = 0.0  # adaptive supersampling (Whitted 1980): cut a pixel whose corners differ by more; 0 = off

    def replace(self, **changes) -> "Settings":
        """A copy with the given fields changed (``None`` values are ignored)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


def validate_settings(s: Settings) -> None:
    """Raise :class:`IRError` naming the first setting that is out of range."""
    if not (isinstance(s.width, int) and isinstance(s.height, int) and s.width > 0 and s.height > 0):
        raise IRError(f"settings: resolution must be positive integers, got {s.width}x{s.height}")
    if s.width * s.height > 16384 * 16384:
        raise IRError(f"settings: resolution {s.width}x{s.height} is larger than 16384x16384")
    if not (isinstance(s.max_depth, int) and 1 <= s.max_depth <= 64):
        raise IRError(f"settings: depth must be an integer from 1 to 64, got {s.max_depth}")
    if not (isinstance(s.samples_per_pixel, int) and 1 <= s.samples_per_pixel <= 4096):
        raise IRError(f"settings: samples per pixel must be an integer from 1 to 4096, got {s.samples_per_pixel}")
    if not (isinstance(s.seed, int) and 0 <= s.seed < 2**63):
        raise IRError(f"settings: seed must be a non-negative integer, got {s.seed}")
    for name in ("background", "ambient"):
        value = getattr(s, name)
        if len(value) != 3 or not all(np.isfinite(v) and v >= 0 for v in value):
            raise IRError(f"settings: {name} must be three finite non-negative numbers, got {value}")
    if s.texture_filter not in ("",) + TEXTURE_FILTERS:
        raise IRError(f"settings: texture filter must be one of {', '.join(TEXTURE_FILTERS)}, got {s.texture_filter!r}")
    if s.shadow_rule not in SHADOW_RULES:
        raise IRError(f"settings: shadow rule must be one of {', '.join(SHADOW_RULES)}, got {s.shadow_rule!r}")
    if isinstance(s.min_weight, bool) or not (isinstance(s.min_weight, (int, float)) and 0 <= s.min_weight < 1):
        raise IRError(f"settings: min weight must be a number from 0 (no cut-off) to below 1, got {s.min_weight!r}")
    if isinstance(s.ray_budget, bool) or not (isinstance(s.ray_budget, int) and s.ray_budget >= 0):
        raise IRError(f"settings: ray budget must be a non-negative integer (0 = no limit), got {s.ray_budget!r}")
    if isinstance(s.adaptive_threshold, bool) or not (
        isinstance(s.adaptive_threshold, (int, float)) and 0 <= s.adaptive_threshold < float("inf")
    ):
        raise IRError(f"settings: adaptive threshold must be a finite number >= 0 (0 = off), got {s.adaptive_threshold!r}")
    if s.adaptive_threshold > 0 and s.samples_per_pixel != 1:
        raise IRError(
            f"settings: adaptive supersampling (threshold {s.adaptive_threshold:g}) chooses its own samples and does not "
            f"combine with {s.samples_per_pixel} samples per pixel; use 1 spp"
        )
