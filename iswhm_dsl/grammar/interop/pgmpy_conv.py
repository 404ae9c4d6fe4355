"""Model <-> pgmpy ``DiscreteBayesianNetwork`` with ``TabularCPD``s (see the package docstring)."""
from __future__ import annotations

from iswhm_dsl.model import Model, Variable


def _network_class():
    from iswhm_dsl.grammar.interop.common import _need

    models = _need("pgmpy.models", "pgmpy")
    return getattr(models, "DiscreteBayesianNetwork", None) or models.BayesianNetwork


def to_pgmpy(model: Model):
    """A pgmpy network with the model's variables, states, parents and CPTs (as doubles)."""
    from iswhm_dsl.grammar.interop.common import _need, meta_of

    TabularCPD = _need("pgmpy.factors.discrete", "pgmpy").TabularCPD
    net = _network_class()()
    for var in model.variables:
        net.add_node(var.name)
        net.nodes[var.name].update(meta_of(var))
    net.add_edges_from((p, var.name) for var in model.variables for p in var.parents)
    cpds = []
    for var in model.variables:
        # pgmpy: one column per parent configuration, the first parent varying slowest = our row order
        values = [[float(row[j]) for row in var.cpt] for j in range(var.card)]
        states = {var.name: list(var.states), **{p: list(model[p].states) for p in var.parents}}
        cpds.append(TabularCPD(var.name, var.card, values, evidence=list(var.parents) or None,
                               evidence_card=[model[p].card for p in var.parents] or None, state_names=states))
    net.add_cpds(*cpds)
    net.name = model.name
    return net


def from_pgmpy(net, name: str | None = None) -> Model:
    """A Model from a pgmpy network with TabularCPDs (variables in the network's node order)."""
    from iswhm_dsl.grammar.interop.common import _finish, _fraction, fields_of

    variables = []
    for node in net.nodes():
        cpd = net.get_cpds(node)
        parents = tuple(cpd.variables[1:])
        states = tuple(str(s) for s in cpd.state_names[node])
        table = cpd.get_values()                     # (card, product of parent cards)
        rows = tuple(tuple(_fraction(table[j, r]) for j in range(len(states))) for r in range(table.shape[1]))
        variables.append(Variable(str(node), states, tuple(str(p) for p in parents), rows,
                                  **fields_of(net.nodes[node])))
    return _finish(variables, name or getattr(net, "name", "") or "model", "<pgmpy>")
