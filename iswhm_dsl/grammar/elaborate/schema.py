"""What a spec may say and how much of it: the allowed keys of each section and the size limits
that keep elaboration bounded (documented in docs/spec-format.md)."""
from __future__ import annotations

MAX_IMPORT_DEPTH = 16
MAX_MODULE_DEPTH = 32
MAX_COUNT = 4096
MAX_VARIABLES = 100_000
MAX_ROWS = 1 << 20
MAX_MATCH_WORK = 4_000_000  # rows x keys (keyed CPTs) or rows x comparisons (rules)

TOP_KEYS = frozenset({"iswhm", "model", "description", "tolerance", "telemetry_bits", "import", "modules",
                      "variables", "instances", "rules"})
TELEMETRY_BITS = range(1, 17)      # bits per health posterior in the telemetry packet (codegen/telemetry.py)
VAR_KEYS = frozenset({"kind", "description", "states", "parents", "prior", "cpt", "function", "sensor",
                      "instance", "clamp", "deterministic",
                      "evidence"})  # evidence mapping: iswhm_dsl/grammar/evidence.py
SOURCES = ("prior", "cpt", "function", "sensor")
MODULE_KEYS = frozenset({"description", "params", "ports", "variables", "instances", "rules"})
INSTANCE_KEYS = frozenset({"module", "description", "args", "ports", "count"})
RULE_KEYS = frozenset({"description", "if", "then", "weight"})
SENSOR_KEYS = frozenset({"reads", "health", "noise", "map", "faulty"})
RULE_STATES = ("holds", "violated")
