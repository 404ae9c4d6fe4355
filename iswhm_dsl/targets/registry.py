"""The numeric targets by CLI name: q15, q31 (and qW@F, e.g. q31@30: the q31 word, 30 fractional bits),
float32, bfp32. A new target is its module plus one line here."""
from __future__ import annotations

from iswhm_dsl.targets.base import Target
from iswhm_dsl.targets.bfp32 import BfpTarget
from iswhm_dsl.targets.float32 import Float32Target
from iswhm_dsl.targets.q import FixedTarget

TARGETS = {            # CLI name -> the target's class (its ``named`` builds it from the name)
    "q15": FixedTarget,
    "q31": FixedTarget,
    "float32": Float32Target,
    "bfp32": BfpTarget,
}
TARGET_NAMES = tuple(TARGETS)


def get_target(name: str) -> Target:
    """Target for a CLI name: q15, q31, float32, bfp32, or qW@F (q15@14, q31@30)."""
    text = name.strip().lower()
    base, _, frac = text.partition("@")
    cls = TARGETS.get(base)
    if frac and not (cls is not None and cls.parameterised):
        raise ValueError(f"{base} takes no fractional-bit parameter")
    if cls is None or (text != base and not cls.parameterised):
        raise ValueError(f"unknown target {name!r} (choose from {', '.join(TARGET_NAMES)}, or q15@F / q31@F)")
    return cls.named(base, frac, name)
