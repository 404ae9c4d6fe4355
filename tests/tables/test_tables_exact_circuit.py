"""A circuit with no parameter (every CPT entry 0 or 1): exact arithmetic, so the q floor is the
smallest positive P(e), and the generated C still builds warning-free."""
import subprocess
from fractions import Fraction

from oracles.c_harness import need_gcc, write_files
from iswhm_dsl.cli import main
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.loader import load
from iswhm_dsl.targets.registry import get_target
from iswhm_dsl.verify.analysis import bounds

SPEC = """model: exact
variables:
  A: {kind: STATUS, states: [on, off], prior: [1, 0]}
  S: {kind: SENSOR, states: [hi, lo], parents: [A], function: {on: hi, off: lo}}
"""


def test_exact_circuit_has_a_floor_and_builds(tmp_path, capsys):
    spec = tmp_path / "exact.yaml"
    spec.write_text(SPEC)
    circuit = compile_model(load(str(spec))).circuit
    tb = bounds.analyse(circuit, get_target("q31@30"), [0], Fraction(1, 10_000))
    assert tb.achievable and 0 < tb.floor < Fraction(1, 2 ** 30) and tb.floor_raw == 1
    for target in ("q31@30", "q15@14", "bfp32", "float32"):
        out = tmp_path / target
        assert main(["tables", str(spec), "--target", target, "-o", str(out)]) == 0, capsys.readouterr().err
        files = {p.name: p.read_text() for p in out.iterdir()}
        write_files(tmp_path / f"c_{target}", files)
        src = tmp_path / f"c_{target}"
        subprocess.run([need_gcc(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
                        str(src / "iswhm_eval.c"), str(src / "exact_tables.c")], check=True, cwd=src)
