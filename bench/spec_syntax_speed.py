"""Parse and write speed of the two spec syntaxes (.iswhm via lark, YAML via PyYAML's composer).

Run: python bench/spec_syntax_speed.py [network ...]   (default: the rover spec and a few of
pgmpy's example networks). Prints one row per model and syntax: text size, parse_doc time (text ->
document tree), elaborate time (tree -> Model) and write time, best of three runs.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from oracles.networks import pgmpy_models_dir  # noqa: E402
from iswhm_dsl import loader  # noqa: E402
from iswhm_dsl.grammar import lark_spec, yaml_spec  # noqa: E402
from iswhm_dsl.grammar.elaborate.passes import elaborate  # noqa: E402

DEFAULT = ["asia", "alarm", "hepar2", "win95pts", "water", "munin1"]


def best(fn, runs: int = 3) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def models(names: list[str]):
    yield "rover", loader.load(ROOT / "specs" / "rover" / "rover.yaml")
    d = pgmpy_models_dir()
    for name in names:
        path = d / f"{name}.bif.gz" if d else None
        if path is not None and path.exists():
            yield name, loader.load(path)


def main(argv: list[str]) -> int:
    lark_spec.parser()  # build the LALR tables outside the timings
    print(f"{'model':<10} {'syntax':<6} {'vars':>5} {'KiB':>8} {'parse_doc s':>12} {'KiB/s':>8} "
          f"{'elaborate s':>12} {'write s':>9}")
    for name, model in models(argv or DEFAULT):
        for ext, front in ((".iswhm", lark_spec), (".yaml", yaml_spec)):
            t_write, text = best(lambda: front.write(model))
            t_doc, doc = best(lambda: front.parse_doc(text, "bench" + ext))
            t_elab, back = best(lambda: elaborate(doc, "bench" + ext), runs=1)
            assert back == model, f"{name}{ext} does not round-trip"
            kib = len(text.encode()) / 1024
            print(f"{name:<10} {ext[1:]:<6} {len(model):>5} {kib:>8.1f} {t_doc:>12.3f} {kib / t_doc:>8.0f} "
                  f"{t_elab:>12.3f} {t_write:>9.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
