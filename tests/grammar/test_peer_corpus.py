"""Networks other projects wrote (/work/shared/peer_corpus, MANIFEST.tsv): iswhm reads what it must
read, agreeing CPT by CPT with pgmpy and pyAgrum where they read the file; refuses what it must refuse
with a located diagnostic (path:line:col, an IswhmError); never raises anything else.

The corpus is not part of the project: it is looked for next to the repository
(``<repo>/../shared/peer_corpus``) and at /work/shared/peer_corpus; the tests skip when it is absent.
pyAgrum's BIF, Hugin and UAI parsers store single-precision floats, so agreement with pyAgrum on those
is checked to 2e-7; pgmpy and pyAgrum's XMLBIF parse doubles (1e-9)."""
from __future__ import annotations

import csv
import logging
import re
import shutil
import warnings
from pathlib import Path

import pytest

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError

REPO = Path(__file__).resolve().parents[2]


def corpus_dir() -> Path | None:
    for d in (REPO.parent / "shared" / "peer_corpus", Path("/work/shared/peer_corpus")):
        if (d / "MANIFEST.tsv").is_file():
            return d
    return None


def manifest() -> list[dict]:
    d = corpus_dir()
    if d is None:
        return []
    rows = []
    with open(d / "MANIFEST.tsv", encoding="utf-8", newline="") as f:
        for row in csv.reader(f, delimiter="\t"):
            if not row or row[0].startswith("#") or row[0] == "file":
                continue
            rows.append({"file": row[0], "expect": row[5], "peer_wrong": set(filter(None, row[6].split(","))),
                         "reason": row[7] if len(row) > 7 else ""})
    return rows


ROWS = manifest()
# Files whose MANIFEST expectation iswhm does not meet, with the reason (checked strictly: when iswhm
# changes so that they pass, the mark must go).
KNOWN = {
    "agrum__BIFReader_file1.bif": "a network with no variables: iswhm refuses an empty model (E212, issue 12)",
    "agrum__BNBIFXMLReader_file1.xmlbif": "a network with no variables: iswhm refuses an empty model (E212, issue 12)",
    "agrum__BNUAIReader_file3.uai": "factor 5 (scope 4 1 5) has rows summing to 0.8 and 1.4 in every axis order "
                                    "of its 12 values; iswhm refuses it with a located E206",
}
# Large files: their peer comparison runs with -m slow only (iswhm's own read stays in the default run).
SLOW_PEERS = {"agrum__Munin1.bif", "agrum__Munin1.xmlbif", "agrum__bn_c.bif", "unbbayes__bn191_treewidth_20.net",
              "agrum__Pigs.bif", "agrum__Pigs.xmlbif", "agrum__Link.bif", "agrum__Link.xmlbif"}
LOCATED = re.compile(r"^.+:\d+:\d+: error\[[A-Z]+[0-9]+\]: ")


def _id(row: dict) -> str:
    return row["file"]


def _params():
    if not ROWS:
        return [pytest.param(None, marks=pytest.mark.skip(reason="no peer corpus (../shared/peer_corpus)"))]
    out = []
    for row in ROWS:
        marks = []
        if row["file"] in KNOWN:
            marks.append(pytest.mark.xfail(reason=KNOWN[row["file"]], strict=True))
        out.append(pytest.param(row, id=_id(row), marks=marks))
    return out


def _load(path: Path):
    """('read', model) or ('refuse', error); any other exception fails the test."""
    try:
        return "read", loader.load(path)
    except IswhmError as exc:
        return "refuse", exc


@pytest.mark.parametrize("row", _params())
def test_corpus_file_read_or_refused_as_the_manifest_says(row):
    path = corpus_dir() / row["file"]
    got, result = _load(path)
    if got == "refuse":
        text = str(result)
        assert result.span is not None and result.span.line > 0, f"unlocated refusal: {text}"
        assert LOCATED.match(text), text
    if row["expect"] != "any":
        assert got == row["expect"], f"{row['file']}: expected {row['expect']}, got {got}: " \
                                     f"{result if got == 'refuse' else ''} ({row['reason']})"


# ---- agreement with the peers ------------------------------------------------------------------
def _clean(name: str) -> str:
    return re.sub(r"\s+", "_", str(name).strip())


def pgmpy_cpts(path: Path):
    """{variable: (child states, parent names, get(child state, {parent: state}) -> float)} from pgmpy."""
    readwrite = pytest.importorskip("pgmpy.readwrite")
    ext = loader.format_of(path)
    reader = {".bif": readwrite.BIFReader, ".net": readwrite.NETReader, ".uai": readwrite.UAIReader,
              ".xmlbif": readwrite.XMLBIFReader, ".xml": readwrite.XMLBIFReader,
              ".bifxml": readwrite.XMLBIFReader}[ext]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        logging.disable(logging.CRITICAL)
        try:
            model = reader(path=str(path)).get_model()
        finally:
            logging.disable(logging.NOTSET)
    out = {}
    for cpd in model.get_cpds():
        names = [str(v) for v in cpd.variables]
        sn = {str(k): [str(s) for s in v] for k, v in cpd.state_names.items()}
        values = cpd.values

        def get(child_state, assignment, names=names, sn=sn, values=values):
            idx = [sn[names[0]].index(child_state)] + [sn[p].index(assignment[p]) for p in names[1:]]
            return float(values[tuple(idx)])

        out[_clean(names[0])] = (sn, names, get)
    return out


def pyagrum_cpts(path: Path, tmp: Path):
    gum = pytest.importorskip("pyagrum")
    ext = loader.format_of(path)
    if ext in (".xmlbif", ".xml"):  # pyAgrum knows XMLBIF by its .bifxml extension only
        target = tmp / (path.name.rsplit(".", 1)[0] + ".bifxml")
        shutil.copyfile(path, target)
        path = target
    bn = gum.loadBN(str(path))
    out = {}
    for node in bn.nodes():
        var = bn.variable(node)
        name = var.name()
        cpt = bn.cpt(node)
        names = list(cpt.names)
        sn = {n: [str(s) for s in bn.variable(n).labels()] for n in names}

        def get(child_state, assignment, name=name, cpt=cpt, sn=sn, bn=bn):  # bn owns cpt: keep it alive
            inst = {name: sn[name].index(child_state)}
            inst.update({p: sn[p].index(s) for p, s in assignment.items()})
            return float(cpt[inst])

        key = f"var_{name}" if ext == ".uai" else _clean(name)
        out[key] = (sn, [name] + [n for n in names if n != name], get)
    return out


def compare(model, peer: dict, tol: float, uai_names: bool = False) -> None:
    assert set(peer) == {v.name for v in model}, "the peer and iswhm see different variables"
    for var in model:
        sn, names, get = peer[var.name]
        child = names[0]
        parents = names[1:]
        by_clean = {_clean(p) if not uai_names else f"var_{p}": p for p in parents}
        assert set(by_clean) == set(var.parents), f"{var.name}: parents differ"
        peer_states = {(_clean(s)): s for s in sn[child]}
        for config, row in zip(model.parent_configs(var), var.cpt):
            assignment = {}
            for p, s in zip(var.parents, config):
                pname = by_clean[p]
                assignment[pname] = {(_clean(x)): x for x in sn[pname]}[s]
            values = [get(peer_states[s], assignment) for s in var.states]
            total = sum(values)
            for s, x, y in zip(var.states, row, values):
                assert abs(float(x) - y / total) <= tol, f"{var.name}={s} | {config}: iswhm {float(x)!r}, " \
                                                           f"peer {y!r}"


def _peer_params():
    out = []
    for row in ROWS:
        if row["expect"] != "read" or row["file"] in KNOWN:
            continue
        for peer in ("pgmpy", "pyagrum"):
            if peer in row["peer_wrong"]:
                continue
            size = (corpus_dir() / row["file"]).stat().st_size
            # pgmpy's pyparsing NETReader takes seconds per few KB (hepar2.net: 40 s)
            slow = row["file"] in SLOW_PEERS or size > 300_000 or (peer == "pgmpy" and size > 20_000) or (
                peer == "pgmpy" and row["file"].endswith(".net") and size > 6_000)
            marks = [pytest.mark.slow] if slow else []
            out.append(pytest.param(row, peer, id=f"{row['file']}-{peer}", marks=marks))
    return out or [pytest.param(None, None, marks=pytest.mark.skip(reason="no peer corpus"))]


@pytest.mark.parametrize("row,peer", _peer_params())
def test_read_files_agree_with_the_peers_that_read_them(row, peer, tmp_path):
    path = corpus_dir() / row["file"]
    model = loader.load(path)
    ext = loader.format_of(path)
    try:
        if peer == "pgmpy":
            cpts, tol = pgmpy_cpts(path), 1e-9
        else:
            cpts = pyagrum_cpts(path, tmp_path)
            tol = 1e-9 if ext in (".xmlbif", ".xml", ".bifxml") else 2e-7
    except pytest.skip.Exception:
        raise
    except BaseException as exc:  # the peer cannot read it: nothing to compare
        pytest.skip(f"{peer} does not read {row['file']}: {type(exc).__name__}: {str(exc)[:120]}")
    compare(model, cpts, tol, uai_names=(ext == ".uai" and peer == "pyagrum"))
