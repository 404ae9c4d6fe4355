"""docs/api.md's examples run as doctests (every ```pycon block, in order, one namespace, from the
repository root). The oracle is the expected output written in the document; a block that no longer
matches fails here, so the documented API cannot drift from the code."""
from __future__ import annotations

import doctest
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "api.md"


def _blocks(text: str) -> list[str]:
    return re.findall(r"^```pycon\n(.*?)^```", text, re.S | re.M)


def test_api_doc_has_examples_for_every_documented_step():
    text = DOC.read_text()
    code = "\n".join(_blocks(text))
    for call in ("iswhm_dsl.load(", "iswhm_dsl.check(", "iswhm_dsl.compile(", ".query(", "mpe=True", ".query_batch(",
                 "iswhm_dsl.verify_model(", "iswhm_dsl.build_release(", "iswhm_dsl.replay("):
        assert call in code, call


def test_api_doc_examples_run(monkeypatch):
    monkeypatch.chdir(ROOT)
    text = "\n".join(_blocks(DOC.read_text()))
    parser = doctest.DocTestParser()
    test = parser.get_doctest(text, {}, "docs/api.md", str(DOC), 0)
    assert len(test.examples) > 20
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out: list[str] = []
    runner.run(test, out=out.append)
    failed, attempted = runner.summarize(verbose=False)
    assert failed == 0, "".join(out)
    assert attempted > 20            # the optional pgmpy/pyAgrum lines are the only skipped ones
