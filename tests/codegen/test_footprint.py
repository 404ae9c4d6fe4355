"""The on-board footprint counts the evaluator, the evidence preprocessing and the telemetry (issue 12 §9), and
`iswhm tables --max-flash/--max-ram` fails when a budget is exceeded. Oracle: gcc's own symbol sizes of the
generated objects (nm -S), and the CLI's exit status and files."""
from __future__ import annotations

import subprocess

from oracles.c_harness import GCC_FLAGS, need_gcc, write_files
from iswhm_dsl.cli import main
from iswhm_dsl.codegen import footprint, preprocess, preprocess_c
from codegen.test_c_codegen import ROOT, generate

PUMP = ROOT / "tests" / "fixtures" / "defects" / "base.yaml"


def _symbol_bytes(obj, kinds: str) -> int:
    out = subprocess.run(["nm", "-S", str(obj)], capture_output=True, text=True, check=True).stdout
    total = 0
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2].lower() in kinds:
            total += int(parts[1], 16)
    return total


def test_rover_footprint_counts_the_preprocessing_windows_and_telemetry(tmp_path):
    gcc = need_gcc()
    model, cm, target, tables, tb, layout = generate("rover", "q31@30", tmp_path)
    plan = preprocess.plan_of(model)
    assert plan.vars, "the rover has evidence mappings"
    files = preprocess_c.render(plan)
    write_files(tmp_path, files)
    fp = footprint.footprint(tables, plan, layout)
    s = tables.sizes()
    assert fp["ram_total"] > s["ram_total"] and fp["flash_total"] > s["flash_total"]
    src = next(n for n in files if n.endswith(".c"))
    obj = tmp_path / "pp.o"
    r = subprocess.run([gcc, *GCC_FLAGS, "-c", str(tmp_path / src), "-o", str(obj)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert fp["ram"]["pp_windows"] + fp["ram"]["pp_state"] == _symbol_bytes(obj, "bcd")   # the object's RAM
    assert fp["flash"]["pp_tables"] == _symbol_bytes(obj, "r")                              # its const tables
    assert fp["ram"]["pp_windows"] >= 2000                                                  # ~2.6 KB on the rover
    tobj = tmp_path / "tel.o"
    r = subprocess.run([gcc, *GCC_FLAGS, f"-I{tmp_path}", "-c", str(tmp_path / "iswhm_telemetry.c"), "-o", str(tobj)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert fp["flash"]["telemetry_tables"] == _symbol_bytes(tobj, "r")


def test_budgets_fail_naming_the_budget_and_the_figure(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["tables", str(PUMP), "--target", "q31", "-o", str(out), "--max-flash", "100", "--bounds-search", "0"])
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists()
    assert "--max-flash 100 B" in err and "flash " in err
    rc = main(["tables", str(PUMP), "--target", "q31", "-o", str(out), "--max-ram", "10", "--bounds-search", "0"])
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists() and "--max-ram 10 B" in err
    rc = main(["tables", str(PUMP), "--target", "q31", "-o", str(out), "--max-flash", "1000000", "--max-ram", "1000000",
               "--bounds-search", "0"])
    assert rc == 0 and (out / "pump.cert.json").is_file()


def test_report_warns_against_the_budget():
    fp = {"flash_total": 33284, "ram_total": 1000}
    assert footprint.budget_warnings(fp, None, None, None) == []        # 13% of the NXT's flash
    w = footprint.budget_warnings(fp, None, 32768, None)
    assert len(w) == 1 and "33284 B" in w[0] and "--max-flash 32768 B" in w[0]
    w = footprint.budget_warnings({"flash_total": 70000, "ram_total": 20000}, {"flash": 80000, "ram": 1}, None, None)
    assert len(w) == 2 and "80000 B" in w[0] and "20000 B" in w[1]
    assert "flash 33284 B = 12.7% of the NXT's 262144 B" in footprint.budget_line(fp, None)
