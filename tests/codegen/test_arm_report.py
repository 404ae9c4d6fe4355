"""Embedded build report: the ARM7TDMI cost classes, and (with arm-none-eabi-gcc + qemu-arm) sizes that match the
tables' own accounting and a traced ARM run whose result equals the Python emulation's."""
from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from oracles.networks import ROOT
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.loader import load
from iswhm_dsl.codegen import arm_report, tables_c
from iswhm_dsl.codegen.arm_report import Insn, classify
from iswhm_dsl.tables.emulate import clamps_of, run_batch
from iswhm_dsl.tables.layout import build_tables
from iswhm_dsl.targets.registry import get_target

BASE = ROOT / "tests" / "fixtures" / "defects" / "base.yaml"


@pytest.mark.parametrize("insn, taken, cycles", [
    (Insn(4, "ldr", "r3, [r5]"), False, 3),
    (Insn(4, "ldrh", "r8, [r5, #2]!"), False, 3),
    (Insn(4, "ldrls", "pc, [pc, r6, lsl #2]"), False, 5),
    (Insn(4, "str", "r3, [r2]"), False, 2),
    (Insn(4, "push", "{r4, r5, r6, lr}"), False, 5),
    (Insn(4, "pop", "{r4, r5, pc}"), False, 7),
    (Insn(4, "ldmia", "r0!, {r1-r3}"), False, 5),
    (Insn(4, "umlal", "r6, fp, r0, r9"), False, 7),
    (Insn(4, "umull", "r0, r1, r2, r3"), False, 6),
    (Insn(4, "mul", "r0, r1, r2"), False, 5),
    (Insn(4, "bne", "82a4 <x>"), True, 3),
    (Insn(4, "bne", "82a4 <x>"), False, 1),
    (Insn(4, "bx", "lr"), True, 3),
    (Insn(4, "add", "r3, r1, r3"), False, 1),
    (Insn(4, "orr", "r0, r6, fp, lsl #2"), False, 1),
    (Insn(4, "orr", "r0, r6, fp, lsl r2"), False, 2),
    (Insn(4, "lsl", "r3, r2, r1"), False, 2),
    (Insn(2, "lsls", "r0, r1"), False, 2),
    (Insn(2, "lsls", "r0, r1, #3"), False, 1),
    (Insn(4, "mov", "pc, lr"), False, 3),
    (Insn(4, "svc", "0x00000000"), False, 3),
])
def test_cost_classes(insn, taken, cycles):
    assert classify(insn, taken)[1] == cycles


def need_toolchain():
    missing = arm_report.missing_tools(need_qemu=True)
    if missing:
        pytest.skip(f"ARM toolchain not installed: {', '.join(missing)} "
                    "(apt-get install gcc-arm-none-eabi qemu-user libnewlib-arm-none-eabi)")


@pytest.fixture(scope="module")
def pump():
    model = load(BASE)
    circuit = compile_model(model).circuit
    return model, circuit


@pytest.mark.parametrize("target", ["q31@29", "bfp32"])
def test_report_sizes_and_cycles(pump, target):
    need_toolchain()
    model, circuit = pump
    t = build_tables(circuit, get_target(target), model.name, clamps_of(model), model.health_outputs())
    files = tables_c.render_all(t, {"model": t.model, "target": t.target.name})
    ev = arm_report.observe_all_evidence(model, 0)
    rep = arm_report.report(files, t.model, t.n_vars, {"observe all": ev})
    assert rep["available"]
    sizes = t.sizes()
    for mode in ("arm", "thumb"):
        e = rep["modes"][mode]
        assert e["sizes"][".rodata"] >= sizes["flash_total"]                # const tables land in .rodata
        assert abs(e["sizes"][".bss"] - sizes["ram_total"]) <= 8            # the work buffer (padding aside)
        assert e["sizes"][".data"] == 0
        c = e["cycles"]["observe all"]
        assert c["instructions"] > t.n_nodes                                 # at least one instruction per node
        assert c["instructions"] <= c["cycles"] <= 7 * c["instructions"]
        assert sum(c["by_class"].values()) == c["cycles"]
        if mode == "arm":                        # one flash wait state: loads, then fetches too, cost more
            w = c["one_wait_state"]
            assert c["cycles"] < w["code_in_ram"] < w["code_in_flash"] == w["code_in_ram"] + c["instructions"]
        else:
            assert "one_wait_state" not in c
    lines = arm_report.format_report(rep)
    assert any("cycle [observe all]" in x for x in lines)
    assert rep["cflags"].endswith("-O2" if target.startswith("q") else "-Os")       # the target's level


def test_traced_arm_run_computes_the_emulated_result(pump):
    """The harness's exit status is the sum of the health posteriors (mod 128): ARM code == emulation."""
    need_toolchain()
    model, circuit = pump
    target = get_target("q31@29")
    t = build_tables(circuit, target, model.name, clamps_of(model), model.health_outputs())
    files = tables_c.render_all(t, {"model": t.model, "target": t.target.name})
    ev = arm_report.observe_all_evidence(model, 3)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, text in files.items():
            (work / name).write_text(text)
        for thumb in (False, True):
            elf = arm_report.build_harness(work, t.model, t.n_vars, ev, thumb, work, arm_report.cflags_for(files))
            status = subprocess.run(["qemu-arm", "-cpu", "ti925t", str(elf)], capture_output=True).returncode
            want = run_batch(circuit, target, np.array([ev]), clamps_of(model), t.floor_raw)
            total = sum(int(want["posterior"][0, t.var_slot[v] + s]) for v in t.health
                        for s in range(t.var_slot[v + 1] - t.var_slot[v]))
            total += int(want["flag"][0])
            assert status == (total & 0xFFFFFFFF) & 0x7F
