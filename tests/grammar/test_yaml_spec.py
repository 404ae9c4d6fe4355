"""The YAML front-end: document tree shape, kept texts and positions, limits, one error boundary."""
from __future__ import annotations

import pytest

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.grammar import yaml_spec
from iswhm_dsl.grammar.document import DMap, DScalar, DSeq


def test_scalars_keep_their_text_quotes_and_1_based_positions():
    doc = yaml_spec.parse_doc("a: 0.10\nb:\n  - 1e-5\n  - '0.5'\n  - !!str 3\n  - yes\nc: |\n  text\n", "d.yaml")
    a = doc.items["a"]
    assert isinstance(a, DScalar) and a.text == "0.10" and not a.quoted
    assert (a.span.line, a.span.col) == (1, 4)
    assert doc.key_span("b").line == 2 and doc.key_span("b").col == 1
    b = doc.items["b"]
    assert isinstance(b, DSeq)
    assert [(x.text, x.quoted) for x in b] == [("1e-5", False), ("0.5", True), ("3", True), ("yes", False)]
    assert (b.items[1].span.line, b.items[1].span.col) == (4, 5)
    assert doc.items["c"].quoted and doc.items["c"].text == "text\n"


def test_key_order_is_kept_and_non_string_scalar_keys_become_text():
    doc = yaml_spec.parse_doc("z: 1\n1: a\ntrue: b\n0.5: c\na: 2\n", "k.yaml")
    assert list(doc.items) == ["z", "1", "true", "0.5", "a"]


def test_null_and_complex_keys_are_errors():
    for text, col in (("~: 1\n", 1), ("? [a]\n: 1\n", 3), ("? {a: 1}\n: 1\n", 3)):
        with pytest.raises(IswhmError) as info:
            yaml_spec.parse_doc(text, "k.yaml")
        assert info.value.code == "E102" and (info.value.span.line, info.value.span.col) == (1, col)


def test_duplicate_keys_everywhere_are_errors():
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("a:\n  b: 1\n  c: 2\n  b: 3\n", "d.yaml")
    assert info.value.code == "E105" and (info.value.span.line, info.value.span.col) == (4, 3)
    assert "first at line 2" in str(info.value)
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("{a: 1, a: 2}\n", "d.yaml")
    assert info.value.code == "E105" and info.value.span.col == 8


def test_aliases_expand_to_equal_trees():
    doc = yaml_spec.parse_doc("x: &r [0.5, 0.5]\ny: *r\n", "a.yaml")
    assert [s.text for s in doc.items["y"]] == ["0.5", "0.5"]
    assert doc.items["y"] is not doc.items["x"]


def test_nothing_is_ever_constructed():
    for tag in ("!!python/object/apply:os.system ['true']", "!!python/name:os.system", "!custom x",
                "!!binary aGk="):
        with pytest.raises(IswhmError) as info:
            yaml_spec.parse_doc(f"a: {tag}\n", "t.yaml")
        assert info.value.code == "E102" and "tag" in str(info.value)


def test_limits(monkeypatch):
    monkeypatch.setattr(yaml_spec, "MAX_BYTES", 100)
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("a: " + "x" * 200 + "\n", "big.yaml")
    assert info.value.code == "E101"
    monkeypatch.setattr(yaml_spec, "MAX_BYTES", 10**6)
    monkeypatch.setattr(yaml_spec, "MAX_ALIASES", 5)
    text = "a: &a 1\nb: [" + ", ".join(["*a"] * 6) + "]\n"
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc(text, "al.yaml")
    assert info.value.code == "E101" and info.value.span.line == 2
    assert info.value.span.col == text.split("\n")[1].rindex("*a") + 1
    monkeypatch.setattr(yaml_spec, "MAX_ALIASES", 100)
    monkeypatch.setattr(yaml_spec, "MAX_NODES", 50)
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]\nb: [*a, *a, *a, *a, *a, *a]\n", "n.yaml")
    assert info.value.code == "E101" and info.value.span.line == 2


def test_deep_nesting_in_block_style_is_a_limit_not_a_crash():
    text = "".join("  " * i + f"k{i}:\n" for i in range(300)) + "  " * 300 + "v\n"
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc(text, "deep.yaml")
    assert info.value.code == "E101"


def test_syntax_errors_at_end_of_file_and_in_the_middle():
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("a: [1, 2\n", "e.yaml")
    assert info.value.code == "E100" and info.value.span.line == 2
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("a: 1\nb: 'unterminated\nc: 3\n", "e.yaml")
    assert info.value.code == "E100" and info.value.span.line >= 2
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc("a: *nowhere\n", "e.yaml")
    assert info.value.code == "E100" and (info.value.span.line, info.value.span.col) == (1, 4)


def test_empty_document_is_an_empty_mapping_and_an_empty_spec_is_an_error():
    doc = yaml_spec.parse_doc("", "e.yaml")
    assert isinstance(doc, DMap) and doc.items == {}
    with pytest.raises(IswhmError) as info:
        loader.parse("# only a comment\n", "e.yaml")
    assert info.value.code == "E104"


def test_write_delegates_to_the_yaml_writer():
    writer = pytest.importorskip("iswhm_dsl.grammar.yaml_writer")
    m = loader.parse("variables:\n  A: {states: [a, b], prior: [0.25, 0.75]}\n", "w.yaml")
    assert yaml_spec.write(m) == writer.write(m)
