"""`verify --tables` reuses, within one process, what the pipeline already computed (issue 12 follow-up): the
spec is compiled once and the model/kinds/structure/equivalence/diagnosability checks run once when the
certificate records the options the verify run used; with other options they run again. Reuse never changes a
byte: the rebuild equals a fresh build, and every tampering is still found (test_tamper.py).

Oracles: call counts of the compiler and of each check's ``run`` (counted here, independent of the code under
test), and a fresh ``build_artifacts`` in its own pipeline (no reuse) for the bytes."""
from __future__ import annotations

import json
import threading

import pytest

from iswhm_dsl.infer import query
from iswhm_dsl.verify import pipeline
from release_helpers import codes, edit_cert, verify_tables

REUSABLE = ("model", "kinds", "structure", "equivalence", "diagnosability")


@pytest.fixture
def counts(monkeypatch):
    """Calls of the compiler and of each check's run during the test."""
    seen = {"compile": 0}
    real_compile = query.compile_model

    def compile_model(*a, **k):
        seen["compile"] += 1
        return real_compile(*a, **k)
    monkeypatch.setattr(query, "compile_model", compile_model)
    for cls in pipeline.CHECKS:
        seen[cls.name] = 0
        real = cls.run

        def run(self, ctx, _real=real, _name=cls.name):
            seen[_name] += 1
            return _real(self, ctx)
        monkeypatch.setattr(cls, "run", run)
    return seen


def test_rebuild_reuses_the_compiled_circuit_and_the_finished_checks(copy, capsys, counts):
    spec, d = copy
    status, found = verify_tables(spec, d, capsys)
    assert status == 0, found
    assert codes(found) == {"ISW700"}
    assert counts["compile"] == 1, counts           # the verify run's; the rebuild takes its circuit
    for name in REUSABLE:
        assert counts[name] == 1, (name, counts)
    assert counts["bounds"] == 1, counts            # the verify run had no --bits: the rebuild bounds it


@pytest.mark.parametrize("flag", [["--seed", "7"], ["--trials", "3"], ["--max-joint", "5"],
                                  ["--max-observable-joint", "3"]])
def test_other_options_rerun_the_checks(copy, capsys, counts, flag):
    """The certificate records seed 0 and the default trials/limits: a verify run with other ones cannot stand
    for the rebuild's checks, so the rebuild runs them again (and still verifies)."""
    spec, d = copy
    status, found = verify_tables(spec, d, capsys, *flag)
    assert status == 0, found
    assert codes(found) == {"ISW700"}
    for name in REUSABLE:
        assert counts[name] == 2, (flag, name, counts)


def test_circuit_file_is_not_reused(copy, capsys, counts):
    """With --circuit the verify run checks a file; the rebuild still compiles the spec itself."""
    spec, d = copy
    status, found = verify_tables(spec, d, capsys, "--circuit", str(d / "pump.circuit.json"))
    assert status == 0, found
    assert counts["compile"] == 1, counts           # the rebuild's own (the verify run read the file)
    for name in REUSABLE:
        assert counts[name] == 2, (name, counts)


def test_reused_rebuild_is_byte_identical_to_a_fresh_build(copy):
    from iswhm_dsl.release import tables_rebuild as rb
    from iswhm_dsl.release.build import build_artifacts
    from iswhm_dsl.verify.context import VerifyContext, VerifyOptions

    spec, d = copy
    model, _ = pipeline.load_spec(str(spec))
    cert, problem = rb.read_certificate(d / "pump.cert.json")
    assert problem is None
    options, bad = rb.recorded_options(cert)
    assert not bad
    fresh = build_artifacts(model, str(spec), options["target"], options["eps"], options["floor"],
                            options["telemetry_bits"], options["bounds_search"], options["seed"],
                            options["derivatives"])
    ctx = VerifyContext(model, VerifyOptions(), spec_path=str(spec))
    pipeline.default_pipeline().run(ctx)
    reused = rb.rebuild(model, str(spec), options, prior=ctx)
    assert reused.files == fresh.files
    assert sorted(p.name for p in d.iterdir()) == sorted(fresh.files)
    for name, text in fresh.files.items():
        assert (d / name).read_text() == text, name
    assert [r.name for r in reused.report.results] == [r.name for r in fresh.report.results]
    assert [r.status for r in reused.report.results] == [r.status for r in fresh.report.results]


def test_a_failing_check_is_reused_as_failing(copy, capsys, counts):
    """A spec edited after the build: the reused results are those of the edited spec (ISW705 stale)."""
    spec, d = copy
    text = spec.read_text()
    spec.write_text(text.replace("prior: [0.95, 0.05]", "prior: [0.94, 0.06]", 1))
    assert spec.read_text() != text
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert "ISW705" in codes(found), found
    assert counts["compile"] == 1, counts


def test_tampered_claim_still_found_with_reuse(copy, capsys, counts):
    spec, d = copy
    edit_cert(d, lambda doc: doc["equivalence"].__setitem__("method", "schwartz-zippel"))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert any(f["code"] == "ISW709" and "equivalence.method" in f["message"] for f in found), found
    assert counts["equivalence"] == 1, counts


def test_no_prefetch_thread_outlives_the_run(copy, capsys):
    spec, d = copy
    status, found = verify_tables(spec, d, capsys)
    assert status == 0, found
    assert not [t for t in threading.enumerate() if t.name.startswith("iswhm-")], threading.enumerate()


def test_prefetch_ignores_a_bad_certificate(copy, capsys):
    spec, d = copy
    (d / "pump.cert.json").write_text(json.dumps({"format": "iswhm-cert/1", "options": {"target": 5}}))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1, found
    assert "ISW703" in codes(found), found
    err = capsys.readouterr().err
    assert "Traceback" not in err
