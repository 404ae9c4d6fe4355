"""docs/spec-format.md says what the elaborator does: its examples load and give the stated numbers."""
from __future__ import annotations

import itertools
import re
from fractions import Fraction as F
from pathlib import Path

import pytest

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "spec-format.md"


def _blocks() -> list[str]:
    return re.findall(r"```yaml\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def test_first_example_is_the_real_figure_1_file():
    assert _blocks()[0] == (ROOT / "specs" / "examples" / "filesystem.yaml").read_text(encoding="utf-8")


def test_keyed_cpt_example_gives_the_documented_rows():
    block = next(b for b in _blocks() if '"stop, *, heavy"' in b)
    m = loader.parse(block, "doc.yaml")
    table = {("fwd", "ok", "light"): "0.99", ("fwd", "ok", "heavy"): "0.90", ("fwd", "broken", "light"): "0.01",
             ("fwd", "broken", "heavy"): "0.01", ("stop", "ok", "light"): "0.02", ("stop", "ok", "heavy"): "0.05",
             ("stop", "broken", "light"): "0.01", ("stop", "broken", "heavy"): "0.05"}
    configs = itertools.product(["fwd", "stop"], ["ok", "broken"], ["light", "heavy"])
    assert m["Moving"].cpt == tuple((F(table[c]), 1 - F(table[c])) for c in configs)
    # the overlap the text describes
    with pytest.raises(IswhmError) as info:
        loader.parse(block.replace('      default:', '      "fwd, *, heavy": [0.5, 0.5]\n      default:'), "d.yaml")
    assert info.value.code == "E159" and "(fwd, ok, heavy)" in str(info.value)
    settled = block.replace('      default:', '      "fwd, *, heavy": [0.5, 0.5]\n'
                            '      "fwd, ok, heavy": [0.8, 0.2]\n      default:')
    assert loader.parse(settled, "d.yaml")["Moving"].cpt[1] == (F(4, 5), F(1, 5))


def test_worked_flight_rule_example_numbers():
    block = next(b for b in _blocks() if "touch_means_near" in b and "Touch:" in b)
    m = loader.parse(block, "doc.yaml")
    rule = m["rule.touch_means_near"]
    assert rule.cpt == ((1, 0), (F(1, 10), F(9, 10)), (1, 0), (1, 0))
    joint = {}
    for i, (t, s) in enumerate(itertools.product(["pressed", "free"], ["near", "far"])):
        p = m["Touch"].cpt[0][m["Touch"].state_index(t)] * m["Sonar"].cpt[0][m["Sonar"].state_index(s)]
        joint[(t, s)] = p * rule.cpt[i][0]
    total = sum(joint.values())
    assert total == F("0.928")
    pressed = joint[("pressed", "near")] + joint[("pressed", "far")]
    assert pressed == F("0.028")
    assert joint[("pressed", "near")] / pressed == F(5, 7)


def test_python_example_runs(monkeypatch):
    import doctest

    text = DOC.read_text(encoding="utf-8")
    block = re.search(r"```python\n(.*?)```", text, flags=re.S).group(1)
    monkeypatch.chdir(ROOT)
    test = doctest.DocTestParser().get_doctest(block, {}, "spec-format.md", str(DOC), 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.failures == 0 and runner.tries >= 3
