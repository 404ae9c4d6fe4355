"""Both spec writers: parse(write(m)) == m on every bundled spec, on pgmpy's networks and on random
flat models; output is deterministic, numbers exact and unquoted, odd names quoted. Standard PyYAML
(``yaml.safe_load``, full type resolution) is the independent reader of the YAML we write."""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from oracles.networks import pgmpy_bif_networks, pgmpy_network
from iswhm_dsl import loader
from iswhm_dsl.grammar import lark_spec, yaml_spec
from iswhm_dsl.grammar.document import DMap, DScalar, DSeq
from iswhm_dsl.model import Kind, Model, Variable

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"

WRITERS = {".iswhm": lark_spec, ".yaml": yaml_spec}


def model_specs() -> list[Path]:
    """Every spec under specs/ that defines a model (module-only libraries and other YAML skipped)."""
    out = []
    for path in sorted(SPECS.rglob("*")):
        if path.suffix not in (".yaml", ".yml", ".iswhm"):
            continue
        try:
            front = lark_spec if path.suffix == ".iswhm" else yaml_spec
            doc = front.parse_doc(path.read_text(encoding="utf-8"), str(path))
        except Exception:  # not a spec at all (e.g. a scenario file): its own tests cover it
            continue
        if isinstance(doc, DMap) and ("variables" in doc or "instances" in doc):
            out.append(path)
    return out


def assert_round_trip(model: Model, ext: str) -> str:
    front = WRITERS[ext]
    text = front.write(model)
    back = loader.parse(text, "roundtrip" + ext)
    assert back == model
    assert back.name == model.name
    assert [v.description for v in back] == [v.description for v in model]
    # a fixed point: deterministic and canonical (except the "# flight rule:" comments, which come
    # from the rule source a flat re-read no longer has)
    assert _uncommented(front.write(back)) == _uncommented(text)
    assert front.write(model) == text
    return text


def _uncommented(text: str) -> str:
    return "\n".join(line for line in text.split("\n") if not line.strip().startswith("# flight rule:"))


def test_bundled_specs_exist():
    names = {p.name for p in model_specs()}
    assert {"filesystem.yaml", "filesystem.iswhm"} <= names


@pytest.mark.parametrize("ext", sorted(WRITERS))
@pytest.mark.parametrize("spec", model_specs(), ids=lambda p: str(p.relative_to(SPECS)))
def test_bundled_specs_round_trip(spec, ext):
    model = loader.load(spec)
    assert len(model) > 0
    assert_round_trip(model, ext)


SMALL_NETWORKS = ["asia", "cancer", "earthquake", "survey", "sachs", "child", "insurance", "alarm",
                  "hepar2", "win95pts"]
LARGER_NETWORKS = ["water", "hailfinder", "andes", "munin1", "pigs", "link"]


@pytest.mark.parametrize("ext", sorted(WRITERS))
@pytest.mark.parametrize("name", SMALL_NETWORKS)
def test_pgmpy_networks_round_trip(name, ext):
    assert_round_trip(loader.load(pgmpy_network(name)), ext)


@pytest.mark.slow
@pytest.mark.parametrize("ext", sorted(WRITERS))
@pytest.mark.parametrize("name", LARGER_NETWORKS)
def test_larger_pgmpy_networks_round_trip(name, ext):
    if name not in pgmpy_bif_networks():
        pytest.skip(f"pgmpy ships no {name}")
    assert_round_trip(loader.load(pgmpy_network(name)), ext)


# ---- the YAML we write, read by standard PyYAML ---------------------------------------------
def check_with_pyyaml(model: Model, text: str) -> None:
    """safe_load resolves numbers, booleans and nulls: every name must still come back a string."""
    data = yaml.safe_load(text)
    assert data["model"] == model.name
    assert list(data["variables"]) == model.names
    for var in model:
        entry = data["variables"][var.name]
        assert entry["states"] == list(var.states)
        assert entry.get("parents", []) == list(var.parents)
        assert entry.get("instance") == var.instance
        assert entry.get("clamp") == var.clamp
        assert entry.get("description", "") == var.description
        assert entry.get("deterministic", False) is var.deterministic
        assert entry.get("kind") == (var.kind.value if var.kind else None)
        rows = [entry["prior"]] if "prior" in entry else entry["cpt"]
        if isinstance(rows, dict):
            rows = list(rows.values())
        assert len(rows) == len(var.cpt)
        for row, exact in zip(rows, var.cpt):
            for value, x in zip(row, exact):
                # numbers are unquoted: PyYAML gives int/float (or a str ratio "p/q", never quoted)
                assert isinstance(value, (int, float)) or (isinstance(value, str) and "/" in value)
                assert Fraction(str(value)) == x if not isinstance(value, float) else abs(value - float(x)) < 1e-12


def test_yaml_numbers_unquoted_and_exact():
    model = Model((
        Variable("A", ("1", "true", "null", "0.5", "yes", "~"), (), ((Fraction(1, 3), Fraction(1, 7),
                 Fraction(1, 10), Fraction(1, 100000), Fraction(1, 2**20), 1 - Fraction(1, 3) - Fraction(1, 7)
                 - Fraction(1, 10) - Fraction(1, 100000) - Fraction(1, 2**20)),)),
    ), "m")
    model.check()
    text = assert_round_trip(model, ".yaml")
    doc = yaml_spec.parse_doc(text, "x.yaml")
    prior = doc.items["variables"].items["A"].items["prior"]
    assert isinstance(prior, DSeq) and not any(s.quoted for s in prior)
    assert [s.text for s in prior][:5] == ["1/3", "1/7", "0.1", "0.00001", "0.00000095367431640625"]
    states = doc.items["variables"].items["A"].items["states"]
    assert all(isinstance(s, DScalar) and s.quoted for s in states)
    check_with_pyyaml(model, text)


def test_unsafe_key_states_fall_back_to_plain_rows():
    a = Variable("A", ("x,y", "*", "default"), (), ((Fraction(1, 3),) * 3,))
    b = Variable("B", ("p", "q"), ("A",), ((1, 0), (0, 1), (Fraction(1, 2), Fraction(1, 2))))
    model = Model((a, b), "m").check()
    for ext in WRITERS:
        text = assert_round_trip(model, ext)
        cpt = WRITERS[ext].parse_doc(text, "x" + ext).items["variables"].items["B"].items["cpt"]
        assert isinstance(cpt, DSeq) and len(cpt) == 3


def test_very_long_names_use_explicit_yaml_keys():
    long_a, long_s = "A" * 1500, "s" * 1200
    a = Variable(long_a, (long_s, "t"), (), ((Fraction(1, 2), Fraction(1, 2)),), description="d" * 3000)
    b = Variable("B", ("x", "y"), (long_a,), ((1, 0), (0, 1)))
    model = Model((a, b), "m").check()
    for ext in WRITERS:
        text = assert_round_trip(model, ext)
        if ext == ".yaml":
            assert "? " in text
            check_with_pyyaml(model, text)


def test_keyed_rows_name_every_parent_configuration():
    a = Variable("A", ("on", "off"), (), ((Fraction(1, 2), Fraction(1, 2)),))
    b = Variable("B", ("x", "y"), (), ((Fraction(1, 2), Fraction(1, 2)),))
    c = Variable("C", ("u", "v"), ("A", "B"), ((1, 0), (0, 1), (Fraction(1, 4), Fraction(3, 4)), (0, 1)),
                 kind=Kind.BEHAVIOR, clamp="u", deterministic=False, instance="acc[2]")
    model = Model((a, b, c), "m").check()
    for ext in WRITERS:
        text = assert_round_trip(model, ext)
        cpt = WRITERS[ext].parse_doc(text, "x" + ext).items["variables"].items["C"].items["cpt"]
        assert isinstance(cpt, DMap) and list(cpt.items) == ["on, x", "on, y", "off, x", "off, y"]
        assert [s.text for s in cpt.items["off, x"]] == ["0.25", "0.75"]


def test_rule_variables_carry_their_rule_as_a_comment():
    model = loader.load(SPECS / "examples" / "modules_demo.yaml")
    for ext in WRITERS:
        text = WRITERS[ext].write(model)
        assert "# flight rule: if L_motor.rotation == yes then R_motor.rotation == yes (weight 0.8)" in text


def test_iswhm_writer_output_reads_well():
    model = loader.load(SPECS / "examples" / "filesystem.yaml")
    text = lark_spec.write(model)
    assert "variable SE : SENSOR { er, ok } given FS" in text
    assert "        full  : 0.3 0.7" in text
    assert 'model filesystem' in text


# ---- random flat models ----------------------------------------------------------------------
_NAME_CHARS = "abcxyzAB_019.-+/[]:#\"'*,${}%\\éΩ"
_SPECIAL = ["prior", "given", "default", "*", "true", "null", "yes", "on", "1", "0.5", "1/3", "-1", "a,b",
            "${x}", "variable", "rule", "not", "e", "inf", "nan", "#c", "//c", "[0]", "a[0].b", "\"", "'"]
names = st.one_of(st.sampled_from(_SPECIAL), st.text(st.sampled_from(_NAME_CHARS), min_size=1, max_size=6))
descriptions = st.one_of(st.just(""), st.text(st.characters(blacklist_categories=("Cc", "Cs")), max_size=12))


@st.composite
def rows(draw, card: int):
    denominator = draw(st.sampled_from([None, 10, 100, 1000]))
    if denominator is None:
        weights = draw(st.lists(st.integers(0, 9), min_size=card, max_size=card).filter(lambda w: sum(w) > 0))
        total = sum(weights)
        return tuple(Fraction(w, total) for w in weights)
    cuts = sorted(draw(st.lists(st.integers(0, denominator), min_size=card - 1, max_size=card - 1)))
    bounds = [0] + cuts + [denominator]
    return tuple(Fraction(bounds[i + 1] - bounds[i], denominator) for i in range(card))


@st.composite
def flat_models(draw):
    count = draw(st.integers(1, 5))
    var_names = draw(st.lists(names, min_size=count, max_size=count, unique=True))
    variables: list[Variable] = []
    for i, name in enumerate(var_names):
        states = tuple(draw(st.lists(names, min_size=1, max_size=3, unique=True)))
        parents = tuple(draw(st.lists(st.sampled_from(var_names[:i]), max_size=2, unique=True))) if i else ()
        n_rows = 1
        for p in parents:
            n_rows *= variables[var_names.index(p)].card
        cpt = tuple(draw(rows(len(states))) for _ in range(n_rows))
        variables.append(Variable(
            name, states, parents, cpt,
            kind=draw(st.one_of(st.none(), st.sampled_from(list(Kind)))),
            instance=draw(st.one_of(st.none(), names)),
            clamp=draw(st.one_of(st.none(), st.sampled_from(states))),
            deterministic=draw(st.booleans()),
            description=draw(descriptions)))
    return Model(tuple(variables), draw(names)).check()


def texts_only(node):
    if isinstance(node, DMap):
        return {k: texts_only(v) for k, v in node.items.items()}
    if isinstance(node, DSeq):
        return [texts_only(v) for v in node.items]
    return node.text


def number_scalars(doc: DMap):
    """Every scalar of a prior or CPT row."""
    for var in doc.items["variables"].items.values():
        table = var.items.get("prior") or var.items["cpt"]
        rows = [table] if "prior" in var.items else list(table.items.values() if isinstance(table, DMap) else table)
        for row in rows:
            yield from row.items


@settings(max_examples=200, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(flat_models())
def test_random_models_round_trip_through_both_writers(model):
    texts = {ext: assert_round_trip(model, ext) for ext in WRITERS}
    check_with_pyyaml(model, texts[".yaml"])
    # the two writers emit the same document tree, so both syntaxes really say the same thing
    docs = {ext: WRITERS[ext].parse_doc(texts[ext], "t" + ext) for ext in WRITERS}
    assert texts_only(docs[".iswhm"]) == texts_only(docs[".yaml"])
    for d in docs.values():
        assert not any(s.quoted for s in number_scalars(d))


def test_top_level_description_survives_both_writers():
    """The spec's own description is kept on the Model and written back by both writers."""
    from iswhm_dsl.loader import dumps, load, parse

    model = load(ROOT / "specs" / "examples" / "filesystem.yaml")
    assert model.description.startswith("Filesys Status")
    for ext in (".yaml", ".iswhm"):
        assert parse(dumps(model, ext), f"x{ext}").description == model.description
