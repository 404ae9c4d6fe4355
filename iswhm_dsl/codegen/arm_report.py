"""Embedded build report: section sizes with arm-none-eabi-gcc and an ARM7TDMI cycle estimate under qemu-arm.

Method (docs/tables.md): the generated ``<model>_tables.c`` and ``iswhm_eval.c`` are compiled with
``-mcpu=arm7tdmi`` and the target's optimisation level (:data:`OPT_LEVEL`: -O2 for the q formats, else
-Os), in ARM mode and with ``-mthumb``; ``arm-none-eabi-size -A`` of the two objects gives
.text/.rodata/.data/.bss. A freestanding harness (no libc; exits through the Linux ``exit`` system
call, so ``qemu-arm`` user mode runs it) performs one full reasoning cycle as the paper's Listing 1
does: observe the evidence, evaluate, differentiate, read every health posterior
(``iswhm_health_posteriors``) and the below-floor flag, between two marker functions. ``qemu-arm -singlestep -d exec,nochain`` logs every executed instruction's
address; each address is classified from ``arm-none-eabi-objdump -d`` and charged the ARM7TDMI
cycle count of its class (:data:`COSTS`, from the ARM7TDMI technical reference manual, zero wait
states): data processing 1 (+1 register-specified shift, 3 when it writes the PC), LDR 3 (5 to PC),
STR 2, LDM n+2 (n+4 with PC), STM n+1, MUL 5 / MLA 6 / UMULL 6 / UMLAL 7 (the worst multiplier
early-termination case), a taken branch 3 and a not-taken one 1, SWI 3. A conditional non-branch
instruction is always charged as executed, so the estimate is an upper bound for the traced path.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

GCC, SIZE, OBJDUMP, NM, QEMU = "arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-objdump", \
    "arm-none-eabi-nm", "qemu-arm"
CLOCK_HZ = 48_000_000
CFLAGS = ("-std=c99", "-mcpu=arm7tdmi", "-ffreestanding", "-Wall", "-Wextra", "-Werror", "-pedantic")
# Per target the level that runs one cycle fastest (measured on the rover, docs/tables.md): the q formats'
# word ops are a multiply and a shift, and -O2 takes ~11 % off their cycle for ~1.1 KB of flash; bfp32's
# and float32's are larger inlined bodies or calls, where -O2 only grows the code (bfp32: +3.4 KB, no faster).
OPT_LEVEL = {"q15": "-O2", "q31": "-O2"}
DEFAULT_OPT = "-Os"
_TARGET = re.compile(r'#define \w+_TARGET "(\w+)')


def cflags_for(files: dict[str, str]) -> tuple[str, ...]:
    """The build flags for the generated files: CFLAGS and the target's optimisation level."""
    m = _TARGET.search(files.get("iswhm_eval.h", ""))
    return CFLAGS + (OPT_LEVEL.get(m.group(1) if m else "", DEFAULT_OPT),)


def missing_tools(need_qemu: bool = True) -> list[str]:
    """The tools of this report that are not on PATH."""
    tools = [GCC, SIZE, OBJDUMP, NM] + ([QEMU] if need_qemu else [])
    return [t for t in tools if shutil.which(t) is None]


# ---- sizes ---------------------------------------------------------------------------------------
def object_sizes(obj: Path) -> dict[str, int]:
    out = subprocess.run([SIZE, "-A", str(obj)], capture_output=True, text=True, check=True).stdout
    sizes = {".text": 0, ".rodata": 0, ".data": 0, ".bss": 0}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            name = parts[0]
            for sec in sizes:
                if name == sec or name.startswith(sec + "."):
                    sizes[sec] += int(parts[1])
    return sizes


def build_sizes(src_dir: Path, model: str, thumb: bool, work: Path, flags: tuple[str, ...]) -> dict[str, int]:
    """Summed sections of every generated object: tables, evaluator, preprocessing, telemetry."""
    total = {".text": 0, ".rodata": 0, ".data": 0, ".bss": 0}
    for name in sorted(p.name for p in src_dir.glob("*.c")):
        obj = work / (name + (".thumb" if thumb else ".arm") + ".o")
        _run([GCC, *flags, *(["-mthumb"] if thumb else []), f"-I{src_dir}", "-c", str(src_dir / name),
              "-o", str(obj)])
        for k, v in object_sizes(obj).items():
            total[k] += v
    return total


# ---- the cycle harness ---------------------------------------------------------------------------
HARNESS = r"""#include <stdint.h>
#include <stddef.h>
#include "iswhm_eval.h"
#include "%(model)s_tables.h"

void *memset(void *p, int c, size_t n);
void *memcpy(void *d, const void *s, size_t n);
void _start(void);
void iswhm_cycle_begin(void);
void iswhm_cycle_end(void);
void iswhm_cycle_mark(void);

void *memset(void *p, int c, size_t n)
{
    unsigned char *q = p;
    while (n--) {
        *q++ = (unsigned char)c;
    }
    return p;
}

void *memcpy(void *d, const void *s, size_t n)
{
    unsigned char *q = d;
    const unsigned char *r = s;
    while (n--) {
        *q++ = *r++;
    }
    return d;
}

static const int16_t evidence[%(n_vars)d] = { %(evidence)s };
volatile uint32_t iswhm_sink;

__attribute__((noinline)) void iswhm_cycle_begin(void) { iswhm_sink = 0u; }
__attribute__((noinline)) void iswhm_cycle_end(void) { iswhm_sink ^= 1u; }
__attribute__((noinline)) void iswhm_cycle_mark(void) { iswhm_sink += 1u; }

static void harness_exit(int code)
{
    register int r0 __asm__("r0") = code;
    register int r7 __asm__("r7") = 1;
    __asm__ volatile ("svc #0" : : "r"(r0), "r"(r7));
}

static uint32_t reasoning_cycle(void)
{
    static iswhm_prob_t post[%(model_upper)s_N_HEALTH_STATES];
    uint32_t v, k, n, acc = 0u;
    for (v = 0u; v < %(n_vars)du; ++v) {   /* the paper's Listing 1: observe every sensor and command */
        if (evidence[v] >= 0) {
            (void)iswhm_observe(v, (uint32_t)evidence[v]);
        }
    }
    iswhm_cycle_mark();
    (void)iswhm_evaluate();
    iswhm_cycle_mark();
    iswhm_differentiate();
    iswhm_cycle_mark();
    n = iswhm_health_posteriors(post);     /* Listing 1's getPosteriors() */
    for (k = 0u; k < n; ++k) {
        acc += (uint32_t)post[k];
    }
    acc += (uint32_t)iswhm_below_floor();
    return acc;
}

void _start(void)
{
    uint32_t acc;
    iswhm_init();                      /* nothing observed, the flight-rule clamps applied */
    %(warm)s
    iswhm_cycle_begin();
    acc = reasoning_cycle();
    iswhm_cycle_end();
    iswhm_sink = acc;
    harness_exit((int)(acc & 0x7fu));
    for (;;) {
    }
}
"""


def build_harness(src_dir: Path, model: str, n_vars: int, evidence, thumb: bool, work: Path,
                  flags: tuple[str, ...], warm: bool = False) -> Path:
    """The cycle harness for ``evidence``; ``warm``: one cycle on the same evidence runs first, so the
    measured one is a cycle whose sensors read as before."""
    text = HARNESS % {"model": model, "model_upper": model.upper(), "n_vars": n_vars,
                      "warm": "(void)reasoning_cycle();       /* the previous cycle, on the same evidence */"
                      if warm else "", "evidence": ", ".join(str(int(x)) for x in evidence)}
    src = work / "cycle_harness.c"
    src.write_text(text)
    elf = work / ("cycle" + (".thumb" if thumb else ".arm") + ".elf")
    _run([GCC, *flags, *(["-mthumb"] if thumb else []), "-nostdlib", "-nostartfiles", "-static",
          f"-I{src_dir}", str(src), str(src_dir / "iswhm_eval.c"), str(src_dir / f"{model}_tables.c"),
          "-lgcc", "-Wl,-e,_start", "-o", str(elf)])
    return elf


# ---- cost model ----------------------------------------------------------------------------------
COSTS = {"data": 1, "data_shift_reg": 2, "data_pc": 3, "mul": 5, "mla": 6, "mull": 6, "mlal": 7,
         "ldr": 3, "ldr_pc": 5, "str": 2, "branch_taken": 3, "branch_not_taken": 1, "swi": 3}
_COND = r"(?:eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?"
_BRANCH = re.compile(r"^(?:b|bl|bx|blx)" + _COND + r"(?:\.[nw])?$")
_LINE = re.compile(r"^\s*([0-9a-f]+):\s+(?:[0-9a-f]{4,8}\s+(?:[0-9a-f]{4}\s+)?)?(\S+)\s*(.*)$")


@dataclass
class Insn:
    size: int
    mnemonic: str
    operands: str


def disassemble(elf: Path) -> dict[int, Insn]:
    out = subprocess.run([OBJDUMP, "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    insns: dict[int, Insn] = {}
    for line in out.splitlines():
        parts = line.split("\t")
        if len(parts) < 3 or not parts[0].strip().endswith(":"):
            continue
        addr = int(parts[0].strip()[:-1], 16)
        raw = parts[1].split()
        size = sum(len(h) for h in raw) // 2
        insns[addr] = Insn(size, parts[2].strip(), parts[3].strip() if len(parts) > 3 else "")
    return insns


def classify(insn: Insn, taken: bool) -> tuple[str, int]:
    """(class, cycles) of one executed instruction."""
    mn, ops = insn.mnemonic.lower(), insn.operands.lower()
    base = re.sub(r"\.[nw]$", "", mn)
    if _BRANCH.match(mn):
        return ("branch_taken", COSTS["branch_taken"]) if taken else ("branch_not_taken", COSTS["branch_not_taken"])
    regs = _reglist(ops)
    if base.startswith(("pop", "ldm")):
        n = len(regs)
        return "ldm", n + 2 + (2 if "pc" in regs else 0)
    if base.startswith(("push", "stm")):
        return "stm", len(regs) + 1
    if re.match(r"^(umlal|smlal)", base):
        return "mlal", COSTS["mlal"]
    if re.match(r"^(umull|smull)", base):
        return "mull", COSTS["mull"]
    if re.match(r"^mla", base):
        return "mla", COSTS["mla"]
    if re.match(r"^mul", base):
        return "mul", COSTS["mul"]
    if re.match(r"^ldr", base):
        dest = ops.split(",")[0].strip()
        return ("ldr_pc", COSTS["ldr_pc"]) if dest == "pc" else ("ldr", COSTS["ldr"])
    if re.match(r"^str", base):
        return "str", COSTS["str"]
    if re.match(r"^(svc|swi)", base):
        return "swi", COSTS["swi"]
    dest = ops.split(",")[0].strip()
    if dest == "pc":
        return "data_pc", COSTS["data_pc"]
    reg = r"(?:r\d+|ip|lr|fp|sl|sb)"
    if (base.startswith(("lsl", "lsr", "asr", "ror")) and re.search(r",\s*" + reg + r"\s*$", ops)) or \
            re.search(r"(?:lsl|lsr|asr|ror)\s+" + reg + r"\b", ops):
        return "data_shift_reg", COSTS["data_shift_reg"]
    return "data", COSTS["data"]


def _reglist(ops: str) -> list[str]:
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return []
    out = []
    for part in m.group(1).split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-")
            out += [f"r{k}" for k in range(int(a.strip()[1:]), int(b.strip()[1:]) + 1)]
        elif part:
            out.append(part)
    return out


def symbols(elf: Path) -> dict[str, int]:
    out = subprocess.run([NM, str(elf)], capture_output=True, text=True, check=True).stdout
    table = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            table[parts[2]] = int(parts[0], 16) & ~1
    return table


_TRACE = re.compile(r"\[[0-9a-f]+/([0-9a-f]+)/")


@dataclass
class CycleEstimate:
    instructions: int
    cycles: int
    by_class: dict[str, int] = field(default_factory=dict)      # class -> cycles
    by_phase: dict[str, int] = field(default_factory=dict)      # observe / upward / downward / posteriors

    @property
    def microseconds(self) -> float:
        return self.cycles / CLOCK_HZ * 1e6


def one_wait_state(est: CycleEstimate) -> dict[str, int]:
    """Upper bounds on the cycle with one flash wait state (the NXT's AT91SAM7 at 48 MHz reads its flash
    in two cycles, without a cache): the tables are in flash, so every single LDR/LDRH/LDRB is charged
    one more cycle (those of v[] and the stack, in RAM, too: the trace has no data addresses); code
    run from flash also pays one per executed ARM instruction fetch; code copied to RAM does not."""
    loads = est.by_class.get("ldr", 0) // COSTS["ldr"]
    return {"code_in_ram": est.cycles + loads, "code_in_flash": est.cycles + loads + est.instructions}


def trace_pcs(elf: Path, work: Path) -> tuple[list[int], int, int]:
    """The addresses qemu-arm executed, and the positions of the two cycle markers in that list."""
    log = work / (elf.name + ".trace")
    subprocess.run([QEMU, "-cpu", "ti925t", "-singlestep", "-d", "exec,nochain", "-D", str(log), str(elf)],
                   capture_output=True, timeout=300)
    syms = symbols(elf)
    begin, end = syms["iswhm_cycle_begin"], syms["iswhm_cycle_end"]
    pcs = [int(m.group(1), 16) for m in _TRACE.finditer(log.read_text())]
    log.unlink()
    try:
        start = pcs.index(begin)
        stop = pcs.index(end, start)
    except ValueError:
        raise RuntimeError("the cycle markers were not executed (qemu trace incomplete)") from None
    return pcs, start, stop


def trace_cycles(elf: Path, work: Path) -> CycleEstimate:
    """Executed instructions between the cycle markers, charged by class (see the module docstring)."""
    pcs, start, stop = trace_pcs(elf, work)
    insns = disassemble(elf)
    syms = symbols(elf)
    by_class: dict[str, int] = {}
    total = 0
    count = 0
    mark = syms.get("iswhm_cycle_mark")
    phases = iter(PHASES[1:])
    phase = PHASES[0]
    by_phase: dict[str, int] = {}
    for k in range(start, stop):
        pc = pcs[k]
        if pc == mark:
            phase = next(phases, phase)
        insn = insns.get(pc)
        if insn is None:
            continue
        taken = pcs[k + 1] != pc + insn.size
        cls, cyc = classify(insn, taken)
        by_class[cls] = by_class.get(cls, 0) + cyc
        by_phase[phase] = by_phase.get(phase, 0) + cyc
        total += cyc
        count += 1
    return CycleEstimate(count, total, dict(sorted(by_class.items())), by_phase)


PHASES = ("observe", "upward", "downward", "posteriors")   # the harness marks the boundaries (marker calls
                                                           # and the loop's own code count with the phase)


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:2])} ... failed:\n{r.stderr.strip()[:2000]}")


# ---- the report ----------------------------------------------------------------------------------
def report(files: dict[str, str], model: str, n_vars: int, evidences: dict[str, list[int]],
           modes: tuple[str, ...] = ("arm", "thumb"), warm: tuple[str, ...] = ()) -> dict:
    """Sizes and the cycle estimate for each named evidence set, per instruction set in ``modes``
    ("arm", "thumb"), as a dict; the sets named in ``warm`` are measured on a cycle that follows one on
    the same evidence (nothing changed)."""
    missing = missing_tools(need_qemu=False)
    if missing:
        return {"available": False, "reason": f"not installed: {', '.join(missing)} (Debian: gcc-arm-none-eabi)"}
    with tempfile.TemporaryDirectory(prefix="iswhm-arm-") as tmp:
        work = Path(tmp)
        src = work / "src"
        src.mkdir()
        for name, text in files.items():
            if name.endswith((".c", ".h")):
                (src / name).write_text(text)
        flags = cflags_for(files)
        out: dict = {"available": True, "cflags": " ".join(flags), "clock_hz": CLOCK_HZ, "modes": {}}
        qemu = shutil.which(QEMU) is not None
        if not qemu:
            out["cycles_reason"] = f"{QEMU} not installed (Debian: qemu-user)"
        for mode in modes:
            thumb = mode == "thumb"
            entry: dict = {"sizes": build_sizes(src, model, thumb, work, flags)}
            s = entry["sizes"]
            entry["flash"] = s[".text"] + s[".rodata"] + s[".data"]
            entry["ram"] = s[".data"] + s[".bss"]
            if qemu:
                entry["cycles"] = {}
                for label, ev in evidences.items():
                    elf = build_harness(src, model, n_vars, ev, thumb, work, flags, warm=label in warm)
                    est = trace_cycles(elf, work)
                    entry["cycles"][label] = {"instructions": est.instructions, "cycles": est.cycles,
                                              "microseconds_at_48MHz": round(est.microseconds, 1),
                                              "by_class": est.by_class, "by_phase": est.by_phase}
                    if not thumb:                  # (Thumb fetches two instructions a flash read)
                        entry["cycles"][label]["one_wait_state"] = one_wait_state(est)
            out["modes"][mode] = entry
        return out


def format_report(rep: dict) -> list[str]:
    if not rep.get("available"):
        return [f"embedded build: skipped ({rep.get('reason')})"]
    lines = [f"embedded build ({rep['cflags']}):"]
    for mode, e in rep["modes"].items():
        s = e["sizes"]
        lines.append(f"  {mode:5s}: .text {s['.text']} B, .rodata {s['.rodata']} B, .data {s['.data']} B, "
                     f".bss {s['.bss']} B (flash {e['flash']} B, RAM {e['ram']} B)")
        for label, c in e.get("cycles", {}).items():
            lines.append(f"         cycle [{label}]: {c['instructions']} instructions, ~{c['cycles']} ARM7TDMI "
                         f"cycles = {c['microseconds_at_48MHz']} us at 48 MHz")
            if c.get("by_phase"):
                lines.append("           phases: " + ", ".join(f"{k} {v}" for k, v in c["by_phase"].items()))
            if c.get("one_wait_state"):
                w = c["one_wait_state"]
                lines.append(f"           one flash wait state (NXT at 48 MHz), at most: {w['code_in_ram']} with the "
                             f"code in RAM, {w['code_in_flash']} run from flash")
    if rep.get("cycles_reason"):
        lines.append(f"  cycles: skipped ({rep['cycles_reason']})")
    return lines


__all__ = ["COSTS", "CycleEstimate", "classify", "format_report", "missing_tools", "observe_all_evidence",
           "one_wait_state", "report", "trace_cycles"]



def observe_all_evidence(model, seed: int = 0) -> list[int]:
    """A realistic "observe all" evidence set: a forward sample of the network (seeded), keeping the
    values of every CMD and SENSOR variable (flight-rule clamps are applied by the evaluator)."""
    import random

    from iswhm_dsl.model import Kind

    rng = random.Random(seed)
    value: dict[str, int] = {}
    for name in model.topological_order():
        var = model[name]
        row = 0
        for p in var.parents:
            row = row * model[p].card + value[p]
        r, acc, pick = rng.random(), 0.0, var.card - 1
        for k, prob in enumerate(var.cpt[row]):
            acc += float(prob)
            if r < acc:
                pick = k
                break
        value[name] = pick
    observed = (Kind.CMD, Kind.SENSOR)
    if not any(v.kind in observed for v in model.variables):
        return [-1] * len(model.variables)
    return [value[v.name] if v.kind in observed else -1 for v in model.variables]
