"""The spec-level ``telemetry_bits``: both syntaxes, writers, range errors, and its use by ``iswhm tables``."""
import pytest

from iswhm_dsl import loader
from iswhm_dsl.release.build import telemetry_bits_of
from iswhm_dsl.errors import IswhmError

YAML = """model: tiny
telemetry_bits: {bits}
variables:
  H: {{kind: HEALTH, states: [ok, bad], prior: [0.9, 0.1]}}
  S: {{kind: SENSOR, states: [lo, hi], parents: [H], cpt: {{ok: [0.8, 0.2], bad: [0.3, 0.7]}}}}
"""

ISWHM = """model tiny
telemetry_bits {bits}
variable H : HEALTH {{ ok, bad }}
    prior [0.9, 0.1]
variable S : SENSOR {{ lo, hi }} given H
    cpt {{
        ok  : 0.8 0.2
        bad : 0.3 0.7
    }}
"""


def _load(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return loader.load(str(path))


def test_yaml_and_iswhm_declare_the_same_bits(tmp_path):
    a = _load(tmp_path, "a.yaml", YAML.format(bits=5))
    b = _load(tmp_path, "b.iswhm", ISWHM.format(bits=5))
    assert a.telemetry_bits == b.telemetry_bits == 5
    assert telemetry_bits_of(a, None) == 5
    assert telemetry_bits_of(a, 12) == 12          # the command-line option wins


def test_undeclared_means_the_default(tmp_path):
    text = YAML.format(bits=1).replace("telemetry_bits: 1\n", "")
    model = _load(tmp_path, "a.yaml", text)
    assert model.telemetry_bits is None
    assert telemetry_bits_of(model, None) == 8


@pytest.mark.parametrize("ext", [".yaml", ".iswhm"])
def test_writers_keep_the_bits(tmp_path, ext):
    model = _load(tmp_path, "a.yaml", YAML.format(bits=11))
    again = _load(tmp_path, "again" + ext, loader.dumps(model, ext))
    assert again.telemetry_bits == 11 and again == model


@pytest.mark.parametrize("bits", ["0", "17", "2.5", "-3"])
def test_out_of_range_is_a_located_error(tmp_path, bits):
    with pytest.raises(IswhmError) as info:
        _load(tmp_path, "a.yaml", YAML.format(bits=bits))
    diag = info.value.diagnostics[0]
    assert diag.code == "E102" and diag.span.line == 2 and "telemetry_bits" in diag.message


def test_iswhm_out_of_range_is_located(tmp_path):
    with pytest.raises(IswhmError) as info:
        _load(tmp_path, "a.iswhm", ISWHM.format(bits=40))
    diag = info.value.diagnostics[0]
    assert diag.code == "E102" and diag.span.line == 2


def test_the_rover_declares_its_packet_width():
    from iswhm_dsl.bundled import ROVER_SPEC
    assert loader.load(str(ROVER_SPEC)).telemetry_bits == 8


def test_tables_use_the_declared_bits(tmp_path):
    import json

    from iswhm_dsl.cli import main

    spec = tmp_path / "tiny.yaml"
    spec.write_text(YAML.format(bits=5))
    assert main(["tables", str(spec), "--target", "bfp32", "-o", str(tmp_path / "out")]) == 0
    cert = json.loads((tmp_path / "out" / "tiny.cert.json").read_text())
    assert cert["telemetry"]["bits"] == 5
    assert main(["tables", str(spec), "--target", "bfp32", "--telemetry-bits", "3", "-o", str(tmp_path / "o3")]) == 0
    assert json.loads((tmp_path / "o3" / "tiny.cert.json").read_text())["telemetry"]["bits"] == 3
