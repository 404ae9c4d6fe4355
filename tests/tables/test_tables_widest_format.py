"""``iswhm tables --target q15`` (no fractional bits named) takes the most bits that do not overflow."""
import json
from pathlib import Path

from iswhm_dsl.cli import main
from iswhm_dsl.loader import load
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.targets.registry import get_target
from iswhm_dsl.verify.analysis import bounds

SPEC = Path(__file__).resolve().parents[1] / "fixtures" / "defects" / "f01_overflow_q_format.yaml"   # Q1.15 overflows at node 20


def test_the_widest_safe_count_is_the_largest_without_overflow():
    circuit = compile_model(load(str(SPEC))).circuit
    F = bounds.largest_safe_frac_bits(circuit, get_target("q15"))
    assert F is not None and F < 15
    assert not bounds.fixed_ranges(circuit, get_target(f"q15@{F}")).overflows
    assert bounds.fixed_ranges(circuit, get_target(f"q15@{F + 1}")).overflows


def test_bare_q15_picks_it_and_says_so(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["tables", str(SPEC), "--target", "q15", "--target-error", "0.05", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "note: q15 overflows this circuit; using q15@14" in text
    assert json.loads((out / "tank.cert.json").read_text())["target"]["name"] == "q15@14"


def test_named_bits_are_kept_and_refused_when_they_overflow(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["tables", str(SPEC), "--target", "q15@15", "--target-error", "0.05", "-o", str(out)]) == 1
    assert "ISW601" in capsys.readouterr().err and not out.exists()
