"""Seeded byte-level mutations of a text, for the importers' never-a-traceback tests."""
from __future__ import annotations

import random
from typing import Iterator

PALETTE = list('{}()[];,|"/*%=<>!-?\n\r\t .0123456789eE+abc\\') + ["\x00", "\u00e9", "\u00b2", "\ufeff"]


def mutants(text: str, seed: int, count: int) -> Iterator[str]:
    """``count`` variants of ``text``, each with 1-4 replaced, inserted, deleted or duplicated spans."""
    rng = random.Random(seed)
    for _ in range(count):
        chars = list(text)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(chars))
            op = rng.random()
            if op < 0.4:
                chars[i] = rng.choice(PALETTE)
            elif op < 0.7:
                chars.insert(i, rng.choice(PALETTE))
            elif op < 0.9:
                del chars[i]
            else:
                j = rng.randrange(len(chars))
                chars[i:i] = chars[j:j + rng.randint(1, 20)]
        yield "".join(chars)
