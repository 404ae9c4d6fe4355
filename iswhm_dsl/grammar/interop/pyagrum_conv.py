"""Model <-> ``pyagrum.BayesNet`` (see the package docstring)."""
from __future__ import annotations

from iswhm_dsl.model import Model, Variable


def to_pyagrum(model: Model):
    """A pyAgrum BayesNet with the model's variables (labelled), arcs and CPTs (as doubles)."""
    from iswhm_dsl.grammar.interop.common import _need, meta_of

    gum = _need("pyagrum", "pyagrum")
    bn = gum.BayesNet(model.name)
    for var in model.variables:
        desc = ";".join(f"{k}={v}" for k, v in meta_of(var).items())
        bn.add(gum.LabelizedVariable(var.name, desc, list(var.states)))
    for var in model.variables:
        for p in var.parents:
            bn.addArc(p, var.name)
    for var in model.variables:
        cpt = bn.cpt(var.name)
        for config, row in zip(model.parent_configs(var), var.cpt):
            cpt[dict(zip(var.parents, config))] = [float(x) for x in row]
    return bn


def from_pyagrum(bn, name: str | None = None) -> Model:
    """A Model from a pyAgrum BayesNet (variables in node-id order, parents in the CPT's order)."""
    import itertools

    from iswhm_dsl.grammar.interop.common import _finish, _fraction, fields_of

    variables = []
    for node in sorted(bn.nodes()):
        v = bn.variable(node)
        var_name = v.name()
        cpt = bn.cpt(var_name)
        parents = tuple(cpt.names[1:])
        parent_states = [bn.variable(p).labels() for p in parents]
        rows = []
        for config in itertools.product(*parent_states):
            values = cpt[dict(zip(parents, config))] if parents else cpt.toarray()
            rows.append(tuple(_fraction(x) for x in values))
        meta = dict(part.split("=", 1) for part in v.description().split(";") if "=" in part)
        variables.append(Variable(var_name, tuple(v.labels()), parents, tuple(rows), **fields_of(meta)))
    return _finish(variables, name or _name_of(bn) or "model", "<pyagrum>")


def _name_of(bn) -> str:
    try:
        return str(bn.property("name"))
    except Exception:          # pyAgrum raises when the property is not set
        return ""
