"""A certificate that is not one gives ISW703 (a finding naming the field), exit 1 — never a traceback.
Oracle: the malformed documents are written by hand here."""
from __future__ import annotations

import json
import os

import pytest

from release_helpers import codes, edit_cert, verify_tables


def test_telemetry_bits_not_a_number(copy, capsys):
    spec, d = copy
    edit_cert(d, lambda doc: doc["telemetry"].__setitem__("bits", "x"))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW703" in codes(found) or "ISW709" in codes(found)
    assert any("telemetry" in f["message"] for f in found)


@pytest.mark.parametrize("field,value", [("floor_raw", [1]), ("options", {"target": 5}),
                                         ("options", {"telemetry_bits": 99}), ("options", {"derivatives": "some"}),
                                         ("options", {"bounds_search": -1}), ("options", {"target_error": "abc"}),
                                         ("options", "q31"), ("model", None)])
def test_wrongly_typed_fields(copy, capsys, field, value):
    spec, d = copy

    def put(doc):
        if isinstance(value, dict) and isinstance(doc.get(field), dict):
            doc[field].update(value)
        else:
            doc[field] = value
    edit_cert(d, put)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert codes(found) & {"ISW703", "ISW709"}, found
    assert any(field in f["message"] for f in found), found


def test_deeply_nested_json(copy, capsys):
    spec, d = copy
    (d / "pump.cert.json").write_text("[" * 100_000 + "]" * 100_000)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW703" in codes(found)


def test_not_json(copy, capsys):
    spec, d = copy
    (d / "pump.cert.json").write_bytes(b"\xff\xfe{")
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW703" in codes(found)


def test_certificate_symlink_to_dev_zero(copy, capsys):
    spec, d = copy
    (d / "pump.cert.json").unlink()
    os.symlink("/dev/zero", d / "pump.cert.json")
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert codes(found) & {"ISW712", "ISW703"}


def test_hand_edit_without_rehash(copy, capsys):
    spec, d = copy
    path = d / "pump.cert.json"
    path.write_text(path.read_text().replace('"verified": true', '"verified": false'))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW703" in codes(found)
    assert not any("seal" in f["message"] for f in found)
