"""Test helpers for the generated C: build tables + C for a network and target, compile a batch harness
with the system gcc, run it on evidence rows (binary stdin -> binary stdout), and sample evidence."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

GCC_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-ffp-contract=off"]

BATCH_HARNESS = r"""#include <stdio.h>
#include <stdint.h>
#include "iswhm_eval.h"
#include "iswhm_telemetry.h"
#include "%(model)s_tables.h"

/* stdin: rows of int16 evidence (state or -1); stdout per row: f, d[slots], posterior[slots], flag, packet */
int main(void)
{
    int16_t ev[%(n_vars)d];
    uint8_t flag, packet[ISWHM_TELEMETRY_BYTES];
    uint32_t v, s, row = 0u;
    iswhm_init();
    while (fread(ev, sizeof ev, 1, stdin) == 1) {
        iswhm_word_t f;
        iswhm_unobserve_all();
        for (v = 0u; v < %(n_vars)du; ++v) {
            if (ev[v] >= 0) {
                (void)iswhm_observe(v, (uint32_t)ev[v]);
            }
        }
        f = iswhm_evaluate();
        iswhm_differentiate();
        fwrite(&f, sizeof f, 1, stdout);
        for (v = 0u; v < %(n_vars)du; ++v) {
            for (s = 0u; s < iswhm_state_count(v); ++s) {
                iswhm_word_t d = iswhm_retracted(v, s);
                fwrite(&d, sizeof d, 1, stdout);
            }
        }
        for (v = 0u; v < %(n_vars)du; ++v) {
            for (s = 0u; s < iswhm_state_count(v); ++s) {
                iswhm_prob_t q = iswhm_posterior(v, s);
                fwrite(&q, sizeof q, 1, stdout);
            }
        }
        flag = (uint8_t)iswhm_below_floor();
        fwrite(&flag, 1, 1, stdout);
        iswhm_telemetry_encode((uint8_t)(row & 0xffu), packet);
        fwrite(packet, sizeof packet, 1, stdout);
        ++row;
    }
    return 0;
}
"""

DECODE_HARNESS = r"""#include <stdio.h>
#include <stdint.h>
#include "iswhm_telemetry.h"

/* stdin: packets; stdout per packet: status, seq, flag, fault (uint32), q[faults] (uint16) */
int main(void)
{
    uint8_t packet[ISWHM_TELEMETRY_BYTES];
    iswhm_packet_t p;
    while (fread(packet, sizeof packet, 1, stdin) == 1) {
        int8_t status = (int8_t)iswhm_telemetry_decode(packet, &p);
        fwrite(&status, 1, 1, stdout);
        fwrite(&p.seq, 1, 1, stdout);
        fwrite(&p.below_floor, 1, 1, stdout);
        fwrite(&p.fault, sizeof p.fault, 1, stdout);
        fwrite(p.q, sizeof p.q, 1, stdout);
    }
    return 0;
}
"""


def need_gcc() -> str:
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler (gcc) on PATH")
    return gcc


def write_files(directory: Path, files: dict[str, str]) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (directory / name).write_text(text)


def compile_harness(directory: Path, model: str, n_vars: int, source: str, name: str, extra_c=()) -> Path:
    gcc = need_gcc()
    src = directory / f"{name}.c"
    src.write_text(source % {"model": model, "n_vars": n_vars})
    exe = directory / name
    cmd = [gcc, *GCC_FLAGS, f"-I{directory}", str(src), *[str(directory / c) for c in extra_c], "-o", str(exe)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


def run_rows(exe: Path, data: bytes) -> bytes:
    r = subprocess.run([str(exe)], input=data, capture_output=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def sample_evidence(model, n: int, seed: int, observe_share: float = 0.5) -> np.ndarray:
    """Rows of evidence: forward samples of the network with a random share of variables observed, and
    a quarter of the rows with uniformly random (possibly impossible) observations."""
    rng = np.random.default_rng(seed)
    names = model.names
    index = {x: k for k, x in enumerate(names)}
    values = np.zeros((n, len(names)), dtype=np.int64)
    for name in model.topological_order():
        var = model[name]
        k = index[name]
        row = np.zeros(n, dtype=np.int64)
        for p in var.parents:
            row = row * model[p].card + values[:, index[p]]
        cpt = np.array([[float(x) for x in r] for r in var.cpt])
        cdf = np.cumsum(cpt[row], axis=1)
        u = rng.random(n)[:, None]
        values[:, k] = np.minimum((u >= cdf).sum(axis=1), var.card - 1)
    cards = np.array([v.card for v in model.variables])
    uniform = rng.integers(0, 1 << 30, size=(n, len(names))) % cards
    pick_uniform = rng.random(n) < 0.25
    values = np.where(pick_uniform[:, None], uniform, values)
    observed = rng.random((n, len(names))) < observe_share
    return np.where(observed, values, -1).astype(np.int64)
