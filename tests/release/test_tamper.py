"""`iswhm verify --tables` under attack (issue 12 §1): every tampering an attacker with write access to DIR
can do after the build — including recomputing the certificate's integrity hash — is a finding and exit 1;
an unreadable certificate is a finding, never a traceback; an untouched release passes.

Oracle: the edits are made by hand here (independent of the code under test), and the expected file of
each edit is named."""
from __future__ import annotations

import os
import re
import shutil

from iswhm_dsl.codegen import certificate
from release_helpers import codes, edit_cert, verify_tables


def named(findings, name: str) -> bool:
    return any(name in f["message"] or f["location"].get("path", "").endswith(name) for f in findings)


def test_untouched_release_passes(copy, capsys):
    spec, d = copy
    status, found = verify_tables(spec, d, capsys)
    assert status == 0, found
    assert codes(found) == {"ISW700"}
    assert "seal" not in found[0]["message"]


def test_prefix_naming_a_missing_file(copy, capsys):
    spec, d = copy
    edit_cert(d, lambda doc: doc["model"].__setitem__("c_prefix", "nothing_here"))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert named(found, "model.c_prefix")


def test_decoy_tables_are_not_what_is_checked(copy, capsys):
    spec, d = copy
    shutil.copy(d / "pump_tables.c", d / "decoy_tables.c")
    path = d / "pump_tables.c"
    text = path.read_text()
    start = text.index("_param[")
    body = text.index("{", start) + 1
    m = list(re.finditer(r"(\d+)u", text[body:]))[2]
    a, b = body + m.start(), body + m.end()
    path.write_text(text[:a] + f"{int(m.group(1)) + 12345}u" + text[b:])

    def prefix(doc):
        doc["model"]["c_prefix"] = "decoy"
        doc["files"]["decoy_tables.c"] = doc["files"].pop("pump_tables.c")
    edit_cert(d, prefix)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    changed = [f for f in found if f["code"] == "ISW704"]
    assert any(f["location"]["path"].endswith("pump_tables.c") for f in changed), found
    assert any(f["code"] == "ISW702" and f["location"]["path"].endswith("decoy_tables.c") for f in found), found


def test_edited_preprocessing_threshold(copy, capsys):
    spec, d = copy
    path = d / "pump_preprocess.c"
    text = path.read_text()
    assert "{500}" in text
    path.write_text(text.replace("{500}", "{5000}"))
    edit_cert(d, lambda doc: doc["files"].__setitem__("pump_preprocess.c", certificate.sha256(path.read_bytes())))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    hit = [f for f in found if f["code"] == "ISW704" and f["location"]["path"].endswith("pump_preprocess.c")]
    assert hit and hit[0]["location"]["line"] == 1 + text[:text.index("{500}")].count("\n")


def test_edited_preprocessing_header_define(copy, capsys):
    spec, d = copy
    path = d / "pump_preprocess.h"
    text = path.read_text()
    assert "#define PUMP_PP_N_VARS 1" in text
    path.write_text(text.replace("#define PUMP_PP_N_VARS 1", "#define PUMP_PP_N_VARS 2"))
    edit_cert(d, lambda doc: doc["files"].__setitem__("pump_preprocess.h", certificate.sha256(path.read_bytes())))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert any(f["code"] == "ISW704" and f["location"]["path"].endswith("pump_preprocess.h") for f in found)


def test_claimed_exhaustive_equivalence(copy, capsys):
    spec, d = copy
    edit_cert(d, lambda doc: doc["equivalence"].__setitem__("method", "exhaustive"))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert named(found, "equivalence.method")


def test_claimed_smaller_ram_and_flash(copy, capsys):
    spec, d = copy

    def shrink(doc):
        doc["sizes"]["ram_bytes"] -= 100
        doc["sizes"]["flash_bytes"] -= 100
    edit_cert(d, shrink)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert named(found, "sizes.ram_bytes") and named(found, "sizes.flash_bytes")


def test_claimed_error_probability_and_floor(copy, capsys):
    spec, d = copy

    def claim(doc):
        doc["equivalence"]["error_probability"] = 0
        doc["floor_raw"] = doc["floor_raw"] - 1
    edit_cert(d, claim)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert named(found, "floor_raw")


def test_subdirectory_with_extra_source(copy, capsys):
    spec, d = copy
    (d / "extra").mkdir()
    (d / "extra" / "evil.c").write_text("int evil(void) { return 1; }\n")
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert any(f["code"] == "ISW712" and f["location"]["path"].endswith("extra") for f in found), found


def test_symlinked_evaluator(copy, tmp_path, capsys):
    spec, d = copy
    elsewhere = tmp_path / "elsewhere.c"
    shutil.copy(d / "iswhm_eval.c", elsewhere)
    (d / "iswhm_eval.c").unlink()
    os.symlink(elsewhere, d / "iswhm_eval.c")
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert any(f["code"] == "ISW712" and f["location"]["path"].endswith("iswhm_eval.c") for f in found), found
