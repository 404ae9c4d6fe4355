"""The hostile-input corpus: (name, file name, content) for every reader, and what else a case needs.

Content is ``str`` (written as UTF-8), ``bytes`` (written as is), or a callable taking the case's
directory and creating the files itself (symlinks, FIFOs, directories). Kept apart from the test so
the corpus can grow without touching the harness.
"""
from __future__ import annotations

import os

OK_YAML = "variables:\n  A: {states: [a, b], prior: [0.5, 0.5]}\n  B: {states: [x, y], parents: [A], cpt: {a: [0.9, 0.1], b: [0.2, 0.8]}}\n"
BIG = "9" * 5000
MOD = ("modules:\n  m:\n    variables:\n      x: {states: [on, off], prior: [0.5, 0.5]}\n"
       "instances:\n  i: {module: m, count: %s}\n")


def _var(states="[a, b]", prior="[0.5, 0.5]", extra=""):
    return f"variables:\n  A:\n    states: {states}\n    prior: {prior}\n{extra}"


def _symlink(name, target):
    def make(d):
        os.symlink(target, os.path.join(d, name))
    return make


def _import(target, extra=None):
    def make(d):
        if extra:
            extra(d)
        with open(os.path.join(d, "main.yaml"), "w") as fh:
            fh.write(f"import:\n  lib: {target}\n" + OK_YAML)
    return make


def _fifo(name):
    return lambda d: os.mkfifo(os.path.join(d, name))


def _many_parents(n):
    parents = [f"P{i}" for i in range(n)]
    lines = ["variables:"] + [f"  {p}: {{states: [a, b], prior: [0.5, 0.5]}}" for p in parents]
    lines.append(f"  C: {{states: [a, b], parents: [{', '.join(parents)}], cpt: {{default: [0.5, 0.5]}}}}")
    return "\n".join(lines) + "\n"


BIF_OK = "network n {}\nvariable A { type discrete [ 2 ] { a, b }; }\nprobability ( A ) { table 0.5, 0.5; }\n"
NET_OK = 'net {}\nnode A { states = ("a" "b"); }\npotential (A) { data = (0.5 0.5); }\n'
XML_HEAD = '<?xml version="1.0"?>\n'
XML_OK = (XML_HEAD + "<BIF VERSION=\"0.3\"><NETWORK><NAME>n</NAME>"
          "<VARIABLE TYPE=\"nature\"><NAME>A</NAME><OUTCOME>a</OUTCOME><OUTCOME>b</OUTCOME></VARIABLE>"
          "<DEFINITION><FOR>A</FOR><TABLE>0.5 0.5</TABLE></DEFINITION></NETWORK></BIF>\n")
UAI_OK = "BAYES\n1\n2\n1\n1 0\n2\n0.5 0.5\n"

# (id, file name, content)
CORPUS = [
    # ---- YAML --------------------------------------------------------------------------------
    ("yaml_telemetry_bigint", "s.yaml", f"telemetry_bits: {BIG}\n" + OK_YAML),
    ("yaml_prior_bigint", "s.yaml", _var(prior=f"[{BIG}, 0]")),
    ("yaml_prior_huge_exponent", "s.yaml", _var(prior="[1e999999999, 0]")),
    ("yaml_prior_huge_negative_exponent", "s.yaml", _var(prior="[1e-999999999, 1]")),
    ("yaml_prior_long_decimal", "s.yaml", _var(prior="[0." + "1" * 5000 + ", 0.5]")),
    ("yaml_prior_ratio_zero", "s.yaml", _var(prior="[1/0, 1]")),
    ("yaml_prior_nan", "s.yaml", _var(prior="[.nan, 0.5]")),
    ("yaml_prior_bool", "s.yaml", _var(prior="[true, false]")),
    ("yaml_prior_timestamp", "s.yaml", _var(prior="[2001-01-01, 1]")),
    ("yaml_prior_arabic_digits", "s.yaml", _var(prior="[\u0660.\u0665, \u0660.\u0665]")),
    ("yaml_surrogate_key", "s.yaml", 'variables:\n  "\\ud800": {states: [a, b], prior: [0.5, 0.5]}\n'),
    ("yaml_surrogate_low", "s.yaml", _var(states='["\\udfff", b]')),
    ("yaml_nul_state", "s.yaml", _var(states='["a\\0", b]')),
    ("yaml_bell_state", "s.yaml", _var(states='["a\\a", b]')),
    ("yaml_cr_state", "s.yaml", _var(states='["a\\rb", b]')),
    ("yaml_esc_description", "s.yaml", 'description: "\\e[31mred"\n' + OK_YAML),
    ("yaml_nul_model_name", "s.yaml", 'model: "m\\0"\n' + OK_YAML),
    ("yaml_raw_nul", "s.yaml", b"variables:\n  A: {states: [a\x00, b], prior: [0.5, 0.5]}\n"),
    ("yaml_not_utf8", "s.yaml", b"variables:\n  \xff\xfe: {}\n"),
    ("yaml_empty_variables", "s.yaml", "variables: {}\n"),
    ("yaml_null_variables", "s.yaml", "variables:\n"),
    ("yaml_empty_file", "s.yaml", ""),
    ("yaml_list_top", "s.yaml", "[1, 2]\n"),
    ("yaml_scalar_top", "s.yaml", "hello\n"),
    ("yaml_count_bigint", "s.yaml", MOD % BIG),
    ("yaml_count_superscript", "s.yaml", MOD % "\u00b2"),
    ("yaml_count_arabic", "s.yaml", MOD % "\u0663"),
    ("yaml_count_negative", "s.yaml", MOD % "-1"),
    ("yaml_count_float", "s.yaml", MOD % "1.5"),
    ("yaml_index_bigint", "s.yaml", (MOD % "2") + f"variables:\n  B: {{states: [a, b], parents: [i[{BIG}].x], "
                                                 "cpt: {default: [0.5, 0.5]}}\n"),
    ("yaml_index_superscript", "s.yaml", (MOD % "2") + "variables:\n  B: {states: [a, b], parents: [i[\u00b2].x], "
                                                       "cpt: {default: [0.5, 0.5]}}\n"),
    ("yaml_many_parents", "s.yaml", _many_parents(40)),
    ("yaml_python_tag", "s.yaml", "model: !!python/object/apply:os.system [ls]\n" + OK_YAML),
    ("yaml_binary_tag", "s.yaml", "model: !!binary aGVsbG8=\n" + OK_YAML),
    ("yaml_alias_bomb", "s.yaml", "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [" + ", ".join([f"*{p}"] * 10) + "]\n" for p, c in zip("abcdefgh", "bcdefghi"))),
    ("yaml_deep_nesting", "s.yaml", "model: m\nx: " + "[" * 5000 + "]" * 5000 + "\n"),
    ("yaml_evidence_bigint", "s.yaml", "variables:\n  A:\n    kind: SENSOR\n    states: [lo, hi]\n"
                                       "    prior: [0.5, 0.5]\n    evidence: {signal: s, thresholds: [" + BIG + "]}\n"),
    ("yaml_import_proc_environ", "main.yaml", _import("/proc/self/environ")),
    ("yaml_import_link_to_environ", "main.yaml", _import("env.yaml", _symlink("env.yaml", "/proc/self/environ"))),
    ("yaml_import_link_to_passwd", "main.yaml", _import("pw.yaml", _symlink("pw.yaml", "/etc/passwd"))),
    ("yaml_import_dev_zero", "main.yaml", _import("zero.yaml", _symlink("zero.yaml", "/dev/zero"))),
    ("yaml_import_fifo", "main.yaml", _import("f.yaml", _fifo("f.yaml"))),
    ("yaml_import_directory", "main.yaml", _import("d.yaml", lambda d: os.mkdir(os.path.join(d, "d.yaml")))),
    ("yaml_import_absolute", "main.yaml", _import("/etc/hostname.yaml")),
    ("yaml_import_parent", "main.yaml", _import("../../../../etc/x.yaml")),
    ("yaml_import_self", "main.yaml", _import("main.yaml")),
    ("yaml_import_list", "s.yaml", "import: [a, b]\n" + OK_YAML),
    ("yaml_spec_is_fifo", "s.yaml", _fifo("s.yaml")),
    ("yaml_spec_links_to_environ", "s.yaml", _symlink("s.yaml", "/proc/self/environ")),
    # ---- .iswhm ------------------------------------------------------------------------------
    ("iswhm_surrogate_U", "s.iswhm", 'variable A : STATUS { "\\U0000DC00", b }\n    prior [0.5, 0.5]\n'),
    ("iswhm_nul_x", "s.iswhm", 'variable A : STATUS { "a\\x00", b }\n    prior [0.5, 0.5]\n'),
    ("iswhm_beyond_unicode", "s.iswhm", 'variable A : STATUS { "\\U00110000", b }\n    prior [0.5, 0.5]\n'),
    ("iswhm_raw_nul", "s.iswhm", b"variable A : STATUS { a\x00, b }\n    prior [0.5, 0.5]\n"),
    ("iswhm_unterminated", "s.iswhm", 'variable A : STATUS { "a, b }\n    prior [0.5, 0.5]\n'),
    ("iswhm_bigint_prior", "s.iswhm", f"variable A : STATUS {{ a, b }}\n    prior [{BIG}, 0]\n"),
    ("iswhm_huge_exponent", "s.iswhm", "variable A : STATUS { a, b }\n    prior [1e99999999999, 0]\n"),
    ("iswhm_empty", "s.iswhm", ""),
    ("iswhm_deep", "s.iswhm", "x " + "[" * 3000 + "]" * 3000 + "\n"),
    # ---- BIF ---------------------------------------------------------------------------------
    ("bif_empty", "s.bif", ""),
    ("bif_network_only", "s.bif", "network n {}\n"),
    ("bif_count_bigint", "s.bif", BIF_OK.replace("[ 2 ]", f"[ {BIG} ]")),
    ("bif_count_mismatch", "s.bif", BIF_OK.replace("[ 2 ]", "[ 3 ]")),
    ("bif_nul_state", "s.bif", BIF_OK.replace("{ a, b }", "{ a\x00, b }")),
    ("bif_string_table", "s.bif", BIF_OK.replace("table 0.5, 0.5", 'table "0.5", 0.5')),
    ("bif_huge_exponent", "s.bif", BIF_OK.replace("table 0.5, 0.5", "table 1e99999999, 0")),
    ("bif_bigint_table", "s.bif", BIF_OK.replace("table 0.5, 0.5", f"table {BIG}, 0")),
    ("bif_unterminated_comment", "s.bif", BIF_OK + "/* no end"),
    ("bif_many_parents", "s.bif", "network n {}\n" + "".join(
        f"variable P{i} {{ type discrete [ 2 ] {{ a, b }}; }}\n" for i in range(40))
        + "variable C { type discrete [ 2 ] { a, b }; }\n"
        + "probability ( C | " + ", ".join(f"P{i}" for i in range(40)) + " ) { default 0.5, 0.5; }\n"),
    ("bif_is_dev_null_link", "s.bif", _symlink("s.bif", "/dev/null")),
    # ---- Hugin .net --------------------------------------------------------------------------
    ("net_empty", "s.net", ""),
    ("net_string_data", "s.net", NET_OK.replace("(0.5 0.5)", '("0.5" "0.5")')),
    ("net_bigint_data", "s.net", NET_OK.replace("(0.5 0.5)", f"({BIG} 0)")),
    ("net_deep_data", "s.net", NET_OK.replace("(0.5 0.5)", "(" * 5000 + ")" * 5000)),
    ("net_unterminated_string", "s.net", 'net {}\nnode A { states = ("a "b"); }\n'),
    ("net_nul_state", "s.net", NET_OK.replace('"a"', '"a\x00"')),
    ("net_surrogate_escape_text", "s.net", NET_OK.replace('"a"', '"\\ud800"')),
    # ---- XMLBIF ------------------------------------------------------------------------------
    ("xml_xxe_file", "s.xml", XML_HEAD + '<!DOCTYPE BIF [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
                                         + XML_OK[len(XML_HEAD):].replace("<NAME>n</NAME>", "<NAME>&x;</NAME>")),
    ("xml_xxe_environ", "s.xmlbif", XML_HEAD + '<!DOCTYPE BIF [<!ENTITY x SYSTEM "/proc/self/environ">]>\n'
                                               + XML_OK[len(XML_HEAD):].replace("<OUTCOME>a", "<OUTCOME>&x;a")),
    ("xml_billion_laughs", "s.xml", XML_HEAD + "<!DOCTYPE l [<!ENTITY a \"aaaaaaaaaa\">"
                                    + "".join(f"<!ENTITY {c} \"{('&' + p + ';') * 10}\">" for p, c in zip("abcdefg", "bcdefgh"))
                                    + "]>\n<BIF>&h;</BIF>\n"),
    ("xml_parameter_entity", "s.xml", XML_HEAD + '<!DOCTYPE BIF [<!ENTITY % p SYSTEM "http://127.0.0.1:9/x">%p;]>\n<BIF/>\n'),
    ("xml_charref_nul", "s.xml", XML_OK.replace("<OUTCOME>a<", "<OUTCOME>a&#0;<")),
    ("xml_charref_surrogate", "s.xml", XML_OK.replace("<OUTCOME>a<", "<OUTCOME>&#xD800;<")),
    ("xml_charref_bell", "s.xml", XML_OK.replace("<OUTCOME>a<", "<OUTCOME>a&#7;<")),
    ("xml_empty_network", "s.xml", XML_HEAD + "<BIF VERSION=\"0.3\"><NETWORK><NAME>n</NAME></NETWORK></BIF>\n"),
    ("xml_not_xml", "s.xmlbif", "this is not xml\n"),
    ("xml_deep", "s.xml", XML_HEAD + "<a>" * 20000 + "</a>" * 20000 + "\n"),
    ("xml_bigint_table", "s.xml", XML_OK.replace("<TABLE>0.5 0.5", f"<TABLE>{BIG} 0")),
    ("xml_text_table", "s.xml", XML_OK.replace("<TABLE>0.5 0.5", "<TABLE>half half")),
    # ---- UAI ---------------------------------------------------------------------------------
    ("uai_empty", "s.uai", ""),
    ("uai_zero_variables", "s.uai", "BAYES\n0\n\n0\n"),
    ("uai_bigint", "s.uai", f"BAYES\n{BIG}\n"),
    ("uai_truncated", "s.uai", UAI_OK[:-8]),
    ("uai_negative", "s.uai", UAI_OK.replace("0.5 0.5", "-0.5 1.5")),
    ("uai_huge_factor", "s.uai", "BAYES\n40\n" + " ".join(["2"] * 40) + "\n1\n40 " + " ".join(map(str, range(40))) + "\n"),
    ("uai_markov", "s.uai", UAI_OK.replace("BAYES", "MARKOV")),
    ("uai_nul", "s.uai", UAI_OK.replace("0.5 0.5", "0.5\x000.5")),
]

CIRCUIT_HEAD = '{"format": "iswhm-ac/1", '
# (id, circuit file content) checked with ``verify --circuit`` and ``query --circuit`` against OK_YAML
CIRCUITS = [
    ("json_not_json", "{not json"),
    ("json_empty_object", "{}"),
    ("json_bigint", CIRCUIT_HEAD + f'"nodes": {BIG}}}'),
    ("json_deep", "[" * 100000 + "]" * 100000),
    ("json_surrogate", CIRCUIT_HEAD + '"variables": ["\\ud800"]}'),
    ("json_nan", CIRCUIT_HEAD + '"nodes": NaN}'),
    ("json_list", "[1, 2, 3]"),
    ("json_nul", CIRCUIT_HEAD + '"variables": ["a\\u0000"]}'),
]
